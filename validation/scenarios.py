"""Closed-loop validation scenarios: the ``tricycle-scenario/1`` format and the embedded set.

This module owns what a scenario *is* (legs of path + mode + speed profile, the initial
condition, the Monte Carlo randomisation, which map / error model / gain tables to use) and its
strict file format. It does not simulate (see :mod:`tricycle_workbench.validation.closed_loop`).

Embedded scenarios (``validation/data/scenarios/*.json``, listed by ``tricycle validate
--list``): ``paper-track``, ``reverse-docking``, ``lab-tour``, ``pallet-pick``.

File format ``tricycle-scenario/1`` (JSON object; unknown fields are errors)::

    {"schema": "tricycle-scenario/1",
     "name": "my-scenario", "description": "...",
     "robot": "default" | "FILE",           # tricycle-robot/1 (relative to this file)
     "map": "default" | "FILE",             # tricycle-map/1 (relative to this file)
     "errors": "default" | "paper" | "none" | "FILE",  # error model (plant.error_model)
     "gains": {"cruise": "default" | "FILE", "manoeuvre": "default" | "FILE"},   # optional
     "initial": {"lateral_offset_m": 0.11, "heading_error_deg": 0.0,
                 "steer": "reference" | <deg>},        # relative to leg 0's guided point
     "randomise": {"lateral_offset_sigma_m": 0.0, "heading_error_sigma_deg": 0.0,
                   "along_sigma_m": 0.0},              # optional, Monte Carlo (--runs > 1)
     "compare_paper": false,                # print the paper's figures next to ours
     "time_limit_s": null,                  # optional; default from path length and speed
     "legs": [{"name": "...", "mode": "cruise" | "manoeuvre",
               "guide_point": "C" | "O",    # optional: C in cruise, O in manoeuvre
               "path": {"start_m": [x, y] | "continue", "heading_deg": h | null,
                        "reverse": false,
                        "segments": [{"type": "line", "length_m": 3.0},
                                     {"type": "arc", "radius_m": 1.24, "angle_deg": 90.0},
                                     {"type": "clothoid", "length_m": 1.0,
                                      "k0_per_m": 0.0, "k1_per_m": 0.5}]},
               "speed": {"profile": [[s_m, v_mps], ...]}  |  {"speed_mps": 0.2}}]}

Conventions: ``heading_deg`` and every arc/clothoid sign are in the direction of TRAVEL
(positive = turning left while travelling); ``reverse`` = the vehicle travels the path
backwards (SPEC §4.1). Speeds are magnitudes [m/s] (the sign comes from ``reverse``), piecewise
linear in the arc length travelled, held beyond the last knot; the harness brakes to a stop at
the end of every leg. ``"start_m": "continue"`` starts the leg where the previous one ended, at
the new guided point of the vehicle's nominal end pose, in the chassis-forward direction.
The initial condition displaces the vehicle from leg 0's start: the guided point is moved
``lateral_offset_m`` to the left of the chassis-forward path direction and the chassis heading
is turned by ``heading_error_deg``; ``steer`` is the initial steering angle (``"reference"`` =
the steady-arc reference γ_ref of the start curvature).

The numeric ranges are the tables :data:`INITIAL_RANGES` and :data:`RANDOMISE_RANGES` and the
``MAX_*`` / ``MIN_*`` constants; :mod:`tricycle_workbench.validation.schemas` builds the JSON
Schema of the format from them.
"""

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path as FsPath

import numpy as np

from tricycle_workbench.core.errors import TricycleInputError, input_error
from tricycle_workbench.core.fileio import (
    check_fields,
    load_json,
    require_number,
    require_range,
)
from tricycle_workbench.design.curvature import arc_reference
from tricycle_workbench.plant import paths as paths_mod

__all__ = [
    "INITIAL_RANGES",
    "MAX_CURVATURE_PER_M",
    "MAX_HEADING_DEG",
    "MAX_LEG_LENGTH_M",
    "MAX_SCENARIO_TIME_S",
    "MAX_SEGMENTS",
    "MAX_SPEED_MPS",
    "MAX_TURN_DEG",
    "MIN_RADIUS_M",
    "MIN_SPEED_MPS",
    "RANDOMISE_RANGES",
    "SCENARIO_SCHEMA",
    "InitialCondition",
    "LegSpec",
    "PathSpec",
    "Randomisation",
    "Scenario",
    "SpeedProfile",
    "build_paths",
    "list_scenarios",
    "load_scenario",
    "named_scenario",
    "resolve_scenario",
    "scenario_from_dict",
    "steer_reference",
]

SCENARIO_SCHEMA = "tricycle-scenario/1"
_MODES = ("cruise", "manoeuvre")
#: Longest leg [m] (and largest |x|, |y| of a start point, longest arc radius): a 10 km site.
MAX_LEG_LENGTH_M = 10_000.0
#: Most segments per leg and most legs per scenario.
MAX_SEGMENTS = 1000
#: Longest nominal driving time of a scenario, sum of leg length / slowest speed [s] (the
#: bound of ``simulate`` input series); ``time_limit_s`` has the same bound.
MAX_SCENARIO_TIME_S = 3600.0
#: Slowest commanded speed [m/s]: below 1 cm/s a leg is a standstill, not a drive.
MIN_SPEED_MPS = 0.01
#: Fastest commanded speed [m/s].
MAX_SPEED_MPS = 5.0
#: Largest |k0|, |k1| of a clothoid [1/m].
MAX_CURVATURE_PER_M = 100.0
#: Largest |heading_deg| of a leg's start [deg].
MAX_HEADING_DEG = 360.0
#: Range of every ``initial`` field, in file units: ``field -> (lo, hi)`` (both inclusive);
#: ``steer`` [deg] applies when it is not ``"reference"``.
INITIAL_RANGES = {
    "lateral_offset_m": (-2.0, 2.0),
    "heading_error_deg": (-45.0, 45.0),
    "steer": (-89.0, 89.0),
}
#: Range of every ``randomise`` field (a standard deviation), in file units: ``field -> (lo,
#: hi)`` (both inclusive).
RANDOMISE_RANGES = {
    "lateral_offset_sigma_m": (0.0, 0.5),
    "heading_error_sigma_deg": (0.0, 10.0),
    "along_sigma_m": (0.0, 1.0),
}
#: Tightest arc radius [m] (a curvature of 100 1/m, the clothoid bound).
MIN_RADIUS_M = 0.01
#: Most turning of one segment [deg] (two full turns: a spiral, not an AGV path).
MAX_TURN_DEG = 720.0
_SEGMENT_FIELDS = {
    "line": ("length_m",),
    "arc": ("radius_m", "angle_deg"),
    "clothoid": ("length_m", "k0_per_m", "k1_per_m"),
}


@dataclass(frozen=True)
class SpeedProfile:
    """Commanded speed magnitude versus arc length travelled (piecewise linear, held beyond).

    Parameters
    ----------
    s : tuple of float
        Arc-length knots, strictly increasing, starting at 0 [m].
    v : tuple of float
        Speed magnitudes at the knots [m/s], > 0.
    """

    s: tuple
    v: tuple

    def at(self, s):
        """Commanded speed magnitude [m/s] at arc length(s) ``s`` [m] (vectorised)."""
        return np.interp(np.asarray(s, float), self.s, self.v)

    @property
    def v_min(self):
        """Slowest commanded speed [m/s]."""
        return float(min(self.v))


@dataclass(frozen=True)
class PathSpec:
    """A path as written in the scenario (built into a ``plant.paths.Path`` by :func:`build_paths`).

    Parameters
    ----------
    start : tuple of float or None
        Start point of the guided point [m]; ``None`` = continue from the previous leg.
    heading : float or None
        Initial direction of travel [rad]; ``None`` with ``start=None`` = continue.
    reverse : bool
        The vehicle travels the path backwards.
    segments : tuple of tuple
        ``("line", length)``, ``("arc", radius, angle[rad])``, ``("clothoid", length, k0, k1)``.
    """

    start: tuple | None
    heading: float | None
    reverse: bool
    segments: tuple


@dataclass(frozen=True)
class LegSpec:
    """One leg: a path driven in one mode at a commanded speed profile, ending at a stop.

    Parameters
    ----------
    name : str
    mode : str
        ``"cruise"`` or ``"manoeuvre"`` (selects the gain table).
    guide_point : str
        ``"C"`` or ``"O"``.
    path : PathSpec
    speed : SpeedProfile
    """

    name: str
    mode: str
    guide_point: str
    path: PathSpec
    speed: SpeedProfile


@dataclass(frozen=True)
class InitialCondition:
    """Initial displacement from leg 0's start.

    Parameters
    ----------
    lateral_offset : float
        Lateral offset of the guided point, left positive [m].
    heading_error : float
        Chassis heading error relative to the steady reference [rad].
    steer : float or None
        Initial steering angle [rad]; ``None`` = the steady-arc reference.
    """

    lateral_offset: float = 0.0
    heading_error: float = 0.0
    steer: float | None = None


@dataclass(frozen=True)
class Randomisation:
    """Per-run randomisation of the initial condition in Monte Carlo campaigns (σ, Gaussian).

    Parameters
    ----------
    lateral_offset_sigma : float
        [m].
    heading_error_sigma : float
        [rad].
    along_sigma : float
        Start shifted along the path direction [m] (dithers the pose, SPEC §7.5).
    """

    lateral_offset_sigma: float = 0.0
    heading_error_sigma: float = 0.0
    along_sigma: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A complete validation scenario (see the module docstring for the file format).

    Parameters
    ----------
    name, description : str
    legs : tuple of LegSpec
    initial : InitialCondition
    randomise : Randomisation
    map : str
        ``"default"`` or a map file path (absolute, or resolved against the scenario's folder).
    robot : str
        ``"default"`` (the embedded robot) or a robot file path (resolved like ``map``).
    errors : str
        ``"default"``, ``"none"`` or an error-model file path.
    gains : dict
        ``{"cruise": "default"|path, "manoeuvre": "default"|path}``.
    compare_paper : bool
        Report the paper's experimental figures alongside.
    time_limit : float or None
        Simulated-time limit [s]; ``None`` = derived from the legs.
    source : str
        Where the scenario came from (file name), for messages.
    """

    name: str
    description: str
    legs: tuple
    initial: InitialCondition = field(default_factory=InitialCondition)
    randomise: Randomisation = field(default_factory=Randomisation)
    map: str = "default"
    robot: str = "default"
    errors: str = "default"
    gains: dict = field(default_factory=lambda: {"cruise": "default", "manoeuvre": "default"})
    compare_paper: bool = False
    time_limit: float | None = None
    source: str = "<scenario>"

    def modes(self):
        """The modes the legs use, each once, in the order of their first leg (a tuple)."""
        return tuple(dict.fromkeys(leg.mode for leg in self.legs))

    def default_time_limit(self, lengths):
        """Time limit [s] from the leg lengths [m]: twice the nominal time plus 20 s per leg."""
        if self.time_limit is not None:
            return self.time_limit
        total = 0.0
        for leg, length in zip(self.legs, lengths, strict=True):
            total += 2.0 * length / leg.speed.v_min + 20.0
        return total


def _name(value, source, fieldname):
    if not isinstance(value, str) or not value or len(value) > 80:
        raise input_error(source, fieldname, value, "a non-empty string of at most 80 characters")
    return value


def _resolve_file(value, source, fieldname, base, keywords):
    if not isinstance(value, str) or not value:
        raise input_error(source, fieldname, value, f"{' | '.join(keywords)} or a file name")
    if value in keywords:
        return value
    p = FsPath(value)
    if not p.is_absolute() and base is not None:
        p = base / p
    return str(p)


def _segment(obj, source, where):
    if not isinstance(obj, dict):
        raise input_error(source, where, obj, "a segment object")
    kind = obj.get("type")
    if not isinstance(kind, str) or kind not in _SEGMENT_FIELDS:
        raise input_error(source, f"{where}.type", kind, "'line', 'arc' or 'clothoid'")
    names = _SEGMENT_FIELDS[kind]
    check_fields(obj, source, required=("type", *names), where=where)

    def length():
        return require_range(
            obj["length_m"], source, f"{where}.length_m", 0.0, MAX_LEG_LENGTH_M, unit="m",
            lo_open=True, why="a 10 km site",
        )

    if kind == "line":
        return ("line", length())
    if kind == "arc":
        r = require_range(
            obj["radius_m"], source, f"{where}.radius_m", MIN_RADIUS_M, MAX_LEG_LENGTH_M,
            unit="m",
        )
        a = require_number(
            obj["angle_deg"], source, f"{where}.angle_deg", lo=-MAX_TURN_DEG, hi=MAX_TURN_DEG
        )
        if a == 0.0:
            raise input_error(source, f"{where}.angle_deg", a, "a non-zero angle")
        return ("arc", r, math.radians(a))
    ln = length()
    k0, k1 = (
        require_number(
            obj[k], source, f"{where}.{k}", lo=-MAX_CURVATURE_PER_M, hi=MAX_CURVATURE_PER_M
        )
        for k in ("k0_per_m", "k1_per_m")
    )
    turn = math.degrees((abs(k0) + 0.5 * abs(k1 - k0)) * ln)
    if turn > MAX_TURN_DEG:
        raise input_error(
            source, f"{where}.length_m", ln,
            f"a clothoid turning at most {MAX_TURN_DEG:g} deg (|k0| L + |k1 - k0| L / 2 = "
            f"{turn:.4g} deg)",
        )
    return ("clothoid", ln, k0, k1)


def _segment_length(seg):
    return seg[1] * abs(seg[2]) if seg[0] == "arc" else seg[1]


def _path(obj, source, where, first):
    check_fields(
        obj,
        source,
        required=("start_m", "segments"),
        optional=("heading_deg", "reverse"),
        where=where,
    )
    start = obj["start_m"]
    if start == "continue":
        if first:
            raise input_error(source, f"{where}.start_m", start, "a point [x, y] for the first leg")
        if obj.get("heading_deg") is not None:
            raise input_error(
                source, f"{where}.heading_deg", obj["heading_deg"], "null with start 'continue'"
            )
        start_xy, heading = None, None
    else:
        if not isinstance(start, list) or len(start) != 2:
            raise input_error(source, f"{where}.start_m", start, "[x, y] in metres or 'continue'")
        start_xy = tuple(
            require_range(
                c, source, f"{where}.start_m", -MAX_LEG_LENGTH_M, MAX_LEG_LENGTH_M, unit="m",
                why="a 10 km site",
            )
            for c in start
        )
        heading = math.radians(
            require_number(
                obj.get("heading_deg"),
                source,
                f"{where}.heading_deg",
                lo=-MAX_HEADING_DEG,
                hi=MAX_HEADING_DEG,
            )
        )
    reverse = obj.get("reverse", False)
    if not isinstance(reverse, bool):
        raise input_error(source, f"{where}.reverse", reverse, "true or false")
    segs = obj["segments"]
    if not isinstance(segs, list) or not segs:
        raise input_error(source, f"{where}.segments", segs, "a non-empty list of segments")
    if len(segs) > MAX_SEGMENTS:
        raise input_error(
            source, f"{where}.segments", f"<{len(segs)} segments>", f"at most {MAX_SEGMENTS}"
        )
    segments = tuple(_segment(s, source, f"{where}.segments[{i}]") for i, s in enumerate(segs))
    total = sum(_segment_length(seg) for seg in segments)
    if total > MAX_LEG_LENGTH_M:
        raise input_error(
            source, f"{where}.segments", f"<{total:.6g} m of path>",
            f"a leg of at most {MAX_LEG_LENGTH_M:g} m",
        )
    return PathSpec(start_xy, heading, reverse, segments)


def _speed(obj, source, where):
    if not isinstance(obj, dict):
        raise input_error(source, where, obj, "an object with 'speed_mps' or 'profile'")
    if "speed_mps" in obj:
        check_fields(obj, source, required=("speed_mps",), where=where)
        v = require_range(
            obj["speed_mps"],
            source,
            f"{where}.speed_mps",
            MIN_SPEED_MPS,
            MAX_SPEED_MPS,
            unit="m/s",
        )
        return SpeedProfile((0.0,), (v,))
    check_fields(obj, source, required=("profile",), where=where)
    prof = obj["profile"]
    if not isinstance(prof, list) or not prof:
        raise input_error(source, f"{where}.profile", prof, "a non-empty list of [s_m, v_mps]")
    if len(prof) > MAX_SEGMENTS:
        raise input_error(
            source, f"{where}.profile", f"<{len(prof)} knots>", f"at most {MAX_SEGMENTS}"
        )
    s_k, v_k = [], []
    for i, knot in enumerate(prof):
        w = f"{where}.profile[{i}]"
        if not isinstance(knot, list) or len(knot) != 2:
            raise input_error(source, w, knot, "[s_m, v_mps]")
        s = require_range(knot[0], source, w, 0.0, MAX_LEG_LENGTH_M, unit="m")
        v = require_range(knot[1], source, w, MIN_SPEED_MPS, MAX_SPEED_MPS, unit="m/s")
        if s_k and s <= s_k[-1]:
            raise input_error(source, w, knot, "arc lengths strictly increasing")
        if not s_k and s != 0.0:
            raise input_error(source, w, knot, "a first knot at s_m = 0")
        s_k.append(s)
        v_k.append(v)
    return SpeedProfile(tuple(s_k), tuple(v_k))


def _leg(obj, source, where, first):
    check_fields(
        obj,
        source,
        required=("name", "mode", "path", "speed"),
        optional=("guide_point",),
        where=where,
    )
    name = _name(obj["name"], source, f"{where}.name")
    mode = obj["mode"]
    if mode not in _MODES:
        raise input_error(source, f"{where}.mode", mode, "'cruise' or 'manoeuvre'")
    guide = obj.get("guide_point", "C" if mode == "cruise" else "O")
    if guide not in ("C", "O"):
        raise input_error(source, f"{where}.guide_point", guide, "'C' or 'O'")
    path = _path(obj["path"], source, f"{where}.path", first)
    if mode == "cruise" and path.reverse:
        raise input_error(
            source, f"{where}.path.reverse", True, "false in cruise mode (v > 0 only)"
        )
    return LegSpec(name, mode, guide, path, _speed(obj["speed"], source, f"{where}.speed"))


def scenario_from_dict(obj, source="<scenario>", base=None):
    """Validate a ``tricycle-scenario/1`` object and build a :class:`Scenario`.

    Parameters
    ----------
    obj : dict
        Parsed JSON.
    source : str
        File name for messages.
    base : pathlib.Path, optional
        Folder against which relative file names are resolved.

    Returns
    -------
    Scenario

    Raises
    ------
    TricycleInputError
        Any missing, unknown or out-of-range field (the message names file, field and value).
    """
    check_fields(
        obj,
        source,
        required=("schema", "name", "legs"),
        optional=(
            "description",
            "robot",
            "map",
            "errors",
            "gains",
            "initial",
            "randomise",
            "compare_paper",
            "time_limit_s",
            "_comment",
        ),
    )
    if obj["schema"] != SCENARIO_SCHEMA:
        raise input_error(source, "schema", obj["schema"], repr(SCENARIO_SCHEMA))
    name = _name(obj["name"], source, "name")
    desc = obj.get("description", "")
    if not isinstance(desc, str):
        raise input_error(source, "description", desc, "a string")
    legs_obj = obj["legs"]
    if not isinstance(legs_obj, list) or not legs_obj:
        raise input_error(source, "legs", legs_obj, "a non-empty list of legs")
    if len(legs_obj) > MAX_SEGMENTS:
        raise input_error(source, "legs", f"<{len(legs_obj)} legs>", f"at most {MAX_SEGMENTS}")
    legs = tuple(_leg(leg, source, f"legs[{i}]", i == 0) for i, leg in enumerate(legs_obj))
    drive = sum(
        sum(_segment_length(seg) for seg in leg.path.segments) / leg.speed.v_min for leg in legs
    )
    if drive > MAX_SCENARIO_TIME_S:
        raise input_error(
            source, "legs", f"<{drive:.6g} s of driving at the slowest speeds>",
            f"at most {MAX_SCENARIO_TIME_S:g} s (leg length / slowest speed, summed)",
        )
    names = [leg.name for leg in legs]
    if len(set(names)) != len(names):
        raise input_error(source, "legs", names, "distinct leg names")
    ini = obj.get("initial", {})
    check_fields(ini, source, optional=tuple(INITIAL_RANGES), where="initial")
    steer = ini.get("steer", "reference")
    if steer == "reference":
        steer_rad = None
    else:
        lo, hi = INITIAL_RANGES["steer"]
        steer_rad = math.radians(require_number(steer, source, "initial.steer", lo=lo, hi=hi))

    def number(section, values, key, ranges):
        lo, hi = ranges[key]
        return require_number(values.get(key, 0.0), source, f"{section}.{key}", lo=lo, hi=hi)

    initial = InitialCondition(
        number("initial", ini, "lateral_offset_m", INITIAL_RANGES),
        math.radians(number("initial", ini, "heading_error_deg", INITIAL_RANGES)),
        steer_rad,
    )
    rnd = obj.get("randomise", {})
    check_fields(rnd, source, optional=tuple(RANDOMISE_RANGES), where="randomise")
    randomise = Randomisation(
        number("randomise", rnd, "lateral_offset_sigma_m", RANDOMISE_RANGES),
        math.radians(number("randomise", rnd, "heading_error_sigma_deg", RANDOMISE_RANGES)),
        number("randomise", rnd, "along_sigma_m", RANDOMISE_RANGES),
    )
    gains_obj = obj.get("gains", {})
    check_fields(gains_obj, source, optional=_MODES, where="gains")
    gains = {
        m: _resolve_file(gains_obj.get(m, "default"), source, f"gains.{m}", base, ("default",))
        for m in _MODES
    }
    compare = obj.get("compare_paper", False)
    if not isinstance(compare, bool):
        raise input_error(source, "compare_paper", compare, "true or false")
    return Scenario(
        name=name,
        description=desc,
        legs=legs,
        initial=initial,
        randomise=randomise,
        map=_resolve_file(obj.get("map", "default"), source, "map", base, ("default",)),
        robot=_resolve_file(obj.get("robot", "default"), source, "robot", base, ("default",)),
        errors=_resolve_file(
            obj.get("errors", "default"), source, "errors", base, ("default", "paper", "none")
        ),
        gains=gains,
        compare_paper=compare,
        time_limit=require_range(
            obj.get("time_limit_s"), source, "time_limit_s", 0.0, MAX_SCENARIO_TIME_S, unit="s",
            lo_open=True, allow_none=True,
        ),
        source=source,
    )


def load_scenario(path):
    """Load and validate a scenario file (``tricycle-scenario/1``).

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    Scenario
    """
    p = FsPath(path)
    obj = load_json(p, SCENARIO_SCHEMA)
    return scenario_from_dict(obj, str(p), base=p.resolve().parent)


def _embedded():
    folder = resources.files("tricycle_workbench.validation").joinpath("data/scenarios")
    return sorted((f for f in folder.iterdir() if f.name.endswith(".json")), key=lambda f: f.name)


def named_scenario(name):
    """One of the embedded scenarios by name.

    Raises
    ------
    TricycleInputError
        Unknown name (the message lists the known ones).
    """
    for f in _embedded():
        if f.name == f"{name}.json":
            src = f"validation/data/scenarios/{f.name}"
            return scenario_from_dict(
                load_json(src, SCENARIO_SCHEMA, text=f.read_text("utf-8")), src
            )
    known = ", ".join(n for n, _ in list_scenarios())
    raise input_error("--scenario", None, name, f"one of {known} or a scenario file")


def list_scenarios():
    """``[(name, description), ...]`` of the embedded scenarios, sorted by name."""
    out = []
    for f in _embedded():
        src = f"validation/data/scenarios/{f.name}"
        sc = scenario_from_dict(load_json(src, SCENARIO_SCHEMA, text=f.read_text("utf-8")), src)
        out.append((sc.name, sc.description))
    return out


def resolve_scenario(name_or_path):
    """An embedded scenario by name, or a scenario file when the argument names an existing file
    or ends in ``.json``."""
    if str(name_or_path).endswith(".json") or FsPath(name_or_path).is_file():
        return load_scenario(name_or_path)
    return named_scenario(name_or_path)


def steer_reference(kappa, guide_point, wheelbase):
    """Steady-arc steering reference γ_ref [rad] for curvature κ [1/m] (chassis-forward sign).

    Thin wrapper of :func:`design.curvature.arc_reference` (C: sin γ_ref = L κ; O: tan γ_ref =
    L κ).
    """
    return arc_reference(kappa, wheelbase, guide_point)[0]


def _chain(paths_mod, spec, start, heading, guide_point):
    segs = []
    for seg in spec.segments:
        if seg[0] == "line":
            segs.append(paths_mod.line(seg[1]))
        elif seg[0] == "arc":
            segs.append(paths_mod.arc(seg[1], seg[2]))
        else:
            segs.append(paths_mod.clothoid(seg[1], seg[2], seg[3]))
    return paths_mod.chain(start, heading, segs, reverse=spec.reverse, guide_point=guide_point)


def _chassis_heading(path, s):
    h = float(np.asarray(path.heading(np.asarray([s]))).reshape(-1)[0])
    return h + math.pi if path.reverse else h


def _kappa_fwd(path, s):
    """Curvature relative to the chassis-forward direction of travel."""
    k = float(np.asarray(path.curvature(np.asarray([s]))).reshape(-1)[0])
    return -k if path.reverse else k


def build_paths(scenario, robot):
    """Build every leg's ``plant.paths.Path`` (resolving ``"continue"``) and check feasibility.

    Parameters
    ----------
    scenario : Scenario
    robot : tricycle_workbench.plant.robot.Robot

    Returns
    -------
    list of tricycle_workbench.plant.paths.Path

    Raises
    ------
    TricycleInputError
        An arc too tight for the guide point and the robot's steering limit.
    """
    built = []
    L = robot.wheelbase
    for i, leg in enumerate(scenario.legs):
        spec = leg.path
        if spec.start is None:
            prev, prev_leg = built[-1], scenario.legs[i - 1]
            s_end = prev.length
            xe, ye, _ = prev.end_pose
            th = _chassis_heading(prev, s_end)
            g = float(steer_reference(_kappa_fwd(prev, s_end), prev_leg.guide_point, L))
            if prev_leg.guide_point == "C":
                psi = th - g
                xo, yo = xe - L * math.cos(psi), ye - L * math.sin(psi)
            else:
                psi = th
                xo, yo = xe, ye
            if leg.guide_point == "C":
                start = (xo + L * math.cos(psi), yo + L * math.sin(psi))
            else:
                start = (xo, yo)
            heading = psi + (math.pi if spec.reverse else 0.0)
        else:
            start, heading = spec.start, spec.heading
        try:
            path = _chain(paths_mod, spec, start, heading, leg.guide_point)
            paths_mod.check_feasible(path, robot, leg.guide_point, strict=True)
        except TricycleInputError as exc:
            raise TricycleInputError(f"{scenario.source}: legs[{i}].path: {exc}") from None
        built.append(path)
    return built
