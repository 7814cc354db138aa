"""The paper-calibrated error profile ``plant/data/errors_paper.json`` (``--errors paper``).

The reduced calibration run: the committed profile on paper-track, 20 randomised runs of our
law in one vectorised batch (no peers, no figures), gives medians of the ``paper_localizer_*``
figures within the calibration's tolerances of the paper's measurements (SPEC §8: 9.7 mm mean,
6.6 mm std, 23 mm max of |e_lat|; ±15 %, ±20 %, ±25 %). The full calibration (the grid search
and the alternative mixes) is ``benchmarks/calibrate_paper_errors.py``.
"""

import json
from importlib import resources

import numpy as np
import pytest

from tricycle_workbench.plant.error_model import (
    ERRORS_SCHEMA,
    default_error_model,
    load_error_model,
    paper_error_model,
)
from tricycle_workbench.validation.campaign import CampaignSpec, load_inputs, run_batch
from tricycle_workbench.validation.cli import main

PAPER_MM = {"mean": 9.7, "std": 6.6, "max": 23.0}
TOLERANCE = {"mean": 0.15, "std": 0.20, "max": 0.25}


def test_paper_profile_reproduces_the_papers_localizer_figures():
    spec = CampaignSpec(scenario="paper-track", runs=20, batch_size=20, errors="paper")
    inputs = load_inputs(spec)
    assert inputs["errors"] == paper_error_model()
    out = run_batch(spec, "law", 0, list(range(20)), inputs=inputs)
    assert len(out) == 20
    for stat, paper in PAPER_MM.items():
        key = f"paper_localizer_{stat}_abs_lateral_error_m"
        median = 1e3 * float(np.median([res["metrics"][key] for _, res in out]))
        assert abs(median / paper - 1.0) <= TOLERANCE[stat], (stat, median)


def test_paper_profile_round_trips_and_is_named(tmp_path):
    model = load_error_model("paper")
    assert model.name == "paper" and model == paper_error_model()
    path = tmp_path / "paper.json"
    path.write_text(json.dumps(model.to_file_dict()))
    again = load_error_model(path)
    assert (again.odometry, again.laser, again.ground_truth) == (
        model.odometry,
        model.laser,
        model.ground_truth,
    )
    # odometry is the default's; the head's sources are on
    assert model.odometry == default_error_model().odometry
    assert model.laser.head_errors_on and model.laser.head_height > 0.0


def test_every_laser_field_of_the_profile_is_justified_in_its_comment():
    text = resources.files("tricycle_workbench.plant").joinpath("data/errors_paper.json")
    obj = json.loads(text.read_text("utf-8"))
    assert obj["schema"] == ERRORS_SCHEMA
    for name in (*obj["laser"], *obj["ground_truth"]):
        if name not in ("detection", "mark_period_s"):
            assert name in obj["_comment"], name


@pytest.mark.parametrize("command", ["validate", "simulate"])
def test_errors_paper_on_the_command_line(command, capsys, tmp_path):
    if command == "validate":
        argv = ["validate", "--scenario", "paper-track", "--errors", "paper", "--runs", "1",
                "--peers", "none", "--no-figures", "--format", "json", "--no-progress"]  # fmt: skip
    else:
        inputs = tmp_path / "in.csv"
        inputs.write_text("t_s,v_mps,gamma_rate_radps\n0.0,0.2,0.0\n1.0,0.2,0.0\n")
        argv = ["simulate", "--inputs", str(inputs), "--errors", "paper",
                "--initial=9,6,0,0", "--out", str(tmp_path / "out")]  # fmt: skip
    assert main(argv) == 0
    if command == "validate":
        rep = json.loads(capsys.readouterr().out)
        assert rep["metrics"]["paper_localizer_max_abs_lateral_error_m"] > 0.0
