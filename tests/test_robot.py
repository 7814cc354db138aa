import json
import math

import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.plant.robot import Robot, default_robot, load_robot


def test_default_robot_matches_spec_section_9():
    r = default_robot()
    assert r.wheelbase == 1.0 and r.laser_offset == 0.8
    assert math.isclose(math.degrees(r.steer_max), 85.0)
    assert math.isclose(math.degrees(r.steer_rate_max), 60.0)
    assert r.encoder_counts == 65535 and r.laser_rate == 8.0
    assert r.control_period == 0.02 and r.steer_lag == 0.05 and r.accel_max == 0.5
    assert math.isclose(r.encoder_resolution * 1e3, 0.09588, rel_tol=1e-4)


def test_partial_file_takes_defaults(tmp_path):
    p = tmp_path / "r.json"
    p.write_text(
        json.dumps({"schema": "tricycle-robot/1", "wheelbase_m": 1.3, "accel_max_mps2": None})
    )
    r = load_robot(p)
    assert r.wheelbase == 1.3 and r.accel_max is None and r.laser_offset == 0.8


@pytest.mark.parametrize(
    ("patch", "needle"),
    [
        ({"wheelbase": 1.0}, "unknown field 'wheelbase'"),
        ({"schema": "tricycle-robot/2"}, "field 'schema'"),
        ({"wheelbase_m": -1}, "field 'wheelbase_m'"),
        ({"steer_max_deg": 90}, "field 'steer_max_deg'"),
        ({"encoder_counts": 1.5}, "field 'encoder_counts'"),
        ({"laser_range_m": 0.4}, "field 'laser_range_m'"),
        ({"control_period_s": "0.02"}, "field 'control_period_s'"),
    ],
)
def test_bad_robot_files_name_file_and_field(tmp_path, patch, needle):
    obj = {"schema": "tricycle-robot/1", **patch}
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(obj))
    with pytest.raises(TricycleInputError) as exc:
        load_robot(p)
    assert needle in str(exc.value) and "bad.json" in str(exc.value)


def test_nan_literal_and_truncated_json_refused(tmp_path):
    p = tmp_path / "nan.json"
    p.write_text('{"schema": "tricycle-robot/1", "wheelbase_m": NaN}')
    with pytest.raises(TricycleInputError, match="non-finite"):
        load_robot(p)
    p.write_text('{"schema": "tricycle-robot/1", ')
    with pytest.raises(TricycleInputError, match="line 1"):
        load_robot(p)


def test_dataclass_is_frozen_and_validated():
    r = Robot()
    with pytest.raises(AttributeError):
        r.wheelbase = 2.0
    with pytest.raises(ValueError):
        Robot(wheelbase=0.0)
