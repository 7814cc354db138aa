"""``tricycle init DIR``: a commented starting set of input files (robot, map, scenario).

Writes ``DIR/robot.json`` (the embedded default robot, every field with its unit and range in
``_comment``, taken from :data:`~tricycle_workbench.plant.robot.ROBOT_RANGES`), ``DIR/map.json``
(the embedded lab map) and ``DIR/scenario.json`` (a short cruise leg with a 90° arc in that lab,
naming ``robot.json`` and ``map.json``, so that ``tricycle validate --scenario
DIR/scenario.json`` runs on them without ``--robot`` or ``--map``). The comments live in the
``_comment`` field every one of these formats accepts at its top level. Existing files are
refused (exit 2, naming the first one) unless ``--force``; nothing is written before all three
files are built, and each is written atomically.
"""

from pathlib import Path

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import check_output
from tricycle_workbench.validation.cli._options import HelpFormatter

__all__ = ["FILES", "register"]

#: The files ``init`` writes, in order.
FILES = ("robot.json", "map.json", "scenario.json")
#: What each robot field is, for the robot file's ``_comment`` (units and ranges are added from
#: the loader's table).
_ROBOT_WORDS = {
    "wheelbase_m": "L, distance O-C from the fork-wheel axle midpoint to the drive wheel",
    "laser_offset_m": "p, distance O-P to the laser head along the chassis axis",
    "laser_rate_hz": "laser head rotation rate, counter-clockwise relative to the chassis",
    "encoder_counts": "head encoder counts per revolution, an integer",
    "laser_min_range_m": "shortest detection range",
    "laser_range_m": "longest detection range (> laser_min_range_m)",
    "steer_max_deg": "steering angle limit",
    "steer_rate_max_dps": "steering rate limit",
    "steer_lag_s": "first-order steering-servo time constant (0 = no lag)",
    "accel_max_mps2": "traction acceleration limit (null = unlimited)",
    "control_period_s": "period of the guidance law and of the odometry samples",
}


def register(subparsers):
    """Add the ``init`` sub-command to ``subparsers``; returns its parser."""
    p = subparsers.add_parser(
        "init",
        help="write a commented starting set of input files (robot, map, scenario)",
        description=(
            "Write DIR/robot.json (tricycle-robot/1, the embedded default robot), DIR/map.json "
            "(tricycle-map/1, the embedded lab) and DIR/scenario.json (tricycle-scenario/1: a "
            "short cruise leg with a 90-degree arc that names robot.json and map.json). Each "
            "file explains its fields in its _comment field and validates against its JSON "
            "Schema. Then: tricycle validate --scenario DIR/scenario.json."
        ),
        epilog="Exit codes: 0 files written, 2 bad input or an existing file (nothing written).",
        formatter_class=HelpFormatter,
    )
    p.add_argument("dir", metavar="DIR", help="folder to write into (created if needed)")
    p.add_argument("--force", action="store_true", help="replace existing files (default: refuse)")
    p.set_defaults(func=_handler)
    return p


def _robot_file():
    from tricycle_workbench.plant.robot import MAX_ENCODER_COUNTS, ROBOT_RANGES, default_robot

    notes = [
        "Your truck: edit the values (units as the field names say; see docs/file-formats.md). "
        "A field left out takes the default robot's value."
    ]
    obj = default_robot().to_file_dict()
    for name in obj:
        if name in ROBOT_RANGES:
            lo, hi, lo_open, hi_open, unit, _ = ROBOT_RANGES[name]
            rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'} {unit}"
            notes.append(f"{name}: {_ROBOT_WORDS[name]}, in {rng}")
        elif name == "encoder_counts":
            notes.append(f"{name}: {_ROBOT_WORDS[name]} in [2, {MAX_ENCODER_COUNTS}]")
    return {"schema": obj.pop("schema"), "_comment": notes, **obj}


def _map_file():
    from tricycle_workbench.plant.maps import default_lab_map

    obj = default_lab_map().to_file_dict()
    notes = [
        "Your reflectors: ids (unique) and world positions x, y [m] of the pose frame; at "
        "least 3, not all on one line. This is the embedded illustrative lab (20 m x 12 m).",
    ]
    return {"schema": obj.pop("schema"), "_comment": notes, **obj}


def _scenario_file():
    return {
        "schema": "tricycle-scenario/1",
        "_comment": [
            "A starting scenario: C guided at 0.3 m/s, 1.5 m straight, a 90-degree left arc "
            "of radius 1.5 m, 1.5 m straight, starting 50 mm left of the path.",
            "robot and map name files relative to this one ('default' = the embedded ones); "
            "tricycle validate --robot / --map override them.",
            "gains: 'default' = the committed tables; after tricycle tune -o gains.json, "
            'write "gains": {"cruise": "gains.json"} or pass --gains-cruise.',
            "errors: 'default' (SPEC section 9 model), 'none' or a tricycle-errors/1 file.",
        ],
        "name": "my-first-scenario",
        "description": "Straight, 90-degree arc, straight in the default lab (tricycle init).",
        "robot": "robot.json",
        "map": "map.json",
        "errors": "default",
        "gains": {"cruise": "default"},
        "initial": {"lateral_offset_m": 0.05, "heading_error_deg": 0.0, "steer": "reference"},
        "randomise": {"lateral_offset_sigma_m": 0.01, "heading_error_sigma_deg": 0.5},
        "legs": [
            {
                "name": "arc",
                "mode": "cruise",
                "path": {
                    "start_m": [6.0, 4.0],
                    "heading_deg": 0.0,
                    "segments": [
                        {"type": "line", "length_m": 1.5},
                        {"type": "arc", "radius_m": 1.5, "angle_deg": 90.0},
                        {"type": "line", "length_m": 1.5},
                    ],
                },
                "speed": {"speed_mps": 0.3},
            }
        ],
    }


def _handler(args):
    from tricycle_workbench.core.fileio import atomic_write_text, dumps_json

    folder = Path(args.dir)
    check_output(folder, "DIR", folder=True)
    targets = [folder / name for name in FILES]
    for path in targets:
        if path.is_dir():
            raise input_error("DIR", None, str(path), "a file name (it is an existing folder)")
        if path.exists() and not args.force:
            raise input_error(
                "DIR",
                None,
                str(path),
                "a file that does not exist yet (pass --force to replace it)",
            )
    texts = [dumps_json(build()) for build in (_robot_file, _map_file, _scenario_file)]
    for path, text in zip(targets, texts, strict=True):
        atomic_write_text(path, text)
    print(f"wrote {', '.join(map(str, targets))}")
    print(f"next: tricycle validate --scenario {targets[-1]}")
    return 0
