"""Tests of ``tricycle derive`` (:mod:`tricycle_workbench.validation.cli.derive`) through the
real command-line entry point."""

import json

import pytest

from tricycle_workbench.validation.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_derive_text_shows_the_facts(capsys):
    code, out, _ = run(capsys, "derive", "--law", "general", "--guide", "C")
    assert code == 0
    assert "Variant (12)" in out and "Variant (13)" in out
    assert "share the same characteristic polynomial" in out
    assert "s**3 + c*s**2 + (b*v/L)*s + (a*v**2/L)" in out
    assert "Routh-Hurwitz, v > 0: c > 0, b > 0, a > 0, b*c > a*v" in out
    code, out, _ = run(capsys, "derive", "--law", "simple", "--guide", "C", "--variant", "20")
    assert "(L*s + v)*(a*v + b*s + s**2)/L" in out
    assert "factor by factor, v < 0: never" in out


def test_derive_json_and_latex(capsys):
    code, out, _ = run(capsys, "derive", "--law", "general", "--guide", "O", "--format", "json")
    assert code == 0
    d = json.loads(out)
    assert [v["variant"] for v in d["variants"]] == ["11"]
    assert d["variants"][0]["A"] == [["0", "v", "0"], ["0", "0", "v/L"], ["-a", "-b", "-c"]]
    code, out, _ = run(capsys, "derive", "--law", "simple", "--guide", "O", "--format", "latex")
    assert code == 0 and "\\frac" in out
    code, _, err = run(capsys, "derive", "--law", "simple", "--guide", "O", "--variant", "11")
    assert code == 2 and "--variant" in err


def test_help_prints_defaults(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["derive", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "(default: general)" in out and "(default: time)" not in out


def test_guide_offset_must_be_finite(capsys):
    code, out, err = run(capsys, "derive", "--guide-offset", "inf")
    assert code == 2 and out == ""
    assert (
        err == "tricycle derive: error: --guide-offset: got inf, expected a finite distance [m]\n"
    )
