"""Tests of validation/noise_bandwidth.py: scaled tables, the pose-noise fit, the sweep, the CLI.

The sweep tests run a short straight (2 m at 0.4 m/s from a 50 mm offset) with 3 runs at the
scales 0.25, 1 and 4, once with the ideal error model and once with 40 µs of latch jitter
(2 mrad of white bearing noise at 8 Hz).
"""

import csv
import json
import math

import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.gains import load_gain_table, tune
from tricycle_workbench.design.response import PoseNoise, closed_loop_matrices
from tricycle_workbench.validation.campaign import CampaignSpec, _default_gains_file
from tricycle_workbench.validation.noise_bandwidth import (
    DEFAULT_SCALES,
    OUTPUT_FILES,
    equivalent_scale,
    evaluate_tables,
    main,
    pose_noise_of,
    scaled_table,
    sweep,
)

SCALES = (0.25, 1.0, 4.0)
RUNS = 3

_SCENARIO = {
    "schema": "tricycle-scenario/1",
    "name": "short-straight",
    "description": "test: 2 m straight at 0.4 m/s from a 50 mm offset",
    "map": "default",
    "errors": "none",
    "gains": {"cruise": "default"},
    "initial": {"lateral_offset_m": 0.05, "heading_error_deg": 0.0, "steer": "reference"},
    "randomise": {
        "lateral_offset_sigma_m": 0.005,
        "heading_error_sigma_deg": 0.2,
        "along_sigma_m": 0.05,
    },
    "legs": [
        {
            "name": "straight",
            "mode": "cruise",
            "guide_point": "C",
            "path": {
                "start_m": [8.0, 4.0],
                "heading_deg": 0.0,
                "reverse": False,
                "segments": [{"type": "line", "length_m": 2.0}],
            },
            "speed": {"speed_mps": 0.4},
        }
    ],
}
_NOISY = {"schema": "tricycle-errors/1", "base": "ideal", "laser": {"latch_jitter_s": 4e-5}}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("nb")
    scen, noisy = d / "short.json", d / "noisy.json"
    scen.write_text(json.dumps(_SCENARIO))
    noisy.write_text(json.dumps(_NOISY))
    return {"scenario": str(scen), "noisy": str(noisy), "dir": d}


@pytest.fixture(scope="module")
def sweeps(files):
    out = {}
    for name, errors, noise in (
        ("ideal", "none", PoseNoise(1e-4, 1e-4)),  # given: no measuring batch
        ("noisy", files["noisy"], None),  # measured on the simulation
    ):
        spec = CampaignSpec(
            scenario=files["scenario"], runs=RUNS, seed=5, batch_size=RUNS, errors=errors
        )
        out[name] = sweep(spec, SCALES, pose_noise=noise)
    return out


def _cruise_default():
    return load_gain_table(_default_gains_file("cruise"))


def test_default_scales_span_a_quarter_to_four():
    assert DEFAULT_SCALES[0] == pytest.approx(0.25) and DEFAULT_SCALES[-1] == pytest.approx(4.0)
    assert np.allclose(np.diff(np.log2(DEFAULT_SCALES)), 0.5)


def test_scaled_simple_law_table_has_scaled_roots():
    base = _cruise_default()
    assert base.law == "simple"
    want = np.sort_complex(
        2.5 * np.array([complex(p["re"], p["im"]) for p in base.design["poles"]])
    )
    scaled = scaled_table(base, 2.5)
    np.testing.assert_array_equal(scaled.speeds, base.speeds)
    for v, a, b in zip(scaled.speeds, scaled.a, scaled.b, strict=True):
        # the simple law's characteristic polynomial is (s² + b s + a v)(s + v/L)
        got = np.sort_complex(np.roots([1.0, b, a * v]))
        np.testing.assert_allclose(got, want, rtol=1e-9)
    zero_dyn = np.min(np.abs(scaled.poles + scaled.speeds[:, None] / base.wheelbase), axis=1)
    assert np.all(zero_dyn < 1e-9)  # the zero-dynamics pole −v/L is not a design pole


def test_scaled_general_law_table_in_distance_domain():
    mu = [-1.5, complex(-1.0, 0.8), complex(-1.0, -0.8)]  # [1/m]
    v = np.array([0.1, 0.5, 1.0])
    base = tune("cruise", "general", "12", mu, v, 1.2, "distance")
    scaled = scaled_table(base, 0.5)
    Acl, *_ = closed_loop_matrices(scaled.variant, scaled.a, scaled.b, scaled.c, v, 1.2)
    for i, vi in enumerate(v):  # time-domain poles s = |v| μ of the ideal loop
        got = np.sort_complex(np.linalg.eigvals(Acl[i]))
        want = np.sort_complex(0.5 * vi * np.array(mu))
        np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-10)


def test_scaled_table_refuses_what_has_no_common_poles():
    base = _cruise_default()
    edited = tune(base.mode, base.law, base.variant, [-1.0, -2.0], base.speeds, base.wheelbase)
    hand = type(base)(**{**edited.__dict__, "design": base.design})  # gains of other poles
    with pytest.raises(TricycleInputError, match=r"design\.poles"):
        scaled_table(hand, 2.0)
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(TricycleInputError, match="scale"):
            scaled_table(base, bad)


@pytest.mark.parametrize("k", [0.3, 1.0, 3.7])
def test_equivalent_scale_of_a_scaled_table_is_its_scale(k):
    base = _cruise_default()
    assert equivalent_scale(scaled_table(base, k), base, 0.2) == pytest.approx(k, rel=1e-9)
    mu = [-1.5, complex(-1.2, 0.9), complex(-1.2, -0.9)]
    general = tune("cruise", "general", "12", mu, [0.1, 0.3], 1.0, "distance")
    assert equivalent_scale(scaled_table(general, k), general, 0.2) == pytest.approx(k, rel=1e-9)
    # one pole of three moved by a factor 8: the geometric mean moves by 2
    moved = tune("cruise", "general", "12", [8 * mu[0], *mu[1:]], [0.1, 0.3], 1.0, "distance")
    assert equivalent_scale(moved, general, 0.2) == pytest.approx(2.0, rel=1e-9)


def test_pose_noise_of_recovers_a_gauss_markov_process():
    rng = np.random.default_rng(1)
    T, tau, sig = 0.02, 0.3, 0.004
    phi = math.exp(-T / tau)
    n, steps = 60, 3000
    x = np.empty((n, steps))
    x[:, 0] = sig * rng.standard_normal(n)
    w = rng.standard_normal((n, steps))
    for k in range(1, steps):
        x[:, k] = phi * x[:, k - 1] + sig * math.sqrt(1 - phi * phi) * w[:, k]
    mask = np.arange(steps)[None, :] < rng.integers(steps // 2, steps, n)[:, None]
    head = 1e-3 * rng.standard_normal((n, steps))
    got = pose_noise_of(x + 0.01, head, mask, T)  # a common bias is not noise
    assert got.sigma_eps == pytest.approx(sig, rel=0.05)
    assert got.sigma_xi == pytest.approx(1e-3, rel=0.02)
    assert got.correlation_time == pytest.approx(tau, rel=0.15)
    white = pose_noise_of(head, head, mask, T)
    assert white.correlation_time < 0.3 * T


def test_ideal_model_error_falls_with_bandwidth_over_the_stable_range(sweeps):
    pts = sweeps["ideal"].points
    slow, nominal, fast = pts
    assert nominal.stable.all() and fast.stable.all()
    # paired runs (common random numbers): every run is better with the faster poles
    assert np.all(fast.max_eps < nominal.max_eps)
    assert np.all(fast.rms_eps < nominal.rms_eps)
    # 0.25×: the transient does not end on 2 m; the window is the whole leg (max ≈ |ε0|)
    assert not slow.stable.any()
    assert np.all(slow.max_eps > 0.04)


def test_noisy_model_has_an_interior_minimum(sweeps):
    res = sweeps["noisy"]
    med = [float(np.median(p.max_eps)) for p in res.points]
    rms = [float(np.median(p.rms_eps)) for p in res.points]
    assert med[1] < med[0] and med[1] < med[2]
    assert rms[1] < rms[0] and rms[1] < rms[2]
    assert res.best_scale("max_eps") == 1.0 and res.best_scale("rms_eps") == 1.0
    # the same runs are worse at 4× with noise than without: noise, not the transient
    assert np.all(res.points[2].max_eps > 2 * sweeps["ideal"].points[2].max_eps)


def test_evaluate_tables_reproduces_the_sweep_point(files, sweeps):
    """Common random numbers: the same settings give the same runs whatever the tables."""
    spec = CampaignSpec(
        scenario=files["scenario"], runs=RUNS, seed=5, batch_size=RUNS, errors=files["noisy"]
    )
    res = sweeps["noisy"]
    table = scaled_table(_cruise_default(), 4.0)
    point = evaluate_tables(spec, {"cruise": table}, pose_noise=res.pose_noise, scale=4.0)
    np.testing.assert_array_equal(point.max_eps, res.points[2].max_eps)
    np.testing.assert_array_equal(point.rms_eps, res.points[2].rms_eps)
    assert point.predicted_std_eps == res.points[2].predicted_std_eps


def test_predicted_noise_std_matches_the_simulated_noise_at_high_bandwidth(sweeps):
    res, ideal = sweeps["noisy"], sweeps["ideal"]
    pn = res.pose_noise
    assert 0.003 < pn.sigma_eps < 0.05 and pn.correlation_time < 1.0
    std = [p.predicted_std_eps for p in res.points]
    assert std[0] < std[1] < std[2]  # more bandwidth passes more of the pose noise
    # at 4× the deterministic part is small: the noise part of the RMS is the linear std
    fast, clean = res.points[2], ideal.points[2]
    noise_part = math.sqrt(np.median(fast.rms_eps) ** 2 - np.median(clean.rms_eps) ** 2)
    assert noise_part == pytest.approx(std[2], rel=0.5)


def test_cli_writes_the_table_and_the_figure(files, capsys):
    out = files["dir"] / "out"
    code = main(
        ["--scenario", files["scenario"], "--errors", "none", "--runs", "1", "--scales", "2",
         "--out", str(out), "--quiet"]
    )  # fmt: skip
    assert code == 0
    for name in OUTPUT_FILES.values():
        assert (out / name).stat().st_size > 0
    data = json.loads((out / OUTPUT_FILES["json"]).read_text())
    assert [p["scale"] for p in data["points"]] == [2.0]
    assert data["points"][0]["design_poles"]["cruise"][0]["re"] == pytest.approx(-1.6)
    rows = list(csv.DictReader((out / OUTPUT_FILES["csv"]).open()))
    assert float(rows[0]["max_eps_median_m"]) == data["points"][0]["per_run_max_eps_m"][0]
    assert "| 2× |" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, field",
    [
        (["--scales", "1,-2"], "--scales"),
        (["--scales", "x"], "--scales"),
        (["--runs", "0"], "--runs"),
        (["--errors", "no-such-file.json"], "no-such-file"),
    ],
)
def test_cli_bad_input_exits_2_naming_it(files, capsys, args, field):
    out = files["dir"] / "bad"
    code = main(["--scenario", files["scenario"], "--out", str(out), *args])
    assert code == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
    assert not (out / OUTPUT_FILES["json"]).exists()
