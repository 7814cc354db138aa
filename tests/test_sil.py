"""Software in the loop (issue 14): the exported C law in the closed loop, on the four
embedded scenarios and every committed table, equals the Python law; ``validate --law-c``."""

import json
import shutil

import pytest

from tricycle_workbench.design.codegen import law_c
from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.plant.robot import load_robot
from tricycle_workbench.validation import campaign, sil
from tricycle_workbench.validation.cli import main

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler (cc)")
DATA = "validation/data"


@pytest.fixture(scope="module")
def c_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("laws")
    out = {}
    for name in ("cruise", "cruise_general", "manoeuvre"):
        c_text, h_text = law_c(load_gain_table(f"{DATA}/gains_{name}.json"), load_robot(None), name)
        (d / f"{name}.c").write_text(c_text)
        (d / f"{name}.h").write_text(h_text)
        out[name] = str(d / f"{name}.c")
    return out


CASES = [
    ("paper-track", None),
    ("reverse-docking", None),
    ("lab-tour", None),
    ("pallet-pick", None),
    ("paper-track", "cruise_general"),  # the third committed table
    ("pallet-pick", "cruise_general"),
]


@pytest.mark.parametrize(("scenario", "cruise"), CASES)
def test_sil_equals_python_law(c_files, scenario, cruise):
    gains = None if cruise is None else f"{DATA}/gains_{cruise}.json"
    spec = campaign.CampaignSpec(scenario=scenario, gains_cruise=gains, randomise=False)
    inputs = campaign.load_inputs(spec)
    files = [c_files[cruise or "cruise"] if m == "cruise" else c_files[m] for m in inputs["gains"]]
    _, rep = sil.run_sil(spec, inputs, files)
    print(scenario, cruise, rep)
    assert rep["python_modes"] == []
    assert all(n > 100 for n in rep["c_calls"].values())
    assert rep["max_position_difference_m"] <= 1e-9
    assert rep["max_heading_difference_rad"] <= 1e-9
    assert rep["max_metric_difference"] <= 1e-9


def test_validate_law_c_json_and_text(c_files, capsys):
    code = main(["validate", "--scenario", "pallet-pick", "--no-figures", "--peers", "none",
                 "--format", "json", "--law-c", c_files["cruise"]])  # fmt: skip
    rep = json.loads(capsys.readouterr().out)
    assert code == 0
    assert rep["sil"]["python_modes"] == ["manoeuvre"]  # no --law-c: the Python law
    assert rep["sil"]["max_position_difference_m"] <= 1e-9
    code = main(["validate", "--scenario", "reverse-docking", "--no-figures", "--peers", "none",
                 "--law-c", c_files["manoeuvre"]])  # fmt: skip
    assert code == 0
    assert "largest difference to the Python law: trajectory" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("scenario", "files", "message"),
    [
        ("paper-track", ["manoeuvre"], "a mode of scenario"),
        ("pallet-pick", ["cruise", "cruise"], "one file per mode"),
        ("paper-track", ["cruise_general"], "the cruise table's"),
    ],
)
def test_validate_law_c_bad_use_exits_2(c_files, capsys, scenario, files, message):
    argv = ["validate", "--scenario", scenario, "--no-figures", "--peers", "none"]
    for f in files:
        argv += ["--law-c", c_files[f]]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_validate_law_c_without_cc_exits_2(c_files, capsys, monkeypatch):
    monkeypatch.setenv("PATH", "")
    argv = ["validate", "--scenario", "paper-track", "--no-figures", "--law-c", c_files["cruise"]]
    assert main(argv) == 2
    assert "system C compiler" in capsys.readouterr().err


def test_validate_law_c_refuses_other_files(tmp_path, capsys):
    bad = tmp_path / "x.c"
    bad.write_text("int main(void) { return 0; }\n")
    assert main(["validate", "--no-figures", "--law-c", str(bad)]) == 2
    assert main(["validate", "--no-figures", "--law-c", str(tmp_path / "none.c")]) == 2
    assert main(["validate", "--no-figures", "--runs", "2", "--law-c", str(bad)]) == 2
