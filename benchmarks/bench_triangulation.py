"""Benchmark ``triangulation``: throughput of the four methods on the same random configurations.

Side by side in one process, on the same 10⁶ configurations (``--quick``: 2·10⁵): reflectors
and head centre uniform in a 40 m × 40 m square, heading uniform, bearings quantised to the
65535-count encoder (+Δ/2), odometric heading with a 0.2° error. Measured: configurations per
second of ``absolute`` (both δ recipes), ``relative``, ``total`` and ``hybrid`` through the
public batch API (best of 5 (quick: 9) interleaved repeats); PyGeodesy's ``pierlot`` called per
configuration on a sample; the single-pose latency of :func:`validation.localizer.triangulate_one`.
``ratio`` = hybrid / ToTal throughput (target ≥ 0.9). Also: absolute / ToTal slowdown (target
≤ 2.5×; the published C benchmark has the paper's method 3.98× slower than ToTal) and hybrid
vs PyGeodesy (target ≥ 1000×).

**Against compiled C.** A ToTal with heading written here in C (:data:`C_TOTAL`, the same
formulas, one loop over the rows) is compiled with ``cc -O3 -march=native`` into a temporary
directory and called through ctypes on the same arrays; ``total_over_c`` is our ToTal's time
over the C one (target ≤ 2.5). Skipped cleanly (``c_total_per_s`` None) when no C compiler
works.

**Timing.** CPU time (``time.process_time``), minimum of the interleaved repeats, with the
process pinned to one CPU (``os.sched_setaffinity``) so that a math-library helper thread
cannot run on a second core unseen: its work is counted.
"""

import ctypes
import math
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from tricycle_workbench.validation.localizer import triangulate, triangulate_one

#: ToTal with heading (Pierlot & Van Droogenbroeck 2014, Algorithm 1), our own C source: the
#: cotangents clipped to ±1e8 as published, NaN pose where D = 0.
C_TOTAL = r"""
#include <math.h>
#define COT_MAX 1e8
static double clipcot(double a) {
    double t = 1.0 / tan(a);
    if (!(t <= COT_MAX)) t = COT_MAX; /* +inf (tan = +0) and NaN */
    if (t < -COT_MAX) t = -COT_MAX;
    return t;
}
void total_c(long n, const double *r, const double *b, double *x, double *y, double *psi) {
    for (long k = 0; k < n; k++) {
        const double *rk = r + 6 * k, *bk = b + 3 * k;
        double x1 = rk[0] - rk[2], y1 = rk[1] - rk[3];
        double x3 = rk[4] - rk[2], y3 = rk[5] - rk[3];
        double t12 = clipcot(bk[1] - bk[0]), t23 = clipcot(bk[2] - bk[1]);
        double den = t12 + t23, t31;
        t31 = den != 0.0 ? (1.0 - t12 * t23) / den : COT_MAX;
        if (t31 > COT_MAX) t31 = COT_MAX;
        if (t31 < -COT_MAX) t31 = -COT_MAX;
        double x12 = x1 + t12 * y1, y12 = y1 - t12 * x1;
        double x23 = x3 - t23 * y3, y23 = y3 + t23 * x3;
        double x31 = (x3 + x1) + t31 * (y3 - y1), y31 = (y3 + y1) - t31 * (x3 - x1);
        double k31 = x1 * x3 + y1 * y3 + t31 * (x1 * y3 - x3 * y1);
        double d = (x12 - x23) * (y23 - y31) - (y12 - y23) * (x23 - x31);
        if (d == 0.0) { x[k] = y[k] = psi[k] = NAN; continue; }
        double f = k31 / d;
        double xr = rk[2] + f * (y12 - y23), yr = rk[3] - f * (x12 - x23);
        x[k] = xr;
        y[k] = yr;
        psi[k] = atan2(rk[1] - yr, rk[0] - xr) - bk[0];
    }
}
"""


def compile_c_total(workdir):
    """Compile :data:`C_TOTAL` into ``workdir``; the ctypes function, or None (no compiler)."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        return None
    src, lib = Path(workdir) / "total.c", Path(workdir) / "libtotal.so"
    src.write_text(C_TOTAL)
    cmd = [cc, "-O3", "-march=native", "-shared", "-fPIC", "-o", str(lib), str(src), "-lm"]
    try:
        subprocess.run(cmd, check=True, capture_output=True, timeout=120)
        func = ctypes.CDLL(str(lib)).total_c
    except (OSError, subprocess.SubprocessError):
        return None
    dp = ctypes.POINTER(ctypes.c_double)
    func.argtypes = [ctypes.c_long, dp, dp, dp, dp, dp]
    func.restype = None

    def call(refl, bearings):
        n = bearings.shape[0]
        r = np.ascontiguousarray(refl, dtype=float)
        b = np.ascontiguousarray(bearings, dtype=float)
        out = [np.empty(n) for _ in range(3)]
        func(n, *(a.ctypes.data_as(dp) for a in (r, b, *out)))
        return out

    return call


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
    n = 200_000 if quick else 1_000_000
    repeats = 9 if quick else 5
    refl, bearings, heading, p = _configs(n)
    triangulate("hybrid", refl[:1000], bearings[:1000], heading[:1000])  # warm-up
    res = {"configurations": n}
    affinity = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    if affinity:
        os.sched_setaffinity(0, {min(affinity)})  # one core: helper threads are counted
    tmp = tempfile.TemporaryDirectory()
    try:
        c_total = compile_c_total(tmp.name)
        _measure(res, quick, n, repeats, refl, bearings, heading, p, c_total)
    finally:
        if affinity:
            os.sched_setaffinity(0, affinity)
        tmp.cleanup()
    return res


def _measure(res, quick, n, repeats, refl, bearings, heading, p, c_total):
    from pygeodesy import Vector3d
    from pygeodesy.resections import ResectionError, pierlot

    variants = {
        "total": ("total", {}),
        "relative": ("relative", {}),
        "absolute": ("absolute", {}),
        "absolute_area": ("absolute", {"delta_method": "area"}),
        "hybrid": ("hybrid", {}),
    }
    times = dict.fromkeys(variants, math.inf)
    times["c_total"] = math.inf
    outs = {}
    # interleaved repeats: on a shared machine a load change hits every method alike
    for _ in range(repeats):
        for name, (method, kwargs) in variants.items():
            h = heading if method in ("absolute", "hybrid") else None
            t0 = time.process_time()
            outs[name] = triangulate(method, refl, bearings, h, **kwargs)
            times[name] = min(times[name], time.process_time() - t0)
        if c_total is not None:
            t0 = time.process_time()
            xc, yc, _ = c_total(refl, bearings)
            times["c_total"] = min(times["c_total"], time.process_time() - t0)
    if c_total is not None:
        res["c_total_per_s"] = n / times["c_total"]
        res["total_over_c"] = times["total"] / times["c_total"]
        ok = outs["total"][3] == 0
        res["c_total_max_diff_m"] = float(
            np.max(np.hypot(xc[ok] - outs["total"][0][ok], yc[ok] - outs["total"][1][ok]))
        )
    else:
        res["c_total_per_s"] = None
        res["total_over_c"] = None
        res["c_total_note"] = "skipped: no working C compiler"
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
    res["targets"] = (
        "hybrid/ToTal >= 0.9; ToTal <= 2.5x the C ToTal; absolute <= 2.5x slower than ToTal; "
        ">= 1000x PyGeodesy"
    )
    res["baseline"] = "ToTal (Pierlot 2014), vectorised, same process, same configurations"
    res["ratio"] = res["hybrid_per_s"] / res["total_per_s"]


if __name__ == "__main__":
    for key, value in run(quick=True).items():
        print(f"{key}: {value}")
