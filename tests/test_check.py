"""Tests of design.check (and its criteria table, thresholds and report): verdicts on tables
built to pass or to fail one criterion, rows against design.criteria.CRITERIA and the generated
docs/check-criteria.md, malformed input (exit 2 with file/field), thresholds from TOML, CLI
help/JSON, and an independent check of the verdicts with python-control; check_table(config=...)
against the CLI on the same pyproject.toml, and the report's column headers."""

import dataclasses
import json
from pathlib import Path

import control as ct
import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design import criteria
from tricycle_workbench.design.check import (
    CheckReport,
    Thresholds,
    check_file,
    check_table,
    load_config,
)
from tricycle_workbench.design.gains import gain_table_from_dict, load_gain_table, tune
from tricycle_workbench.design.placement import poles_of_gains
from tricycle_workbench.design.thresholds import find_pyproject
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation.cli import main


def _repole(d):
    """A hand-edited table dict with each entry's ``poles`` recomputed from its a, b, c."""
    for e in d["entries"]:
        p = poles_of_gains(d["variant"], e["a"], e["b"], e["c"], e["speed_mps"],
                           d["wheelbase_m"])  # fmt: skip
        e["poles"] = [{"re": float(z.real), "im": float(z.imag)} for z in p]
    return d


ROBOT = default_robot()
NO_LAG = dataclasses.replace(ROBOT, steer_lag=0.0)
SPEEDS = np.round(np.arange(0.1, 1.51, 0.1), 10)
POLES = [-1.0, -0.8 + 0.6j, -0.8 - 0.6j]


@pytest.fixture(scope="module")
def good():
    return tune("cruise", "general", None, POLES, SPEEDS, 1.0)


def _failed(report):
    return {(r.where.split()[0], r.criterion) for r in report.failures}


def _write(tmp_path, obj, name="gains.json"):
    path = tmp_path / name
    path.write_text(json.dumps(obj), encoding="utf-8")
    return path


def _robot_file(tmp_path, **fields):
    d = {"schema": "tricycle-robot/1", **fields}
    path = tmp_path / "robot.json"
    path.write_text(json.dumps(d), encoding="utf-8")
    return path


# ------------------------------------------------------------------ verdicts
def test_good_table_passes_every_criterion(good):
    rep = check_table(good, ROBOT)
    assert isinstance(rep, CheckReport)
    assert rep.passed and rep.exit_code == 0 and not rep.failures
    # every entry appears with every per-entry criterion of the table, in the table's order
    per_entry = [r for r in rep.results if r.where.startswith("entry")]
    assert len(per_entry) == len(criteria.names("entry")) * len(SPEEDS)
    first = [r.criterion for r in per_entry if r.speed == per_entry[0].speed]
    assert tuple(first) == criteria.names("entry")
    schedule = [r for r in rep.results if r.where.startswith("schedule")]
    assert {r.where for r in schedule} == {"schedule forward"}
    assert tuple(r.criterion for r in schedule) == criteria.names("schedule")


@pytest.mark.parametrize("domain", ["time", "distance"])
def test_report_rows_come_from_the_criteria_table(domain):
    # Rows of a full report (both directions, a standstill entry in the distance domain) carry
    # only names of CRITERIA, at a place the criterion is evaluated, with its requirement and
    # unit; every gated criterion of each place appears in the report of a passing table.
    speeds = [-0.5, -0.3, -0.1, 0.1, 0.3, 0.5] if domain == "time" else [-0.5, 0.0, 0.5]
    t = tune("manoeuvre", "general", None, POLES, speeds, 1.0, domain)
    th = Thresholds(min_decay=0.01)
    rep = check_table(t, ROBOT, th)
    assert rep.passed, rep.to_text(verbose=False)
    table = {c.name: c for c in criteria.CRITERIA}
    for r in rep.results:
        crit = table[r.criterion]
        assert r.where.split()[0] in crit.places
        assert r.threshold == crit.requirement(th) and r.gated == crit.gated
        assert r.unit == crit.unit_in(domain)
    for place in criteria.PLACES:
        seen = {r.criterion for r in rep.results if r.where.startswith(place)}
        assert set(criteria.names(place, gated=True)) <= seen
        assert seen <= set(criteria.names(place))


def test_criteria_table_is_consistent():
    names = [c.name for c in criteria.CRITERIA]
    assert len(names) == len(set(names))
    fields = {f.name for f in dataclasses.fields(Thresholds)}
    for c in criteria.CRITERIA:
        assert c.places and set(c.places) <= set(criteria.PLACES)
        assert c.threshold is None or c.threshold in fields
        assert c.gated or (c.threshold is None and "reported" in c.guards)
        assert c.measured and c.guards
    # every threshold but the tolerances (which shape the loop, not a bound) is some bound
    assert {c.threshold for c in criteria.CRITERIA} - {None} == fields - {"wheelbase_tolerance"}
    # the per-entry table's columns, in order, with their headers at the default thresholds
    heads = [c.header(Thresholds()) for c in criteria.CRITERIA if c.column]
    assert heads[:4] == ["gm<1", "dv>0.1", "ζ>=0.4", "decay>0"]
    assert heads[-1] == "DMpose>=0.02"
    assert criteria.criterion("decay").header(Thresholds(min_decay=0.5)) == "decay>=0.5"


def test_criteria_doc_is_generated_from_the_table():
    doc = (Path(__file__).resolve().parents[1] / "docs" / "check-criteria.md").read_text(
        encoding="utf-8"
    )
    assert doc == criteria.markdown_table(), (
        "docs/check-criteria.md is stale: regenerate it with "
        "python -c 'from tricycle_workbench.design.criteria import markdown_table; "
        'print(markdown_table(), end="")\' > docs/check-criteria.md'
    )
    for c in criteria.CRITERIA:
        assert f"| `{c.name}` |" in doc


def test_margins_in_report_match_python_control(good):
    # Independent: python-control on the servo-lagged loop built from the table's gains.
    rep = check_table(good, ROBOT)
    i = 7
    v, a, b, c = good.speeds[i], good.a[i], good.b[i], good.c[i]
    tau, L = ROBOT.steer_lag, good.wheelbase
    loop = ct.tf([c, b * v / L, a * v**2 / L], np.polymul([1, 0, 0, 0], [tau, 1]))
    gm, pm, _, _, wgc, _ = ct.stability_margins(loop)
    got = {r.criterion: r.value for r in rep.results if r.speed == pytest.approx(v)}
    assert got["gain_reduction_margin"] == pytest.approx(gm, rel=1e-6)
    assert got["phase_margin"] == pytest.approx(pm, rel=1e-6)
    assert got["crossover"] == pytest.approx(wgc, rel=1e-6)
    assert got["delay_margin"] == pytest.approx(np.radians(pm) / wgc, rel=1e-6)
    # pose-only loop: γ closed undelayed through c, ε and ξ broken
    pose = ct.tf([b * v / L, a * v**2 / L], np.polymul([1, 0, 0], [tau, 1, c]))
    _, pm_p, _, _, w_p, _ = ct.stability_margins(pose)
    assert got["delay_margin_pose"] == pytest.approx(np.radians(pm_p) / w_p, rel=1e-6)


def test_routh_failure_at_an_entry_is_explained_in_words(good):
    d = good.to_dict()
    e = d["entries"][11]  # v = 1.2
    assert e["speed_mps"] == pytest.approx(1.2)
    e["a"], e["b"], e["c"] = 0.95 / 1.2, 0.7, 1.2  # b·c = 0.84 < a·v = 0.95
    rep = check_table(gain_table_from_dict(_repole(d), "g.json"), NO_LAG)
    routh = [r for r in rep.failures if r.criterion == "routh" and r.where.startswith("entry")]
    assert len(routh) == 1
    assert routh[0].reason == ("entry v=1.20 m/s: b·c = 0.84 < a·v = 0.95, unstable above 1.06 m/s")
    assert rep.exit_code == 1


def test_speed_tolerance_fails_alone():
    # Gains stable at v = 1.0 but only up to 1.05 m/s (b c / a = 1.05): 5 % < 10 % headroom.
    # Everything else is relaxed so that only the fixed-gain speed interval decides.
    t = tune("cruise", "general", None, POLES, [0.5, 1.0, 1.5], 1.0)
    d = t.to_dict()
    d["entries"][1].update(a=1.0, b=1.05, c=1.0)
    table = gain_table_from_dict(_repole(d), "g.json")
    robot = dataclasses.replace(NO_LAG, control_period=1e-3)
    th = Thresholds(min_damping=0.0, delay=0.0, wheelbase_tolerance=0.0)
    rep = check_table(table, robot, th)
    assert _failed(rep) == {("entry", "speed_tolerance")}
    (f,) = rep.failures
    assert "unstable above 1.05 m/s" in f.reason and "0.9…1.1 m/s" in f.reason


def test_damping_fails_alone():
    t = tune("cruise", "general", None, [-1.0, -0.3 + 0.9j, -0.3 - 0.9j], SPEEDS, 1.0)
    rep = check_table(t, ROBOT)
    fails = _failed(rep)
    assert fails and all("damping" in crit for _, crit in fails)
    assert ("entry", "damping") in fails
    reason = next(r.reason for r in rep.failures if r.criterion == "damping")
    assert "damping ratio ζ = 0.3" in reason and "< 0.4" in reason


def test_decay_fails_alone_and_names_zero_dynamics():
    # Simple law: the zero-dynamics pole −v/L limits the decay at low speed.
    t = tune("cruise", "simple", None, [-2.0 + 1.0j, -2.0 - 1.0j], [0.2, 0.4, 0.6, 0.8], 1.0)
    rep = check_table(t, ROBOT, Thresholds(min_decay=0.5))
    fails = _failed(rep)
    assert fails and all("decay" in crit for _, crit in fails)
    entry_fail = [r for r in rep.failures if r.criterion == "decay" and r.where.startswith("e")]
    assert {round(r.speed, 2) for r in entry_fail} == {0.2, 0.4}
    assert all("zero-dynamics pole −v/L" in r.reason for r in entry_fail)
    # the pole is reported as such in the entry's pole list
    kinds = [p["kind"] for p in rep.entries[0]["poles"]]
    assert "zero dynamics −v/L" in kinds
    zd = next(p for p in rep.entries[0]["poles"] if p["kind"] == "zero dynamics −v/L")
    assert zd["re"] == pytest.approx(-0.2, rel=0.05)  # −v/L, shifted slightly by the lag


def test_passes_every_entry_but_fails_between_entries():
    t = tune("cruise", "general", None, [-0.3, -0.5, -0.5], [0.1, 1.5], 1.0)
    rep = check_table(t, ROBOT)
    fails = _failed(rep)
    assert fails and all(where == "schedule" for where, _ in fails)
    routh = next(r for r in rep.failures if r.criterion == "routh")
    (lo, hi) = routh.detail["unstable_ranges_mps"][0]
    assert 0.1 < lo < hi < 1.5
    assert "between entries 0.1 and 1.5 m/s" in routh.reason
    # independent: python-control poles of the lagged loop at the scheduled gains
    tau = ROBOT.steer_lag
    for v, unstable in ((0.5 * (lo + hi), True), (lo - 0.05, False), (hi + 0.05, False)):
        a, b, c = (float(x) for x in t.schedule(v))
        sys = ct.tf([c, b * v, a * v**2], np.polymul([1, 0, 0, 0], [tau, 1]))
        assert (ct.feedback(sys).poles().real.max() > 0) == unstable


def test_fails_only_in_discrete_time(good):
    slow = dataclasses.replace(ROBOT, control_period=1.0)
    rep = check_table(good, slow)
    fails = _failed(rep)
    assert fails and all(crit.startswith("discrete") for _, crit in fails)
    assert ("entry", "discrete_stability") in fails
    # independent: scipy ZOH of the physical plant with the general-law row at one entry
    from scipy.signal import cont2discrete

    v, a, b, c = 1.0, *(float(x) for x in good.schedule(1.0))
    tau = slow.steer_lag
    A = np.array([[0, v, 0, 0], [0, 0, v, 0], [0, 0, 0, 1], [0, 0, 0, -1 / tau]])
    B = np.array([[0], [0], [0], [1 / tau]])
    Phi, Gam, *_ = cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), 1.0)
    z = np.linalg.eigvals(Phi - Gam @ np.array([[a, b, c, 0.0]]))
    assert np.abs(z).max() > 1
    # at the default period the same table passes
    assert check_table(good, ROBOT).passed


def test_wheelbase_mismatch_fails_alone():
    # Distance-domain gains interpolate exactly (∝ v) and no lag: ζ = 0.8 everywhere, but a
    # plant wheelbase 2 % off lowers it: a threshold between the two fails only the mismatch.
    t = tune("cruise", "general", None, POLES, [0.0, 0.5, 1.0, 1.5], 1.0, "distance")
    robot = dataclasses.replace(NO_LAG, control_period=1e-4)
    rep = check_table(t, robot, Thresholds(min_damping=0.799, speed_tolerance=0.0))
    assert _failed(rep) == {("entry", "wheelbase_damping")}
    f = rep.failures[0]
    assert "plant wheelbase L′ = " in f.reason
    lp = f.detail["worst_wheelbase_m"]
    assert lp == pytest.approx(0.98, abs=1e-6) or lp == pytest.approx(1.02, abs=1e-6)
    # independent: numpy roots of the mismatched cubic s³ + c s² + b v/L′ s + a v²/L′
    v, a, b, c = 1.0, t.a[2], t.b[2], t.c[2]
    r = np.roots([1, c, b * v / lp, a * v**2 / lp])
    assert (-r.real / np.abs(r)).min() == pytest.approx(f.value, abs=1e-6)


def test_pose_delay_margin_gate(good):
    rep = check_table(good, ROBOT, Thresholds(delay=1.0))
    assert _failed(rep) == {("entry", "delay_margin_pose"), ("schedule", "delay_margin_pose")}
    f = rep.failures[0]
    assert "pose terms (ε, ξ) delayed" in f.reason and "< 1 s" in f.reason


def test_reverse_table_checks_both_directions():
    t = tune("manoeuvre", "general", None, POLES, [-0.5, -0.3, -0.1, 0.1, 0.3, 0.5], 1.0)
    rep = check_table(t, ROBOT)
    assert rep.passed
    wheres = {r.where for r in rep.results if r.where.startswith("schedule")}
    assert wheres == {"schedule forward", "schedule reverse"}
    interval = rep.entries[0]["stable_interval_mps"]
    assert interval[1] == 0.0 and interval[0] < -0.5


def test_thresholds_are_frozen_and_validated():
    th = Thresholds()
    assert (th.min_damping, th.min_decay, th.speed_tolerance) == (0.4, 0.0, 0.1)
    assert (th.wheelbase_tolerance, th.delay) == (0.02, 0.02)
    with pytest.raises(dataclasses.FrozenInstanceError):
        th.delay = 1.0
    with pytest.raises(TricycleInputError, match="delay"):
        Thresholds(delay=-1.0)
    with pytest.raises(TricycleInputError, match="min_damping"):
        Thresholds(min_damping=float("nan"))


def test_wheelbase_differs_from_robot_raises(good):
    other = dataclasses.replace(ROBOT, wheelbase=1.2)
    with pytest.raises(TricycleInputError, match="wheelbase_m"):
        check_table(good, other, source="g.json")
    rep = check_table(good, other, allow_wheelbase_mismatch=True)
    assert rep.robot["wheelbase_plant_m"] == 1.2


# ------------------------------------------------------------------ command line
def _run(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_pass_and_fail_exit_codes(tmp_path, good, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, good.to_dict())
    code, out, _ = _run(["check", str(path)], capsys)
    assert code == 0 and "PASS" in out and "DMpose>=0.02" in out
    code, out, _ = _run(["check", str(path), "--delay", "1.0"], capsys)
    assert code == 1 and "FAIL entry v=0.10 m/s" in out


def test_cli_json_output(tmp_path, good, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, good.to_dict())
    code, out, _ = _run(["check", str(path), "--format", "json", "--min-damping", "0.9"], capsys)
    assert code == 1
    rep = json.loads(out)
    assert rep["passed"] is False and rep["thresholds"]["min_damping"] == 0.9
    assert rep["n_failed"] == len(rep["failures"]) > 0
    assert {r["criterion"] for r in rep["results"] if not r["passed"]} >= {"damping"}
    row = rep["results"][0]
    assert set(row) >= {"where", "criterion", "value", "threshold", "passed", "reason"}
    assert len(rep["entries"]) == len(SPEEDS)


def test_cli_help_prints_every_default(capsys):
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    for text in (
        "(default: 0.4)",
        "(default: 0, i.e.",
        "(default: 0.1)",
        "(default: 0.02)",
        "(default: 0.02 = one control period",
        "(default: text)",
        "pyproject.toml",
    ):
        assert text in out


def test_cli_robot_lag_and_wheelbase(tmp_path, good, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, good.to_dict())
    # a very slow servo destabilises the loop: the lag from --robot is in every criterion
    robot = _robot_file(tmp_path, steer_lag_s=1.0)
    code, out, _ = _run(["check", str(path), "--robot", str(robot)], capsys)
    assert code == 1 and "servo lag τ = 1 s" in out
    robot = _robot_file(tmp_path, wheelbase_m=1.2)
    code, _, err = _run(["check", str(path), "--robot", str(robot)], capsys)
    assert code == 2 and str(path) in err and "wheelbase_m" in err


def _mutations(base):
    def missing(d):
        del d["variant"]

    def schema(d):
        d["schema"] = "tricycle-gains/0"

    def unsorted(d):
        d["entries"][0], d["entries"][1] = d["entries"][1], d["entries"][0]

    def duplicate(d):
        d["entries"][1]["speed_mps"] = d["entries"][0]["speed_mps"]

    def sign(d):
        d["entries"][2]["c"] = -0.5

    return {
        "missing field": (missing, "missing field 'variant'"),
        "wrong schema": (schema, "field 'schema'"),
        "unsorted speeds": (unsorted, "entries[1].speed_mps"),
        "duplicate speeds": (duplicate, "duplicate"),
        "sign violation": (sign, "entries[2].c"),
    }


@pytest.mark.parametrize(
    "case",
    [
        "missing field",
        "wrong schema",
        "unsorted speeds",
        "duplicate speeds",
        "sign violation",
        "NaN",
        "truncated JSON",
        "no such file",
    ],
)
def test_cli_malformed_tables_exit_2(case, tmp_path, good, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    d = json.loads(json.dumps(good.to_dict()))
    path = tmp_path / "gains.json"
    if case in _mutations(d):
        mutate, expect = _mutations(d)[case]
        mutate(d)
        path.write_text(json.dumps(d), encoding="utf-8")
    elif case == "NaN":
        text = json.dumps(d).replace(json.dumps(d["entries"][0]["a"]), "NaN", 1)
        path.write_text(text, encoding="utf-8")
        expect = "NaN"
    elif case == "truncated JSON":
        text = json.dumps(d, indent=2)
        path.write_text(text[: len(text) // 2], encoding="utf-8")
        expect = "invalid JSON at line"
    else:
        path = tmp_path / "absent.json"
        expect = "file not found"
    code, out, err = _run(["check", str(path)], capsys)
    assert code == 2, (case, out, err)
    assert str(path) in err and expect in err
    assert err.count("\n") == 1  # one line


def test_toml_config_from_pyproject_and_override(tmp_path, good, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, good.to_dict())
    (tmp_path / "pyproject.toml").write_text(
        '[project]\nname = "x"\n\n[tool.tricycle.check]\ndelay = 1.0\nmin-damping = 0.5\n',
        encoding="utf-8",
    )
    assert load_config() == {"delay": 1.0, "min_damping": 0.5}
    code, out, _ = _run(["check", str(path)], capsys)
    assert code == 1 and "pose delay margin >= 1 s" in out
    code, out, _ = _run(["check", str(path), "--delay", "0.05"], capsys)
    assert code == 0 and "damping >= 0.5" in out  # CLI wins, the rest stays from TOML


def test_toml_config_file_and_errors(tmp_path, good, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _write(tmp_path, good.to_dict())
    cfg = tmp_path / "gate.toml"
    cfg.write_text("min_decay = 0.9\n", encoding="utf-8")
    code, out, _ = _run(["check", str(path), "--config", str(cfg)], capsys)
    assert code == 1 and "decay rate" in out
    cfg.write_text("[tool.tricycle.check]\nmin-dampin = 0.5\n", encoding="utf-8")
    code, _, err = _run(["check", str(path), "--config", str(cfg)], capsys)
    assert code == 2 and str(cfg) in err and "min-dampin" in err
    cfg.write_text("[tool.tricycle.check]\ndelay = 'soon'\n", encoding="utf-8")
    code, _, err = _run(["check", str(path), "--config", str(cfg)], capsys)
    assert code == 2 and "tool.tricycle.check.delay" in err
    cfg.write_text("[tool.tricycle.check\n", encoding="utf-8")
    code, _, err = _run(["check", str(path), "--config", str(cfg)], capsys)
    assert code == 2 and "invalid TOML" in err
    code, _, err = _run(["check", str(path), "--min-damping", "2"], capsys)
    assert code == 2 and "min_damping" in err


def test_schedule_wheelbase_stability_is_exact_at_the_tolerance_ends():
    # Independent: numpy roots of τ s⁴ + s³ + c s² + b v/L′ s + a v²/L′ on a dense (v, L′) grid
    # (L′ not only at the ends: this also checks the monotonicity that the exact test relies on).
    t = tune("cruise", "general", None, [-0.3, -0.5, -0.5], [0.1, 1.5], 1.0)
    tol, tau = 0.3, ROBOT.steer_lag
    rep = check_table(t, ROBOT, Thresholds(wheelbase_tolerance=tol, min_damping=0.0))
    row = next(r for r in rep.results if r.criterion == "wheelbase_routh")
    ranges = row.detail["unstable_ranges_mps"]
    v = np.linspace(0.01, 1.65, 1200)
    a, b, c = t.schedule(v)
    unstable = np.zeros(v.size, dtype=bool)
    for lp in np.linspace(1 - tol, 1 + tol, 13):
        for i in range(v.size):
            poly = [tau, 1.0, c[i], b[i] * v[i] / lp, a[i] * v[i] ** 2 / lp]
            unstable[i] |= np.roots(poly).real.max() >= 0
    inside = np.zeros_like(unstable)
    for lo, hi in ranges:
        inside |= (v >= lo) & (v <= hi)
    assert unstable.any() and not row.passed
    assert np.array_equal(unstable, inside)
    # the mismatch widens the nominal unstable range
    nominal = next(r for r in rep.results if r.criterion == "routh" and r.where[0] == "s")
    (n_lo, n_hi) = nominal.detail["unstable_ranges_mps"][0]
    assert ranges[0][0] < n_lo and ranges[0][1] > n_hi


@pytest.mark.parametrize(
    "poles, speeds, delay",
    [
        (POLES, SPEEDS, 0.02),
        (POLES, SPEEDS, 0.6),  # between the whole-loop and the pose-only margins
        ([-0.3, -0.5, -0.5], [0.1, 1.5], 0.02),
        ([-3.0, -2.0 + 3.0j, -2.0 - 3.0j], [0.2, 0.6, 1.0], 0.02),
    ],
)
def test_python_control_engine_gives_the_same_report(poles, speeds, delay):
    t = tune("cruise", "general", None, poles, speeds, 1.0)
    th = Thresholds(delay=delay)
    ours = check_table(t, ROBOT, th)
    ref = check_table(t, ROBOT, th, margins="python-control")
    assert [r.passed for r in ours.results] == [r.passed for r in ref.results]
    for r1, r2 in zip(ours.results, ref.results, strict=True):
        assert r1.criterion == r2.criterion
        if np.isfinite(r1.value):
            assert r1.value == pytest.approx(r2.value, rel=1e-6, abs=1e-9), r1.criterion


def test_distance_domain_manoeuvre_with_standstill_entry():
    # Gains vanish at v = 0 (distance domain): the Routh boundaries at standstill must stay
    # exact in both directions (no spurious unstable sliver next to v = 0).
    poles = [-2.0, -1.6 + 1.2j, -1.6 - 1.2j]
    t = tune("manoeuvre", "general", None, poles, [-0.5, -0.25, 0.0, 0.25, 0.5], 1.0, "distance")
    rep = check_table(t, ROBOT)
    assert rep.passed, rep.to_text(verbose=False)
    for r in rep.results:
        if r.criterion in ("routh", "wheelbase_routh") and r.where.startswith("schedule"):
            assert r.detail["unstable_ranges_mps"] == []
    # independent: numpy roots of the lagged quartic at scheduled gains, close to and far from 0
    tau = ROBOT.steer_lag
    v = np.concatenate([-np.geomspace(1e-7, 0.55, 300), np.geomspace(1e-7, 0.55, 300)])
    a, b, c = t.schedule(v)
    worst = max(
        np.roots([tau, 1.0, c[i], b[i] * v[i], a[i] * v[i] ** 2]).real.max() for i in range(v.size)
    )
    assert worst < 0
    # decay per metre tends to a positive limit at standstill instead of 0
    dec = next(r for r in rep.results if r.criterion == "decay" and r.where == "schedule reverse")
    assert dec.value > 1.0


# ------------------------------------------------------------------ one configuration: CI, pytest
def _rows(results):
    """Result rows as comparable tuples, entry by entry and criterion by criterion."""
    return [(r["where"], r["criterion"], r["passed"], r["threshold"], r["value"]) for r in results]


def test_check_table_config_agrees_with_the_cli_entry_by_entry(tmp_path, good, capsys, monkeypatch):
    # The pose delay margin falls with speed: a configured delay between its smallest and
    # largest entry value fails some entries and passes others, so a run that ignored the
    # file (or read another one) could not give the same rows.
    dmp = [r.value for r in check_table(good, ROBOT).results if r.criterion == "delay_margin_pose"]
    delay = float(np.median(dmp))
    (tmp_path / "pyproject.toml").write_text(
        f'[project]\nname = "x"\n\n[tool.tricycle.check]\ndelay = {delay!r}\nmin-damping = 0.45\n',
        encoding="utf-8",
    )
    path = _write(tmp_path, good.to_dict())
    sub = tmp_path / "tests" / "deeper"
    sub.mkdir(parents=True)
    monkeypatch.chdir(sub)  # found upward, as pytest run from a subfolder would
    code, out, _ = _run(["check", str(path), "--format", "json"], capsys)
    cli = json.loads(out)
    api = check_table(load_gain_table(path), config=True, source=str(path)).to_dict()
    assert code == 1 and cli["thresholds"] == api["thresholds"]
    assert cli["thresholds"]["delay"] == delay and cli["thresholds"]["min_damping"] == 0.45
    assert _rows(api["results"]) == _rows(cli["results"])
    assert _rows(check_file(path, config=True).to_dict()["results"]) == _rows(cli["results"])
    gate = [r["passed"] for r in cli["results"] if r["criterion"] == "delay_margin_pose"]
    assert any(gate) and not all(gate)
    # the default reads no file: the defaults decide, whatever the pyproject.toml says
    default = check_table(load_gain_table(path), source=str(path)).to_dict()
    assert default["passed"] and _rows(default["results"]) != _rows(cli["results"])
    # an explicit file: the same as --config FILE, from any folder
    monkeypatch.chdir(tmp_path.parent)
    cfg = tmp_path / "pyproject.toml"
    code, out, _ = _run(["check", str(path), "--format", "json", "--config", str(cfg)], capsys)
    api = check_table(load_gain_table(path), config=cfg, source=str(path)).to_dict()
    assert _rows(api["results"]) == _rows(json.loads(out)["results"])


def test_check_table_config_errors(tmp_path, good, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(TypeError, match="not both"):
        check_table(good, thresholds=Thresholds(), config=True)
    with pytest.raises(TricycleInputError, match="file not found"):
        check_table(good, config=tmp_path / "missing.toml")
    (tmp_path / "pyproject.toml").write_text("[tool.tricycle.check]\nmin-dampin = 1\n", "utf-8")
    with pytest.raises(TricycleInputError, match="min-dampin"):
        check_table(good, config=True)
    check_table(good)  # config=False reads nothing, so the bad file is not an error


def test_find_pyproject_goes_upward_to_the_nearest(tmp_path, monkeypatch):
    inner = tmp_path / "a" / "b"
    inner.mkdir(parents=True)
    (tmp_path / "pyproject.toml").write_text("", encoding="utf-8")
    monkeypatch.chdir(inner)
    assert find_pyproject() == Path("..", "..", "pyproject.toml")
    assert find_pyproject(inner).resolve() == (tmp_path / "pyproject.toml").resolve()
    (tmp_path / "a" / "pyproject.toml").write_text("", encoding="utf-8")
    assert find_pyproject() == Path("..", "pyproject.toml")
    assert find_pyproject(Path("/")) in (None, Path("/pyproject.toml"))


def test_text_report_heads_every_column_with_the_criterion_in_words(good):
    text = check_table(good, ROBOT).to_text()
    lines = text.splitlines()
    rule = next(i for i, line in enumerate(lines) if set(line) == {"-"})
    head = lines[rule - 3 : rule]  # words (up to two lines), then the short header
    cols = [c for c in criteria.CRITERIA if c.column]
    step = (len(head[-1]) - len("  result") - 8) // len(cols)  # a space, then the column
    for k, c in enumerate(cols):
        cell = [line[8 + k * step : 8 + (k + 1) * step].strip() for line in head]
        assert " ".join(x for x in cell[:-1] if x) == c.name.replace("_", " ")
        assert cell[-1] == c.header(Thresholds())
    assert head[-1].split()[0] == "[m/s]" and head[-1].endswith("  result")
