"""Benchmark ``triangulation``: throughput of the four methods on the same random configurations.

Side by side in one process, on the same 10⁶ configurations (``--quick``: 2·10⁵): reflectors
and head centre uniform in a 40 m × 40 m square, heading uniform, bearings quantised to the
65535-count encoder (+Δ/2), odometric heading with a 0.2° error. Measured: configurations per
second of ``absolute`` (both δ recipes), ``relative``, ``total`` and ``hybrid`` through the
public batch API (best of 5 (quick: 9) interleaved repeats); PyGeodesy's ``pierlot`` called per
configuration on a sample; the single-pose latency of :func:`validation.localizer.triangulate_one`.
``ratio`` = hybrid / ToTal throughput (target ≥ 0.8). Also: absolute / ToTal slowdown (target
≤ 2.5×; the published C benchmark has the paper's method 3.98× slower than ToTal) and hybrid
vs PyGeodesy (target ≥ 1000×).
"""

import math
import time

import numpy as np

from tricycle_workbench.validation.localizer import triangulate, triangulate_one


def _configs(n, seed=0):
    rng = np.random.default_rng(seed)
    refl = rng.uniform(-20.0, 20.0, (n, 3, 2))
    p = rng.uniform(-20.0, 20.0, (n, 2))
    psi = rng.uniform(-math.pi, math.pi, n)
    d = refl - p[:, None, :]
    theta = np.mod(np.arctan2(d[..., 1], d[..., 0]) - psi[:, None], 2 * math.pi)
    delta = 2 * math.pi / 65535
    bearings = (np.floor(theta / delta) + 0.5) * delta
    heading = psi + rng.normal(0.0, math.radians(0.2), n)
    return refl, bearings, heading, p


def run(quick=False):
    """Measure the triangulation methods; returns the figures (see the module docstring)."""
    from pygeodesy import Vector3d
    from pygeodesy.resections import ResectionError, pierlot

    n = 200_000 if quick else 1_000_000
    repeats = 9 if quick else 5
    refl, bearings, heading, p = _configs(n)
    triangulate("hybrid", refl[:1000], bearings[:1000], heading[:1000])  # warm-up
    res = {"configurations": n}
    variants = {
        "total": ("total", {}),
        "relative": ("relative", {}),
        "absolute": ("absolute", {}),
        "absolute_area": ("absolute", {"delta_method": "area"}),
        "hybrid": ("hybrid", {}),
    }
    times = dict.fromkeys(variants, math.inf)
    outs = {}
    # interleaved repeats: on a shared machine a load change hits every method alike
    for _ in range(repeats):
        for name, (method, kwargs) in variants.items():
            h = heading if method in ("absolute", "hybrid") else None
            t0 = time.perf_counter()
            outs[name] = triangulate(method, refl, bearings, h, **kwargs)
            times[name] = min(times[name], time.perf_counter() - t0)
    for name in variants:
        res[f"{name}_per_s"] = n / times[name]
        x, y, _, s = outs[name]
        res[f"{name}_median_error_m"] = float(np.nanmedian(np.hypot(x - p[:, 0], y - p[:, 1])))
        res[f"{name}_fix_fraction"] = float(np.mean(s <= 2))
    # PyGeodesy, one call per configuration, on a sample
    m = 500 if quick else 3000
    pts = [[Vector3d(*refl[k, i], 0.0) for i in range(3)] for k in range(m)]
    a12 = np.degrees(np.mod(bearings[:m, 1] - bearings[:m, 0], 2 * math.pi)).tolist()
    a23 = np.degrees(np.mod(bearings[:m, 2] - bearings[:m, 1], 2 * math.pi)).tolist()
    t0 = time.perf_counter()
    for k in range(m):
        try:
            pierlot(pts[k][0], pts[k][1], pts[k][2], a12[k], a23[k])
        except ResectionError:
            pass
    t_pg = (time.perf_counter() - t0) / m
    res["pygeodesy_pierlot_per_s"] = 1.0 / t_pg
    # scalar path latency
    lat = {}
    for method in ("hybrid", "total"):
        h = heading[0] if method == "hybrid" else None
        ts = []
        for k in range(200 if quick else 1000):
            t0 = time.perf_counter()
            triangulate_one(method, refl[k], bearings[k], h)
            ts.append(time.perf_counter() - t0)
        lat[method] = float(np.median(ts))
    res["scalar_latency_hybrid_us"] = 1e6 * lat["hybrid"]
    res["scalar_latency_total_us"] = 1e6 * lat["total"]
    res["absolute_over_total_slowdown"] = times["absolute"] / times["total"]
    res["area_over_complex_slowdown"] = times["absolute_area"] / times["absolute"]
    res["hybrid_over_pygeodesy"] = res["hybrid_per_s"] / res["pygeodesy_pierlot_per_s"]
    res["targets"] = "hybrid/ToTal >= 0.8; absolute <= 2.5x slower than ToTal; >= 1000x PyGeodesy"
    res["baseline"] = "ToTal (Pierlot 2014), vectorised, same process, same configurations"
    res["ratio"] = res["hybrid_per_s"] / res["total_per_s"]
    return res


if __name__ == "__main__":
    for key, value in run(quick=True).items():
        print(f"{key}: {value}")
