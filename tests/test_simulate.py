import json
import math
from dataclasses import fields

import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.plant.error_model import (
    _LASER,
    _ODO,
    default_error_model,
    ideal_error_model,
    load_error_model,
)
from tricycle_workbench.plant.goniometer import LaserErrors
from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.plant.odometry import OdometryErrors
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.simulate import read_inputs_csv, simulate

HEADER = "t_s,v_mps,gamma_rate_radps\n"


def _inputs(tmp_path, body, name="in.csv"):
    p = tmp_path / name
    p.write_text(HEADER + body)
    return p


def test_default_error_model_is_spec_section_9():
    m = default_error_model()
    assert m.laser.survey_sigma == 0.001 and m.laser.bearing_jitter == 0.05e-3
    assert m.odometry.traction_scale_sigma == 0.003 and m.odometry.traction_noise_sigma == 0.005
    assert math.isclose(m.odometry.steer_bias_sigma, math.radians(0.1))
    assert math.isclose(m.odometry.steer_noise_sigma, math.radians(0.02))
    assert m.laser.mounting_yaw == 0 and m.laser.reflector_width == 0
    assert m.laser.miss_probability == 0 and m.laser.spurious_rate == 0
    assert ideal_error_model().odometry.exact and load_error_model(None) == ideal_error_model()


def test_error_file_tables_cover_every_field():
    assert {a for a, _ in _ODO.values()} == {f.name for f in fields(OdometryErrors)}
    assert {a for a, _ in _LASER.values()} | {"detection"} == {f.name for f in fields(LaserErrors)}


def test_error_file_base_and_errors(tmp_path):
    p = tmp_path / "e.json"
    laser = {"miss_probability": 0.1, "detection": "centroid"}
    p.write_text(json.dumps({"schema": "tricycle-errors/1", "base": "default", "laser": laser}))
    m = load_error_model(p)
    assert m.laser.miss_probability == 0.1 and m.laser.detection == "centroid"
    assert m.laser.survey_sigma == 0.001  # from the base
    p.write_text(json.dumps({"schema": "tricycle-errors/1", "laser": {"miss_prob": 0.1}}))
    with pytest.raises(TricycleInputError, match=r"unknown field 'laser\.miss_prob'"):
        load_error_model(p)
    p.write_text(
        json.dumps({"schema": "tricycle-errors/1", "odometry": {"steer_noise_sigma_deg": -1}})
    )
    with pytest.raises(TricycleInputError, match="steer_noise_sigma_deg"):
        load_error_model(p)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("t,v,u\n0,0,0\n1,0,0\n", "line 1"),
        (HEADER + "0,0.2,0\n1,abc,0\n", r"line 3, column 2 \('v_mps'\): got 'abc'"),
        (HEADER + "0,0.2,0\n1,0.2,nan\n", r"line 3, column 3 \('gamma_rate_radps'\)"),
        (HEADER + "0,0.2,0\n2,0.2,0\n1,0.2,0\n", r"line 4, column 1 \('t_s'\)"),
        (HEADER + "0.5,0.2,0\n2,0.2,0\n", r"line 2, column 1 \('t_s'\)"),
        (HEADER + "0,0.2,0\n1,0.2\n", "line 3"),
        (HEADER + "0,0.2,0\n", "at least 2"),
    ],
)
def test_bad_inputs_are_refused_with_line_and_column(tmp_path, text, needle):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(TricycleInputError, match=needle) as exc:
        read_inputs_csv(p)
    assert "bad.csv" in str(exc.value)


def test_open_loop_matches_closed_form_and_odometry_is_exact(tmp_path):
    robot = default_robot()  # accel 0.5 m/s², servo lag 0.05 s
    cmds = read_inputs_csv(_inputs(tmp_path, "0,0.5,0\n3,0.5,0\n"))
    g0 = 0.4
    log = simulate(robot, default_lab_map(), cmds, (8.0, 4.0, 0.2, g0))
    assert log.t[-1] == pytest.approx(3.0) and log.x.shape == (151, 1)
    # distance of C: 1 s ramp at 0.5 m/s², then 2 s at 0.5 m/s; constant γ: closed-form circle
    dist = 0.5 * 0.5 * 1.0**2 + 0.5 * 2.0
    r = 1.0 / math.tan(g0)
    phi = dist * math.sin(g0) / 1.0
    cx, cy = 8.0 - r * math.sin(0.2), 4.0 + r * math.cos(0.2)
    assert log.x[-1, 0] == pytest.approx(cx + r * math.sin(0.2 + phi), abs=1e-10)
    assert log.y[-1, 0] == pytest.approx(cy - r * math.cos(0.2 + phi), abs=1e-10)
    np.testing.assert_array_equal(log.v_meas, log.v)
    np.testing.assert_array_equal(log.gamma_meas, log.gamma)
