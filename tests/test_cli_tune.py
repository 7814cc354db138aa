"""Tests of ``tricycle tune`` (:mod:`tricycle_workbench.validation.cli.tune`) through the real
command-line entry point, and of its parsers of poles and speeds."""

import json

import numpy as np
import pytest

from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.validation.cli import main
from tricycle_workbench.validation.cli.tune import parse_poles, parse_speeds


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_make_run_command_prints_table(capsys):
    code, out, err = run(
        capsys,
        "tune",
        "--mode",
        "cruise",
        "--law",
        "simple",
        "--zeta",
        "0.8",
        "--wn",
        "1.0",
        "--speeds",
        "0.1:1.5:0.1",
    )
    assert code == 0 and err == ""
    rows = [line.split() for line in out.splitlines() if not line.startswith("#")]
    assert len(rows) == 15  # STOP is inclusive
    v = np.array([float(r[0]) for r in rows])
    np.testing.assert_allclose(v, np.arange(1, 16) / 10)
    # SPEC (23): b = 2 zeta wn, a = wn^2 / v
    np.testing.assert_allclose([float(r[1]) for r in rows], 1.0 / v, rtol=1e-5)
    np.testing.assert_allclose([float(r[2]) for r in rows], 1.6, rtol=1e-5)


@pytest.mark.parametrize("suffix", ["json", "csv", "h"])
def test_tune_writes_each_format(capsys, tmp_path, suffix):
    out = tmp_path / f"g.{suffix}"
    code, text, _ = run(
        capsys,
        "tune",
        "--mode",
        "manoeuvre",
        "--poles=-1,-0.8+0.6j,-0.8-0.6j",
        "--speeds=-0.5:0.5:0.25",
        "--domain",
        "distance",
        "-o",
        str(out),
    )
    assert code == 0 and out.exists() and "wrote 5 entries" in text
    if suffix == "json":
        t = load_gain_table(out)
        np.testing.assert_allclose(t.speeds, [-0.5, -0.25, 0.0, 0.25, 0.5])
        assert t.a[2] == 0 and t.variant == "11" and t.design["unit"] == "1/m"
        # distance domain: closed-loop poles in 1/s are |v| times the requested ones
        np.testing.assert_allclose(t.poles[-1], 0.5 * np.array([-1, -0.8 + 0.6j, -0.8 - 0.6j]))


def test_tune_descriptive_spec_recorded(capsys, tmp_path):
    out = tmp_path / "g.json"
    code, _, _ = run(
        capsys,
        "tune",
        "--mode",
        "cruise",
        "--zeta",
        "0.7",
        "--settling",
        "8",
        "--real-ratio",
        "2",
        "--speeds",
        "0.2,0.4",
        "-o",
        str(out),
    )
    assert code == 0
    d = json.loads(out.read_text())
    assert d["design"]["zeta"] == 0.7 and d["design"]["settling"] == 8
    wn = 4 / (0.7 * 8)
    poles = sorted(complex(p["re"], p["im"]).real for p in d["design"]["poles"])
    np.testing.assert_allclose(poles, [-2 * wn, -0.7 * wn, -0.7 * wn])


def test_tune_robot_file(capsys, tmp_path):
    robot = tmp_path / "r.json"
    robot.write_text('{"schema": "tricycle-robot/1", "wheelbase_m": 1.5}')
    out = tmp_path / "g.json"
    code, _, _ = run(
        capsys,
        "tune",
        "--mode",
        "cruise",
        "--poles=-1,-1+1j,-1-1j",
        "--speeds",
        "0.5",
        "--robot",
        str(robot),
        "-o",
        str(out),
    )
    assert code == 0
    t = load_gain_table(out)
    assert t.wheelbase == 1.5 and t.guide_offset == 1.5
    assert t.b[0] == pytest.approx(1.5 * (2 + 2) / 0.5)  # b = L(2σλ + σ² + ω²)/v


BAD = [
    (["--mode", "cruise", "--poles=-1,-1+1j,-1-1j", "--speeds", "0,0.5"], "time domain"),
    (["--mode", "cruise", "--poles=-1,-1+1j,-1-1j", "--speeds=-0.5:0.5:0.5"], "cruise"),
    (
        ["--mode", "cruise", "--law", "simple", "--poles=-1+1j,-1-1j", "--speeds=-0.5,0.5"],
        "zero-dynamics",
    ),
    (
        ["--mode", "manoeuvre", "--law", "simple", "--poles=-1+1j,-1-1j", "--speeds=0.5"],
        "zero-dynamics",
    ),
    (["--mode", "cruise", "--poles=1,-1+1j,-1-1j", "--speeds", "0.5"], "Re < 0"),
    (["--mode", "cruise", "--poles=-1,0+1j,0-1j", "--speeds", "0.5"], "Re < 0"),
    (["--mode", "cruise", "--poles=-1,-1+1j,-1-2j", "--speeds", "0.5"], "conjugate"),
    (["--mode", "cruise", "--poles=-1,-2", "--speeds", "0.5"], "3 poles"),
    (["--mode", "cruise", "--law", "simple", "--poles=-1,-2,-3", "--speeds", "0.5"], "2 poles"),
    (["--mode", "cruise", "--poles=nan,-1+1j,-1-1j", "--speeds", "0.5"], "finite"),
    (["--mode", "cruise", "--poles=-1,-1+1j,-1-1j", "--speeds", "0.5,inf"], "finite"),
    (["--mode", "cruise", "--poles=-1,-1+1j,-1-1j", "--speeds", "nan"], "finite"),
    (["--mode", "cruise", "--zeta", "nan", "--wn", "1", "--speeds", "0.5"], "--zeta"),
    (["--mode", "cruise", "--zeta", "0.7", "--wn", "-1", "--speeds", "0.5"], "--wn"),
    (["--mode", "cruise", "--zeta", "0.7", "--speeds", "0.5"], "--wn"),
    (["--mode", "cruise", "--poles=-1,x,-1-1j", "--speeds", "0.5"], "complex"),
    (["--mode", "cruise", "--poles=-1,-1+1j,-1-1j", "--zeta", "1", "--speeds", "0.5"], "not both"),
    (["--mode", "cruise", "--speeds", "0.5"], "--poles"),
    (["--mode", "cruise", "--poles=-1,-1+1j,-1-1j", "--speeds", "0.5:0.1:0.1"], "STEP"),
    (["--mode", "cruise", "--poles=-1,-1+1j,-1-1j", "--speeds", "0.5,0.5"], "duplicate"),
    (
        [
            "--mode",
            "cruise",
            "--law",
            "simple",
            "--zeta",
            "0.7",
            "--wn",
            "1",
            "--real-ratio",
            "2",
            "--speeds",
            "0.5",
        ],
        "real",
    ),
    (
        ["--mode", "cruise", "--variant", "11", "--poles=-1,-1+1j,-1-1j", "--speeds", "0.5"],
        "cruise mode",
    ),
    (["--mode", "cruise", "--optimize", "--noise-weight", "5", "--speeds", "0.5"], "--pose-noise"),
    (
        [
            *("--mode", "cruise", "--optimize", "--noise-weight=-1"),
            *("--pose-noise", "0.01,0.01", "--speeds", "0.5"),
        ],
        "--noise-weight",
    ),
    (
        ["--mode", "cruise", "--poles=-1,-1+1j,-1-1j", "--noise-weight", "5", "--speeds", "0.5"],
        "--optimize",
    ),
]


@pytest.mark.parametrize(("argv", "match"), BAD)
@pytest.mark.parametrize("suffix", ["json", "h"])
def test_bad_input_exit_2_nothing_written(capsys, tmp_path, argv, match, suffix):
    out = tmp_path / f"g.{suffix}"
    code, _, err = run(capsys, "tune", *argv, "-o", str(out))
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and match in err, err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_bad_robot_and_output(capsys, tmp_path):
    robot = tmp_path / "r.json"
    robot.write_text('{"schema": "tricycle-robot/1", "wheelbase_m": 0}')
    code, _, err = run(
        capsys,
        "tune",
        "--mode",
        "cruise",
        "--poles=-1,-1+1j,-1-1j",
        "--speeds",
        "0.5",
        "--robot",
        str(robot),
        "-o",
        str(tmp_path / "g.json"),
    )
    assert code == 2 and "wheelbase_m" in err and not (tmp_path / "g.json").exists()
    code, _, err = run(
        capsys,
        "tune",
        "--mode",
        "cruise",
        "--poles=-1,-1+1j,-1-1j",
        "--speeds",
        "0.5",
        "-o",
        str(tmp_path / "g.txt"),
    )
    assert code == 2 and ".json, .csv or .h" in err and not (tmp_path / "g.txt").exists()


def test_parse_speeds_ranges():
    assert parse_speeds("0.1:0.5:0.1") == [0.1, 0.2, 0.3, 0.4, 0.5]
    assert parse_speeds("-0.5:0.5:0.5") == [-0.5, 0.0, 0.5]
    assert parse_speeds("1:0:-0.5") == [1.0, 0.5, 0.0]
    assert parse_speeds("0.1:0.45:0.1") == [0.1, 0.2, 0.3, 0.4]
    assert parse_speeds("0.3, 0.1") == [0.3, 0.1]
    assert parse_poles("-1, -0.8+0.6j,-0.8-0.6j") == [-1, -0.8 + 0.6j, -0.8 - 0.6j]


def test_help_prints_defaults(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["tune", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "(default: general)" in out and "(default: time)" in out


def test_optimize_noise_weight_reported_and_recorded(capsys, tmp_path):
    """--noise-weight with --pose-noise: the report's cost column is J + W std/|E0| of the
    printed prediction, and the table records the weight and the noise."""
    out = tmp_path / "n.json"
    code, text, err = run(
        capsys, "tune", "--optimize", "--mode", "cruise", "--speeds", "0.8",
        "--pose-noise", "0.02,0.01", "--noise-correlation", "0.5", "--noise-weight", "50",
        "-o", str(out),
    )  # fmt: skip
    assert code == 0, text + err
    assert "cost = J + 50 m x std(eps)/|e0|" in text and "cost[m]" in text
    t = load_gain_table(out)
    rec = t.design["optimize"]
    assert rec["noise_weight"] == 50.0 and rec["pose_noise"]["correlation_time_s"] == 0.5
    row = next(line for line in text.splitlines() if line.startswith("        0.8 "))
    cost = float(row.split()[5])
    fields = text.split("# predicted")[1].splitlines()[3].split()
    J, std_mm = float(fields[5]), float(fields[7])
    assert cost == pytest.approx(J + 50.0 * std_mm * 1e-3 / 0.2, rel=5e-3), (row, J, std_mm)


def test_optimize_simple_law_cruise_passes_check(capsys, tmp_path):
    """--optimize --law simple: two gains per entry (c null), the −v/L pole in the report,
    the table passes check; in manoeuvre mode the simple law is refused (exit 2)."""
    out = tmp_path / "s.json"
    code, text, err = run(
        capsys, "tune", "--optimize", "--mode", "cruise", "--law", "simple",
        "--speeds", "0.4,1.2", "--max-overshoot", "0.05", "-o", str(out),
    )  # fmt: skip
    assert code == 0, text + err
    assert "zero dynamics" in text and "PASS" in text.splitlines()[-1]
    t = load_gain_table(out)
    assert t.law == "simple" and t.c is None
    for v, poles in zip(t.speeds, t.poles, strict=True):
        assert np.min(np.abs(poles + v / t.wheelbase)) < 1e-9
    code, _, err = run(
        capsys, "tune", "--optimize", "--mode", "manoeuvre", "--law", "simple",
        "--speeds=-0.4", "-o", str(tmp_path / "m.json"),
    )  # fmt: skip
    assert code == 2 and "manoeuvre" in err
