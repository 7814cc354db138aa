"""Tests of validation.nlsys: the nonlinear closed loop as a python-control ``nlsys``.

Independent references: ``GainTable.to_ss`` (the linear loop of check's model) for
``control.linearize`` and for small-offset responses; the continuous loop of
design.frenet_loop (the law as a sympy expression, integrated by CasADi RK4); a world-frame
simulation written here (plant.kinematics pose rates, the controller's own projection on the
path, scipy's ``solve_ivp``); analytic steady states.
"""

import dataclasses
import math
from pathlib import Path

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.frenet_loop import continuous_closed_loop
from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.plant import kinematics, paths
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation.controllers import LawController, LawParams
from tricycle_workbench.validation.nlsys import closed_loop_nlsys, path_state
from tricycle_workbench.validation.scenarios import build_paths, named_scenario

REPO = Path(__file__).resolve().parents[1]
TIGHT = {"rtol": 1e-10, "atol": 1e-13}
CASES = [  # table, speed (the manoeuvre table forward and in reverse)
    ("gains_cruise", 0.45),
    ("gains_cruise_general", 0.45),
    ("gains_manoeuvre", 0.3),
    ("gains_manoeuvre", -0.25),
]


def _table(name):
    return load_gain_table(REPO / "validation" / "data" / f"{name}.json")


def _line(v, length=60.0):
    return paths.chain((0.0, 0.0), 0.0, [paths.line(length)], reverse=v < 0)


def _robot(lag):
    return dataclasses.replace(default_robot(), steer_lag=lag)


@pytest.mark.parametrize("name, v", CASES)
@pytest.mark.parametrize("lag", [0.0, 0.05, 0.12])
def test_linearisation_on_a_straight_line_is_to_ss(name, v, lag):
    t = _table(name)
    path = _line(v)
    sys = closed_loop_nlsys(t, path, v, robot=_robot(lag))
    x0 = path_state(t, path, s=5.0, robot=_robot(lag))
    lin = control.linearize(sys, x0, [0.0, 0.0])
    ref = t.to_ss(v, servo_lag=lag)
    n = ref.nstates
    assert sys.state_labels == [*ref.state_labels, "s"]
    assert (sys.input_labels, sys.output_labels) == (ref.input_labels, ref.output_labels)
    for got, want in ((lin.A[:n, :n], ref.A), (lin.B[:n], ref.B), (lin.C[:, :n], ref.C)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6 * max(1.0, np.abs(want).max()))
    np.testing.assert_allclose(lin.D, ref.D, atol=1e-6)
    # s does not feed back on a line; its own rate is v to second order
    assert np.max(np.abs(lin.A[:, n])) < 1e-6 and np.max(np.abs(lin.A[n])) < 1e-6
    assert np.max(np.abs(lin.C[:, n])) < 1e-6


@pytest.mark.parametrize("name, v", CASES)
def test_small_offsets_follow_the_linear_loop_to_second_order(name, v):
    """|nonlinear − linear| ≤ C e0²: it shrinks at least fourfold when e0 halves."""
    t = _table(name)
    path = _line(v)
    sys = closed_loop_nlsys(t, path, v)
    lin = t.to_ss(v)
    T = np.linspace(0.0, 15.0, 751)
    diffs = []
    for e0 in (0.02, 0.01, 0.005):
        x0 = path_state(t, path, eps=e0)
        nl = control.input_output_response(sys, T, 0.0, x0, solve_ivp_kwargs=TIGHT)
        li = control.forced_response(lin, T, 0.0, x0[:-1])
        assert np.max(np.abs(li.outputs[0])) >= 0.99 * e0  # it is a response, not zeros
        diffs.append(np.max(np.abs(nl.outputs - li.outputs)))
    assert diffs[0] < 0.01 * 0.02
    assert diffs[0] / diffs[1] > 3.5 and diffs[1] / diffs[2] > 3.5, diffs


def test_the_paper_track_leg_is_frenet_loops_continuous_loop():
    """Servo lag off, limits inactive: the loop of the closed_loop benchmark (law (20) as a
    sympy expression, CasADi RK4 at 1 ms) and this one (guidance_law, RK45) agree."""
    robot = default_robot()
    (path,) = build_paths(named_scenario("paper-track"), robot)
    t = _table("gains_cruise")
    g = math.asin(robot.wheelbase / 1.24)
    q0 = [0.11, -g, g, 0.0]  # 110 mm offset on the arc's steady reference
    tt, q = continuous_closed_loop(t, path, 0.2, q0, 24.0, dt=1e-3)
    sys = closed_loop_nlsys(t, path, 0.2, robot=robot, servo_lag=False)
    np.testing.assert_allclose(path_state(t, path, eps=0.11, servo_lag=False), q0, atol=1e-15)
    resp = control.input_output_response(sys, tt, 0.0, q0, solve_ivp_kwargs=TIGHT)
    diff = np.max(np.abs(resp.states - q.T), axis=1)
    # ε and s to 1e-9; ξ and γ to 5e-5 (the fixed 1 ms RK4 step across the arc's end, where
    # the feedforward jumps, is first order there: halving it halves this difference)
    assert diff[0] < 1e-9 and diff[3] < 1e-8 and max(diff[1], diff[2]) < 5e-5, diff
    assert np.max(np.abs(q[:, 0])) > 0.1  # a real transient


def _world_loop(table, path, v, robot):
    """ẏ of y = (x_O, y_O, ψ, γ, γ_cmd): the controller on the exact pose, the vehicle's servo."""
    ctrl = LawController(path, robot, table, LawParams())
    ctrl.reset(1)
    umax, gmax, tau = robot.steer_rate_max, robot.steer_max, robot.steer_lag

    def f(_t, y):
        out = ctrl.command(0.0, y[:1], y[1:2], y[2:3], y[3:4], np.array([v]))
        u = float(np.clip(out.u_cmd[0], -umax, umax))
        if abs(y[4]) >= gmax and u * y[4] > 0:
            u = 0.0
        xd, yd, psid = kinematics.pose_rates(y[2], y[3], v, robot.wheelbase)
        return [xd, yd, psid, float(np.clip((y[4] - y[3]) / tau, -umax, umax)), u]

    return f, ctrl


@pytest.mark.parametrize("name, v", [("gains_cruise", 0.5), ("gains_cruise_general", 0.5),
                                     ("gains_manoeuvre", -0.3)])  # fmt: skip
def test_an_arc_from_an_offset_matches_a_world_frame_simulation(name, v):
    """Frenet rates vs the pose integrated in the plane and projected by the controller."""
    t = _table(name)
    robot = default_robot()
    segs = [paths.line(1.0), paths.arc(2.0, 1.2), paths.line(2.0)]
    path = paths.chain((3.0, 1.0), 0.4, segs, reverse=v < 0)
    sys = closed_loop_nlsys(t, path, v, robot=robot)
    x0 = path_state(t, path, eps=0.05, robot=robot)
    # the same start in the plane: G at ε = 5 cm left of the path's start, along the path
    px, py = path.point(0.0)
    th = float(path.heading(0.0)) + (math.pi if v < 0 else 0.0)  # chassis-forward direction
    gx, gy = float(px) - 0.05 * math.sin(th), float(py) + 0.05 * math.cos(th)
    ell = float(t.guide_offset)
    y0 = [gx - ell * math.cos(th), gy - ell * math.sin(th), th, 0.0, 0.0]
    f, ctrl = _world_loop(t, path, v, robot)
    T = np.linspace(0.0, 7.0, 141)
    sol = solve_ivp(f, (0.0, T[-1]), y0, t_eval=T, rtol=1e-9, atol=1e-12)
    ctrl.reset(T.size)
    eps_world = ctrl.errors(sol.y[0], sol.y[1], sol.y[2]).lateral  # vectorised over samples
    resp = control.input_output_response(sys, T, 0.0, x0, solve_ivp_kwargs=TIGHT)
    assert np.max(np.abs(resp.outputs[0] - eps_world)) < 2e-6
    np.testing.assert_allclose(resp.outputs[2], sol.y[3], atol=2e-6)  # γ
    assert np.max(np.abs(resp.outputs[2])) > 0.2  # the arc was steered


@pytest.mark.parametrize("name", ["gains_cruise", "gains_cruise_general"])
def test_the_steady_arc_reference_is_an_equilibrium(name):
    t = _table(name)
    path = paths.chain((0.0, 0.0), 0.0, [paths.arc(2.0, 2.0)])
    sys = closed_loop_nlsys(t, path, 0.5)
    x0 = path_state(t, path, s=0.0)
    assert abs(x0[2] - math.asin(t.wheelbase / 2.0)) < 1e-12  # sin γ = κ L for C
    resp = control.input_output_response(sys, np.linspace(0, 7, 71), 0.0, x0,
                                         solve_ivp_kwargs=TIGHT)  # fmt: skip
    assert np.max(np.abs(resp.outputs[0])) < 1e-9
    assert np.max(np.abs(resp.states[:-1] - x0[:-1, None])) < 1e-9


@pytest.mark.parametrize("name", ["gains_cruise", "gains_cruise_general", "gains_manoeuvre"])
def test_a_constant_rate_disturbance_leaves_eps_d_over_a(name):
    """Nonlinear steady state with d: ξ = γ = 0 and the law's −a ε cancels d, so ε = d/a."""
    t = _table(name)
    v, d = 0.5, 0.01
    path = _line(v)
    sys = closed_loop_nlsys(t, path, v)
    a = float(np.asarray(t.schedule(v)[0]))
    T = np.linspace(0.0, 80.0, 801)
    resp = control.input_output_response(sys, T, [np.zeros_like(T), np.full_like(T, d)],
                                         path_state(t, path), solve_ivp_kwargs=TIGHT)  # fmt: skip
    assert resp.outputs[0][-1] == pytest.approx(d / a, rel=1e-6)
    assert resp.outputs[3][-1] == pytest.approx(-d, rel=1e-6)


def test_a_reference_step_is_tracked_and_the_limits_hold():
    t = _table("gains_cruise_general")
    robot = default_robot()
    path = _line(1.0)
    sys = closed_loop_nlsys(t, path, 1.0, robot=robot)
    T = np.linspace(0.0, 20.0, 2001)
    resp = control.input_output_response(sys, T, [np.ones_like(T), 0 * T], path_state(t, path),
                                         solve_ivp_kwargs=TIGHT)  # fmt: skip
    u, gamma = resp.outputs[3], resp.outputs[2]
    assert resp.outputs[0][-1] == pytest.approx(1.0, abs=1e-4)  # a 1 m lane change
    assert np.max(np.abs(u)) == pytest.approx(robot.steer_rate_max, rel=1e-9)  # saturated
    assert np.max(np.abs(np.diff(gamma) / np.diff(T))) <= robot.steer_rate_max * (1 + 1e-6)
    assert np.max(np.abs(gamma)) < robot.steer_max
    # the linear loop, unlimited, asks for more than the actuator can give
    lin = control.forced_response(t.to_ss(1.0), T, [np.ones_like(T), 0 * T])
    assert np.max(np.abs(lin.outputs[3])) > 1.5 * robot.steer_rate_max


def test_bad_arguments_are_refused():
    t = _table("gains_cruise")
    fwd = _line(0.5)
    with pytest.raises(TricycleInputError, match="speed"):
        closed_loop_nlsys(t, fwd, -0.5)
    with pytest.raises(TricycleInputError, match="speed"):
        closed_loop_nlsys(t, fwd, float("nan"))
    with pytest.raises(TricycleInputError, match="wheelbase"):
        closed_loop_nlsys(t, fwd, 0.5, robot=dataclasses.replace(default_robot(), wheelbase=1.3))
    with pytest.raises(TricycleInputError, match="curvature_compensation"):
        closed_loop_nlsys(_table("gains_cruise_general"), fwd, 0.5,
                          params=LawParams(curvature_compensation=True))  # fmt: skip
    with pytest.raises(TricycleInputError, match="simple"):
        closed_loop_nlsys(t, _line(-0.5), -0.5)  # the simple law in reverse
    with pytest.raises(TricycleInputError, match="servo_lag"):
        closed_loop_nlsys(t, fwd, 0.5, servo_lag=-1.0)
