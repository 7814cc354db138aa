"""tricycle_workbench.core.fileio: the bounded strict readers, through the loaders and the CLI.

Every hostile input must give a TricycleInputError (exit 2 at the command line) whose one-line
message names the file and the field, never a Python traceback.
"""

import json
import os
import subprocess
import sys

import pytest

from tricycle_workbench.core import fileio
from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.core.fileio import (
    MAX_CSV_FIELD,
    MAX_INT_DIGITS,
    MAX_JSON_DEPTH,
    load_json,
    read_csv_table,
    require_number,
)
from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.plant.robot import load_robot


def _tricycle(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "tricycle_workbench.validation.cli", *map(str, args)],
        cwd=cwd, capture_output=True, text=True,
    )


def test_long_integer_is_reported_with_its_field(tmp_path):
    f = tmp_path / "robot.json"
    f.write_text('{"schema": "tricycle-robot/1", "wheelbase": ' + "9" * 5000 + "}")
    with pytest.raises(TricycleInputError) as err:
        load_robot(f)
    msg = str(err.value)
    assert str(f) in msg and "wheelbase" in msg and "5000 digits" in msg
    assert "9" * 100 not in msg


def test_integer_over_float_range_is_a_bad_value_not_an_overflow(tmp_path):
    # 400 digits: within MAX_INT_DIGITS? no -> long-int path; 310 digits -> require_number path
    assert MAX_INT_DIGITS < 400
    with pytest.raises(TricycleInputError, match="wheelbase"):
        require_number(10**309, "robot.json", "wheelbase", lo=0)
    f = tmp_path / "robot.json"
    f.write_text('{"schema": "tricycle-robot/1", "wheelbase": 1' + "0" * 309 + "}")
    with pytest.raises(TricycleInputError, match="wheelbase"):
        load_robot(f)


@pytest.mark.parametrize("depth", [MAX_JSON_DEPTH + 1, 2000, 100_000])
def test_deep_nesting(tmp_path, depth):
    f = tmp_path / "deep.json"
    f.write_text('{"schema": "tricycle-gains/1", "entries": ' + "[" * depth + "]" * depth + "}")
    with pytest.raises(TricycleInputError, match="nest"):
        load_gain_table(f)


def test_nesting_within_the_limit_is_parsed():
    depth = MAX_JSON_DEPTH - 1
    obj = load_json("x.json", text='{"a": ' + "[" * depth + "]" * depth + "}")
    inner, levels = obj["a"], 1
    while inner:
        inner, levels = inner[0], levels + 1
    assert levels == depth


def test_csv_long_field(tmp_path):
    for size in (MAX_CSV_FIELD + 1, 200_000):
        f = tmp_path / "odometry.csv"
        f.write_text("t_s,v_mps,gamma_rad\n0,0," + "1" * size + "\n")
        with pytest.raises(TricycleInputError) as err:
            read_csv_table(f, ["t_s", "v_mps", "gamma_rad"])
        assert str(f) in str(err.value) and "line 2" in str(err.value)


def test_special_files_are_refused(tmp_path):
    with pytest.raises(TricycleInputError, match="not a regular file"):
        load_json(tmp_path)
    with pytest.raises(TricycleInputError, match="not a regular file"):
        load_json("/dev/zero")


def test_size_limit(tmp_path, monkeypatch):
    monkeypatch.setattr(fileio, "MAX_FILE_BYTES", 100)
    f = tmp_path / "big.json"
    f.write_text(json.dumps({"schema": "x", "pad": "a" * 200}))
    with pytest.raises(TricycleInputError, match="larger than 100 bytes"):
        load_json(f)


@pytest.mark.parametrize(
    ("name", "text", "field"),
    [
        ("gains.json", '{"schema": "tricycle-gains/1", "wheelbase_m": ' + "7" * 400 + "}",
         "wheelbase_m"),
        ("gains.json", '{"schema": "tricycle-gains/1", "x": ' + "[" * 3000 + "]" * 3000 + "}",
         "nest"),
    ],
)
def test_check_command_exits_2_in_one_line(tmp_path, name, text, field):
    (tmp_path / name).write_text(text)
    proc = _tricycle("check", name, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0] and field in lines[0], proc.stderr


def test_toml_long_integer(tmp_path):
    (tmp_path / "pyproject.toml").write_text("[tool.tricycle.check]\ndelay = " + "9" * 400)
    table = tmp_path / "g.json"
    proc = _tricycle("check", table, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "delay" in lines[0] and "digits" in lines[0], proc.stderr


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_atomic_write_follows_the_umask(tmp_path, mask):
    old = os.umask(mask)
    try:
        fileio.atomic_write_text(tmp_path / "out.json", "{}")
        plain = tmp_path / "plain.txt"
        plain.write_text("x")  # what open() gives any new file under this umask
    finally:
        os.umask(old)
    assert (tmp_path / "out.json").stat().st_mode & 0o777 == plain.stat().st_mode & 0o777
    assert list(tmp_path.glob(".*.tmp")) == []
