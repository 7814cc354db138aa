"""Tests of the JUnit XML of the gate (design.check_report.junit_xml, ``tricycle check
--junit-xml``): the XML parsed back with the standard library, its counts against the report's,
the failures of a table whose damping is known analytically, and the output path's checks."""

import json
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tricycle_workbench.design import check, criteria
from tricycle_workbench.design.check import check_table
from tricycle_workbench.design.check_report import junit_xml
from tricycle_workbench.design.gains import tune
from tricycle_workbench.design.response import ResponseThresholds
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation.cli import main

ROBOT = default_robot()
SPEEDS = [0.5, 1.0, 1.5]
#: damping ratio of the pair −0.3 ± 0.9j: 0.3 / √(0.3² + 0.9²) ≈ 0.316 < 0.4 (the default)
POOR = [-1.0, -0.3 + 0.9j, -0.3 - 0.9j]
GOOD = [-1.0, -0.8 + 0.6j, -0.8 - 0.6j]


def _write(path, poles):
    table = tune("cruise", "general", None, poles, SPEEDS, 1.0)
    path.write_text(json.dumps(table.to_dict()), encoding="utf-8")
    return path


def _cases(suite):
    out = {}
    for case in suite.iter("testcase"):
        kids = list(case)
        out[case.get("classname"), case.get("name")] = kids[0] if kids else None
    return out


def test_xml_counts_and_failures_match_the_report(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = _write(tmp_path / "gains_bad.json", POOR)
    code = main(["check", str(bad), "--format", "json", "--junit-xml", "out/check.xml"])
    report = json.loads(capsys.readouterr().out)
    assert code == 1
    root = ET.parse(tmp_path / "out" / "check.xml").getroot()
    assert root.tag == "testsuites"
    (suite,) = root.findall("testsuite")
    assert suite.get("name") == str(bad)
    cases = _cases(suite)
    tests, skipped = int(suite.get("tests")), int(suite.get("skipped"))
    assert tests == len(cases) == len(list(suite.iter("testcase")))
    assert tests - skipped == report["n_checks"]
    assert int(suite.get("failures")) == report["n_failed"] == len(suite.findall(".//failure"))
    assert root.get("tests") == suite.get("tests") and root.get("failures") == suite.get("failures")
    assert skipped == len(suite.findall(".//skipped"))
    # one case per criterion and place, classname = file + place, name = criterion
    places = list(dict.fromkeys(r["where"] for r in report["results"]))
    expect = {
        (f"{bad}: {w}", c.name)
        for w in places
        for c in criteria.CRITERIA
        if w.split()[0] in c.places
    }
    assert set(cases) == expect
    # every failure of the report is a <failure> with its reason as the message
    failures = {
        (f"{bad}: {r['where']}", r["criterion"]): r["reason"]
        for r in report["results"]
        if r["gated"] and not r["passed"]
    }
    got = {k: v.get("message") for k, v in cases.items() if v is not None and v.tag == "failure"}
    assert got == failures
    # independently: ζ = 0.3/√0.9 < 0.4 at every entry, so damping fails at each of them
    zeta = 0.3 / math.hypot(0.3, 0.9)
    assert zeta < 0.4
    for v in SPEEDS:
        el = cases[f"{bad}: entry v={v:.2f} m/s", "damping"]
        assert el.tag == "failure" and "damping ratio ζ = 0.3" in el.get("message")
        assert el.get("type") == "damping" and "required >= 0.4" in el.text
    # reported-not-gated and opt-in criteria are skipped, with the reason
    first = f"{bad}: entry v=0.50 m/s"
    assert cases[first, "phase_margin"].tag == "skipped"
    assert cases[first, "phase_margin"].get("message").startswith("reported, not gated: ")
    assert "--max-overshoot" in cases[first, "response_overshoot"].get("message")
    # the passing cases are empty test cases
    assert cases[f"{bad}: schedule forward", "routh"] is None


def test_several_tables_one_suite_each_and_the_exit_code(tmp_path, capsys):
    good = _write(tmp_path / "gains_good.json", GOOD)
    bad = _write(tmp_path / "gains_bad.json", POOR)
    xml = tmp_path / "check.xml"
    assert main(["check", str(good), "--junit-xml", str(xml)]) == 0
    root = ET.parse(xml).getroot()
    assert root.get("failures") == "0" and int(root.get("tests")) > 0
    capsys.readouterr()
    assert main(["check", str(good), str(bad), "--junit-xml", str(xml)]) == 1
    out = capsys.readouterr().out
    assert out.count("PASS:") == 1 and out.count("FAILED:") == 1
    suites = ET.parse(xml).getroot().findall("testsuite")
    assert [s.get("name") for s in suites] == [str(good), str(bad)]
    assert [s.get("failures") == "0" for s in suites] == [True, False]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # atomic: no temp


def test_opt_in_criteria_once_requested_are_test_cases():
    table = tune("cruise", "general", None, GOOD, SPEEDS, 1.0)
    report = check_table(table, ROBOT, response=ResponseThresholds(0.2, max_overshoot=0.0))
    root = ET.fromstring(junit_xml([report]))
    cases = _cases(root)
    rows = {(f"<table>: {r.where}", r.criterion): r for r in report.results}
    for key in (k for k in cases if k[1] == "response_overshoot"):
        el, row = cases[key], rows[key]
        assert (el is None) == row.passed
        if el is not None:
            assert el.tag == "failure" and el.get("message") == row.reason
    assert int(root.get("tests")) - int(root.get("skipped")) == sum(r.gated for r in rows.values())
    overshoot = np.array([r.value for k, r in rows.items() if k[1] == "response_overshoot"])
    assert np.all(overshoot >= 0.0)


@pytest.mark.parametrize("kind", ["folder", "under a file", "read-only folder"])
def test_bad_junit_path_exits_2_before_any_work(kind, tmp_path, capsys, monkeypatch):
    table = _write(tmp_path / "gains.json", GOOD)
    if kind == "folder":
        target = tmp_path
    elif kind == "under a file":
        target = table / "check.xml"
    else:
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        target = ro / "check.xml"
        if os.access(ro, os.W_OK):  # root ignores the mode
            pytest.skip("running as root: a read-only folder is writable")

    def boom(*args, **kwargs):
        raise AssertionError("the check ran before the path was refused")

    monkeypatch.setattr(check, "check_file", boom)  # the handler imports it from there
    code = main(["check", str(table), "--junit-xml", str(target)])
    err = capsys.readouterr().err
    assert code == 2 and "--junit-xml" in err and str(target) in err
    assert err.count("\n") == 1


def test_json_format_takes_one_table(tmp_path, capsys):
    good = _write(tmp_path / "gains_good.json", GOOD)
    assert main(["check", str(good), str(good), "--format", "json"]) == 2
    assert "--format" in capsys.readouterr().err
