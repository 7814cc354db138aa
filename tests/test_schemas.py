"""Tests of validation.schemas: the JSON Schemas against the loaders, with ``jsonschema``.

Every committed data file and every file the workbench writes validates against its format's
schema; the committed schema files are the generated ones; each numeric range of the schema is
the loader's (a value just inside is accepted by both, just outside refused by both); and a
hypothesis property: a mutated document that the schema rejects is refused by the loader too.
"""

import copy
import json
import math
import tempfile
from pathlib import Path

import jsonschema
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.check import check_table
from tricycle_workbench.design.export import json_text, provenance
from tricycle_workbench.design.gains import load_gain_table, tune
from tricycle_workbench.plant.error_model import (
    ERRORS_RANGES,
    default_error_model,
    load_error_model,
)
from tricycle_workbench.plant.maps import default_lab_map, load_map
from tricycle_workbench.plant.paths import load_path, paper_track, path_to_file_dict
from tricycle_workbench.plant.robot import ROBOT_RANGES, default_robot, load_robot
from tricycle_workbench.plant.simulate import read_inputs_csv, simulate
from tricycle_workbench.validation import schemas
from tricycle_workbench.validation.scenarios import load_scenario

REPO = Path(__file__).resolve().parents[1]
SCHEMAS = schemas.build_schemas()
VALIDATORS = {
    fmt: jsonschema.Draft202012Validator(s, format_checker=None) for fmt, s in SCHEMAS.items()
}
COMMITTED = sorted(
    [
        *(REPO / "plant" / "data").glob("*.json"),
        *(REPO / "validation" / "data").glob("*.json"),
        *(REPO / "validation" / "data" / "scenarios").glob("*.json"),
    ]
)
LOADERS = {
    "tricycle-robot/1": load_robot,
    "tricycle-map/1": load_map,
    "tricycle-errors/1": load_error_model,
    "tricycle-path/1": load_path,
    "tricycle-gains/1": load_gain_table,
    "tricycle-scenario/1": load_scenario,
}


def _errors_of(doc):
    fmt = doc["schema"]
    return [e.message for e in VALIDATORS[fmt].iter_errors(doc)]


def test_committed_schema_files_are_the_generated_ones():
    problems = schemas.check_schemas()
    assert not problems, (
        "schema files out of date with the loaders' tables:\n  "
        + "\n  ".join(problems)
        + f"\nregenerate them with: {schemas.REGENERATE}"
    )


def test_every_format_has_a_valid_draft_2020_12_schema_fixing_its_name():
    expected = {"robot", "map", "errors", "path", "gains", "scenario", "check", "drawn"}
    assert {f"tricycle-{k}/1" for k in expected | {"campaign"}} == set(SCHEMAS)
    for fmt, schema in SCHEMAS.items():
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
        assert schema["properties"]["schema"] == {"const": fmt}
        assert "schema" in schema["required"]
        assert schemas.load_schema(fmt) == json.loads(json.dumps(schema))
    assert VALIDATORS["tricycle-robot/1"].is_valid({"schema": "tricycle-robot/1"})
    assert not VALIDATORS["tricycle-robot/1"].is_valid({"schema": "tricycle-robot/2"})


def test_load_schema_names_the_packaged_ones_for_an_unknown_format():
    with pytest.raises(TricycleInputError, match=r"tricycle-robot-1\.schema\.json"):
        schemas.load_schema("tricycle-nothing/1")


@pytest.mark.parametrize("path", COMMITTED, ids=lambda p: p.name)
def test_every_committed_data_file_validates(path):
    doc = json.loads(path.read_text("utf-8"))
    assert _errors_of(doc) == []


def test_generated_documents_validate(tmp_path):
    robot, lab = default_robot(), default_lab_map()
    table = tune(
        "manoeuvre", "general", None, [-0.8, complex(-0.6, 0.5), complex(-0.6, -0.5)],
        [-0.5, -0.2, 0.2, 0.5], 1.0, "time",
    )  # fmt: skip
    exported = json.loads(json_text(table, provenance(table, robot=robot)))
    log = simulate(
        robot, lab, _commands(tmp_path), (8.0, 4.0, 0.0, 0.0), errors=default_error_model(), n=2
    )
    report = check_table(load_gain_table(REPO / "validation/data/gains_cruise.json"), robot)
    docs = [
        robot.to_file_dict(),
        lab.to_file_dict(),
        default_error_model().to_file_dict(),
        path_to_file_dict(paper_track(reverse=True)),
        table.to_dict(),
        exported,
        log.drawn,
        json.loads(json.dumps(report.to_dict())),
    ]
    for doc in docs:
        assert _errors_of(doc) == [], doc["schema"]
    assert isinstance(exported["_comment"], dict)  # the provenance rides in _comment


def _commands(tmp_path):
    f = tmp_path / "commands.csv"
    f.write_text("t_s,v_mps,gamma_rate_radps\n0,0.2,0.0\n0.5,0.2,0.1\n1.0,0.0,0.0\n")
    return read_inputs_csv(f)


# -- ranges: the schema's are the loader's ---------------------------------------------------
def _robot_range_cases():
    for name, (lo, hi, lo_open, hi_open, _, _) in ROBOT_RANGES.items():
        yield name, lo, not lo_open, math.nextafter(lo, -math.inf)
        yield name, hi, not hi_open, math.nextafter(hi, math.inf)


@pytest.mark.parametrize(("name", "bound", "inclusive", "outside"), list(_robot_range_cases()))
def test_robot_ranges_agree_with_the_loader(tmp_path, name, bound, inclusive, outside):
    # laser_range_m > laser_min_range_m is a cross-field rule: keep it true at every bound
    base = {"schema": "tricycle-robot/1", "laser_min_range_m": 0.0, "laser_range_m": 1000.0}
    for value, want in ((outside, False), (bound, inclusive)):
        doc = {**base, name: value}
        schema_ok = VALIDATORS["tricycle-robot/1"].is_valid(doc)
        assert schema_ok is want, (name, value)
        assert _loader_accepts("tricycle-robot/1", doc, tmp_path) is want, (name, value)


def _errors_range_cases():
    for section, values in default_error_model().to_file_dict().items():
        if not isinstance(values, dict):
            continue
        for key in values:
            if key in ERRORS_RANGES:
                lo, hi = ERRORS_RANGES[key][:2]
                yield (
                    section,
                    key,
                    lo,
                    math.nextafter(lo, -math.inf) if isinstance(lo, float) else lo - 1,
                )
                yield (
                    section,
                    key,
                    hi,
                    math.nextafter(hi, math.inf) if isinstance(hi, float) else hi + 1,
                )


@pytest.mark.parametrize(("section", "key", "bound", "outside"), list(_errors_range_cases()))
def test_errors_ranges_agree_with_the_loader(tmp_path, section, key, bound, outside):
    for value, want in ((outside, False), (bound, True)):
        doc = {"schema": "tricycle-errors/1", section: {key: value}}
        assert VALIDATORS["tricycle-errors/1"].is_valid(doc) is want, (key, value)
        assert _loader_accepts("tricycle-errors/1", doc, tmp_path) is want, (key, value)


# -- the property: what the schema rejects, the loader rejects --------------------------------
def _loader_accepts(fmt, doc, folder):
    f = Path(folder) / "doc.json"
    f.write_text(json.dumps(doc, allow_nan=False))
    try:
        LOADERS[fmt](f)
    except TricycleInputError:
        return False
    return True


def _seeds():
    by_format = {}
    for path in COMMITTED:
        doc = json.loads(path.read_text("utf-8"))
        by_format.setdefault(doc["schema"], []).append(doc)
    by_format["tricycle-path/1"] = [
        path_to_file_dict(paper_track()),
        {
            "schema": "tricycle-path/1",
            "guide_point": "O",
            "start": {"x_m": 1.0, "y_m": 2.0, "heading_rad": 0.5},
            "reverse": True,
            "segments": [
                {"type": "clothoid", "length_m": 1.0, "k0_per_m": 0.0, "k1_per_m": 0.5},
                {"type": "arc", "radius_m": 2.0, "angle_rad": -0.5},
            ],
        },
    ]
    return by_format


SEEDS = _seeds()


def _bounds(node):
    """Every number a schema names (its range ends), for mutations near them."""
    if isinstance(node, dict):
        for key, value in node.items():
            if key in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
                yield value
            yield from _bounds(value)
    elif isinstance(node, list):
        for value in node:
            yield from _bounds(value)


def _near(x):
    return [x, math.nextafter(x, -math.inf), math.nextafter(x, math.inf), -x, 10 * x + 1]


BOUNDS = sorted({v for s in SCHEMAS.values() for b in _bounds(s) for v in _near(float(b))})
_SCALARS = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**20), max_value=10**20)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.sampled_from(BOUNDS)
    | st.sampled_from(
        [
            "",
            "default",
            "none",
            "continue",
            "reference",
            "C",
            "O",
            "cruise",
            "manoeuvre",
            "line",
            "arc",
            "clothoid",
            "11",
            "20",
            "x" * 81,
        ]
    )
)
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=6,
)


def _node_paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _node_paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _node_paths(value, (*prefix, i))


def _get(doc, path):
    for key in path:
        doc = doc[key]
    return doc


@st.composite
def _mutated(draw, fmt):
    doc = copy.deepcopy(draw(st.sampled_from(SEEDS[fmt])))
    for _ in range(draw(st.integers(1, 2))):
        paths = [p for p in _node_paths(doc) if p and p != ("schema",)]
        path = draw(st.sampled_from(paths))
        parent, key = _get(doc, path[:-1]), path[-1]
        op = draw(st.sampled_from(["replace", "replace", "delete", "add", "nudge"]))
        if op == "delete":
            del parent[key]
        elif op == "add" and isinstance(parent[key], dict):
            parent[key][draw(st.sampled_from(["typo", "_comment", "name", "x"]))] = draw(_VALUES)
        elif op == "nudge" and isinstance(parent[key], (int, float)):
            parent[key] = draw(st.sampled_from(_near(float(parent[key])) + BOUNDS))
        else:
            parent[key] = draw(_VALUES)
    return doc


@pytest.fixture(scope="module")
def scratch():
    with tempfile.TemporaryDirectory() as tmp:
        yield Path(tmp)


@pytest.mark.parametrize("fmt", sorted(LOADERS))
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_what_the_schema_rejects_the_loader_rejects(scratch, fmt, data):
    doc = data.draw(_mutated(fmt))
    if not VALIDATORS[fmt].is_valid(doc):
        assert not _loader_accepts(fmt, doc, scratch), (fmt, _errors_of(doc), doc)


def test_the_seed_documents_are_accepted_by_both(scratch):
    for fmt, docs in SEEDS.items():
        for doc in docs:
            assert VALIDATORS[fmt].is_valid(doc)
            if fmt in LOADERS:
                assert _loader_accepts(fmt, doc, scratch), fmt


def test_schema_states_some_cross_field_rules_of_the_gain_table():
    doc = json.loads((REPO / "validation/data/gains_cruise.json").read_text("utf-8"))
    assert doc["law"] == "simple"
    for change in ({"law": "general"}, {"guide_point": "O"}, {"mode": "manoeuvre"}):
        assert not VALIDATORS["tricycle-gains/1"].is_valid({**doc, **change}), change
    bad = copy.deepcopy(doc)
    bad["entries"][0]["c"] = 1.0
    assert not VALIDATORS["tricycle-gains/1"].is_valid(bad)


def test_check_mode_exits_1_and_names_the_command(tmp_path, capsys, monkeypatch):
    for sub in ("validation/data", "docs"):
        (tmp_path / sub).mkdir(parents=True)
    assert schemas.write_schemas(tmp_path)
    assert schemas.check_schemas(tmp_path) == []
    stale = tmp_path / "docs" / "schemas" / "tricycle-robot-1.schema.json"
    stale.write_text("{}\n")
    (tmp_path / "docs" / "schemas" / "tricycle-old-1.schema.json").write_text("{}\n")
    problems = schemas.check_schemas(tmp_path)
    assert [p.split(":")[0] for p in problems] == [
        "docs/schemas/tricycle-robot-1.schema.json",
        "docs/schemas/tricycle-old-1.schema.json",
    ]
    monkeypatch.setattr(schemas, "check_schemas", lambda: problems)
    assert schemas.main(["--check"]) == 1
    assert schemas.REGENERATE in capsys.readouterr().err
    assert schemas.main(["--bogus"]) == 2
