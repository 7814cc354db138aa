"""Hostile command-line input: each case is bad input, exit 2, one line naming the option or
field, nothing written (the reproductions of the reliability issue that are fixed so far)."""

import copy
import json
import subprocess
import sys
import time
from pathlib import Path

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


# -- reproductions 9-14 of the reliability issue: hostile files, each exit 2 naming the field --
_ROOT = Path(__file__).resolve().parents[1]
_MANOEUVRE = json.loads((_ROOT / "validation/data/gains_manoeuvre.json").read_text())
_SCENARIO = json.loads((_ROOT / "validation/data/scenarios/paper-track.json").read_text())


def _robot(**kw):
    return json.dumps({"schema": "tricycle-robot/1", **kw})


def _table(i, **kw):
    d = copy.deepcopy(_MANOEUVRE)
    d["entries"][i].update(kw)
    return json.dumps(d)


def _scenario(segment):
    d = copy.deepcopy(_SCENARIO)
    d["legs"][0]["path"]["segments"] = [segment]
    return json.dumps(d)


def _poles_swapped():
    d = copy.deepcopy(_MANOEUVRE)
    d["entries"][2]["poles"] = d["entries"][3]["poles"]
    return json.dumps(d)


SIM = ["simulate", "--inputs", "ok.csv", "--initial", "7,4,0,0", "--out", "o"]
VAL = ["validate", "--no-figures", "--no-progress", "--peers", "none"]
FILE_CASES = {
    # 9: check on b = -1e308 (a LinAlgError before), a control period of 1e300 or 1e-7
    "check b -1e308": ({"g.json": _table(0, b=-1e308)}, ["check", "g.json"], "entries[0].b"),
    "check period 1e300": ({"r.json": _robot(control_period_s=1e300)},
                           ["check", str(_ROOT / "validation/data/gains_cruise.json"),
                            "--robot", "r.json"], "control_period_s"),
    "check period 1e-7": ({"r.json": _robot(control_period_s=1e-7)},
                          ["check", str(_ROOT / "validation/data/gains_cruise.json"),
                           "--robot", "r.json"], "control_period_s"),
    "check inconsistent poles": ({"g.json": _poles_swapped()}, ["check", "g.json"],
                                 "entries[2].poles"),
    # 10: encoder_counts 1e300 (an OverflowError before)
    "encoder_counts 1e300": ({"r.json": _robot(encoder_counts=1e300)},
                             [*SIM, "--robot", "r.json"], "encoder_counts"),
    "wheelbase 5e-324": ({"r.json": _robot(wheelbase_m=5e-324)}, [*SIM, "--robot", "r.json"],
                         "wheelbase_m"),
    "laser_rate_hz 1e308": ({"r.json": _robot(laser_rate_hz=1e308)},
                            [*SIM, "--robot", "r.json"], "laser_rate_hz"),
    # 11: a segment with "type": {} (a TypeError before)
    "segment type {}": ({"s.json": _scenario({"type": {}, "length_m": 1.0})},
                        [*VAL, "--scenario", "s.json"], "segments[0].type"),
    # 12: no size limit: a clothoid of 1e6 m, a radius or length of 1e308, --runs 10**9,
    # spurious_rate_hz 1e9, jitter 1e308
    "clothoid 1e6 m": ({"s.json": _scenario({"type": "clothoid", "length_m": 1e6,
                                             "k0_per_m": 0.0, "k1_per_m": 0.5})},
                       [*VAL, "--scenario", "s.json"], "segments[0].length_m"),
    "radius 1e308": ({"s.json": _scenario({"type": "arc", "radius_m": 1e308,
                                           "angle_deg": 90.0})},
                     [*VAL, "--scenario", "s.json"], "segments[0].radius_m"),
    "line 1e308": ({"s.json": _scenario({"type": "line", "length_m": 1e308})},
                   [*VAL, "--scenario", "s.json"], "segments[0].length_m"),
    "runs 10**9": ({}, [*VAL, "--runs", str(10**9)], "--runs"),
    "spurious 1e9": ({"e.json": json.dumps({"schema": "tricycle-errors/1",
                                            "laser": {"spurious_rate_hz": 1e9}})},
                     [*VAL, "--errors", "e.json"], "laser.spurious_rate_hz"),
    "jitter 1e308": ({"e.json": json.dumps({"schema": "tricycle-errors/1",
                                            "laser": {"bearing_jitter_rad": 1e308}})},
                     [*SIM, "--errors", "e.json"], "laser.bearing_jitter_rad"),
    "hall width -1": ({"m.json": json.dumps({"schema": "tricycle-map/1",
                                             "hall": {"width_m": -1, "depth_m": 5},
                                             "reflectors": [{"id": "A", "x": 0, "y": 0},
                                                            {"id": "B", "x": 5, "y": 0},
                                                            {"id": "C", "x": 0, "y": 5}]})},
                      [*SIM, "--map", "m.json"], "hall.width_m"),
    # 14: a damaged campaign.json on --resume (a JSONDecodeError before)
    "damaged campaign.json": ({"o/campaign.json": '{"schema": "tricycle-campaign/1", "ru'},
                              [*VAL, "--runs", "2", "--out", "o", "--resume"], "campaign.json"),
    # --budget-runs -1 was reported as field 'n' of simulate after the main run
    "budget-runs -1": ({}, [*VAL, "--budget", "--budget-runs", "-1"], "--budget-runs"),
}


@pytest.mark.parametrize("name", sorted(FILE_CASES))
def test_hostile_file_exits_2_naming_the_field(tmp_path, name):
    files, args, field = FILE_CASES[name]
    (tmp_path / "ok.csv").write_text(INPUTS_OK)
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    proc = subprocess.run(
        [sys.executable, "-m", "tricycle_workbench.validation.cli", *args],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], proc.stderr
    assert proc.stdout == ""
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before


def test_unreachable_scheduler_exits_2_within_20_s(tmp_path):
    # 13: --scheduler tcp://127.0.0.1:1 raised OSError after 30 s
    pytest.importorskip("dask.distributed")
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "tricycle_workbench.validation.cli", *VAL, "--runs", "2",
         "--scheduler", "tcp://127.0.0.1:1"],
        cwd=tmp_path, capture_output=True, text=True, timeout=60,
    )
    assert time.monotonic() - t0 < 20
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--scheduler" in lines[0], proc.stderr


def test_simulate_errors_none_is_accepted_like_validate(tmp_path):
    (tmp_path / "ok.csv").write_text(INPUTS_OK)
    proc = subprocess.run(
        [sys.executable, "-m", "tricycle_workbench.validation.cli", *SIM, "--errors", "none"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "o" / "truth.csv").is_file()
    assert not (tmp_path / "o" / "errors_drawn.json").exists()  # the same as no --errors


def test_a_batch_too_large_for_memory_is_refused_before_any_run(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "tricycle_workbench.validation.cli", *VAL, "--scenario",
         "lab-tour", "--runs", "10000", "--batch-size", "10000"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--batch-size" in lines[0] and "run-steps" in lines[0], lines
