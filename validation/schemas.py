"""JSON Schemas (draft 2020-12) of every ``tricycle-*/1`` file format, built from the loaders.

Owns :func:`build_schemas` (one schema per format, built from the loaders' own range tables and
constants: :data:`~tricycle_workbench.plant.robot.ROBOT_RANGES`,
:data:`~tricycle_workbench.plant.error_model.ERRORS_RANGES`, the map, path, gain-table and
scenario bounds, so that a schema cannot drift from its loader), the packaged copies
(``validation/data/schemas/<format>.schema.json``, read with :func:`load_schema`), their copies
in ``docs/schemas/`` and the command that regenerates both or checks them::

    python -m tricycle_workbench.validation.schemas          # write both copies
    python -m tricycle_workbench.validation.schemas --check  # exit 1 when either differs

A schema checks what one field, or one object, can be; the loaders also apply cross-field rules
that a schema does not state (sorted speeds, poles consistent with the gains, reflectors not
collinear, …; listed in ``docs/file-formats.md``). So a file the schema rejects is always
refused by its loader; a file the schema accepts may still be refused.
"""

import json
import sys
import types
from dataclasses import fields
from importlib import resources
from pathlib import Path

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.core.fileio import atomic_write_text
from tricycle_workbench.design.check_report import CriterionResult
from tricycle_workbench.design.derivation import LAWS, guide_point_of, law_of
from tricycle_workbench.design.gains import (
    GAINS_REQUIRED,
    GAINS_SCHEMA,
    MODE_VARIANTS,
    MODES,
    POLE_UNITS,
)
from tricycle_workbench.design.placement import DOMAINS, MAX_GAIN, MAX_SPEED
from tricycle_workbench.design.response import (
    OPTIMIZE_RECORD_NULLABLE,
    OPTIMIZE_RECORD_NUMBERS,
    PREDICTED_FIELDS,
)
from tricycle_workbench.design.thresholds import Thresholds
from tricycle_workbench.plant import maps, paths
from tricycle_workbench.plant.error_model import ERRORS_RANGES, ERRORS_SCHEMA, ideal_error_model
from tricycle_workbench.plant.goniometer import DETECTION_MODES
from tricycle_workbench.plant.robot import MAX_ENCODER_COUNTS, ROBOT_RANGES, ROBOT_SCHEMA
from tricycle_workbench.validation import scenarios as sc
from tricycle_workbench.validation.campaign import CampaignSpec

__all__ = [
    "CHECK_SCHEMA",
    "DRAWN_SCHEMA",
    "MANIFEST_SCHEMA",
    "REGENERATE",
    "build_schemas",
    "check_schemas",
    "load_schema",
    "main",
    "schema_file_name",
    "write_schemas",
]

CHECK_SCHEMA = "tricycle-check/1"
DRAWN_SCHEMA = "tricycle-drawn/1"
MANIFEST_SCHEMA = "tricycle-campaign/1"
#: The command that regenerates the schema files (quoted by ``--check`` and the tests).
REGENERATE = "python -m tricycle_workbench.validation.schemas"
_DRAFT = "https://json-schema.org/draft/2020-12/schema"
_PACKAGE_DIR = Path("validation") / "data" / "schemas"
_DOCS_DIR = Path("docs") / "schemas"
_ANY = {}  # a field that takes any JSON value (``_comment``)
_NUMBER = {"type": "number"}
_STRING = {"type": "string"}
_NAME = {"type": "string", "minLength": 1, "maxLength": 80}
_FILE_OR_DEFAULT = {"type": "string", "minLength": 1}


def schema_file_name(fmt):
    """File name of a format's schema: ``tricycle-robot/1`` → ``tricycle-robot-1.schema.json``."""
    return fmt.replace("/", "-") + ".schema.json"


def _num(lo=None, hi=None, lo_open=False, hi_open=False, *, null=False, unit="", text=""):
    out = {"type": ["number", "null"] if null else "number"}
    if lo is not None:
        out["exclusiveMinimum" if lo_open else "minimum"] = lo
    if hi is not None:
        out["exclusiveMaximum" if hi_open else "maximum"] = hi
    words = " ".join(w for w in (text, f"[{unit}]" if unit else "") if w)
    if words:
        out["description"] = words
    return out


def _object(properties, required=(), *, closed=True, comment=False):
    props = dict(properties)
    if comment:
        props["_comment"] = _ANY
    out = {"type": "object", "properties": props}
    if required:
        out["required"] = list(required)
    if closed:
        out["additionalProperties"] = False
    return out


def _array(items, lo=None, hi=None):
    out = {"type": "array", "items": items}
    if lo is not None:
        out["minItems"] = lo
    if hi is not None:
        out["maxItems"] = hi
    return out


def _document(fmt, title, body):
    head = {
        "$schema": _DRAFT,
        "$id": f"urn:tricycle-workbench:{schema_file_name(fmt)}",
        "title": f"{fmt}: {title}",
    }
    body = dict(body)
    body["properties"] = {"schema": {"const": fmt}, **body["properties"]}
    body["required"] = ["schema", *body.get("required", [])]
    return {**head, **body}


def _robot():
    props = {}
    for name, (lo, hi, lo_open, hi_open, unit, why) in ROBOT_RANGES.items():
        props[name] = _num(
            lo, hi, lo_open, hi_open, null=name == "accel_max_mps2", unit=unit, text=why
        )
    props["encoder_counts"] = {
        "type": "integer",
        "minimum": 2,
        "maximum": MAX_ENCODER_COUNTS,
        "description": "head encoder resolution [counts/rev]",
    }
    return _document(
        ROBOT_SCHEMA,
        "robot geometry, actuator limits and sensor rates (fields left out take "
        "the default robot's values)",
        _object(props, comment=True),
    )


def _errors_body():
    sections = {}
    for section, values in ideal_error_model().to_file_dict().items():
        if section == "schema":
            continue
        props = {}
        for key in values:
            if key in ERRORS_RANGES:
                lo, hi, unit = ERRORS_RANGES[key][:3]
                props[key] = _num(lo, hi, unit=unit)
                if isinstance(values[key], int) and not isinstance(values[key], bool):
                    props[key]["type"] = "integer"
            elif key == "detection":
                props[key] = {"enum": list(DETECTION_MODES)}
            else:
                raise TricycleInputError(
                    f"errors field {section}.{key}: no range in ERRORS_RANGES and no schema "
                    "rule; add one to plant/error_model.py or validation/schemas.py"
                )
        sections[section] = {**_object(props), "type": ["object", "null"]}  # null = the base's
    return _object({"base": {"enum": ["ideal", "default"]}, **sections}, comment=True)


def _errors():
    return _document(
        ERRORS_SCHEMA,
        "odometry and goniometer error model (fields left out take the value of base)",
        _errors_body(),
    )


def _map():
    side = _num(0.0, maps.MAX_COORDINATE_M, lo_open=True, unit="m")
    coord = _num(-maps.MAX_COORDINATE_M, maps.MAX_COORDINATE_M, unit="m")
    reflector = _object(
        {
            "id": {"type": "string", "minLength": 1, "maxLength": maps.MAX_ID_LENGTH},
            "x": coord,
            "y": coord,
        },
        ("id", "x", "y"),
    )
    body = _object(
        {
            "reflectors": _array(reflector, 3, maps.MAX_REFLECTORS),
            "hall": _object({"width_m": side, "depth_m": side}, ("width_m", "depth_m")),
        },
        ("reflectors",),
        comment=True,
    )
    return _document(maps.MAP_SCHEMA, "reflector map (ids and world positions)", body)


def _segments(max_len, min_radius, turn, turn_name, turn_unit, curvature, max_segments):
    length = _num(0.0, max_len, lo_open=True, unit="m")
    k = _num(-curvature, curvature, unit="1/m")
    angle = {**_num(-turn, turn, unit=turn_unit), "not": {"const": 0}}
    kinds = [
        _object({"type": {"const": "line"}, "length_m": length}, ("type", "length_m")),
        _object(
            {
                "type": {"const": "arc"},
                "radius_m": _num(min_radius, max_len, unit="m"),
                turn_name: angle,
            },
            ("type", "radius_m", turn_name),
        ),
        _object(
            {"type": {"const": "clothoid"}, "length_m": length, "k0_per_m": k, "k1_per_m": k},
            ("type", "length_m", "k0_per_m", "k1_per_m"),
        ),
    ]
    return _array({"oneOf": kinds}, 1, max_segments)


def _path():
    site = _num(-paths.MAX_PATH_LENGTH_M, paths.MAX_PATH_LENGTH_M, unit="m")
    start = _object(
        {
            "x_m": site,
            "y_m": site,
            "heading_rad": _num(-paths.MAX_TURN_RAD, paths.MAX_TURN_RAD, unit="rad"),
        },
        ("x_m", "y_m", "heading_rad"),
    )
    segments = _segments(
        paths.MAX_PATH_LENGTH_M,
        paths.MIN_RADIUS_M,
        paths.MAX_TURN_RAD,
        "angle_rad",
        "rad",
        paths.MAX_CURVATURE_PER_M,
        paths.MAX_PATH_SEGMENTS,
    )
    body = _object(
        {
            "start": start,
            "segments": segments,
            "reverse": {"type": "boolean"},
            "guide_point": {"enum": ["C", "O", None]},
        },
        ("start", "segments"),
        comment=True,
    )
    return _document(paths.PATH_SCHEMA, "reference path in its direction of travel", body)


def _pose_noise():
    keys = ("sigma_eps_m", "sigma_xi_rad", "correlation_time_s")
    return _object({key: _num(0.0) for key in keys}, keys)


def _gains():
    pole = _object({"re": _NUMBER, "im": _NUMBER}, ("re", "im"))
    positive = _num(0.0, lo_open=True, null=True)
    optimize = _object(
        {
            "objective": _STRING,
            "method": _STRING,
            **{key: _num(null=key in OPTIMIZE_RECORD_NULLABLE) for key in OPTIMIZE_RECORD_NUMBERS},
            "pose_noise": _pose_noise(),
        },
        ("objective", "method", *OPTIMIZE_RECORD_NUMBERS, "pose_noise"),
    )
    design = _object(
        {
            "unit": {"enum": sorted(POLE_UNITS.values())},
            "poles": _array(pole, 1),
            **{key: positive for key in ("zeta", "wn", "real_ratio", "settling")},
            "optimize": optimize,
        }
    )
    gain = _num(-MAX_GAIN, MAX_GAIN)
    entry = _object(
        {
            "speed_mps": _num(-MAX_SPEED, MAX_SPEED, unit="m/s"),
            "a": gain,
            "b": gain,
            "c": {**gain, "type": ["number", "null"]},
            "poles": {**_array(pole, 3, 3), "description": "closed-loop poles [1/s]"},
        },
        ("speed_mps", "a", "b", "c", "poles"),
    )
    row_keys = ("speed_mps", *PREDICTED_FIELDS.values())
    predicted = _object(
        {
            "model": _STRING,
            "initial_offset_m": {**_NUMBER, "not": {"const": 0}},
            "initial_heading_rad": _NUMBER,
            "steer_lag_s": _num(0.0, unit="s"),
            "control_period_s": _num(0.0, lo_open=True, unit="s"),
            "pose_noise": _pose_noise(),
            "entries": _array(
                _object(
                    {"speed_mps": _NUMBER, **{k: _num(0.0, null=True) for k in row_keys[1:]}},
                    row_keys,
                ),
            ),
        },
        (
            "model",
            "initial_offset_m",
            "initial_heading_rad",
            "steer_lag_s",
            "control_period_s",
            "pose_noise",
            "entries",
        ),
    )
    lo_wb, hi_wb = ROBOT_RANGES["wheelbase_m"][:2]
    required = tuple(f for f in GAINS_REQUIRED if f != "schema")
    body = _object(
        {
            "mode": {"enum": list(MODES)},
            "law": {"enum": ["general", "simple"]},
            "variant": {"enum": list(LAWS)},
            "guide_point": {"enum": ["C", "O"]},
            "guide_offset_m": _num(unit="m"),
            "wheelbase_m": _num(lo_wb, hi_wb, unit="m"),
            "pole_domain": {"enum": list(DOMAINS)},
            "design": design,
            "entries": _array(entry, 1),
            "predicted": predicted,
        },
        required,
        comment=True,
    )
    rules = []
    for variant in LAWS:
        law = law_of(variant)
        then = {"law": {"const": law}, "guide_point": {"const": guide_point_of(variant)}}
        if law == "simple":
            then["entries"] = {"items": {"properties": {"c": {"type": "null"}}}}
        rules.append(
            {
                "if": {"properties": {"variant": {"const": variant}}, "required": ["variant"]},
                "then": {"properties": then},
            }
        )
    for mode, variants in MODE_VARIANTS.items():
        rules.append(
            {
                "if": {"properties": {"mode": {"const": mode}}, "required": ["mode"]},
                "then": {"properties": {"variant": {"enum": list(variants)}}},
            }
        )
    body["allOf"] = rules
    return _document(GAINS_SCHEMA, "gain table over speed (one law variant, one mode)", body)


def _scenario():
    site = _num(-sc.MAX_LEG_LENGTH_M, sc.MAX_LEG_LENGTH_M, unit="m")
    segments = _segments(
        sc.MAX_LEG_LENGTH_M,
        sc.MIN_RADIUS_M,
        sc.MAX_TURN_DEG,
        "angle_deg",
        "deg",
        sc.MAX_CURVATURE_PER_M,
        sc.MAX_SEGMENTS,
    )
    path = _object(
        {
            "start_m": {
                "anyOf": [
                    {"const": "continue"},
                    {"type": "array", "prefixItems": [site, site], "items": False, "minItems": 2},
                ]
            },
            "heading_deg": _num(-sc.MAX_HEADING_DEG, sc.MAX_HEADING_DEG, null=True, unit="deg"),
            "reverse": {"type": "boolean"},
            "segments": segments,
        },
        ("start_m", "segments"),
    )
    path["if"] = {"properties": {"start_m": {"const": "continue"}}}
    path["then"] = {"properties": {"heading_deg": {"type": "null"}}}
    path["else"] = {"required": ["heading_deg"], "properties": {"heading_deg": _NUMBER}}
    speed_v = _num(sc.MIN_SPEED_MPS, sc.MAX_SPEED_MPS, unit="m/s")
    knot = {
        "type": "array",
        "prefixItems": [_num(0.0, sc.MAX_LEG_LENGTH_M, unit="m"), speed_v],
        "items": False,
        "minItems": 2,
    }
    speed = {
        "oneOf": [
            _object({"speed_mps": speed_v}, ("speed_mps",)),
            _object({"profile": _array(knot, 1, sc.MAX_SEGMENTS)}, ("profile",)),
        ]
    }
    leg = _object(
        {
            "name": _NAME,
            "mode": {"enum": ["cruise", "manoeuvre"]},
            "guide_point": {"enum": ["C", "O"]},
            "path": path,
            "speed": speed,
        },
        ("name", "mode", "path", "speed"),
    )
    leg["if"] = {"properties": {"mode": {"const": "cruise"}}, "required": ["mode"]}
    leg["then"] = {"properties": {"path": {"properties": {"reverse": {"const": False}}}}}
    lo_steer, hi_steer = sc.INITIAL_RANGES["steer"]
    initial = {key: _num(lo, hi) for key, (lo, hi) in sc.INITIAL_RANGES.items() if key != "steer"}
    initial["steer"] = {"anyOf": [{"const": "reference"}, _num(lo_steer, hi_steer, unit="deg")]}
    body = _object(
        {
            "name": _NAME,
            "description": _STRING,
            "robot": _FILE_OR_DEFAULT,
            "map": _FILE_OR_DEFAULT,
            "errors": _FILE_OR_DEFAULT,
            "gains": _object({m: _FILE_OR_DEFAULT for m in ("cruise", "manoeuvre")}),
            "initial": _object(initial),
            "randomise": _object(
                {key: _num(lo, hi) for key, (lo, hi) in sc.RANDOMISE_RANGES.items()}
            ),
            "compare_paper": {"type": "boolean"},
            "time_limit_s": _num(0.0, sc.MAX_SCENARIO_TIME_S, lo_open=True, null=True, unit="s"),
            "legs": {
                **_array(leg, 1, sc.MAX_SEGMENTS),
                "prefixItems": [
                    {"properties": {"path": {"properties": {"start_m": {"type": "array"}}}}}
                ],
            },
        },
        ("name", "legs"),
        comment=True,
    )
    return _document(sc.SCENARIO_SCHEMA, "closed-loop validation scenario", body)


def _check():
    result_keys = [f.name for f in fields(CriterionResult)] + ["gated"]
    value = {"type": ["number", "string", "null"]}
    body = _object(
        {
            "source": _STRING,
            "passed": {"type": "boolean"},
            "table": {"type": "object"},
            "robot": {"type": "object"},
            "thresholds": _object(
                {f.name: _ANY for f in fields(Thresholds)}, [f.name for f in fields(Thresholds)]
            ),
            "n_checks": {"type": "integer", "minimum": 0},
            "n_failed": {"type": "integer", "minimum": 0},
            "failures": _array(_STRING),
            "results": _array(
                _object(
                    {key: value if key == "value" else _ANY for key in result_keys}, result_keys
                )
            ),
            "entries": _array({"type": "object"}),
            "notes": _array(_STRING),
        },
        (
            "source",
            "passed",
            "table",
            "robot",
            "thresholds",
            "n_checks",
            "n_failed",
            "failures",
            "results",
            "entries",
            "notes",
        ),
    )
    return _document(CHECK_SCHEMA, "report of tricycle check --format json", body)


def _drawn():
    coord = {"type": "number"}
    run = _object(
        {
            "run": {"type": "integer", "minimum": 0},
            "traction_scale": _NUMBER,
            "steer_bias_rad": _NUMBER,
            "reflectors_true": _array(
                _object({"id": _STRING, "x": coord, "y": coord}, ("id", "x", "y"))
            ),
        },
        ("run", "traction_scale", "steer_bias_rad", "reflectors_true"),
    )
    errors = _errors_body()
    errors["properties"] = {"schema": {"const": ERRORS_SCHEMA}, **errors["properties"]}
    body = _object(
        {"seed": {"type": ["integer", "null"]}, "errors": errors, "runs": _array(run)},
        ("seed", "errors", "runs"),
    )
    return _document(DRAWN_SCHEMA, "errors drawn by tricycle simulate (errors_drawn.json)", body)


def _manifest():
    props = {"controllers": _array(_STRING, 1)}
    for f in fields(CampaignSpec):
        if f.name in props:
            continue
        kinds = f.type.__args__ if isinstance(f.type, types.UnionType) else (f.type,)
        names = {str: "string", int: "integer", bool: "boolean", type(None): "null"}
        if not all(k in names for k in kinds):
            raise TricycleInputError(
                f"CampaignSpec.{f.name}: type {f.type} has no schema rule; add one to "
                "validation/schemas.py"
            )
        json_types = [names[k] for k in kinds]
        props[f.name] = {"type": json_types[0] if len(json_types) == 1 else json_types}
    body = _object(props, list(props), closed=False)
    return _document(MANIFEST_SCHEMA, "campaign settings (OUT/campaign.json)", body)


def build_schemas():
    """Every format's JSON Schema, built from the loaders' tables.

    Returns
    -------
    dict
        ``{format name: schema dict}``, e.g. ``{"tricycle-robot/1": {...}, ...}``.
    """
    out = {}
    for build in (_robot, _map, _errors, _path, _gains, _scenario, _check, _drawn, _manifest):
        schema = build()
        out[schema["properties"]["schema"]["const"]] = schema
    return out


def _texts():
    return {
        schema_file_name(fmt): json.dumps(schema, indent=2, ensure_ascii=False) + "\n"
        for fmt, schema in build_schemas().items()
    }


def _source_root(root):
    root = Path(__file__).resolve().parent.parent if root is None else Path(root)
    for sub in (_PACKAGE_DIR.parent, Path("docs")):
        if not (root / sub).is_dir():
            raise TricycleInputError(
                f"{root}: no {sub}/ folder; the schema files are regenerated in a source "
                "checkout of tricycle-workbench"
            )
    return root


def write_schemas(root=None):
    """Write every schema to ``validation/data/schemas/`` and ``docs/schemas/`` (atomically).

    Parameters
    ----------
    root : str or Path, optional
        The source checkout (default: the one this module was loaded from).

    Returns
    -------
    list of Path
        The files written.
    """
    root = _source_root(root)
    written = []
    for folder in (_PACKAGE_DIR, _DOCS_DIR):
        (root / folder).mkdir(parents=True, exist_ok=True)
        for name, text in _texts().items():
            atomic_write_text(root / folder / name, text)
            written.append(root / folder / name)
    return written


def check_schemas(root=None):
    """Compare the committed schema files with freshly built ones.

    Parameters
    ----------
    root : str or Path, optional
        The source checkout (default: the one this module was loaded from).

    Returns
    -------
    list of str
        One line per difference (a missing, stale or extra file); empty when all agree.
    """
    root = _source_root(root)
    want = _texts()
    problems = []
    for folder in (_PACKAGE_DIR, _DOCS_DIR):
        have = {p.name for p in (root / folder).glob("*.schema.json")}
        for name, text in want.items():
            path = root / folder / name
            if not path.is_file():
                problems.append(f"{folder / name}: missing")
            elif path.read_text("utf-8") != text:
                problems.append(f"{folder / name}: differs from the loaders' tables")
        problems += [f"{folder / n}: no such format any more" for n in sorted(have - set(want))]
    return problems


def load_schema(fmt):
    """The packaged JSON Schema of a format.

    Parameters
    ----------
    fmt : str
        Format name, e.g. ``"tricycle-robot/1"``.

    Returns
    -------
    dict
    """
    name = schema_file_name(fmt)
    folder = resources.files("tricycle_workbench.validation").joinpath("data/schemas")
    if not folder.joinpath(name).is_file():
        known = sorted(f.name for f in folder.iterdir() if f.name.endswith(".schema.json"))
        raise TricycleInputError(f"no schema for {fmt!r} (packaged: {', '.join(known)})")
    return json.loads(folder.joinpath(name).read_text("utf-8"))


def main(argv=None):
    """Regenerate the schema files, or with ``--check`` compare them; returns the exit code.

    Parameters
    ----------
    argv : list of str, optional
        ``[]`` (write) or ``["--check"]``; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 written or up to date, 1 a file differs (``--check``), 2 bad usage.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv not in ([], ["--check"]):
        print(f"usage: {REGENERATE} [--check]", file=sys.stderr)
        return 2
    try:
        if argv:
            problems = check_schemas()
            for line in problems:
                print(line, file=sys.stderr)
            if problems:
                print(f"regenerate them with: {REGENERATE}", file=sys.stderr)
                return 1
            print("schema files up to date")
            return 0
        for path in write_schemas():
            print(f"wrote {path}")
    except TricycleInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
