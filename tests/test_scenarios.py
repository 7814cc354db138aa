"""Tests of validation.scenarios: the embedded set, strict validation, path building."""

import copy
import json
import math
import pathlib

import jsonschema
import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.plant.paths import Path, check_feasible
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation import scenarios as S
from tricycle_workbench.validation.schemas import load_schema

MINIMAL = {
    "schema": "tricycle-scenario/1",
    "name": "mine",
    "legs": [
        {
            "name": "l0",
            "mode": "cruise",
            "path": {
                "start_m": [1.0, 2.0],
                "heading_deg": 30.0,
                "segments": [{"type": "line", "length_m": 2.0}],
            },
            "speed": {"speed_mps": 0.5},
        }
    ],
}


def test_embedded_scenarios_are_the_four_of_issue_6():
    names = [n for n, _ in S.list_scenarios()]
    assert names == sorted(["paper-track", "reverse-docking", "lab-tour", "pallet-pick"])


def test_paper_track_matches_spec_section_8():
    sc = S.named_scenario("paper-track")
    assert sc.compare_paper and sc.errors == "default" and sc.map == "default"
    (leg,) = sc.legs
    assert leg.mode == "cruise" and leg.guide_point == "C" and not leg.path.reverse
    assert leg.speed.at(0.0) == 0.2
    assert leg.path.segments == (("arc", 1.24, math.pi / 2), ("line", 3.0))
    assert sc.initial.lateral_offset == 0.11


def test_reverse_and_pallet_pick_modes():
    rd = S.named_scenario("reverse-docking")
    assert [(leg.mode, leg.guide_point, leg.path.reverse) for leg in rd.legs] == [
        ("manoeuvre", "O", True)
    ]
    pp = S.named_scenario("pallet-pick")
    assert [(leg.mode, leg.guide_point, leg.path.reverse) for leg in pp.legs] == [
        ("cruise", "C", False),
        ("manoeuvre", "O", True),
    ]
    assert pp.legs[1].path.start is None


def test_minimal_user_file_loads(tmp_path):
    p = tmp_path / "s.json"
    p.write_text(json.dumps(MINIMAL))
    sc = S.load_scenario(p)
    assert sc.legs[0].guide_point == "C" and sc.gains == {
        "cruise": "default",
        "manoeuvre": "default",
    }
    assert math.isclose(sc.legs[0].path.heading, math.radians(30.0))
    assert S.resolve_scenario(str(p)).name == "mine"


def _mutate(fn):
    obj = copy.deepcopy(MINIMAL)
    fn(obj)
    return obj


BAD = [
    (lambda o: o.update(schema="tricycle-scenario/2"), "schema"),
    (lambda o: o.update(colour="red"), "colour"),
    (lambda o: o["legs"][0].update(mode="sprint"), "mode"),
    (
        lambda o: o["legs"][0]["path"]["segments"].append(
            {"type": "arc", "radius_m": -1, "angle_deg": 9}
        ),
        "radius_m",
    ),
    (lambda o: o["legs"][0]["path"]["segments"].append({"type": "spiral"}), "type"),
    (lambda o: o["legs"][0]["path"].update(start_m="continue"), "start_m"),
    (lambda o: o["legs"][0]["path"].update(reverse=True), "reverse"),
    (lambda o: o["legs"][0].update(speed={"speed_mps": 0}), "speed_mps"),
    (lambda o: o["legs"][0].update(speed={"profile": [[0, 1], [0, 2]]}), "profile"),
    (lambda o: o["legs"][0].update(speed={"profile": [[1, 1]]}), "profile"),
    (lambda o: o.update(initial={"lateral_offset_m": "big"}), "lateral_offset_m"),
    (lambda o: o.update(randomise={"lateral_offset_sigma_m": -1}), "lateral_offset_sigma_m"),
    (lambda o: o.update(legs=[]), "legs"),
    (lambda o: o["legs"].append(copy.deepcopy(o["legs"][0])), "legs"),
    (lambda o: o["legs"][0].update(guide_point="P"), "guide_point"),
    (lambda o: o.update(robot=""), "robot"),
    (lambda o: o.update(robot=1.0), "robot"),
    (lambda o: o.update(initial={"steer": 89.5}), "initial.steer"),
    (lambda o: o.update(randomise={"along_sigma_m": 1.5}), "randomise.along_sigma_m"),
]


@pytest.mark.parametrize(("mutate", "field"), BAD)
def test_bad_files_are_refused_naming_the_field(tmp_path, mutate, field):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(_mutate(mutate)))
    with pytest.raises(TricycleInputError) as err:
        S.load_scenario(p)
    assert field in str(err.value) and "bad.json" in str(err.value)


def test_nan_literal_refused(tmp_path):
    p = tmp_path / "nan.json"
    p.write_text(json.dumps(MINIMAL).replace("0.5", "NaN"))
    with pytest.raises(TricycleInputError):
        S.load_scenario(p)


def test_unknown_name_lists_known():
    with pytest.raises(TricycleInputError) as err:
        S.named_scenario("nope")
    assert "paper-track" in str(err.value)


def test_speed_profile_is_piecewise_linear_and_held():
    prof = S.SpeedProfile((0.0, 2.0, 4.0), (1.0, 0.5, 1.5))
    np.testing.assert_allclose(prof.at([0.0, 1.0, 3.0, 9.0]), [1.0, 0.75, 1.0, 1.5])
    assert prof.v_min == 0.5


def test_steer_reference_closed_forms():
    L = 1.0
    # C on a circle of radius R: O on radius sqrt(R^2 - L^2); sin(gamma) = L / R
    R = 1.24
    g = float(S.steer_reference(1 / R, "C", L))
    assert math.isclose(math.sin(g), L / R)
    assert math.isclose(math.degrees(g), 53.75, abs_tol=0.05)  # SPEC §9: 53.8 deg
    go = float(S.steer_reference(-1 / 2.0, "O", L))
    assert math.isclose(math.tan(go), -L / 2.0)


def test_relative_files_resolved_against_scenario_folder(tmp_path):
    obj = copy.deepcopy(MINIMAL)
    obj["map"] = "maps/lab.json"
    obj["gains"] = {"cruise": "g.json"}
    p = tmp_path / "s.json"
    p.write_text(json.dumps(obj))
    sc = S.load_scenario(p)
    assert sc.map == str(tmp_path / "maps" / "lab.json")
    assert sc.gains["cruise"] == str(tmp_path / "g.json") and sc.gains["manoeuvre"] == "default"
    assert sc.robot == "default"


def test_a_scenario_names_its_robot_relative_to_its_folder_or_absolute(tmp_path):
    obj = copy.deepcopy(MINIMAL)
    (tmp_path / "sub").mkdir()
    p = tmp_path / "sub" / "s.json"
    for given, want in (
        ("robots/truck.json", tmp_path / "sub" / "robots" / "truck.json"),
        ("../truck.json", tmp_path / "sub" / ".." / "truck.json"),
        (str(tmp_path / "abs.json"), tmp_path / "abs.json"),
        ("default", "default"),
    ):
        obj["robot"] = given
        p.write_text(json.dumps(obj))
        assert S.load_scenario(p).robot == str(want)


def test_the_minimal_file_and_the_embedded_scenarios_validate_against_the_schema():
    validator = jsonschema.Draft202012Validator(load_schema(S.SCENARIO_SCHEMA))
    validator.validate(MINIMAL)
    validator.validate({**MINIMAL, "robot": "truck.json"})
    folder = pathlib.Path(__file__).resolve().parents[1] / "validation" / "data" / "scenarios"
    for f in folder.glob("*.json"):
        validator.validate(json.loads(f.read_text("utf-8")))


def _range_cases():
    for section, table in (("initial", S.INITIAL_RANGES), ("randomise", S.RANDOMISE_RANGES)):
        for key, (lo, hi) in table.items():
            yield section, key, lo, math.nextafter(lo, -math.inf)
            yield section, key, hi, math.nextafter(hi, math.inf)


@pytest.mark.parametrize(("section", "key", "bound", "outside"), list(_range_cases()))
def test_initial_and_randomise_ranges_are_the_loaders_and_the_schemas(section, key, bound, outside):
    validator = jsonschema.Draft202012Validator(load_schema(S.SCENARIO_SCHEMA))
    for value, accepted in ((bound, True), (outside, False)):
        obj = {**MINIMAL, section: {key: value}}
        assert validator.is_valid(obj) is accepted, (key, value)
        if accepted:
            S.scenario_from_dict(obj, "s.json")
        else:
            with pytest.raises(TricycleInputError, match=f"{section}.{key}"):
                S.scenario_from_dict(obj, "s.json")


def test_build_paths_of_every_embedded_scenario_are_feasible_and_continue():
    robot = default_robot()
    continued = 0
    for name, _ in S.list_scenarios():
        sc = S.named_scenario(name)
        paths = S.build_paths(sc, robot)
        assert len(paths) == len(sc.legs)
        for k, (leg, path) in enumerate(zip(sc.legs, paths, strict=True)):
            assert isinstance(path, Path) and path.reverse == leg.path.reverse
            feasibility = check_feasible(path, robot, leg.guide_point)
            assert feasibility.ok and feasibility.guide_point == leg.guide_point, (name, k)
            x, y = path.point(np.linspace(0.0, path.length, 200))
            # inside the 20 m x 12 m hall with 1 m clearance
            assert np.all((x > 1.0) & (x < 19.0) & (y > 1.0) & (y < 11.0)), name
            if leg.path.start is None:  # "continue": starts where the vehicle stopped
                continued += 1
                xe, ye, _ = paths[k - 1].end_pose
                x0, y0 = (float(np.asarray(c).reshape(-1)[0]) for c in path.point([0.0]))
                same = leg.guide_point == sc.legs[k - 1].guide_point
                # the same guided point, or the other one: C and O are L apart
                gap = 0.0 if same else robot.wheelbase
                assert math.isclose(math.hypot(x0 - xe, y0 - ye), gap, abs_tol=1e-9), (name, k)
    assert continued >= 1
    pp = S.named_scenario("pallet-pick")
    a, b = S.build_paths(pp, robot)
    # leg 2 starts at O of the nominal stop pose: C end - L * (chassis direction)
    xc, yc = (float(np.asarray(c).reshape(-1)[0]) for c in a.point(np.array([a.length])))
    h = float(np.asarray(a.heading(np.array([a.length]))).reshape(-1)[0])
    xo, yo = (float(np.asarray(c).reshape(-1)[0]) for c in b.point(np.array([0.0])))
    assert math.isclose(xo, xc - robot.wheelbase * math.cos(h), abs_tol=1e-6)
    assert math.isclose(yo, yc - robot.wheelbase * math.sin(h), abs_tol=1e-6)


def test_infeasible_arc_is_refused(tmp_path):
    obj = copy.deepcopy(MINIMAL)
    obj["legs"][0]["path"]["segments"] = [{"type": "arc", "radius_m": 0.5, "angle_deg": 45}]
    sc = S.scenario_from_dict(obj, "tight.json")
    with pytest.raises(TricycleInputError) as err:
        S.build_paths(sc, default_robot())
    assert "tight.json" in str(err.value)
