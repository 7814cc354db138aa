"""Property-based fuzzing of every loader and of the commands that read them (hypothesis).

Each case mutates a valid file (a value replaced by a hostile one: wrong type, huge, tiny,
negative or non-finite number, 400-digit integer, NaN/Infinity literal, deep nesting, long
string; a field deleted; an unknown field added; for CSV files a cell, a column, the header
or the row order damaged) and loads it. The property: the loader either accepts the file or
raises a :class:`TricycleInputError` whose message names the file, never anything else. A
subset is run through the command line in-process (``tricycle ... FILE``): a refused file is
exit 2, one line on stderr naming the file, nothing on stdout, nothing written; an accepted
gain table or robot reaches ``check`` with exit 0, 1 or 2, never 3.

Deterministic and bounded: ``derandomize=True`` (a fixed seed), no example database, a fixed
number of examples per test (:data:`EXAMPLES`; ``CASES`` counts them), well under 60 s on
two cores. ``test_zz_case_count`` prints the total.
"""

import contextlib
import copy
import io
import json
import os
import tempfile
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.plant.error_model import load_error_model
from tricycle_workbench.plant.maps import load_map
from tricycle_workbench.plant.paths import load_path, paper_track, path_to_file_dict
from tricycle_workbench.plant.robot import default_robot, load_robot
from tricycle_workbench.plant.simulate import read_inputs_csv
from tricycle_workbench.validation.cli import main
from tricycle_workbench.validation.localizer.logs import read_detections, read_odometry
from tricycle_workbench.validation.scenarios import build_paths, load_scenario

ROOT = Path(__file__).resolve().parents[1]
#: Examples per loader test (JSON loaders, CSV readers) and per command-line test.
EXAMPLES = {"json": 400, "csv": 300, "cli": 100}
#: Cases run, per test (printed by test_zz_case_count); ``ACCEPTED``: how many of them the
#: loader accepted (a mutation can leave a file valid).
CASES, ACCEPTED = Counter(), Counter()


@pytest.fixture(autouse=True)
def _report_cases(record_property):
    """Attach this test's case counts to its report (summed by conftest for ``make test``)."""
    before, accepted = sum(CASES.values()), sum(ACCEPTED.values())
    yield
    record_property("fuzz_cases", sum(CASES.values()) - before)
    record_property("fuzz_accepted", sum(ACCEPTED.values()) - accepted)


def _settings(n):
    return settings(
        derandomize=True,
        database=None,
        deadline=None,
        max_examples=n,
        suppress_health_check=list(HealthCheck),
    )


def _doc(rel):
    return json.loads((ROOT / rel).read_text("utf-8"))


BASES = {
    "robot": (_doc("plant/data/robot_default.json"), load_robot),
    "map": (_doc("plant/data/lab_map.json"), load_map),
    "errors": (_doc("plant/data/errors_default.json"), load_error_model),
    "gains": (_doc("validation/data/gains_manoeuvre.json"), load_gain_table),
    "gains-simple": (_doc("validation/data/gains_cruise.json"), load_gain_table),
    "path": (path_to_file_dict(paper_track()), load_path),
    "scenario": (_doc("validation/data/scenarios/lab-tour.json"), load_scenario),
    "scenario-paper": (_doc("validation/data/scenarios/paper-track.json"), load_scenario),
}

_RAW = "__raw_token__"
_HOSTILE = st.one_of(
    st.sampled_from([
        None, True, False, "", "x" * 5000, [], {}, [1, 2], {"a": 1}, 0, -1, 1, 2**63, 10**40,
        1e308, -1e308, 5e-324, -5e-324, 1e-320, 1e12, -1e12, 0.5, -0.5, 1e6, 720.0, "default",
        "none", "C", "line", {"type": {}}, [[0, 1]], "\x00", "é" * 100,
    ]),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=12),
)
HOSTILE = _HOSTILE.map(copy.deepcopy)  # the sampled lists and objects are shared otherwise
RAW_TOKENS = st.sampled_from([
    "NaN", "Infinity", "-Infinity", "1e999", "-1e999", "9" * 400, "-" + "9" * 5000, "1" * 310,
    "[" * 100 + "]" * 100, "{\"a\":" * 70 + "1" + "}" * 70, "[" * 3000 + "]" * 3000,
])


def _paths(obj, prefix=()):
    out = [prefix]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _paths(v, (*prefix, i))
    return out


def _parent(doc, path):
    node = doc
    for k in path[:-1]:
        node = node[k]
    return node


@st.composite
def mutated_json(draw, base):
    """Text of ``base`` with one to three hostile mutations."""
    doc = copy.deepcopy(base)
    raw = None
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        path = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(["replace", "replace", "raw", "delete", "add"]))
        if not path:
            op = "add"
        if op == "add":
            node = doc
            for k in path:
                node = node[k]
            if isinstance(node, dict):
                node[draw(st.sampled_from(["typo", "_comment", "schema", "x" * 300]))] = draw(
                    HOSTILE
                )
            elif isinstance(node, list):
                node.append(draw(HOSTILE))
            continue
        parent = _parent(doc, path)
        if op == "delete":
            del parent[path[-1]]
        elif op == "raw" and raw is None:
            raw = draw(RAW_TOKENS)
            parent[path[-1]] = _RAW
        else:
            parent[path[-1]] = draw(HOSTILE)
    text = json.dumps(doc)
    if raw is not None:
        text = text.replace(json.dumps(_RAW), raw, 1)
    if draw(st.integers(0, 19)) == 0:  # sometimes a truncated or garbled file
        text = text[: draw(st.integers(0, len(text)))] + draw(st.sampled_from(["", "\x00", "}"]))
    return text


@contextlib.contextmanager
def _workdir():
    with tempfile.TemporaryDirectory(prefix="tricycle-fuzz-") as d:
        old = os.getcwd()
        os.chdir(d)
        try:
            yield Path(d)
        finally:
            os.chdir(old)


def _load(loader, path):
    """Run the loader; ``None`` if it accepted the file, else the (checked) error."""
    try:
        out = loader(str(path))
    except TricycleInputError as exc:
        assert path.name in str(exc), f"message does not name {path.name}: {exc}"
        assert "\n" not in str(exc), str(exc)
        return exc
    if loader is load_scenario:  # what validate does next with an accepted scenario
        try:
            build_paths(out, default_robot())
        except TricycleInputError as exc:
            return exc
    return None


@pytest.mark.parametrize("kind", sorted(BASES))
def test_json_loader_refuses_hostile_files_naming_them(kind):
    base, loader = BASES[kind]

    @_settings(EXAMPLES["json"])
    @given(text=mutated_json(base))
    def run(text):
        CASES[f"json:{kind}"] += 1
        with _workdir() as d:
            f = d / f"fuzz-{kind}.json"
            f.write_text(text, "utf-8", errors="surrogatepass")
            if _load(loader, f) is None:
                ACCEPTED[f"json:{kind}"] += 1

    run()


# -- CSV logs --------------------------------------------------------------------------------
CSV_BASES = {
    "odometry": ("t_s,v_mps,gamma_rad", [(0.02 * k, 0.3, 0.01) for k in range(8)],
                 read_odometry),
    "detections": ("t_s,bearing_rad,reflector_id",
                   [(0.01 * k, 0.7 * k % 6.28, f"R{k % 8 + 1}") for k in range(8)],
                   read_detections),
    "inputs": ("t_s,v_mps,gamma_rate_radps", [(0.5 * k, 0.2, 0.0) for k in range(6)],
               read_inputs_csv),
}  # fmt: skip
CELL = st.sampled_from([
    "", "nan", "NaN", "inf", "-inf", "1e400", "-1e400", "9" * 400, "x", "1,2", '"', "\x00",
    "x" * 5000, "y" * 200_000, "0x10", "1_000", " 1 ", "1e300", "-1e300", "5e-324", "true",
    "\ufeff1",
])


@st.composite
def mutated_csv(draw, kind):
    header, rows, _ = CSV_BASES[kind]
    head = header.split(",")
    body = [[repr(v) if not isinstance(v, str) else v for v in r] for r in rows]
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["cell", "cell", "cell", "drop-col", "add-col", "dup-col",
                                   "swap", "blank", "short", "empty"]))  # fmt: skip
        if op == "cell" and body:
            r = draw(st.integers(0, len(body) - 1))
            c = draw(st.integers(0, len(body[r]) - 1)) if body[r] else 0
            if body[r]:
                body[r][c] = draw(CELL)
        elif op == "drop-col" and len(head) > 1:
            c = draw(st.integers(0, len(head) - 1))
            head = head[:c] + head[c + 1 :]
            body = [row[:c] + row[c + 1 :] for row in body]
        elif op == "add-col":
            head = [*head, draw(st.sampled_from(["extra", "t_s", ""]))]
            body = [[*row, "1"] for row in body]
        elif op == "dup-col":
            head = [*head, head[0]]
            body = [[*row, row[0] if row else "1"] for row in body]
        elif op == "swap" and len(body) > 2:
            body[0], body[-1] = body[-1], body[0]
        elif op == "blank" and len(body) > 2:
            body.insert(1, [])
        elif op == "short" and body:
            body[-1] = body[-1][:-1]
        elif op == "empty":
            body = body[: draw(st.integers(0, 1))]
    lines = [",".join(head)] + [",".join(row) for row in body]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("kind", sorted(CSV_BASES))
def test_csv_reader_refuses_hostile_logs_naming_them(kind):
    reader = CSV_BASES[kind][2]

    @_settings(EXAMPLES["csv"])
    @given(text=mutated_csv(kind))
    def run(text):
        CASES[f"csv:{kind}"] += 1
        with _workdir() as d:
            f = d / f"fuzz-{kind}.csv"
            f.write_text(text, "utf-8")
            if _load(reader, f) is None:
                ACCEPTED[f"csv:{kind}"] += 1

    run()


# -- the commands that read them -------------------------------------------------------------
def _cli(args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


_OK_INPUTS = "t_s,v_mps,gamma_rate_radps\n0,0.2,0\n0.5,0.2,0\n"
_OK_ODO = "t_s,v_mps,gamma_rad\n0,0.3,0\n0.02,0.3,0\n"
_OK_DET = "t_s,bearing_rad\n0.01,1.0\n"
_GAINS = str(ROOT / "validation/data/gains_cruise.json")
COMMANDS = {
    # kind -> (file name, command line with {f} for the hostile file)
    "robot": ("r.json", ["check", _GAINS, "--robot", "{f}"]),
    "gains": ("g.json", ["check", "{f}"]),
    "map": ("m.json", ["simulate", "--inputs", "in.csv", "--initial", "7,4,0,0", "--map",
                       "{f}", "--out", "o"]),
    "errors": ("e.json", ["simulate", "--inputs", "in.csv", "--initial", "7,4,0,0",
                          "--errors", "{f}", "--out", "o"]),
    "scenario": ("s.json", ["validate", "--scenario", "{f}", "--no-figures", "--out", "o"]),
    "odometry": ("odo.csv", ["localize", "--detections", "det.csv", "--odometry", "{f}",
                             "--map", str(ROOT / "plant/data/lab_map.json"), "--initial",
                             "7,4,0", "-o", "poses.csv"]),
    "detections": ("det2.csv", ["localize", "--detections", "{f}", "--odometry", "odo.csv",
                                "--map", str(ROOT / "plant/data/lab_map.json"), "--initial",
                                "7,4,0", "-o", "poses.csv"]),
    "inputs": ("in2.csv", ["simulate", "--inputs", "{f}", "--initial", "7,4,0,0", "--out",
                           "o"]),
}  # fmt: skip
_LOADER = {"robot": load_robot, "gains": load_gain_table, "map": load_map,
           "errors": load_error_model, "scenario": load_scenario, "odometry": read_odometry,
           "inputs": read_inputs_csv, "detections": read_detections}  # fmt: skip


def _hostile(kind):
    if kind in CSV_BASES:
        return mutated_csv(kind)
    return mutated_json(BASES[kind][0])


@pytest.mark.parametrize("kind", sorted(COMMANDS))
def test_command_on_a_hostile_file_is_exit_2_one_line_nothing_written(kind):
    name, template = COMMANDS[kind]

    @_settings(EXAMPLES["cli"])
    @given(text=_hostile(kind))
    def run(text):
        CASES[f"cli:{kind}"] += 1
        with _workdir() as d:
            for fname, content in (("in.csv", _OK_INPUTS), ("odo.csv", _OK_ODO),
                                   ("det.csv", _OK_DET)):  # fmt: skip
                (d / fname).write_text(content)
            f = d / name
            f.write_text(text, "utf-8", errors="surrogatepass")
            refused = _load(_LOADER[kind], f)
            if refused is None:
                ACCEPTED[f"cli:{kind}"] += 1
            if refused is None and kind not in ("robot", "gains"):
                return  # an accepted file would start a whole simulation: not fuzzed here
            before = sorted(p.name for p in d.rglob("*"))
            code, out, err = _cli([a.replace("{f}", str(f)) for a in template])
            if refused is None:  # check on an accepted table or robot: a verdict, never a crash
                assert code in (0, 1, 2), err
                return
            assert code == 2, err
            lines = err.strip().splitlines()
            assert len(lines) == 1 and name in lines[0], err
            assert out == ""
            assert sorted(p.name for p in d.rglob("*")) == before

    run()


def test_zz_case_count():
    total = sum(CASES.values())
    parts = ", ".join(f"{k} {v} ({ACCEPTED[k]} accepted)" for k, v in sorted(CASES.items()))
    print(f"\nfuzz cases: {total}, {sum(ACCEPTED.values())} accepted as valid: {parts}")
    if len(CASES) == 19:  # the whole file ran
        assert total == 8 * EXAMPLES["json"] + 3 * EXAMPLES["csv"] + 8 * EXAMPLES["cli"]
