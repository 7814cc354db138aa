"""Tests of ``tricycle validate`` (:mod:`tricycle_workbench.validation.cli.validate`): --list, the
JSON contract, text table, exit codes, figures."""

import json
import math

import numpy as np
import pytest

from tricycle_workbench.design.export import write_gain_table
from tricycle_workbench.design.gains import tune
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation import campaign
from tricycle_workbench.validation import report as R
from tricycle_workbench.validation.cli import main

REQUIRED = (
    "max_lateral_error_after_transient_m",
    "rms_lateral_error_after_transient_m",
    "max_wheel_orientation_error_after_transient_deg",
    "max_lateral_error_m",
    "settling_distance_m",
    "transient_end_distance_m",
    "time_at_steer_rate_limit_s",
    "time_at_steer_rate_limit_fraction",
    "time_at_steer_angle_limit_s",
    "time_at_steer_angle_limit_fraction",
    "peak_commanded_steer_rate_degps",
    "peak_wheel_steer_rate_degps",
    "peak_steer_angle_deg",
    "localizer_mean_abs_lateral_error_m",
    "localizer_std_lateral_error_m",
    "localizer_max_lateral_error_m",
    "paper_localizer_mean_abs_lateral_error_m",
    "paper_localizer_std_abs_lateral_error_m",
    "paper_localizer_max_abs_lateral_error_m",
    "stable",
)
#: Undefined (None) when the run ends outside the 2 % band (the arc's tracking error).
NULLABLE = "settling_distance_m"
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


@pytest.fixture(scope="module")
def short_paper(tmp_path_factory):
    p = tmp_path_factory.mktemp("sc") / "short_paper.json"
    p.write_text(json.dumps({**SHORT, "compare_paper": True}))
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
        want = bool if key == "stable" else (float, type(None)) if key == NULLABLE else float
        assert isinstance(rep["metrics"][key], want), key
    assert set(rep["peers"]) == {"pure-pursuit", "stanley"}
    for peer in rep["peers"].values():
        assert set(REQUIRED) <= set(peer)
    assert "paper" not in rep and "paper_note" not in rep  # the scenario does not compare
    m = rep["metrics"]
    # 2 % band exit no earlier than the first 10 % crossing (None: still outside the band at
    # the end of the arc); whole-run max >= the offset
    assert (m["settling_distance_m"] or math.inf) >= m["transient_end_distance_m"] > 0.0
    assert m["max_lateral_error_m"] >= 0.05 - 1e-9
    assert m["peak_commanded_steer_rate_degps"] <= default_robot().steer_rate_max * 57.3
    assert 0.0 <= m["time_at_steer_rate_limit_fraction"] <= 1.0
    assert _finite_tree(rep)


def test_paper_column_only_when_the_scenario_compares_with_the_paper(capsys, short_paper):
    code, rep = _json(
        capsys,
        ["validate", "--scenario", short_paper, "--format", "json", "--pose-feedback", "exact",
         "--peers", "none"],
    )  # fmt: skip
    assert code == 0
    assert rep["paper"]["max_lateral_error_after_transient_m"] == 0.0165
    assert rep["paper"]["paper_localizer_max_abs_lateral_error_m"] == 0.023
    assert "localizer_max_lateral_error_m" not in rep["paper"]
    assert "paper (§8)" in R.format_table(rep)
    rep.pop("paper")
    assert "paper (§8)" not in R.format_table(rep)


def test_per_leg_rows_say_after_the_transient_and_give_the_whole_leg_max():
    # a reverse leg starting at 130 mm and peaking at 155 mm, 12.7 mm after its transient
    leg = {"max_lateral_error_after_transient_m": 0.0127, "max_lateral_error_m": 0.155,
           "settling_distance_m": None, "final_lateral_error_m": 0.001,
           "final_heading_error_deg": 0.5, "time_at_steer_rate_limit_s": 0.4,
           "time_at_steer_angle_limit_s": 0.0, "peak_commanded_steer_rate_degps": 60.0,
           "peak_steer_angle_deg": 30.0, "stable": True}  # fmt: skip
    summary = {"law": ({**leg}, {"approach": leg, "reverse": leg})}
    text = R.format_table(R.assemble("s", 1, 0, summary))
    line = next(x for x in text.splitlines() if x.strip().startswith("reverse:"))
    assert "max |ε| after the transient 12.70 mm" in line
    assert "max |ε| over the whole leg 155.00 mm" in line
    assert "settling distance (2 %) n/a," in line and "at rate limit 0.40 s" in line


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


@pytest.mark.parametrize("cpus", [1, 3])
def test_workers_default_to_the_cpus_available(capsys, monkeypatch, tmp_path, short, cpus):
    # the CLI's default --workers is the number of CPUs this process may use: 3 CPUs and 6
    # runs give three batches of 2 run by 3 workers; 1 CPU, one batch in the process itself
    seen = {}
    real = campaign.run_campaign

    def spy(*args, **kwargs):
        seen["workers"] = kwargs["workers"]
        return real(*args, **kwargs)

    monkeypatch.setattr(campaign.os, "sched_getaffinity", lambda pid: set(range(cpus)))
    monkeypatch.setattr(campaign, "run_campaign", spy)
    out = tmp_path / "c"
    code, rep = _json(
        capsys,
        ["validate", "--scenario", short, "--format", "json", "--pose-feedback", "exact",
         "--runs", "6", "--peers", "none", "--no-progress", "--no-figures", "--out", str(out)],
    )  # fmt: skip
    assert code == 0 and rep["runs"] == 6
    assert seen["workers"] == cpus
    assert json.loads((out / "campaign.json").read_text())["batch_size"] == (6 if cpus == 1 else 2)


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


def test_budget_progress_lines_in_a_log_and_none_with_no_progress(capsys, short):
    # captured stderr is not a terminal: plain lines counting runs over the configurations
    argv = ["validate", "--scenario", short, "--peers", "none", "--budget", "--budget-runs", "1",
            "--format", "json"]  # fmt: skip
    assert main(argv) == 0
    captured = capsys.readouterr()
    rows = len(json.loads(captured.out)["budget"]["rows"])
    last = captured.err.strip().splitlines()[-1]
    assert last.startswith(f"tricycle validate: error budget: {rows}/{rows} runs (100 %)")
    assert main([*argv, "--no-progress"]) == 0
    assert capsys.readouterr().err == ""
