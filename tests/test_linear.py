"""Tests of design.linear's gain-table systems (``GainTable.to_ss`` / ``to_tf``) and of the
python-control page of the documentation.

Independent references: the table's recorded poles (closed form of design.placement), the
closed-loop poles of ``tricycle check``'s report and of its LoopModel (coefficients lambdified
from the symbolic derivation), a loop written out by hand in this file and integrated with
scipy's ``solve_ivp``, the analytic transfer function of law (11) and analytic DC gains.
"""

import contextlib
import io
import re
from pathlib import Path

import control
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.check import check_table
from tricycle_workbench.design.gains import load_gain_table, tune
from tricycle_workbench.design.linear import (
    TABLE_INPUTS,
    TABLE_OUTPUTS,
    servo_lag_value,
    table_ss,
    table_tf,
)
from tricycle_workbench.design.robustness import LoopModel
from tricycle_workbench.plant.robot import default_robot

REPO = Path(__file__).resolve().parents[1]
TABLES = ("gains_cruise", "gains_cruise_general", "gains_manoeuvre")


def _table(name):
    return load_gain_table(REPO / "validation" / "data" / f"{name}.json")


def _match(p, q, tol):
    """The pole sets agree: equal monic polynomials to ``tol`` relative to their coefficients.

    (Polynomials, not roots: a double root — the simple law's −v/L on a design pole — is
    ill-conditioned, its computed copies differ by ~√eps while the polynomial is exact.)
    """
    cp, cq = np.poly(np.asarray(p, complex)), np.poly(np.asarray(q, complex))
    assert cp.shape == cq.shape, (p, q)
    err = np.max(np.abs(cp - cq)) / max(1.0, np.max(np.abs(cq)))
    assert err <= tol, (p, q, err)


@pytest.mark.parametrize("name", TABLES)
def test_poles_without_lag_are_the_tables_poles_at_every_entry(name):
    t = _table(name)
    for i, v in enumerate(t.speeds):
        if v == 0:
            continue
        sys = t.to_ss(float(v), servo_lag=False)
        assert sys.nstates == 3
        _match(sys.poles(), t.poles[i], 1e-8)


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(TABLES), st.floats(0.0, 1.0), st.booleans())
def test_poles_between_entries_are_checks_loop_at_the_scheduled_gains(name, frac, lag):
    """Between entries the gains are the schedule's; the poles those of check's LoopModel."""
    t = _table(name)
    lo = max(float(t.speeds[0]), -1.5)
    v = lo + frac * (float(t.speeds[-1]) - lo)
    if abs(v) < 1e-3:
        v = 0.05
    tau = 0.05 if lag else 0.0
    a, b, c = t.schedule(v)
    model = LoopModel(t.variant, float(t.wheelbase), tau)
    want = model.metrics(a, b, 0.0 if c is None else c, v, which={"poles"})["poles"]
    _match(t.to_ss(v, servo_lag=tau).poles(), want, 1e-7)


@pytest.mark.parametrize("name", ["gains_cruise", "gains_manoeuvre"])
def test_poles_with_the_lag_are_the_check_reports_poles(name):
    t = _table(name)
    report = check_table(t)  # the default robot's servo lag, as to_ss(servo_lag=True)
    moving = [v for v in t.speeds if v != 0]
    assert len(report.entries) == len(moving)
    for entry in report.entries:
        got = t.to_ss(entry["speed_mps"]).poles()
        want = [complex(p["re"], p["im"]) for p in entry["poles"]]
        assert len(got) == 4
        _match(got, want, 1e-7)


def _hand_loop(variant, a, b, c, v, L, tau, lp):
    """ẋ of (ε_O, ξ, γ, γ̇) with a reference r and a disturbance d, the laws written out.

    ε_O' = v ξ, ξ' = (v/L′) γ, servo γ̈ = (u + d − γ̇)/τ (γ' = u + d without lag); the laws
    (11), (12), (20) linearised by hand from their definitions (SPEC §4), guide ε − r.
    """

    def law(x, r):
        eps_o, xi, g = x[0], x[1], x[2]
        if variant == "11":
            return -a * (eps_o - r) - b * xi - c * g
        if variant == "12":
            return -a * (eps_o + L * xi - r) - (b - a * L) * xi - c * g
        if variant == "20":
            return -a * (eps_o + L * xi - r) - b * (xi + g) - v / L * g
        raise AssertionError(variant)

    def f(_t, x, r, d):
        u = law(x, r) + d
        dx = [v * x[1], v / lp * x[2]]
        if tau > 0:
            return [*dx, x[3], (u - x[3]) / tau]
        return [*dx, u]

    return f


@pytest.mark.parametrize("name, v", [(n, 0.45) for n in TABLES] + [("gains_manoeuvre", -0.25)])
@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_step_responses_of_tf_ss_and_a_hand_written_loop_agree(name, v, tau):
    t = _table(name)
    lp = 1.05 * float(t.wheelbase)  # a wheelbase mismatch as well
    ell = float(t.guide_offset)
    a, b, c = (None if g is None else float(np.asarray(g)) for g in t.schedule(v))
    T = np.linspace(0.0, 12.0, 601)
    sys = t.to_ss(v, servo_lag=tau, wheelbase_plant=lp)
    f = _hand_loop(t.variant, a, b, c, v, float(t.wheelbase), tau, lp)
    n = 4 if tau > 0 else 3
    for inp, r, d in (("eps_ref", 1.0, 0.0), ("gamma_dot_dist", 0.0, 1.0)):
        sol = solve_ivp(f, (0, T[-1]), np.zeros(n), t_eval=T, args=(r, d), rtol=1e-11, atol=1e-13)
        eps_hand = sol.y[0] + ell * sol.y[1]
        ss_step = control.step_response(sys["eps", inp], T).outputs
        tf = t.to_tf(v, input=inp, servo_lag=tau, wheelbase_plant=lp)
        tf_step = control.step_response(tf, T).outputs
        scale = max(1.0, np.max(np.abs(eps_hand)))
        assert np.max(np.abs(ss_step - eps_hand)) < 1e-7 * scale
        assert np.max(np.abs(tf_step - eps_hand)) < 1e-6 * scale
        # DC gains: a constant reference is tracked; a rate disturbance d leaves ε = d / a
        want = 1.0 if inp == "eps_ref" else 1.0 / a
        assert control.dcgain(tf) == pytest.approx(want, rel=1e-9)
        assert control.dcgain(sys["eps", inp]) == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_law_11_transfer_function_is_the_closed_form(tau):
    """Guide O, law (11): ε/ε_ref = p0 / (τ s⁴ + s³ + p2 s² + p1 s + p0), (1, c, bv/L, av²/L)."""
    t = _table("gains_manoeuvre")
    v = 0.37
    a, b, c = (float(np.asarray(g)) for g in t.schedule(v))
    L = float(t.wheelbase)
    p2, p1, p0 = c, b * v / L, a * v * v / L
    w = np.array([0.03, 0.3, 1.0, 3.0, 30.0])
    s = 1j * w
    want = p0 / (tau * s**4 + s**3 + p2 * s**2 + p1 * s + p0)
    tf = t.to_tf(v, servo_lag=tau)
    np.testing.assert_allclose(tf(s), want, rtol=1e-10)
    got = np.squeeze(t.to_ss(v, servo_lag=tau)["eps", "eps_ref"](s))
    np.testing.assert_allclose(got, want, rtol=1e-9)


def test_outputs_are_the_documented_combinations_of_the_states():
    t = _table("gains_cruise")
    sys = t.to_ss(0.8)
    assert sys.state_labels == ["eps", "xi", "gamma", "gamma_cmd"]
    assert sys.input_labels == list(TABLE_INPUTS)
    assert sys.output_labels == list(TABLE_OUTPUTS)
    x = np.array([0.1, -0.02, 0.03, 0.05])
    y = sys.C @ x + sys.D @ np.array([0.04, 0.0])
    a, b = (float(np.asarray(g)) for g in t.schedule(0.8)[:2])
    L = float(t.wheelbase)
    # law (20) at C: u = −a (ε_C − r) − b ξ_r − (v/L) γ
    u = -a * (0.1 - 0.04) - b * (-0.02 + 0.03) - 0.8 / L * 0.03
    np.testing.assert_allclose(y, [0.1, 0.01, 0.03, u], rtol=1e-12)
    # the servo: γ' = (γ_cmd − γ)/τ, γ_cmd' = u + d
    tau = default_robot().steer_lag
    dx = sys.A @ x + sys.B @ np.array([0.04, 0.2])
    assert dx[2] == pytest.approx((0.05 - 0.03) / tau)
    assert dx[3] == pytest.approx(u + 0.2)


def test_servo_lag_argument():
    assert servo_lag_value(True) == default_robot().steer_lag
    assert servo_lag_value(False) == 0.0
    assert servo_lag_value(0.12) == 0.12
    for bad in (-0.1, float("nan"), "slow", None):
        with pytest.raises(TricycleInputError, match="servo_lag"):
            servo_lag_value(bad)


def test_bad_speeds_and_names_are_refused():
    cruise, manoeuvre = _table("gains_cruise"), _table("gains_manoeuvre")
    with pytest.raises(TricycleInputError, match="speed"):
        cruise.to_ss(0.0)
    with pytest.raises(TricycleInputError, match="direction"):
        cruise.to_ss(-0.3)  # a cruise table has no reverse entries
    only_forward = tune("cruise", "general", None, [-1, -1.2, -1.4], [0.5, 1.0], 1.0)
    with pytest.raises(TricycleInputError, match="direction"):
        only_forward.to_ss(-0.5)
    assert manoeuvre.to_ss(-0.3, servo_lag=False).nstates == 3
    with pytest.raises(TricycleInputError, match="input"):
        table_tf(cruise, 0.5, input="lane")
    with pytest.raises(TricycleInputError, match="output"):
        table_tf(cruise, 0.5, output="eps_O")
    with pytest.raises(TricycleInputError, match="wheelbase_plant"):
        table_ss(cruise, 0.5, wheelbase_plant=0.0)


# --- docs/python-control.md: every code block runs and prints what the page shows ---------

DOC = REPO / "docs" / "python-control.md"
_BLOCK = re.compile(r"```python\n(.*?)```\n(?:\n((?:    [^\n]*\n|\n)+))?", re.S)


def doc_blocks(text):
    """``[(code, expected output or None)]``: each python block and the indented block after."""
    out = []
    for m in _BLOCK.finditer(text):
        shown = m.group(2)
        if shown is not None:
            lines = [ln[4:] for ln in shown.rstrip("\n").split("\n")]
            shown = "\n".join(lines).strip("\n")
        out.append((m.group(1), shown))
    return out


def test_the_doc_extractor_finds_blocks_and_outputs():
    text = "x\n```python\nprint(1)\n```\n\n    1\n\n```python\ny = 2\n```\nprose\n"
    assert doc_blocks(text) == [("print(1)\n", "1"), ("y = 2\n", None)]


def test_python_control_page_examples_run_and_print_what_it_shows(monkeypatch):
    matplotlib.use("Agg")
    monkeypatch.chdir(REPO)
    blocks = doc_blocks(DOC.read_text(encoding="utf-8"))
    assert len(blocks) >= 5
    names = {}
    for code, shown in blocks:
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            exec(compile(code, str(DOC), "exec"), names)  # the page's own code
        if shown is not None:
            assert buf.getvalue().strip("\n") == shown, code
    plt.close("all")
    for used in ("step_response", "bode_plot", "input_output_response"):
        assert any(used in code for code, _ in blocks), used
