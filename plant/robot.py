"""Robot parameters: the :class:`Robot` dataclass and the ``tricycle-robot/1`` file format.

Every quantity is SI inside (radians, metres, seconds); the file uses the units its field
names say (degrees where ``_deg`` or ``_dps``). The embedded default robot
(``plant/data/robot_default.json``) is illustrative: the paper gives no dimensions (SPEC §9).
"""

import math
from dataclasses import asdict, dataclass
from importlib import resources

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import (
    check_fields,
    load_json,
    require_number,
    require_range,
)

__all__ = ["MAX_ENCODER_COUNTS", "ROBOT_RANGES", "ROBOT_SCHEMA", "Robot", "default_robot",
           "load_robot"]  # fmt: skip

ROBOT_SCHEMA = "tricycle-robot/1"

_FILE_FIELDS = (
    "wheelbase_m",
    "laser_offset_m",
    "laser_rate_hz",
    "encoder_counts",
    "laser_min_range_m",
    "laser_range_m",
    "steer_max_deg",
    "steer_rate_max_dps",
    "steer_lag_s",
    "accel_max_mps2",
    "control_period_s",
)


#: Most head-encoder counts per revolution accepted (2**24: 0.4 µrad, finer than any
#: commercial goniometer; keeps the quantisation arithmetic exact in float).
MAX_ENCODER_COUNTS = 2**24

#: Plausibility range of every numeric file field: ``field -> (lo, hi, lo_open, hi_open,
#: unit, why)``. Anything outside is not a tricycle AGV (or would make the simulation
#: meaningless: a control period of 1e-7 s runs unbounded, 1e300 s breaks the sampled loop).
ROBOT_RANGES = {
    "wheelbase_m": (0.1, 20.0, False, False, "m", "an AGV's wheelbase"),
    "laser_offset_m": (-20.0, 20.0, False, False, "m", "within the chassis"),
    "laser_rate_hz": (0.1, 100.0, False, False, "Hz", "a rotating laser head"),
    "laser_min_range_m": (0.0, 100.0, False, False, "m", "a laser goniometer"),
    "laser_range_m": (0.0, 1000.0, True, False, "m", "a laser goniometer"),
    "steer_max_deg": (0.0, 90.0, True, True, "deg", "a steering limit below 90 degrees"),
    "steer_rate_max_dps": (0.0, 3600.0, True, False, "deg/s", "a steering servo"),
    "steer_lag_s": (0.0, 10.0, False, False, "s", "a steering servo"),
    "accel_max_mps2": (0.0, 20.0, True, False, "m/s^2", "a traction drive"),
    "control_period_s": (1e-3, 1.0, False, False, "s", "a guidance loop of 1 Hz to 1 kHz"),
}


@dataclass(frozen=True)
class Robot:
    """Geometry, actuator limits and sensor rates of a tricycle AGV.

    Parameters
    ----------
    wheelbase : float
        Distance O–C between the fork-wheel axle midpoint and the drive wheel [m].
    laser_offset : float
        Distance O–P from O to the laser head centre along the chassis axis [m].
    laser_rate : float
        Head rotation rate relative to the chassis, counter-clockwise [Hz].
    encoder_counts : int
        Head encoder counts per revolution.
    laser_min_range, laser_range : float
        Detection range limits [m].
    steer_max : float
        Steering angle limit γ_max [rad], < π/2.
    steer_rate_max : float
        Steering rate limit u_max [rad/s].
    steer_lag : float
        Time constant of the first-order steering servo [s]; 0 means no lag.
    accel_max : float or None
        Traction acceleration limit [m/s²]; ``None`` means unlimited.
    control_period : float
        Period T of the guidance law and of the odometry samples [s].
    """

    wheelbase: float = 1.0
    laser_offset: float = 0.8
    laser_rate: float = 8.0
    encoder_counts: int = 65535
    laser_min_range: float = 0.5
    laser_range: float = 30.0
    steer_max: float = math.radians(85.0)
    steer_rate_max: float = math.radians(60.0)
    steer_lag: float = 0.05
    accel_max: float | None = 0.5
    control_period: float = 0.02

    def __post_init__(self):
        src = "Robot"
        require_number(self.wheelbase, src, "wheelbase", lo=0.0, lo_open=True)
        require_number(self.laser_offset, src, "laser_offset")
        require_number(self.laser_rate, src, "laser_rate", lo=0.0, lo_open=True)
        if not isinstance(self.encoder_counts, int) or self.encoder_counts < 2:
            raise input_error(src, "encoder_counts", self.encoder_counts, "an integer >= 2")
        require_number(self.laser_min_range, src, "laser_min_range", lo=0.0)
        require_number(self.laser_range, src, "laser_range", lo=self.laser_min_range, lo_open=True)
        require_number(self.steer_max, src, "steer_max", lo=0.0, lo_open=True, hi=math.pi / 2)
        if self.steer_max >= math.pi / 2:
            raise input_error(src, "steer_max", self.steer_max, "a steering limit < π/2 rad")
        require_number(self.steer_rate_max, src, "steer_rate_max", lo=0.0, lo_open=True)
        require_number(self.steer_lag, src, "steer_lag", lo=0.0)
        require_number(self.accel_max, src, "accel_max", lo=0.0, lo_open=True, allow_none=True)
        require_number(self.control_period, src, "control_period", lo=0.0, lo_open=True)

    @property
    def encoder_resolution(self):
        """Head encoder resolution Δ = 2π / counts [rad]."""
        return 2.0 * math.pi / self.encoder_counts

    def to_file_dict(self):
        """The robot as a ``tricycle-robot/1`` JSON object (file units)."""
        d = asdict(self)
        return {
            "schema": ROBOT_SCHEMA,
            "wheelbase_m": d["wheelbase"],
            "laser_offset_m": d["laser_offset"],
            "laser_rate_hz": d["laser_rate"],
            "encoder_counts": d["encoder_counts"],
            "laser_min_range_m": d["laser_min_range"],
            "laser_range_m": d["laser_range"],
            "steer_max_deg": math.degrees(d["steer_max"]),
            "steer_rate_max_dps": math.degrees(d["steer_rate_max"]),
            "steer_lag_s": d["steer_lag"],
            "accel_max_mps2": d["accel_max"],
            "control_period_s": d["control_period"],
        }


def _from_file_dict(obj, source, base=None):
    check_fields(obj, source, required=("schema",), optional=(*_FILE_FIELDS, "_comment"))
    merged = {} if base is None else base.to_file_dict()
    merged.update(obj)
    missing = [f for f in _FILE_FIELDS if f not in merged]
    if missing:
        raise input_error(source, missing[0], None, "a value (field missing)")

    def num(name, allow_none=False):
        lo, hi, lo_open, hi_open, unit, why = ROBOT_RANGES[name]
        return require_range(
            merged[name], source, name, lo, hi, unit=unit, lo_open=lo_open, hi_open=hi_open,
            allow_none=allow_none, why=why,
        )

    counts = merged["encoder_counts"]
    if (
        isinstance(counts, bool)
        or not isinstance(counts, (int, float))
        or (isinstance(counts, float) and not math.isfinite(counts))
        or counts != int(counts)
    ):
        raise input_error(source, "encoder_counts", _shown_count(counts), "an integer")
    if not 2 <= counts <= MAX_ENCODER_COUNTS:
        raise input_error(
            source, "encoder_counts", _shown_count(counts),
            f"an integer in [2, {MAX_ENCODER_COUNTS}] counts/rev (a head encoder)",
        )
    min_range = num("laser_min_range_m")
    rng = num("laser_range_m")
    if rng <= min_range:
        raise input_error(
            source, "laser_range_m", rng, f"a range > laser_min_range_m = {min_range}"
        )
    return Robot(
        wheelbase=num("wheelbase_m"),
        laser_offset=num("laser_offset_m"),
        laser_rate=num("laser_rate_hz"),
        encoder_counts=int(counts),
        laser_min_range=min_range,
        laser_range=rng,
        steer_max=math.radians(num("steer_max_deg")),
        steer_rate_max=math.radians(num("steer_rate_max_dps")),
        steer_lag=num("steer_lag_s"),
        accel_max=num("accel_max_mps2", allow_none=True),
        control_period=num("control_period_s"),
    )


def _shown_count(counts):
    if isinstance(counts, int) and not isinstance(counts, bool) and abs(counts) > 10**30:
        return f"<integer of {len(str(abs(counts)))} digits>"
    return counts


def default_robot():
    """The embedded, illustrative default robot (SPEC §9).

    Returns
    -------
    Robot
    """
    name = "plant/data/robot_default.json"
    text = resources.files("tricycle_workbench.plant").joinpath("data/robot_default.json")
    text = text.read_text("utf-8")
    return _from_file_dict(load_json(name, ROBOT_SCHEMA, text=text), name)


def load_robot(path=None):
    """Load a ``tricycle-robot/1`` file; fields left out take the default robot's values.

    Parameters
    ----------
    path : str or Path or None
        Robot file; ``None`` returns :func:`default_robot`.

    Returns
    -------
    Robot

    Raises
    ------
    TricycleInputError
        Unreadable file, wrong schema, unknown field (usually a typo), or a value out of range.
    """
    if path is None:
        return default_robot()
    return _from_file_dict(load_json(path, ROBOT_SCHEMA), str(path), base=default_robot())
