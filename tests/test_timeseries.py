"""Tests of validation.timeseries: the per-run CSV files of ``validate --out``.

Independent references: the :class:`ClosedLoopResult` arrays the files are written from, the
robot's limits (saturation flags recomputed from the commands), a finite difference of the
steering angle (the wheel rate) and the campaign's own per-run metric files.
"""

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

from tricycle_workbench.design.gains import tune
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation import closed_loop as CL
from tricycle_workbench.validation import timeseries as TS
from tricycle_workbench.validation.cli import main
from tricycle_workbench.validation.scenarios import scenario_from_dict

SPEEDS = np.round(np.arange(0.1, 1.51, 0.1), 10)
# a slow steering servo and a small angle limit, so that both saturations happen
ROBOT = dataclasses.replace(
    default_robot(), steer_rate_max=math.radians(20.0), steer_max=math.radians(15.0)
)
SCENARIO = {
    "schema": "tricycle-scenario/1",
    "name": "saturating",
    "initial": {"lateral_offset_m": 0.3, "steer": 0.0},
    "randomise": {"lateral_offset_sigma_m": 0.02},
    "legs": [
        {
            "name": "l",
            "mode": "cruise",
            "path": {
                "start_m": [6.0, 4.0],
                "heading_deg": 0.0,
                "segments": [
                    {"type": "line", "length_m": 3.0},
                    {"type": "arc", "radius_m": 5.0, "angle_deg": 20.0},
                ],
            },
            "speed": {"speed_mps": 0.8},
        }
    ],
}
UNITS = ("_s", "_m", "_rad", "_mps", "_radps")
UNITLESS = {"leg", "rate_limited", "angle_limited", "loc_status"}


def _table():
    return tune("cruise", "simple", "20", [complex(-1.5, 0.8), complex(-1.5, -0.8)], SPEEDS, 1.0)


@pytest.fixture(scope="module")
def result():
    sc = scenario_from_dict(SCENARIO, "saturating.json")
    return CL.simulate(sc, ROBOT, {"cruise": _table()}, n=2, rng=CL.run_rng(5, 0))


@pytest.fixture(scope="module")
def files(result, tmp_path_factory):
    out = tmp_path_factory.mktemp("ts")
    return TS.write_timeseries(result, out)


def _read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def test_files_parse_with_units_in_the_header(files, result):
    assert [p.name for p in files] == ["run_000000.csv", "run_000001.csv"]
    assert all(p.parent.name == "law" and p.parent.parent.name == "timeseries" for p in files)
    header, data = _read(files[1])
    assert header[0] == "t_s" and tuple(header) == TS.COLUMNS
    for name in header:
        assert name in UNITLESS or name.endswith(UNITS), name
    assert data.shape == (result.t.size, len(header))


def test_values_equal_the_result_arrays(files, result):
    tr = result.truth(0)
    for i, path in enumerate(files):
        header, data = _read(path)
        col = {name: data[:, j] for j, name in enumerate(header)}
        np.testing.assert_allclose(col["t_s"], result.t, atol=1e-6)
        for name, arr in (("x_m", result.x), ("psi_rad", result.psi), ("gamma_rad", result.gamma),
                          ("v_mps", result.v), ("x_hat_m", result.x_hat),
                          ("u_radps", result.u_cmd), ("v_cmd_mps", result.v_cmd),
                          ("dead_reckoning_m", result.fix_age_distance)):  # fmt: skip
            np.testing.assert_allclose(col[name], arr[i], rtol=1e-8, atol=1e-12, err_msg=name)
        np.testing.assert_array_equal(col["leg"], result.leg[i])
        np.testing.assert_array_equal(col["loc_status"], result.loc_status[i])
        act = tr.active[i]
        assert act.sum() > 100 and np.all(col["leg"][act] == 0)
        np.testing.assert_allclose(col["eps_m"][act], tr.eps[i, act], rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(col["loc_lateral_error_m"][act], tr.loc_lat[i, act],
                                   rtol=1e-8, atol=1e-12)  # fmt: skip
        assert np.all(np.isnan(col["eps_m"][~act]))


def test_flags_agree_with_the_limits(files, result):
    for i, path in enumerate(files):
        header, data = _read(path)
        col = {name: data[:, j] for j, name in enumerate(header)}
        rate = np.abs(result.u_cmd[i]) >= ROBOT.steer_rate_max
        angle = np.abs(result.gamma_ref[i]) >= ROBOT.steer_max
        np.testing.assert_array_equal(col["rate_limited"], rate.astype(float))
        np.testing.assert_array_equal(col["angle_limited"], angle.astype(float))
        assert 0 < rate.sum() < rate.size  # the test means something: the limit is reached
        assert angle.sum() > 0
        # the servo reference never leaves the angle limit, the wheel never turns faster
        assert np.all(np.abs(col["gamma_ref_rad"]) <= ROBOT.steer_max * (1 + 1e-9))
        assert np.all(np.abs(col["wheel_rate_radps"]) <= ROBOT.steer_rate_max * (1 + 1e-9))


def test_wheel_rate_matches_a_finite_difference_of_the_angle(result):
    # mean rate over a period = the trapezoid of the rates at its ends, up to the servo's
    # curvature within 20 ms (τ = 50 ms)
    dt = ROBOT.control_period
    mean = np.diff(result.gamma, axis=1) / dt
    trap = 0.5 * (result.wheel_rate[:, 1:] + result.wheel_rate[:, :-1])
    assert np.max(np.abs(mean - trap)) < 0.1 * ROBOT.steer_rate_max
    assert np.max(np.abs(result.wheel_rate)) > 0.9 * ROBOT.steer_rate_max


def test_actuator_metrics_count_the_flagged_samples(files, result):
    (legs,) = [result.leg_metrics()]
    for i, path in enumerate(files):
        header, data = _read(path)
        col = {name: data[:, j] for j, name in enumerate(header)}
        act = col["leg"] == 0
        n_rate = int(np.sum(col["rate_limited"][act]))
        assert legs[0]["time_at_steer_rate_limit_s"][i] == pytest.approx(
            n_rate * ROBOT.control_period, rel=1e-9
        )
        assert legs[0]["time_at_steer_rate_limit_fraction"][i] == pytest.approx(
            n_rate / act.sum(), rel=1e-12
        )
        assert legs[0]["peak_steer_angle_deg"][i] == pytest.approx(
            math.degrees(np.max(np.abs(col["gamma_rad"][act]))), rel=1e-8
        )


def test_validate_writes_the_first_k_runs_of_a_campaign(tmp_path):
    sc = tmp_path / "sc.json"
    short = json.loads(json.dumps(SCENARIO))
    short["legs"][0]["path"]["segments"] = [{"type": "line", "length_m": 1.5}]
    sc.write_text(json.dumps(short))
    robot = tmp_path / "robot.json"
    robot.write_text(json.dumps(ROBOT.to_file_dict()))
    out = tmp_path / "out"
    argv = ["validate", "--scenario", str(sc), "--robot", str(robot), "--runs", "3",
            "--batch-size", "2", "--peers", "none", "--no-progress", "--no-figures",
            "--out", str(out), "--timeseries-runs", "2", "--format", "json"]  # fmt: skip
    assert main(argv) in (0, 1)
    rep = json.loads((out / "report.json").read_text())
    assert rep["timeseries"]["files"] == 2 and rep["timeseries"]["runs"] == 2
    files = sorted((out / "timeseries" / "law").glob("*.csv"))
    assert [p.name for p in files] == ["run_000000.csv", "run_000001.csv"]
    assert rep["timeseries"]["bytes"] == sum(p.stat().st_size for p in files)
    for i, path in enumerate(files):  # the campaign's own runs
        header, data = _read(path)
        col = {name: data[:, j] for j, name in enumerate(header)}
        last = np.nonzero(col["leg"] == 0)[0][-1]
        run = json.loads((out / "runs" / "law" / f"run_{i:06d}.json").read_text())
        assert abs(col["eps_m"][last]) == pytest.approx(
            run["metrics"]["final_lateral_error_m"], rel=1e-8, abs=1e-12
        )
    # a resumed campaign whose batches are done simulates again only the missing file's batch
    before = files[1].read_bytes()
    files[1].unlink()
    assert main([*argv, "--resume"]) in (0, 1)
    assert files[1].read_bytes() == before
