"""Tests of the opt-in predicted-response criteria of ``tricycle check`` and of the
``predicted`` field written by ``tricycle tune --initial-offset`` (issue #13)."""

import json
import math

import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design import criteria
from tricycle_workbench.design.check import check_table
from tricycle_workbench.design.gains import gain_table_from_dict, load_gain_table, tune
from tricycle_workbench.design.response import PoseNoise, ResponseThresholds, predict_table
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation.cli import main

ROBOT = default_robot()
POLES = [-1.0, -0.8 + 0.6j, -0.8 - 0.6j]
SPEEDS = [0.4, 0.6, 0.8, 1.0, 1.2]
OPT_IN = {c.name for c in criteria.CRITERIA if c.opt_in}


@pytest.fixture(scope="module")
def table():
    return tune("cruise", "general", None, POLES, SPEEDS, 1.0)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_opt_in_criteria_are_off_by_default(table):
    rep = check_table(table, ROBOT)
    assert not {r.criterion for r in rep.results} & OPT_IN
    assert set(criteria.names()) & OPT_IN == set()
    on = ResponseThresholds(max_overshoot=0.1, rate_headroom=1, max_settling_distance=9)
    assert set(criteria.names(response=on)) >= OPT_IN - {"response_noise_std"}


def test_opt_in_values_are_the_prediction(table):
    th = ResponseThresholds(
        0.2,
        max_overshoot=0.5,
        rate_headroom=2.0,
        max_settling_distance=20.0,
        max_noise_std=1.0,
        noise=PoseNoise(0.01, 0.003),
    )
    rep = check_table(table, ROBOT, response=th)
    assert rep.passed, rep.to_text(verbose=False)
    pred = predict_table(table, ROBOT, initial_offset=0.2, noise=th.noise)
    rows = {(r.where, r.criterion): r for r in rep.results}
    for i, v in enumerate(SPEEDS):
        w = f"entry v={v:.2f} m/s"
        r = rows[(w, "response_rate")]
        assert r.value == pytest.approx(pred["peak_rate_cmd"][i] / ROBOT.steer_rate_max)
        assert r.threshold == "<= 2" and r.gated
        assert rows[(w, "response_steer")].value == pytest.approx(
            pred["peak_steer"][i] / ROBOT.steer_max
        )
        assert rows[(w, "response_overshoot")].value == pytest.approx(pred["overshoot"][i])
        assert rows[(w, "response_settling")].value == pytest.approx(pred["settling_distance"][i])
        assert rows[(w, "response_noise_std")].value == pytest.approx(pred["std_eps"][i])
    # the schedule's worst point is at least the worst entry
    sched = rows[("schedule forward", "response_overshoot")]
    assert sched.value >= max(pred["overshoot"]) - 1e-12


def test_each_opt_in_criterion_can_fail(table):
    pred = predict_table(table, ROBOT, initial_offset=0.2, noise=PoseNoise(0.01, 0.003))
    cases = {
        "response_overshoot": dict(max_overshoot=0.5 * float(np.max(pred["overshoot"]))),
        "response_rate": dict(
            rate_headroom=0.5 * float(np.max(pred["peak_rate_cmd"])) / ROBOT.steer_rate_max
        ),
        "response_settling": dict(
            max_settling_distance=0.9 * float(np.max(pred["settling_distance"]))
        ),
        "response_noise_std": dict(
            max_noise_std=0.9 * float(np.max(pred["std_eps"])), noise=PoseNoise(0.01, 0.003)
        ),
    }
    for name, kw in cases.items():
        rep = check_table(table, ROBOT, response=ResponseThresholds(0.2, **kw))
        failed = {r.criterion for r in rep.failures}
        assert failed == {name}, (name, failed)
        assert rep.exit_code == 1
    small = ROBOT.__class__(steer_max=math.radians(2.0))
    rep = check_table(table, small, response=ResponseThresholds(0.2))
    assert {r.criterion for r in rep.failures} == {"response_steer"}
    assert "peak steering angle" in rep.failures[0].reason


def test_check_cli_opt_in(tmp_path, capsys):
    path = tmp_path / "g.json"
    code, *_ = run(
        capsys,
        "tune",
        "--mode",
        "cruise",
        "--zeta",
        "0.8",
        "--wn",
        "1",
        "--speeds",
        "0.4:1.2:0.2",
        "-o",
        path,
    )
    assert code == 0
    code, out, _ = run(capsys, "check", path, "--max-overshoot", "0.001", "--failures-only")
    assert code == 1 and "FAIL entry v=0.40 m/s: predicted from e0 = 0.2 m: overshoot" in out
    code, out, _ = run(capsys, "check", path, "--rate-headroom", "5", "--format", "json")
    doc = json.loads(out)
    assert code == 0 and any(r["criterion"] == "response_rate" for r in doc["results"])
    code, _, err = run(capsys, "check", path, "--max-noise-std", "0.01")
    assert code == 2 and "pose noise" in err
    code, out, _ = run(
        capsys,
        "check",
        path,
        "--max-noise-std",
        "0.01",
        "--pose-noise",
        "0.01,0.002",
        "--failures-only",
    )
    assert code == 0 and out.endswith("checks passed\n")


def test_tune_prints_and_stores_prediction(tmp_path, capsys):
    args = ["tune", "--mode", "cruise", "--zeta", "0.8", "--wn", "1", "--speeds", "0.4:1.2:0.4"]
    code, plain, _ = run(capsys, *args)
    code, out, _ = run(capsys, *args, "--initial-offset", "0.2", "--pose-noise", "0.01,0.003")
    assert code == 0 and out.startswith(plain)
    extra = out[len(plain) :].splitlines()
    assert extra[0].startswith("# predicted response from eps_G = 0.2 m")
    assert len([x for x in extra if not x.startswith("#")]) == 3
    path = tmp_path / "p.json"
    code, out, _ = run(capsys, *args, "--initial-offset", "0.2", "-o", path)
    assert code == 0 and "# predicted response" in out
    t = load_gain_table(path)
    assert t.predicted["initial_offset_m"] == 0.2
    want = predict_table(t, ROBOT, initial_offset=0.2)
    got = [e["error_distance_m"] for e in t.predicted["entries"]]
    np.testing.assert_allclose(got, want["error_distance"])
    # a table without the field still loads; a malformed field names itself
    obj = json.loads(path.read_text())
    obj.pop("predicted")
    assert gain_table_from_dict(obj, "x").predicted is None
    obj = json.loads(path.read_text())
    obj["predicted"]["entries"][1]["overshoot"] = -1
    with pytest.raises(TricycleInputError, match=r"predicted.entries\[1\].overshoot"):
        gain_table_from_dict(obj, "x")
    obj = json.loads(path.read_text())
    obj["predicted"]["entries"].pop()
    with pytest.raises(TricycleInputError, match=r"predicted\.entries"):
        gain_table_from_dict(obj, "x")
    code, _, err = run(capsys, *args, "--pose-noise", "0.01,0.003")
    assert code == 2 and "--initial-offset" in err
