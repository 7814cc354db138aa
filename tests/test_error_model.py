import json
import math

import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.plant.error_model import (
    ERRORS_RANGES,
    ERRORS_SCHEMA,
    ErrorModel,
    GroundTruthErrors,
    default_error_model,
    ideal_error_model,
    load_error_model,
)
from tricycle_workbench.plant.goniometer import LaserErrors

NEW_LASER = {
    # file field: (value in file units, dataclass field, value in SI)
    "beam_divergence_mrad": (1.0, "beam_divergence", 1e-3),
    "encoder_eccentricity_mrad": (0.2, "encoder_eccentricity", 2e-4),
    "rate_ripple": (0.01, "rate_ripple", 0.01),
    "ripple_harmonic": (3, "ripple_harmonic", 3),
    "tilt_sigma_deg": (0.5, "tilt_sigma", math.radians(0.5)),
    "tilt_correlation_m": (2.0, "tilt_correlation", 2.0),
    "mounting_roll_deg": (0.2, "mounting_roll", math.radians(0.2)),
    "mounting_pitch_deg": (-0.3, "mounting_pitch", math.radians(-0.3)),
    "latch_latency_s": (1e-4, "latch_latency", 1e-4),
    "latch_jitter_s": (2e-5, "latch_jitter", 2e-5),
    "head_height_m": (1.5, "head_height", 1.5),
}


def _write(tmp_path, obj, name="e.json"):
    p = tmp_path / name
    p.write_text(json.dumps(obj))
    return p


def test_new_sources_are_off_in_the_ideal_and_default_models():
    for model in (ideal_error_model(), default_error_model()):
        for _, attr, _ in NEW_LASER.values():
            assert getattr(model.laser, attr) == getattr(LaserErrors(), attr)
        assert not model.laser.head_errors_on
        assert model.laser.beam_divergence == 0.0
        assert model.ground_truth == GroundTruthErrors(mark_period=1.0, position_sigma=0.0)
    # the default's existing values (SPEC §9) are unchanged
    d = default_error_model()
    assert d.laser.survey_sigma == 0.001 and d.laser.bearing_jitter == 5e-5
    assert d.odometry.traction_scale_sigma == 0.003


def test_new_fields_load_in_si_units(tmp_path):
    laser = {key: val for key, (val, _, _) in NEW_LASER.items()}
    obj = {"schema": ERRORS_SCHEMA, "laser": laser,
           "ground_truth": {"mark_period_s": 0.5, "position_sigma_m": 3e-4}}  # fmt: skip
    model = load_error_model(_write(tmp_path, obj))
    for _, attr, si in NEW_LASER.values():
        assert getattr(model.laser, attr) == pytest.approx(si, rel=1e-12)
    assert isinstance(model.laser.ripple_harmonic, int)
    assert model.ground_truth.mark_period == 0.5
    assert model.ground_truth.position_sigma == 3e-4
    assert model.laser.head_errors_on


def test_file_round_trip(tmp_path):
    laser = {key: val for key, (val, _, _) in NEW_LASER.items()}
    obj = {"schema": ERRORS_SCHEMA, "base": "default", "laser": laser,
           "ground_truth": {"mark_period_s": 2.0, "position_sigma_m": 1e-3}}  # fmt: skip
    model = load_error_model(_write(tmp_path, obj))
    out = model.to_file_dict()
    assert set(out) == {"schema", "odometry", "laser", "ground_truth"}
    assert out["ground_truth"] == {"mark_period_s": 2.0, "position_sigma_m": 1e-3}
    for key, (val, _, _) in NEW_LASER.items():
        assert out["laser"][key] == pytest.approx(val, rel=1e-12)
    again = load_error_model(_write(tmp_path, out, "again.json"))
    assert again.odometry == model.odometry and again.ground_truth == model.ground_truth
    for name in LaserErrors.__dataclass_fields__:
        a, b = getattr(again.laser, name), getattr(model.laser, name)
        assert a == (b if isinstance(b, str) else pytest.approx(b, rel=1e-12))


def test_old_file_without_ground_truth_loads(tmp_path):
    obj = {"schema": ERRORS_SCHEMA, "laser": {"bearing_jitter_rad": 1e-3}}
    model = load_error_model(_write(tmp_path, obj))
    assert model.ground_truth == GroundTruthErrors()
    assert model.laser == LaserErrors(bearing_jitter=1e-3)
    # a partial ground-truth section keeps the base's other field
    obj["ground_truth"] = {"position_sigma_m": 5e-4}
    model = load_error_model(_write(tmp_path, obj))
    assert model.ground_truth == GroundTruthErrors(mark_period=1.0, position_sigma=5e-4)


@pytest.mark.parametrize(
    "section, key",
    [("laser", k) for k in NEW_LASER] + [("ground_truth", "mark_period_s"),
                                         ("ground_truth", "position_sigma_m")],
)  # fmt: skip
def test_out_of_range_refused_with_one_line_naming_the_field(tmp_path, section, key):
    lo, hi, _ = ERRORS_RANGES[key]
    for bad in (hi * 1.5 + 1, lo - 1):
        obj = {"schema": ERRORS_SCHEMA, section: {key: bad}}
        with pytest.raises(TricycleInputError) as exc:
            load_error_model(_write(tmp_path, obj))
        msg = str(exc.value)
        assert f"{section}.{key}" in msg and "e.json" in msg and "\n" not in msg


def test_ripple_harmonic_must_be_an_integer(tmp_path):
    obj = {"schema": ERRORS_SCHEMA, "laser": {"ripple_harmonic": 2.5}}
    with pytest.raises(TricycleInputError, match=r"laser\.ripple_harmonic.*integer"):
        load_error_model(_write(tmp_path, obj))


def test_unknown_ground_truth_field_refused(tmp_path):
    obj = {"schema": ERRORS_SCHEMA, "ground_truth": {"mark_period": 1.0}}
    with pytest.raises(TricycleInputError, match="mark_period"):
        load_error_model(_write(tmp_path, obj))


def test_ground_truth_dataclass_validates():
    with pytest.raises(TricycleInputError, match="mark_period"):
        GroundTruthErrors(mark_period=0.0)
    with pytest.raises(TricycleInputError, match="position_sigma"):
        GroundTruthErrors(position_sigma=-1e-3)
    assert ErrorModel().ground_truth.mark_period == 1.0


def test_none_is_the_ideal_model():
    assert load_error_model("none") == ideal_error_model() == load_error_model(None)
