"""Tests of validation.peers: linearisation, fair tuning, convergence, reverse, saturation.

The linearised loop of each peer is obtained by central differences of its real (nonlinear)
``command`` composed with ``design.derivation.plant_matrices``, and compared with (a) the
peer's straight-line model of the module docstring and (b) OUR law's poles, to within the
pole mismatch the fair-tuning fit reports (exactly for the rear-axle law). Convergence is
checked on nonlinear closed loops with ``tricycle_workbench.plant.vehicle.step``.
"""

import itertools
import math

import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.derivation import plant_matrices
from tricycle_workbench.design.gains import tune
from tricycle_workbench.plant import paths, vehicle
from tricycle_workbench.plant.robot import Robot, default_robot
from tricycle_workbench.validation import peers
from tricycle_workbench.validation.controller_factory import make_controller

ROBOT = default_robot()
L = ROBOT.wheelbase
MAN = tune("manoeuvre", "general", "11", [-1.0, -0.8 + 0.6j, -0.8 - 0.6j],
           [-0.5, -0.3, -0.1, 0.1, 0.3, 0.5], ROBOT, "time")  # fmt: skip
CRU = tune("cruise", "simple", "20", [-1.2 + 0.9j, -1.2 - 0.9j], [0.1, 0.2, 0.5, 1.0], ROBOT)


def _straight(reverse, gp):
    if reverse:
        return paths.chain((30.0, 0.0), math.pi, [paths.line(30.0)], reverse=True, guide_point=gp)
    return paths.chain((0.0, 0.0), 0.0, [paths.line(30.0)], guide_point=gp)


def _feedback(ctrl, v, h=1e-6):
    rows = []
    for i in range(3):
        d = np.zeros(3)
        d[i] = h
        st = np.stack([d, -d])
        ctrl.reset(2)
        out = ctrl.command(0.0, np.full(2, 12.0), st[:, 0], st[:, 1], st[:, 2], np.full(2, v))
        rows.append((out.u_cmd[0] - out.u_cmd[1]) / (2 * h))
    return -np.array(rows)


def _rms_rel(p, q):
    p, q = np.asarray(p, complex), np.asarray(q, complex)
    return min(
        math.sqrt(np.mean(np.abs(p[list(m)] - q) ** 2 / np.abs(q) ** 2))
        for m in itertools.permutations(range(3))
    )


CASES = [
    ("pure-pursuit", "O", False, MAN, 0.3),
    ("pure-pursuit", "O", True, MAN, -0.3),
    ("pure-pursuit", "C", False, CRU, 0.5),
    ("stanley", "C", False, CRU, 0.2),
    ("stanley", "O", True, MAN, -0.5),
    ("stanley", "O", False, MAN, 0.1),
]


@pytest.mark.parametrize(("kind", "gp", "rev", "table", "v"), CASES)
def test_linearised_peer_matches_model_and_fair_fit(kind, gp, rev, table, v):
    ctrl = make_controller(kind, _straight(rev, gp), ROBOT, gains=table)
    assert ctrl.guide_point == gp
    K = _feedback(ctrl, v)
    A, B = plant_matrices(v, L)
    fd_poles = np.linalg.eigvals(A - B @ K[None, :])
    p = ctrl.params
    i = list(p.speeds).index(abs(v))
    if isinstance(p, peers.RearAxleParams):
        args = (p.k_theta[i], p.k_e[i], p.steer_gain[i])
    elif isinstance(p, peers.StanleyParams):
        args = (p.gain[i], p.steer_gain[i], 0.0)
    else:
        args = (p.lookahead[i], p.steer_gain[i], 0.0)
    model = peers.peer_poles(ctrl.law, *args, v, L)
    assert _rms_rel(fd_poles, model) < 1e-5
    ours = table.poles[list(table.speeds).index(v)]
    assert _rms_rel(fd_poles, ours) == pytest.approx(p.fit_error[i], abs=1e-5)
    if ctrl.law == "rear-O":  # three parameters: our poles exactly
        assert _rms_rel(fd_poles, ours) < 1e-6
    assert np.all(fd_poles.real < 0)


def test_fair_fit_is_a_local_optimum():
    p = peers.fair_params("pure-pursuit", MAN, ROBOT, guide_point="O")
    target = MAN.poles[list(MAN.speeds).index(0.3)]
    i = list(p.speeds).index(0.3)
    best = _rms_rel(peers.peer_poles("pp-O", p.lookahead[i], p.steer_gain[i], 0, 0.3, L), target)
    for f1, f2 in itertools.product((0.95, 1.0, 1.05), repeat=2):
        if (f1, f2) == (1.0, 1.0):
            continue
        pp = peers.peer_poles("pp-O", p.lookahead[i] * f1, p.steer_gain[i] * f2, 0, 0.3, L)
        assert _rms_rel(pp, target) >= best - 1e-9
    # time-domain table: look-ahead ∝ |v| (same time-domain poles at every speed)
    ratio = np.asarray(p.lookahead) / np.asarray(p.speeds)
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-4)


def _simulate(ctrl, st, v, seconds, robot=ROBOT):
    ctrl.reset(st.x.size)
    outs = []
    for _ in range(round(seconds / robot.control_period)):
        out = ctrl.command(0.0, st.x, st.y, st.psi, st.gamma, st.v)
        outs.append(out)
        st = vehicle.step(robot, st, v, out.u_cmd, substeps=4)
    return st, outs


@pytest.mark.parametrize(
    ("kind", "gp", "table"),
    [
        ("pure-pursuit", "O", MAN),
        ("pure-pursuit", "C", CRU),
        ("stanley", "C", CRU),
        ("stanley", "O", MAN),
    ],
)
def test_peers_converge_on_line_then_arc(kind, gp, table):
    # 3 m straight then a 3 m-radius left arc (a clothoid-free line-arc junction)
    path = paths.chain((0.0, -3.0), 0.0, [paths.line(3.0), paths.arc(3.0, 2.0)], guide_point=gp)
    x0 = 0.0 if gp == "O" else -L
    st = vehicle.initial_state(x0, -3.0 + 0.1, 0.0, 0.0, v=0.5)
    ctrl = make_controller(kind, path, ROBOT, gains=table)
    _, outs = _simulate(ctrl, st, 0.5, 14.0)
    lat = np.array([o.lateral[0] for o in outs])
    s = np.array([o.s[0] for o in outs])
    assert lat[0] == pytest.approx(0.1, abs=1e-9)
    on_line = (s > 2.5) & (s < 3.0)
    assert np.max(np.abs(lat[on_line])) < 0.03  # converged from 0.1 m before the arc
    assert np.max(np.abs(lat[-100:])) < 0.01  # tracking the arc after 2 s on it


@pytest.mark.parametrize("kind", ["pure-pursuit", "stanley"])
def test_reverse_peers_steer_back_from_the_left(kind):
    path = _straight(True, "O")
    st = vehicle.initial_state(25.0, 0.2, 0.0, 0.0, v=-0.3)  # O left of chassis-forward +x
    ctrl = make_controller(kind, path, ROBOT, gains=MAN)
    first = ctrl.command(0.0, st.x, st.y, st.psi, st.gamma, st.v)
    assert first.lateral[0] == pytest.approx(0.2) and first.u_cmd[0] < 0
    st1, _ = _simulate(ctrl, st, -0.3, 25.0)
    assert st1.x[0] < 19.0 and abs(st1.y[0]) < 0.005


def test_peer_saturation_respects_actuator_limits():
    robot = Robot(steer_max=math.radians(30.0), steer_rate_max=math.radians(20.0), steer_lag=0.0)
    table = tune("manoeuvre", "general", "11", [-1.0, -0.8 + 0.6j, -0.8 - 0.6j], [0.3, 0.5],
                 robot)  # fmt: skip
    for kind in ("pure-pursuit", "stanley"):
        ctrl = make_controller(kind, _straight(False, "O"), robot, gains=table)
        st = vehicle.initial_state(2.0, np.array([1.5, -1.5]), 0.0, 0.0, v=0.5)
        _, outs = _simulate(ctrl, st, 0.5, 4.0, robot)
        u = np.array([o.u_cmd for o in outs])
        assert np.max(np.abs(u)) <= robot.steer_rate_max + 1e-12
        gam = np.cumsum(u, axis=0) * robot.control_period
        assert np.max(np.abs(gam)) <= robot.steer_max + 1e-9
        assert np.any([o.saturated for o in outs])


def test_peer_input_errors():
    with pytest.raises(TricycleInputError, match="guide_point"):
        make_controller("pure-pursuit", _straight(True, "O"), ROBOT, gains=MAN, guide_point="C")
    with pytest.raises(TricycleInputError, match="guide_point"):
        make_controller("stanley", _straight(True, None), ROBOT, gains=MAN, guide_point="C")
    with pytest.raises(TricycleInputError, match="gains"):
        make_controller("stanley", _straight(False, "C"), ROBOT)
    with pytest.raises(TricycleInputError, match="params"):
        make_controller("stanley", _straight(False, "C"), ROBOT,
                        params=peers.PurePursuitParams((0.5,), (1.0,), (2.0,)))  # fmt: skip
    with pytest.raises(TricycleInputError, match="v < 0"):  # cruise table, reverse path
        make_controller("pure-pursuit", _straight(True, "O"), ROBOT, gains=CRU)
