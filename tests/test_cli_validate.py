"""Tests of ``tricycle validate`` (:mod:`tricycle_workbench.validation.cli.validate`): --list, the
JSON contract, text table, exit codes, figures."""

import json
import math

import numpy as np
import pytest

from tricycle_workbench.design.export import write_gain_table
from tricycle_workbench.design.gains import tune
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation.cli import main

REQUIRED = (
    "max_lateral_error_after_transient_m",
    "rms_lateral_error_after_transient_m",
    "max_wheel_orientation_error_after_transient_deg",
    "settling_distance_m",
    "localizer_mean_abs_lateral_error_m",
    "localizer_std_lateral_error_m",
    "localizer_max_lateral_error_m",
    "paper_localizer_mean_abs_lateral_error_m",
    "paper_localizer_std_abs_lateral_error_m",
    "paper_localizer_max_abs_lateral_error_m",
    "stable",
)
SPEEDS = np.round(np.arange(0.1, 1.51, 0.1), 10)

SHORT = {
    "schema": "tricycle-scenario/1",
    "name": "short-arc",
    "initial": {"lateral_offset_m": 0.05, "steer": 0.0},
    "randomise": {"lateral_offset_sigma_m": 0.01},
    "legs": [
        {
            "name": "l",
            "mode": "cruise",
            "path": {
                "start_m": [7.0, 4.0],
                "heading_deg": 0.0,
                "segments": [
                    {"type": "line", "length_m": 1.0},
                    {"type": "arc", "radius_m": 3.0, "angle_deg": 20.0},
                ],
            },
            "speed": {"speed_mps": 0.5},
        }
    ],
}


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    p = tmp_path_factory.mktemp("sc") / "short.json"
    p.write_text(json.dumps(SHORT))
    return str(p)


def _json(capsys, argv):
    code = main(argv)
    out = capsys.readouterr().out
    return code, json.loads(out)


def _finite_tree(obj):
    if isinstance(obj, dict):
        return all(_finite_tree(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite_tree(v) for v in obj)
    if isinstance(obj, float):
        return math.isfinite(obj)
    return True


def test_list_names_the_embedded_scenarios(capsys):
    assert main(["validate", "--list"]) == 0
    out = capsys.readouterr().out
    for name in ("paper-track", "reverse-docking", "lab-tour", "pallet-pick"):
        assert name in out


def test_json_contract_single_run_with_peers(capsys, short):
    code, rep = _json(
        capsys,
        ["validate", "--scenario", short, "--format", "json", "--pose-feedback", "exact"],
    )
    assert code == 0
    assert rep["scenario"] == "short-arc" and rep["runs"] == 1
    for key in REQUIRED:
        assert key in rep["metrics"]
        assert isinstance(rep["metrics"][key], bool if key == "stable" else float)
    assert set(rep["peers"]) == {"pure-pursuit", "stanley"}
    for peer in rep["peers"].values():
        assert set(REQUIRED) <= set(peer)
    assert rep["paper"]["max_lateral_error_after_transient_m"] == 0.0165
    assert rep["paper"]["paper_localizer_max_abs_lateral_error_m"] == 0.023
    assert "localizer_max_lateral_error_m" not in rep["paper"]
    assert _finite_tree(rep)


def test_multi_run_metrics_are_distributions(capsys, short):
    code, rep = _json(
        capsys,
        ["validate", "--scenario", short, "--format", "json", "--pose-feedback", "exact",
         "--runs", "3", "--peers", "none", "--no-progress"],
    )  # fmt: skip
    assert code == 0 and rep["runs"] == 3 and rep["peers"] == {}
    d = rep["metrics"]["max_lateral_error_after_transient_m"]
    assert set(d) == {"median", "p95", "max"} and d["median"] <= d["p95"] <= d["max"]
    assert rep["metrics"]["stable"] is True


def test_unstable_table_exits_1_with_a_finite_table(capsys, tmp_path, short):
    # loads fine (the simple law's signs are right) but its poles (-25 ± 25j 1/s) are far
    # too fast for T = 20 ms with a 50 ms servo lag: `tricycle check` rejects it
    bad = tune("cruise", "simple", "20", [complex(-25, 25), complex(-25, -25)], SPEEDS, 1.0)
    path = tmp_path / "bad.json"
    write_gain_table(bad, path)
    code, rep = _json(
        capsys,
        ["validate", "--scenario", short, "--gains-cruise", str(path), "--format", "json",
         "--pose-feedback", "exact", "--peers", "none"],
    )  # fmt: skip
    assert code == 1 and rep["metrics"]["stable"] is False and rep["exit_code"] == 1
    assert _finite_tree(rep)
    assert main(["validate", "--scenario", short, "--gains-cruise", str(path),
                 "--pose-feedback", "exact", "--peers", "none"]) == 1  # fmt: skip
    out = capsys.readouterr().out
    assert "UNSTABLE" in out and "nan" not in out.lower()


def test_bad_inputs_exit_2(capsys, tmp_path, short):
    assert main(["validate", "--scenario", "no-such-scenario"]) == 2
    table = tune(
        "cruise", "simple", "20", [complex(-1, 0.5), complex(-1, -0.5)], SPEEDS, 1.2
    )  # wheelbase 1.2 m != the robot's 1.0 m
    path = tmp_path / "l12.json"
    write_gain_table(table, path)
    assert main(["validate", "--scenario", short, "--gains-cruise", str(path)]) == 2
    err = capsys.readouterr().err
    assert "wheelbase" in err
    assert main(["validate", "--scenario", short, "--peers", "bogus"]) == 2
    assert default_robot().wheelbase == 1.0


def test_text_table_and_figures(capsys, tmp_path, short):
    out_dir = tmp_path / "out"
    code = main(
        ["validate", "--scenario", short, "--pose-feedback", "exact", "--out", str(out_dir)]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "our law" in text and "pure pursuit" in text and "Stanley" in text
    assert "paper" in text and "figures written" in text
    pngs = sorted(p.name for p in out_dir.glob("*.png"))
    assert len(pngs) == 5
    for p in out_dir.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rep = json.loads((out_dir / "report.json").read_text())
    assert rep["figures"] and rep["metrics"]["stable"] is True
