"""Tests of ``tricycle simulate`` (:mod:`tricycle_workbench.validation.cli.simulate`) through the
real command-line entry point: the logs it writes, the error draws, and bad input."""

import csv
import json
import math

import numpy as np
import pytest

from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation.cli import main

HEADER = "t_s,v_mps,gamma_rate_radps\n"


def _inputs(tmp_path, body, name="in.csv"):
    p = tmp_path / name
    p.write_text(HEADER + body)
    return p


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def test_cli_writes_logs_that_agree_with_an_independent_bearing(tmp_path):
    p = _inputs(tmp_path, "0,0,0\n1,0,0\n")
    out = tmp_path / "out"
    assert main(["simulate", "--inputs", str(p), "--initial", "9,6,0.3,0", "--out", str(out)]) == 0
    head, truth = _read(out / "truth.csv")
    assert head == ["t_s", "x_m", "y_m", "psi_rad", "gamma_rad", "v_mps"] and len(truth) == 51
    head, odo = _read(out / "odometry.csv")
    assert head == ["t_s", "v_mps", "gamma_rad"] and len(odo) == 51
    head, det = _read(out / "detections.csv")
    assert head == ["t_s", "bearing_rad", "reflector_id"]
    assert len(det) == 64  # 8 reflectors, 8 revolutions, standing still
    assert not (out / "errors_drawn.json").exists()
    m, robot = default_lab_map(), default_robot()
    px, py = 9 + 0.8 * math.cos(0.3), 6 + 0.8 * math.sin(0.3)
    res = robot.encoder_resolution
    for t_s, bearing, rid in det:
        x, y = m.xy[m.index(rid)]
        true = math.atan2(y - py, x - px) - 0.3
        expected = math.floor((true % (2 * math.pi)) / res) * res
        assert abs(float(bearing) - expected) < 1e-12, (t_s, rid)


def test_cli_errors_default_writes_drawn_values(tmp_path):
    p = _inputs(tmp_path, "0,0.3,0\n0.5,0.3,0.2\n1,0.3,0\n")
    out = tmp_path / "out"
    args = ["simulate", "--inputs", str(p), "--initial", "8,4,0,0", "--out", str(out)]
    assert main([*args, "--errors", "default", "--seed", "5"]) == 0
    drawn = json.loads((out / "errors_drawn.json").read_text())
    run = drawn["runs"][0]
    assert drawn["seed"] == 5 and drawn["errors"]["laser"]["survey_sigma_m"] == 0.001
    assert len(run["reflectors_true"]) == 8 and abs(run["traction_scale"]) < 0.02
    _, truth = _read(out / "truth.csv")
    _, odo = _read(out / "odometry.csv")
    v_true = np.array([float(r[5]) for r in truth])
    v_meas = np.array([float(r[1]) for r in odo])
    assert np.any(v_meas != v_true) and np.allclose(v_meas, v_true, atol=0.02)
    # the same seed gives the same logs; a rerun without errors removes the stale draws
    first = (out / "detections.csv").read_text()
    assert main([*args, "--errors", "default", "--seed", "5"]) == 0
    assert (out / "detections.csv").read_text() == first
    assert main(args) == 0 and not (out / "errors_drawn.json").exists()


@pytest.mark.parametrize(
    ("extra", "body", "needle"),
    [
        (["--initial", "1,2,3"], "0,0,0\n1,0,0\n", "--initial"),
        (["--initial", "1,2,0,1.6"], "0,0,0\n1,0,0\n", "GAMMA"),
        (["--initial", "1,2,0,0"], "0,0,0\n1,x,0\n", "line 3"),
        (["--initial", "1,2,0,0", "--errors", "nofile.json"], "0,0,0\n1,0,0\n", "nofile"),
    ],
)
def test_cli_bad_input_exit_2_and_nothing_written(tmp_path, capsys, extra, body, needle):
    p = _inputs(tmp_path, body)
    out = tmp_path / "out"
    assert main(["simulate", "--inputs", str(p), "--out", str(out), *extra]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("initial", "message"),
    [
        ("1,2,3", "--initial: got '1,2,3', expected four comma-separated numbers X,Y,PSI,GAMMA"),
        ("1,2,x,0", "--initial: field 'PSI': got 'x', expected a finite number"),
        ("1,2,0,inf", "--initial: field 'GAMMA': got 'inf', expected a finite number"),
    ],
)
def test_cli_initial_messages(tmp_path, capsys, initial, message):
    p = _inputs(tmp_path, "0,0,0\n1,0,0\n")
    argv = ["simulate", "--inputs", str(p), "--initial", initial, "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    assert capsys.readouterr().err == f"tricycle simulate: error: {message}\n"
