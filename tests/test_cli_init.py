"""Tests of ``tricycle init``: the starting set validates, runs, and is never overwritten silently.

The newcomer's path ``init`` → ``tune`` → ``check`` → ``validate`` → ``export`` is one test
(in-process through the ``tricycle`` main, a short scenario and two runs).
"""

import json
from pathlib import Path

import jsonschema
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.plant.maps import default_lab_map, load_map
from tricycle_workbench.plant.robot import ROBOT_RANGES, default_robot, load_robot
from tricycle_workbench.validation import campaign
from tricycle_workbench.validation.cli import main
from tricycle_workbench.validation.cli.init import FILES
from tricycle_workbench.validation.scenarios import load_scenario
from tricycle_workbench.validation.schemas import load_schema


def _valid(doc):
    jsonschema.Draft202012Validator(load_schema(doc["schema"])).validate(doc)


def _init(folder, *extra):
    return main(["init", str(folder), *extra])


def test_init_writes_a_commented_set_that_validates_and_loads(tmp_path, capsys):
    d = tmp_path / "new" / "truck"
    assert _init(d) == 0
    out = capsys.readouterr().out
    assert f"tricycle validate --scenario {d / 'scenario.json'}" in out
    docs = {name: json.loads((d / name).read_text("utf-8")) for name in FILES}
    for doc in docs.values():
        _valid(doc)
        assert isinstance(doc["_comment"], list) and doc["_comment"]
    assert load_robot(d / "robot.json") == default_robot()
    assert load_map(d / "map.json").ids == default_lab_map().ids
    comments = " ".join(docs["robot.json"]["_comment"])
    for name in (*ROBOT_RANGES, "encoder_counts"):
        assert f"{name}:" in comments, name
    sc = load_scenario(d / "scenario.json")
    assert sc.robot == str((d / "robot.json").resolve())
    assert sc.map == str((d / "map.json").resolve())
    assert any(seg[0] == "arc" and abs(seg[2]) > 1.5 for seg in sc.legs[0].path.segments)


def test_init_refuses_an_existing_file_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "map.json").write_text("mine\n")
    assert _init(tmp_path) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "map.json" in err[0] and "--force" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.json"]
    assert (tmp_path / "map.json").read_text() == "mine\n"
    assert _init(tmp_path, "--force") == 0
    _valid(json.loads((tmp_path / "map.json").read_text("utf-8")))


def test_init_refuses_a_file_given_as_the_folder(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert _init(f) == 2
    assert "folder" in capsys.readouterr().err


def test_the_scenario_names_its_robot_and_map_and_the_options_override_them(tmp_path):
    assert _init(tmp_path) == 0
    scenario = str(tmp_path / "scenario.json")
    robot = json.loads((tmp_path / "robot.json").read_text())
    robot["wheelbase_m"] = 1.3  # the committed default tables are tuned for L = 1.0 m
    (tmp_path / "robot.json").write_text(json.dumps(robot))
    lab = json.loads((tmp_path / "map.json").read_text())
    for r in lab["reflectors"]:
        r["id"] = "mine-" + r["id"]
    (tmp_path / "map.json").write_text(json.dumps(lab))
    with pytest.raises(TricycleInputError, match="wheelbase"):
        campaign.load_inputs(campaign.CampaignSpec(scenario=scenario))
    default_file = tmp_path / "default_robot.json"
    default_file.write_text(json.dumps(default_robot().to_file_dict()))
    inputs = campaign.load_inputs(campaign.CampaignSpec(scenario=scenario, robot=str(default_file)))
    assert inputs["robot"] == default_robot()
    assert inputs["map"].ids[0] == "mine-R1"


def test_init_tune_check_validate_export(tmp_path, capsys):
    d = tmp_path / "truck"
    assert _init(d) == 0
    robot = str(d / "robot.json")
    gains = d / "gains.json"
    tune = ["tune", "--mode", "cruise", "--law", "simple", "--poles=-0.9,-1.4"]
    assert main([*tune, "--speeds", "0.2,0.3,0.4", "--robot", robot, "-o", str(gains)]) == 0
    _valid(json.loads(gains.read_text("utf-8")))
    assert main(["check", str(gains), "--robot", robot, "--failures-only"]) == 0
    scenario = json.loads((d / "scenario.json").read_text("utf-8"))
    scenario["gains"] = {"cruise": "gains.json"}
    leg = scenario["legs"][0]  # shorter: the arc alone, faster
    leg["path"]["segments"], leg["speed"] = leg["path"]["segments"][1:2], {"speed_mps": 0.4}
    (d / "scenario.json").write_text(json.dumps(scenario))
    capsys.readouterr()
    out = d / "out"
    validate = ["validate", "--scenario", str(d / "scenario.json"), "--runs", "2"]
    quiet = ["--peers", "none", "--no-figures", "--no-progress", "--format", "json"]
    assert main([*validate, *quiet, "--out", str(out)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert "poles -0.9, -1.4 1/s" in report["settings"]["gains_cruise"]  # the tuned table
    _valid(json.loads((out / "campaign.json").read_text("utf-8")))
    exported = d / "export" / "gains_export.json"
    assert main(["export", str(gains), "--robot", robot, "-o", str(exported)]) == 0
    doc = json.loads(exported.read_text("utf-8"))
    _valid(doc)
    assert load_gain_table(exported).a.tolist() == load_gain_table(gains).a.tolist()
    assert not list(Path(d).glob(".*.tmp"))
