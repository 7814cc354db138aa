"""Hostile command-line input: each case is bad input, exit 2, one line naming the option or
field, nothing written (the reproductions of the reliability issue that are fixed so far)."""

import subprocess
import sys

import pytest

INPUTS_OK = "t_s,v_mps,gamma_rate_radps\n0,0.2,0\n1,0.2,0\n"
INPUTS_LONG = "t_s,v_mps,gamma_rate_radps\n0,0.2,0\n1e300,0.2,0\n"
TUNE = ["tune", "--mode", "cruise", "--zeta", "0.7"]

CASES = {
    "t_s 1e300": (["simulate", "--inputs", "long.csv", "--initial", "7,4,0,0", "--out", "o"],
                  "t_s"),
    "speed range overflow": ([*TUNE, "--wn", "1", "--speeds=-1e308:1e308:1e307"], "--speeds"),
    "speed beyond 10 m/s": ([*TUNE, "--wn", "1", "--speeds", "20"], "speeds"),
    "wn 1e308": ([*TUNE, "--wn", "1e308", "--speeds", "0.5", "-o", "g.json"], "poles"),
    "speed 1e-320": ([*TUNE, "--wn", "1", "--speeds", "1e-320", "-o", "g.json"], "poles"),
    "-o through a file": ([*TUNE, "--wn", "1", "--speeds", "0.5", "-o", "afile/g.json"], "-o"),
    "-o a folder": ([*TUNE, "--wn", "1", "--speeds", "0.5", "-o", "folder.json"], "-o"),
    "simulate --out ''": (["simulate", "--inputs", "ok.csv", "--initial", "7,4,0,0", "--out",
                           ""], "--out"),
    "simulate --out a file": (["simulate", "--inputs", "ok.csv", "--initial", "7,4,0,0",
                               "--out", "afile"], "--out"),
    "simulate --seed -1": (["simulate", "--inputs", "ok.csv", "--initial", "7,4,0,0", "--out",
                            "o", "--seed", "-1"], "--seed"),
    "validate --seed -1": (["validate", "--seed", "-1", "--no-figures"], "--seed"),
    "validate --out a file": (["validate", "--out", "afile", "--no-figures"], "--out"),
    "localize -o a folder": (["localize", "--detections", "d.csv", "--odometry", "o.csv",
                              "--map", "m.json", "--initial", "0,0,0", "-o", "folder.json"],
                             "-o"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_exits_2_in_one_line(tmp_path, name):
    args, field = CASES[name]
    (tmp_path / "ok.csv").write_text(INPUTS_OK)
    (tmp_path / "long.csv").write_text(INPUTS_LONG)
    (tmp_path / "afile").write_text("precious")
    (tmp_path / "folder.json").mkdir()
    before = sorted(p.name for p in tmp_path.rglob("*"))
    proc = subprocess.run(
        [sys.executable, "-m", "tricycle_workbench.validation.cli", *args],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]  # argparse prints its usage first
    assert field in last, proc.stderr
    assert proc.stdout == ""
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing written
    assert (tmp_path / "afile").read_text() == "precious"
