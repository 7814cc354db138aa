"""Tests of :mod:`tricycle_workbench.validation.cli._options`, what the sub-commands share."""

import argparse
import math

import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.validation.cli._options import (
    HelpFormatter,
    add_initial,
    add_seed,
    parse_initial,
    require_suffix,
    writable_output,
)

POSE = ("X", "Y", "PSI")
STATE = ("X", "Y", "PSI", "GAMMA")
LOCALIZE = "X,Y,PSI: three finite numbers [m, m, rad]"
COUNT = "four comma-separated numbers X,Y,PSI,GAMMA"


@pytest.mark.parametrize(
    ("text", "names", "values"),
    [
        ("7,4,0", POSE, (7.0, 4.0, 0.0)),
        ("-1, 2.5 ,1e-3", POSE, (-1.0, 2.5, 0.001)),
        ("7,4,0,0.1", STATE, (7.0, 4.0, 0.0, 0.1)),
    ],
)
def test_parse_initial_accepts_finite_numbers(text, names, values):
    assert parse_initial(text, names) == values
    assert parse_initial(text, names, expected="anything") == values


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1,2,3", f"--initial: got '1,2,3', expected {COUNT}"),
        ("1,2,3,4,5", f"--initial: got '1,2,3,4,5', expected {COUNT}"),
        ("", f"--initial: got '', expected {COUNT}"),
        ("1,x,3,4", "--initial: field 'Y': got 'x', expected a finite number"),
        ("1,2,nan,4", "--initial: field 'PSI': got 'nan', expected a finite number"),
        ("1,2,3,-inf", "--initial: field 'GAMMA': got '-inf', expected a finite number"),
        ("1,2,3,1e999", "--initial: field 'GAMMA': got '1e999', expected a finite number"),
    ],
)
def test_parse_initial_names_the_count_or_the_field(text, message):
    with pytest.raises(TricycleInputError) as exc:
        parse_initial(text, STATE)
    assert str(exc.value) == message


@pytest.mark.parametrize("text", ["1,2", "1,2,3,4", "", "1,x,3", "1,2,nan", "inf,2,3", "1,,3"])
def test_parse_initial_with_expected_says_the_same_for_every_refusal(text):
    with pytest.raises(TricycleInputError) as exc:
        parse_initial(text, POSE, expected=LOCALIZE)
    assert str(exc.value) == f"--initial: got {text!r}, expected {LOCALIZE}"
    assert exc.value.source == "--initial" and exc.value.field is None


def test_add_initial_and_add_seed_build_the_options():
    p = argparse.ArgumentParser(prog="t", formatter_class=HelpFormatter)
    add_initial(p, STATE, "initial pose of O and steering angle", "m, m, rad, rad")
    add_seed(p, "random seed")
    a = p.parse_args(["--initial=-1,2,0,0"])
    assert a.initial == "-1,2,0,0" and a.seed == 0
    assert p.parse_args(["--initial", "1,2,3,4", "--seed", "7"]).seed == 7
    text = " ".join(p.format_help().split())
    assert (
        "--initial X,Y,PSI,GAMMA initial pose of O and steering angle [m, m, rad, rad]; "
        "write --initial=-1,2,0,0 when X is negative"
    ) in text
    assert "--seed SEED random seed (default: 0)" in text
    with pytest.raises(SystemExit):
        p.parse_args([])  # --initial is required


def test_help_formatter_prints_a_default_only_where_the_help_does_not():
    p = argparse.ArgumentParser(prog="t", formatter_class=HelpFormatter)
    p.add_argument("--law", default="general", help="law")
    p.add_argument("--said", default="x", help="said (default: x)")
    p.add_argument("--none", default=None, help="no default")
    text = p.format_help()
    assert "law (default: general)" in text and text.count("(default: x)") == 1
    assert "no default (default" not in text


def test_output_path_checks(tmp_path):
    require_suffix("-o", "g.JSON", {".json": "json"}, "a .json file")
    with pytest.raises(TricycleInputError, match=r"^-o: got 'g\.txt', expected a \.json file$"):
        require_suffix("-o", "g.txt", {".json": "json"}, "a .json file")
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(TricycleInputError, match=r"^--out: got .*, expected a writable folder \("):
        with writable_output("--out", str(blocker)):
            (blocker / "x").mkdir()
    with writable_output("--out", str(tmp_path)):
        value = math.pi  # no error: nothing happens
    assert value == math.pi
