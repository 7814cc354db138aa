"""Tests of tricycle_workbench.validation.controllers (our laws) against independent computations.

- Straight line: the Jacobian of ``command`` (central differences, pose mapped from the error
  state) composed with ``design.derivation.plant_matrices`` has the poles requested from
  ``tricycle_workbench.design.gains.tune`` (roots of the requested set, not of our code).
- Steady arc: the closed loop of ``command`` with geometrically computed errors (projection on
  a circle written here) has the κ-dependent poles of ``design.curvature``; for the general
  law those differ from the straight-line ones.
- Nonlinear closed loops with ``plant.vehicle.step`` (exact pose, no localizer): reverse sign
  conventions, arc tracking with the feedforward, saturation.
"""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design import curvature
from tricycle_workbench.design.derivation import plant_matrices
from tricycle_workbench.design.gains import tune
from tricycle_workbench.plant import paths, vehicle
from tricycle_workbench.plant.robot import Robot, default_robot
from tricycle_workbench.validation.controller_factory import make_controller
from tricycle_workbench.validation.controllers import (
    Controller,
    ControlOutput,
    LawParams,
    saturate_rate,
)

ROBOT = default_robot()
L = ROBOT.wheelbase
GEN_POLES = [-1.0, -0.8 + 0.6j, -0.8 - 0.6j]
SIMPLE_POLES = [-1.2 + 0.9j, -1.2 - 0.9j]


def _close(p, q, tol):
    p, q = np.asarray(p, dtype=complex), np.asarray(q, dtype=complex)
    err = min(np.max(np.abs(p[list(perm)] - q)) for perm in itertools.permutations(range(3)))
    assert err < tol, (p, q)


def _table(mode, law, variant, speeds, domain="time"):
    poles = GEN_POLES if law == "general" else SIMPLE_POLES
    return tune(mode, law, variant, poles, speeds, ROBOT, domain)


def _straight(reverse):
    if reverse:  # travelled towards −x: the chassis-forward direction is +x
        return paths.chain((30.0, 0.0), math.pi, [paths.line(30.0)], reverse=True)
    return paths.chain((0.0, 0.0), 0.0, [paths.line(30.0)])


def _linear_feedback(ctrl, v, x0=12.0, h=1e-6):
    """K with u = −K (ε_O, ξ, γ), by central differences of ctrl.command."""
    base = np.zeros(3)
    rows = []
    for i in range(3):
        d = np.zeros(3)
        d[i] = h
        states = np.stack([base + d, base - d])
        ctrl.reset(2)
        out = ctrl.command(0.0, np.full(2, x0), states[:, 0], states[:, 1], states[:, 2],
                           np.full(2, v))  # fmt: skip
        rows.append((out.u_cmd[0] - out.u_cmd[1]) / (2 * h))
    return -np.array(rows)


@pytest.mark.parametrize(
    ("mode", "law", "variant", "v", "reverse"),
    [
        ("manoeuvre", "general", "11", 0.3, False),
        ("manoeuvre", "general", "11", -0.3, True),
        ("manoeuvre", "general", "11", -0.45, True),  # between entries: interpolated gains
        ("cruise", "general", "12", 1.0, False),
        ("cruise", "general", "13", 0.5, False),
        ("cruise", "simple", "20", 0.2, False),
        ("cruise", "simple", "21", 0.8, False),
        ("cruise", "simple", "22", 0.5, False),
    ],
)
def test_linearised_closed_loop_has_the_designed_poles(mode, law, variant, v, reverse):
    speeds = [-0.5, -0.3, 0.3, 0.5] if mode == "manoeuvre" else [0.2, 0.5, 0.8, 1.0]
    if variant == "11" and v == -0.45:
        speeds = [-0.5, -0.4, 0.4, 0.5]
    table = _table(mode, law, variant, speeds)
    ctrl = make_controller("law", _straight(reverse), ROBOT, gains=table)
    assert isinstance(ctrl, Controller)
    K = _linear_feedback(ctrl, v)
    A, B = plant_matrices(v, L)
    poles = np.linalg.eigvals(A - B @ K[None, :])
    if law == "general" and v == -0.45:
        # schedule rule: gains linear in v between entries (SPEC §10), formulas of SPEC §4.1
        lam, sig2, w2 = 1.0, 0.8, 0.8**2 + 0.6**2
        gain_a = [L * lam * w2 / vv**2 for vv in (-0.5, -0.4)]
        gain_b = [L * (2 * sig2 * lam + w2) / vv for vv in (-0.5, -0.4)]
        a_i, b_i = (np.mean(g) for g in (gain_a, gain_b))  # v = −0.45 is the midpoint
        expected = np.roots([1.0, lam + 2 * sig2, b_i * v / L, a_i * v**2 / L])
    elif law == "general":
        expected = GEN_POLES  # time-domain design: the same poles at every speed
    else:
        expected = [*SIMPLE_POLES, -v / L]  # plus the zero-dynamics pole (24)
    _close(poles, expected, 1e-5)


def test_distance_domain_poles_scale_with_speed():
    table = tune("manoeuvre", "general", "11", [-1.0, -0.8 + 0.6j, -0.8 - 0.6j],
                 [-0.5, 0.0, 0.5], ROBOT, "distance")  # fmt: skip
    for v, rev in ((0.25, False), (-0.4, True)):
        ctrl = make_controller("law", _straight(rev), ROBOT, gains=table)
        K = _linear_feedback(ctrl, v)
        A, B = plant_matrices(v, L)
        _close(np.linalg.eigvals(A - B @ K[None, :]), np.array(GEN_POLES) * abs(v), 1e-5)


# --- steady arc --------------------------------------------------------------------------

R_ARC = 2.0


def _arc_path(kappa_sign=1.0, reverse=False):
    # circle of radius R centred at the origin
    if not reverse:
        return paths.chain((0.0, -R_ARC * kappa_sign), 0.0, [paths.arc(R_ARC, kappa_sign * 4.0)])
    # reverse: travelled clockwise, chassis-forward counter-clockwise (κ_fwd = +1/R)
    return paths.chain((R_ARC, 0.0), -math.pi / 2, [paths.arc(R_ARC, -4.0)], reverse=True)


def _errors(pose, l, kappa):
    x, y, psi, gamma = pose
    gx, gy = x + l * math.cos(psi), y + l * math.sin(psi)
    sig = math.copysign(1.0, kappa)
    r, phi = math.hypot(gx, gy), math.atan2(gy, gx)
    xi = (psi - (phi + sig * math.pi / 2) + math.pi) % (2 * math.pi) - math.pi
    return np.array([sig * (1 / abs(kappa) - r), xi, gamma])


def _pose(err, l, kappa, phi):
    eps, xi, gamma = err
    sig = math.copysign(1.0, kappa)
    r = 1 / abs(kappa) - sig * eps
    psi = phi + sig * math.pi / 2 + xi
    return np.array(
        [r * math.cos(phi) - l * math.cos(psi), r * math.sin(phi) - l * math.sin(psi), psi, gamma]
    )


def _arc_jacobian(ctrl, err0, l, kappa, v, phi, h=1e-4, ht=1e-5):
    def rates(err):
        pose = _pose(err, l, kappa, phi)
        ctrl.reset(1)
        u = ctrl.command(0.0, *(np.array([q]) for q in pose), np.array([v])).u_cmd[0]
        _x, _y, psi, g = pose
        f = np.array([v * math.cos(g) * math.cos(psi), v * math.cos(g) * math.sin(psi),
                      v / L * math.sin(g), u])  # fmt: skip
        return (_errors(pose + ht * f, l, kappa) - _errors(pose - ht * f, l, kappa)) / (2 * ht)

    cols = []
    for i in range(3):
        d = np.zeros(3)
        d[i] = h
        cols.append((rates(err0 + d) - rates(err0 - d)) / (2 * h))
    assert np.max(np.abs(rates(err0))) < 1e-7  # the references make the arc an equilibrium
    return np.array(cols).T


@pytest.mark.parametrize(
    ("variant", "v", "sign", "reverse"),
    [
        ("11", 0.4, 1.0, False),
        ("11", 0.4, -1.0, False),
        ("11", -0.3, 1.0, True),
        ("12", 0.8, 1.0, False),
        ("13", 0.6, -1.0, False),
    ],
)
def test_general_law_on_arc_has_curvature_predicted_poles(variant, v, sign, reverse):
    mode = "manoeuvre" if variant == "11" else "cruise"
    speeds = [-0.5, -0.3, 0.3, 0.5] if mode == "manoeuvre" else [0.2, 0.6, 0.8, 1.0]
    table = _table(mode, "general", variant, speeds)
    path = _arc_path(sign, reverse)
    ctrl = make_controller("law", path, ROBOT, gains=table)
    kappa = sign / R_ARC
    l = 0.0 if variant == "11" else L
    g0, x0 = (
        (math.atan(kappa * L), 0.0) if l == 0 else (math.asin(kappa * L), -math.asin(kappa * L))
    )
    phi = -math.pi / 2 + 0.3 if not reverse else -0.3
    if sign < 0:
        phi = math.pi / 2 - 0.3
    jac = _arc_jacobian(ctrl, np.array([0.0, x0, g0]), l, kappa, v, phi)
    a, b, c = table.schedule(np.array([v]))
    predicted = curvature.arc_poles(variant, a[0], b[0], c[0], v, L, kappa)
    _close(np.linalg.eigvals(jac), predicted, 1e-4)
    assert np.max(np.abs(np.sort_complex(predicted) - np.sort_complex(GEN_POLES))) > 1e-3
    # with curvature compensation the straight-line poles of the scheduled gains are restored
    ctrl2 = make_controller("law", path, ROBOT, gains=table,
                            params=LawParams(curvature_compensation=True))  # fmt: skip
    straight = np.roots([1.0, c[0], b[0] * v / L, a[0] * v**2 / L])  # eq. (17), κ = 0
    _close(np.linalg.eigvals(_arc_jacobian(ctrl2, np.array([0.0, x0, g0]), l, kappa, v, phi)),
           straight, 1e-4)  # fmt: skip


def test_simple_law_on_arc_is_kappa_independent():
    table = _table("cruise", "simple", "20", [0.2, 0.5])
    v, kappa = 0.5, 1 / R_ARC
    ctrl = make_controller("law", _arc_path(), ROBOT, gains=table)
    g0 = math.asin(kappa * L)
    jac = _arc_jacobian(ctrl, np.array([0.0, -g0, g0]), L, kappa, v, -math.pi / 2 + 0.3)
    _close(np.linalg.eigvals(jac), [*SIMPLE_POLES, -v / L * math.cos(g0)], 1e-4)


# --- nonlinear closed loops --------------------------------------------------------------


def _simulate(ctrl, state, v_cmd, seconds, robot=ROBOT):
    n = state.x.size
    ctrl.reset(n)
    outs = []
    for k in range(round(seconds / robot.control_period)):
        out = ctrl.command(k * robot.control_period, state.x, state.y, state.psi, state.gamma,
                           state.v)  # fmt: skip
        outs.append(out)
        state = vehicle.step(robot, state, v_cmd, out.u_cmd, substeps=4)
    return state, outs


def test_reverse_vehicle_left_of_path_is_steered_back():
    table = _table("manoeuvre", "general", "11", [-0.5, -0.3, 0.3, 0.5])
    path = _straight(reverse=True)
    ctrl = make_controller("law", path, ROBOT, gains=table)
    # O 0.2 m to the LEFT of the chassis-forward direction (+x): y = +0.2; moving in −x
    st0 = vehicle.initial_state(25.0, 0.2, 0.0, 0.0, v=-0.3)
    first = ctrl.command(0.0, st0.x, st0.y, st0.psi, st0.gamma, st0.v)
    assert first.lateral[0] == pytest.approx(0.2, abs=1e-9)
    assert first.u_cmd[0] < 0  # γ̇ = −a ε with a > 0 (SPEC §4.1)
    st1, _outs = _simulate(ctrl, st0, -0.3, 25.0)
    assert st1.x[0] < 25.0 - 6.0  # it did travel backwards
    assert abs(st1.y[0]) < 0.005 and abs(st1.psi[0]) < 0.01


def test_simple_law_tracks_the_paper_arc_with_feedforward():
    table = _table("cruise", "simple", "20", [0.1, 0.2, 0.5])
    path = paths.paper_track()
    ctrl = make_controller("law", path, ROBOT, gains=table)
    x0, y0 = path.point(np.array([0.0]))
    # start on the path (C on it, steering at the arc reference): stays within 0.5 mm
    g0 = math.asin(L / 1.24)
    psi0 = path.heading(np.array([0.0]))[0] - g0
    st0 = vehicle.initial_state(x0[0] - L * math.cos(psi0), y0[0] - L * math.sin(psi0), psi0,
                                g0, v=0.2)  # fmt: skip
    _, outs = _simulate(ctrl, st0, 0.2, 8.0)  # 1.6 m of the 1.95 m arc
    lat = np.array([o.lateral[0] for o in outs])
    assert np.max(np.abs(lat)) < 5e-4
    # the paper's linear variant settles off the path by the predicted equilibrium offset
    ctrl_lin = make_controller("law", path, ROBOT, gains=table, params=LawParams(exact=False))
    _, outs = _simulate(ctrl_lin, st0, 0.2, 9.0)
    a = table.schedule(np.array([0.2]))[0][0]
    eps_eq, _ = curvature.simple_law_arc_equilibrium(1 / 1.24, a, 0.2, L)
    assert outs[-1].lateral[0] == pytest.approx(eps_eq, abs=0.2 * abs(eps_eq))


def test_done_flag_at_path_end():
    table = _table("cruise", "general", "12", [0.5, 1.0])
    path = paths.chain((0.0, 0.0), 0.0, [paths.line(2.0)])
    ctrl = make_controller("law", path, ROBOT, gains=table)
    out = ctrl.command(0.0, np.array([0.0, 1.5]), np.zeros(2), np.zeros(2), np.zeros(2),
                       np.full(2, 0.5))  # fmt: skip
    assert isinstance(out, ControlOutput)
    assert list(out.done) == [False, True]  # C is at 1.0 m and 2.5 m


def test_saturation_keeps_gamma_within_limits_in_closed_loop():
    robot = Robot(steer_max=math.radians(30.0), steer_rate_max=math.radians(20.0), steer_lag=0.0)
    table = tune("manoeuvre", "general", "11", GEN_POLES, [0.3, 0.5], robot, "time")
    ctrl = make_controller("law", _straight(False), robot, gains=table)
    st0 = vehicle.initial_state(2.0, np.array([1.5, -1.5]), 0.0, 0.0, v=0.5)
    _, outs = _simulate(ctrl, st0, 0.5, 6.0, robot)
    u = np.array([o.u_cmd for o in outs])
    assert np.max(np.abs(u)) <= robot.steer_rate_max + 1e-12
    gam = np.cumsum(u, axis=0) * robot.control_period  # γ with no lag = integral of u
    assert np.max(np.abs(gam)) <= robot.steer_max + 1e-9
    assert np.any([o.saturated for o in outs])


@settings(max_examples=100, deadline=None)
@given(u=st.floats(-50, 50), g=st.floats(-1.6, 1.6))
def test_saturate_rate_properties(u, g):
    out, sat = saturate_rate(np.array([u]), np.array([g]), ROBOT)
    assert abs(out[0]) <= ROBOT.steer_rate_max + 1e-12
    nxt = g + out[0] * ROBOT.control_period
    if abs(g) <= ROBOT.steer_max:
        assert abs(nxt) <= ROBOT.steer_max + 1e-12
    else:  # outside the limit (encoder bias): moves back towards it as fast as allowed
        assert abs(nxt) < abs(g)
    assert sat[0] == (out[0] != u)


def test_simple_law_refuses_reverse():
    table = _table("cruise", "simple", "20", [0.2, 0.5])
    with pytest.raises(TricycleInputError, match="reverse"):
        make_controller("law", _straight(reverse=True), ROBOT, gains=table)
    ctrl = make_controller("law", _straight(False), ROBOT, gains=table)
    with pytest.raises(TricycleInputError, match="v_meas"):
        ctrl.command(0.0, np.array([3.0]), np.zeros(1), np.zeros(1), np.zeros(1),
                     np.array([-0.2]))  # fmt: skip
    # a measured speed within the tolerance of zero is accepted (noise at a stop)
    ctrl.command(0.0, np.array([3.0]), np.zeros(1), np.zeros(1), np.zeros(1), np.array([-0.001]))


def test_factory_errors():
    table = _table("cruise", "general", "12", [0.5, 1.0])
    with pytest.raises(TricycleInputError, match="kind"):
        make_controller("lqr", _straight(False), ROBOT, gains=table)
    with pytest.raises(TricycleInputError, match="gains"):
        make_controller("law", _straight(False), ROBOT)
    with pytest.raises(TricycleInputError, match="guide_point"):
        make_controller("law", _straight(False), ROBOT, gains=table, guide_point="O")
    with pytest.raises(TricycleInputError, match="v < 0"):  # cruise table on a reverse path
        make_controller("law", _straight(True), ROBOT, gains=table)


def test_general_law_path_references_track_a_clothoid_at_low_speed():
    # line, clothoid 0 -> 1/3 1/m, arc R = 3 m: C starts on the path at rest on the line
    table = _table("cruise", "general", "12", [0.2, 0.5])
    path = paths.chain((0.0, 0.0), 0.0, [paths.line(1.0), paths.clothoid(2.0, 0.0, 1 / 3),
                                         paths.arc(3.0, 0.6)], guide_point="C")  # fmt: skip
    st0 = vehicle.initial_state(-L, 0.0, 0.0, 0.0, v=0.2)
    worst = {}
    for refs in ("path", "arc"):
        ctrl = make_controller("law", path, ROBOT, gains=table, params=LawParams(references=refs))
        _, outs = _simulate(ctrl, st0, 0.2, 20.0)
        worst[refs] = max(abs(o.lateral[0]) for o in outs)
    assert worst["path"] < 1e-3
    # the steady-arc references are not the reference on a clothoid: at 0.2 m/s the quasi-
    # static offset is ≈ L (c − b + aL)/a · L κ' (≈ 0.1 m here), far beyond the exact one
    assert worst["arc"] > 0.03


def test_distance_domain_law_holds_the_steering_at_standstill():
    table = tune("manoeuvre", "general", "11", GEN_POLES, [-0.5, 0.0, 0.5], ROBOT, "distance")
    for rev in (False, True):
        ctrl = make_controller("law", _straight(rev), ROBOT, gains=table)
        out = ctrl.command(0.0, np.array([12.0]), np.array([0.1]), np.array([0.05]),
                           np.array([0.2]), np.zeros(1))  # fmt: skip
        assert abs(out.u_cmd[0]) < 1e-9  # SPEC §4.1: every gain vanishes at v = 0
