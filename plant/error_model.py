"""The error model of a simulation: odometry and goniometer errors bundled (SPEC §9).

Owns :class:`ErrorModel` (an :class:`~tricycle_workbench.plant.odometry.OdometryErrors`, a
:class:`~plant.goniometer.LaserErrors` and the :class:`GroundTruthErrors` of the experiment's
reference measurement, which is not a localizer error: the metrics use it), the ideal model
(exact odometry, point reflectors, no jitter, no missed or spurious detections: only the head
encoder's quantisation, which is always on), the embedded default of SPEC §9
(``plant/data/errors_default.json``), the embedded profile calibrated to the paper's localizer
figures (``plant/data/errors_paper.json``, ``"paper"``) and the ``tricycle-errors/1`` file format::

    {"schema": "tricycle-errors/1", "base": "ideal" | "default" (optional, default "ideal"),
     "odometry": {"traction_scale", "traction_scale_sigma", "traction_noise_sigma",
                  "traction_bias_mps", "traction_quantum_mps", "steer_bias_deg",
                  "steer_bias_sigma_deg", "steer_noise_sigma_deg", "steer_quantum_deg"},
     "laser": {"survey_sigma_m", "bearing_jitter_rad", "time_jitter_s", "mounting_yaw_deg",
               "reflector_width_m", "detection": "leading" | "centroid",
               "miss_probability", "spurious_rate_hz", "beam_divergence_mrad",
               "encoder_eccentricity_mrad", "rate_ripple", "ripple_harmonic",
               "tilt_sigma_deg", "tilt_correlation_m", "mounting_roll_deg",
               "mounting_pitch_deg", "latch_latency_s", "latch_jitter_s",
               "head_height_m"},
     "ground_truth": {"mark_period_s", "position_sigma_m"}}

Every field is optional; a field left out takes the value of ``base`` (so ``"base":
"default"`` plus ``"laser": {"miss_probability": 0.05}`` is the default model with missed
detections). Unknown fields are errors (usually typos). A file without ``ground_truth`` takes
the base's (1 s marks, exact positions). The sources' physics: ``docs/error-model.md``.
"""

import math
from dataclasses import dataclass, field, replace
from importlib import resources

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import check_fields, load_json, require_number, require_range
from tricycle_workbench.plant.goniometer import DETECTION_MODES, LaserErrors
from tricycle_workbench.plant.odometry import OdometryErrors

__all__ = [
    "ERRORS_RANGES",
    "ERRORS_SCHEMA",
    "ErrorModel",
    "GroundTruthErrors",
    "default_error_model",
    "ideal_error_model",
    "load_error_model",
    "paper_error_model",
]

ERRORS_SCHEMA = "tricycle-errors/1"

# file field -> (dataclass field, factory from file units to SI)
_DEG = math.radians


def _mrad(val):
    """Milliradians to radians."""
    return 1e-3 * val


_TO_FILE = {_DEG: math.degrees, _mrad: lambda val: 1e3 * val}
_ODO = {
    "traction_scale": ("traction_scale", float),
    "traction_scale_sigma": ("traction_scale_sigma", float),
    "traction_noise_sigma": ("traction_noise_sigma", float),
    "traction_bias_mps": ("traction_bias", float),
    "traction_quantum_mps": ("traction_quantum", float),
    "steer_bias_deg": ("steer_bias", _DEG),
    "steer_bias_sigma_deg": ("steer_bias_sigma", _DEG),
    "steer_noise_sigma_deg": ("steer_noise_sigma", _DEG),
    "steer_quantum_deg": ("steer_quantum", _DEG),
}
_LASER = {
    "survey_sigma_m": ("survey_sigma", float),
    "bearing_jitter_rad": ("bearing_jitter", float),
    "time_jitter_s": ("time_jitter", float),
    "mounting_yaw_deg": ("mounting_yaw", _DEG),
    "reflector_width_m": ("reflector_width", float),
    "miss_probability": ("miss_probability", float),
    "spurious_rate_hz": ("spurious_rate", float),
    "beam_divergence_mrad": ("beam_divergence", _mrad),
    "encoder_eccentricity_mrad": ("encoder_eccentricity", _mrad),
    "rate_ripple": ("rate_ripple", float),
    "ripple_harmonic": ("ripple_harmonic", int),
    "tilt_sigma_deg": ("tilt_sigma", _DEG),
    "tilt_correlation_m": ("tilt_correlation", float),
    "mounting_roll_deg": ("mounting_roll", _DEG),
    "mounting_pitch_deg": ("mounting_pitch", _DEG),
    "latch_latency_s": ("latch_latency", float),
    "latch_jitter_s": ("latch_jitter", float),
    "head_height_m": ("head_height", float),
}
_GROUND_TRUTH = {
    "mark_period_s": ("mark_period", float),
    "position_sigma_m": ("position_sigma", float),
}
#: Fields that must be integers in the file.
_INTEGER_FIELDS = ("ripple_harmonic",)
#: Plausibility range of every numeric field, in file units: ``field -> (lo, hi, unit)``
#: (both ends inclusive). Wider than any real sensor's error, narrow enough that a run stays
#: meaningful (a jitter of 1e308 or 1e9 spurious reflections per second is not a sensor).
ERRORS_RANGES = {
    "traction_scale": (-0.5, 0.5, ""),
    "traction_scale_sigma": (0.0, 0.5, ""),
    "traction_noise_sigma": (0.0, 1.0, ""),
    "traction_bias_mps": (-1.0, 1.0, "m/s"),
    "traction_quantum_mps": (0.0, 1.0, "m/s"),
    "steer_bias_deg": (-10.0, 10.0, "deg"),
    "steer_bias_sigma_deg": (0.0, 10.0, "deg"),
    "steer_noise_sigma_deg": (0.0, 10.0, "deg"),
    "steer_quantum_deg": (0.0, 10.0, "deg"),
    "survey_sigma_m": (0.0, 1.0, "m"),
    "bearing_jitter_rad": (0.0, 0.5, "rad"),
    "time_jitter_s": (0.0, 1.0, "s"),
    "mounting_yaw_deg": (-180.0, 180.0, "deg"),
    "reflector_width_m": (0.0, 2.0, "m"),
    "miss_probability": (0.0, 1.0, ""),
    "spurious_rate_hz": (0.0, 100.0, "Hz"),
    "beam_divergence_mrad": (0.0, 50.0, "mrad"),
    "encoder_eccentricity_mrad": (0.0, 50.0, "mrad"),
    "rate_ripple": (0.0, 0.5, ""),
    "ripple_harmonic": (1, 64, ""),
    "tilt_sigma_deg": (0.0, 10.0, "deg"),
    "tilt_correlation_m": (0.01, 1000.0, "m"),
    "mounting_roll_deg": (-10.0, 10.0, "deg"),
    "mounting_pitch_deg": (-10.0, 10.0, "deg"),
    "latch_latency_s": (0.0, 0.01, "s"),
    "latch_jitter_s": (0.0, 0.01, "s"),
    "head_height_m": (0.0, 10.0, "m"),
    "mark_period_s": (0.01, 60.0, "s"),
    "position_sigma_m": (0.0, 0.1, "m"),
}


@dataclass(frozen=True)
class GroundTruthErrors:
    """Error of the experiment's reference measurement (not a localizer error).

    The paper measures the truck's true path by photometry: a tracer marks the floor once per
    mark period and the marks are located by a camera against sub-millimetre references. The
    metrics sample the true path at the marks and add this Gaussian error to each mark.

    Parameters
    ----------
    mark_period : float
        Time between two tracer marks [s] (the paper: 1).
    position_sigma : float
        Standard deviation of a mark's measured lateral position [m] (0 = exact).
    """

    mark_period: float = 1.0
    position_sigma: float = 0.0

    def __post_init__(self):
        src = "GroundTruthErrors"
        require_number(self.mark_period, src, "mark_period", lo=0.0, lo_open=True)
        require_number(self.position_sigma, src, "position_sigma", lo=0.0)


@dataclass(frozen=True)
class ErrorModel:
    """Odometry and goniometer errors of a simulation.

    Parameters
    ----------
    odometry : OdometryErrors
    laser : LaserErrors
    name : str
        Where the model came from (``"ideal"``, ``"default"`` or a file name).
    ground_truth : GroundTruthErrors
        The reference measurement of the experiment (used by the metrics only).
    """

    odometry: OdometryErrors = field(default_factory=OdometryErrors)
    laser: LaserErrors = field(default_factory=LaserErrors)
    name: str = "ideal"
    ground_truth: GroundTruthErrors = field(default_factory=GroundTruthErrors)

    def to_file_dict(self):
        """The model as a ``tricycle-errors/1`` object (file units)."""
        odo = _to_file(self.odometry, _ODO)
        las = _to_file(self.laser, _LASER)
        las["detection"] = self.laser.detection
        truth = _to_file(self.ground_truth, _GROUND_TRUTH)
        return {"schema": ERRORS_SCHEMA, "odometry": odo, "laser": las, "ground_truth": truth}


def _to_file(part, table):
    """The fields of ``part`` in file units, in the order of ``table``."""
    out = {}
    for key, (attr, conv) in table.items():
        val = getattr(part, attr)
        out[key] = _TO_FILE[conv](val) if conv in _TO_FILE else val
    return out


def ideal_error_model():
    """Exact odometry and an ideal goniometer apart from its encoder quantisation."""
    return ErrorModel()


def _section(obj, source, name, table, base, extra=()):
    if obj is None:
        return base
    check_fields(obj, source, optional=(*table, *extra), where=name)
    changes = {}
    for key, (attr, conv) in table.items():
        if key in obj:
            lo, hi, unit = ERRORS_RANGES[key]
            val = require_range(obj[key], source, f"{name}.{key}", lo, hi, unit=unit)
            if key in _INTEGER_FIELDS and not isinstance(obj[key], int):
                raise input_error(source, f"{name}.{key}", obj[key], f"an integer in [{lo}, {hi}]")
            changes[attr] = conv(val)
    if "detection" in extra and "detection" in obj:
        if not isinstance(obj["detection"], str) or obj["detection"] not in DETECTION_MODES:
            raise input_error(
                source, f"{name}.detection", obj["detection"], " or ".join(DETECTION_MODES)
            )
        changes["detection"] = obj["detection"]
    return replace(base, **changes)


def _from_file_dict(obj, source):
    check_fields(
        obj,
        source,
        required=("schema",),
        optional=("base", "odometry", "laser", "ground_truth", "_comment"),
    )
    base_name = obj.get("base", "ideal")
    if not isinstance(base_name, str):
        raise input_error(source, "base", base_name, "'ideal' or 'default'")
    if base_name == "ideal":
        base = ideal_error_model()
    elif base_name == "default":
        base = default_error_model()
    else:
        raise input_error(source, "base", base_name, "'ideal' or 'default'")
    odo = _section(obj.get("odometry"), source, "odometry", _ODO, base.odometry)
    las = _section(obj.get("laser"), source, "laser", _LASER, base.laser, extra=("detection",))
    truth = _section(
        obj.get("ground_truth"), source, "ground_truth", _GROUND_TRUTH, base.ground_truth
    )
    return ErrorModel(odo, las, name=source, ground_truth=truth)


def _embedded(name):
    """The embedded model ``plant/data/errors_<name>.json``, named ``name``."""
    source = f"plant/data/errors_{name}.json"
    text = resources.files("tricycle_workbench.plant").joinpath(f"data/errors_{name}.json")
    obj = load_json(source, ERRORS_SCHEMA, text=text.read_text("utf-8"))
    return replace(_from_file_dict(obj, source), name=name)


def default_error_model():
    """The embedded default error model of SPEC §9.

    Returns
    -------
    ErrorModel
    """
    return _embedded("default")


def paper_error_model():
    """The embedded profile calibrated to the paper's localizer figures (SPEC §8).

    ``plant/data/errors_paper.json``: magnitudes of the paper's hardware class, fitted by
    ``benchmarks/calibrate_paper_errors.py`` (``docs/error-model.md``, calibration section).

    Returns
    -------
    ErrorModel
    """
    return _embedded("paper")


def load_error_model(path=None):
    """Load an error model.

    Parameters
    ----------
    path : str or Path or None
        ``None``, ``"ideal"`` or ``"none"``: the ideal model; ``"default"``: SPEC §9;
        ``"paper"``: the profile calibrated to the paper; otherwise a ``tricycle-errors/1``
        file.

    Returns
    -------
    ErrorModel

    Raises
    ------
    TricycleInputError
        Unreadable file, bad JSON or schema, unknown field, value out of range.
    """
    if path is None or str(path) in ("ideal", "none"):
        return ideal_error_model()
    if str(path) == "default":
        return default_error_model()
    if str(path) == "paper":
        return paper_error_model()
    return _from_file_dict(load_json(path, ERRORS_SCHEMA), str(path))
