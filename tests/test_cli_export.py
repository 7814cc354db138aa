"""Tests of ``tricycle export``: every format carries the provenance and the law, the CSV and
JSON round trips, malformed tables exit 2, and the README's "on the truck" example compiles."""

import hashlib
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tricycle_workbench.design.export_read import read_csv_export
from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.validation.cli import main

TABLES = ["gains_cruise.json", "gains_cruise_general.json", "gains_manoeuvre.json"]
DATA = Path("validation/data")
PROV = ("source_sha256", "schema", "mode", "law", "variant", "guide_point", "guide_offset_m",
        "wheelbase_m", "pole_domain", "robot", "tool")  # fmt: skip
needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler (cc)")


def _export(tmp_path, table, name):
    out = tmp_path / name
    assert main(["export", str(DATA / table), "-o", str(out)]) == 0
    return out


def _comment_fields(text):
    head = text.split("*/", 1)[0] if text.startswith("/*") else text
    return dict(re.findall(r"^(?: \*|#) (\w+): (.*)$", head, flags=re.M))


@pytest.mark.parametrize("table", TABLES)
def test_every_format_carries_provenance_and_law(tmp_path, table):
    sha = hashlib.sha256((DATA / table).read_bytes()).hexdigest()
    for name in ("g.h", "law.c", "law.h", "g.csv"):
        if name != "law.h":
            _export(tmp_path, table, name)
        text = (tmp_path / name).read_text()
        fields = _comment_fields(text)
        for key in PROV:
            assert key in fields, (name, key)
        assert json.loads(fields["source_sha256"]) == sha
        assert "equation" in fields and "u = " in text
        assert "1.6000000000000001" not in text
    _export(tmp_path, table, "g.json")
    d = json.loads((tmp_path / "g.json").read_text())
    prov = d["_comment"]["provenance"]
    assert all(k in prov for k in PROV) and prov["source_sha256"] == sha
    assert d["_comment"]["law"][0].startswith(f"({d['variant']})")
    assert prov["robot"]["steer_rate_max_radps"] > 0


@pytest.mark.parametrize("table", TABLES)
def test_csv_and_json_round_trips(tmp_path, table):
    t = load_gain_table(DATA / table)
    u = load_gain_table(_export(tmp_path, table, "g.json"))
    assert u.to_dict() == t.to_dict()
    meta, v = read_csv_export(_export(tmp_path, table, "g.csv").read_text())
    assert v.to_dict() == t.to_dict()
    assert meta["mode"] == t.mode and meta["wheelbase_m"] == t.wheelbase
    np.testing.assert_array_equal(v.a, t.a)


@pytest.mark.parametrize(
    "edit",
    [
        lambda d: d.update(schema="tricycle-gains/9"),
        lambda d: d.update(variant="11"),
        lambda d: d["entries"][0].update(a=-1.0),
        lambda d: d.update(unknown=1),
        lambda d: d.update(entries=[]),
        lambda d: d.update(wheelbase_m=1.3, guide_offset_m=1.3 if d["guide_point"] == "C" else 0),
    ],
)
def test_malformed_tables_exit_2_and_write_nothing(tmp_path, capsys, edit):
    d = json.loads((DATA / "gains_cruise.json").read_text())
    edit(d)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    assert main(["export", str(bad), "-o", str(tmp_path / "law.c")]) == 2
    assert "tricycle export: error:" in capsys.readouterr().err
    assert not (tmp_path / "law.c").exists() and not (tmp_path / "law.h").exists()


def test_bad_suffix_and_missing_file_exit_2(tmp_path):
    assert main(["export", str(DATA / TABLES[0]), "-o", str(tmp_path / "g.txt")]) == 2
    assert main(["export", str(tmp_path / "none.json"), "-o", str(tmp_path / "g.c")]) == 2


def _readme_example():
    text = Path("README.md").read_text()
    m = re.search(r"<!-- on-the-truck-example -->\s*```c\n(.*?)```", text, flags=re.S)
    assert m, "README has no on-the-truck C example"
    return m.group(1)


@needs_cc
def test_readme_on_the_truck_example_compiles_and_runs(tmp_path):
    code = _readme_example()
    assert len(code.strip().splitlines()) <= 25
    _export(tmp_path, "gains_cruise.json", "cruise_law.c")
    (tmp_path / "main.c").write_text(code)
    flags = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2"]
    subprocess.run(["cc", *flags, "-o", "truck", "main.c", "cruise_law.c", "-lm"],
                   cwd=tmp_path, check=True, capture_output=True, text=True)  # fmt: skip
    out = subprocess.run([str(tmp_path / "truck")], check=True, capture_output=True, text=True)
    assert "status 0" in out.stdout


def test_gate_passes_and_is_recorded_or_fails_with_exit_1(tmp_path, capsys):
    from tricycle_workbench.design.export import write_gain_table
    from tricycle_workbench.design.gains import tune

    out = tmp_path / "law.c"
    assert main(["export", str(DATA / TABLES[2]), "--gate", "-o", str(out)]) == 0
    assert '* gate: "passed' in out.read_text()
    poor = tune("cruise", None, None, [-1, -0.2 + 1j, -0.2 - 1j], [0.5, 1.0], 1.0)  # ζ ≈ 0.2
    write_gain_table(poor, tmp_path / "poor.json")
    capsys.readouterr()
    code = main(["export", str(tmp_path / "poor.json"), "--gate", "-o", str(tmp_path / "p.c")])
    assert code == 1 and "fails the stability gate" in capsys.readouterr().out
    assert not (tmp_path / "p.c").exists()
