import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.vehicle import arc, arc_step, initial_state, step

L = 1.0


def _circle_closed_form(x0, y0, psi0, gamma, v, t, wheelbase):
    """Independent: O turns about the instantaneous centre at L / tan γ to its left."""
    if abs(gamma) < 1e-300:
        return x0 + v * t * math.cos(psi0), y0 + v * t * math.sin(psi0), psi0
    r = wheelbase / math.tan(gamma)
    cx, cy = x0 - r * math.sin(psi0), y0 + r * math.cos(psi0)
    psi = psi0 + v * math.sin(gamma) / wheelbase * t
    return cx + r * math.sin(psi), cy - r * math.cos(psi), psi


@settings(max_examples=200, deadline=None)
@given(
    gamma=st.one_of(
        st.floats(-1.5, 1.5), st.floats(-1e-7, 1e-7), st.sampled_from([0.0, 1e-12, -1e-15])
    ),
    v=st.floats(-2.0, 2.0),
    t=st.floats(0.0, 8.0),
    psi0=st.floats(-math.pi, math.pi),
)
def test_arc_step_matches_circle_closed_form(gamma, v, t, psi0):
    x, y, psi = arc_step(1.0, -2.0, psi0, gamma, v, t, L)
    if abs(gamma) > 1e-6:
        xe, ye, pe = _circle_closed_form(1.0, -2.0, psi0, gamma, v, t, L)
        tol = 1e-9 * (1.0 + abs(L / math.tan(gamma)))
    else:  # straight-line limit, with the O(γ) curvature bound
        xe, ye = 1.0 + v * t * math.cos(psi0), -2.0 + v * t * math.sin(psi0)
        pe = psi0 + v * t * math.sin(gamma) / L
        tol = 1e-9 + (v * t) ** 2 * abs(gamma)
    assert abs(x - xe) < tol and abs(y - ye) < tol
    assert abs(math.remainder(psi - pe, 2 * math.pi)) < 1e-9
    assert -math.pi <= psi < math.pi


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-1e4, 1e4), st.floats(-1e4, 1e4), st.floats(-1e3, 1e3),
            st.one_of(st.floats(-1.6, 1.6), st.sampled_from([0.0, -0.0, 1e-300])),
            st.one_of(st.floats(-3.0, 3.0), st.just(0.0)),
            st.one_of(st.floats(-1.0, 1.0), st.just(0.0)),
        ),
        min_size=1, max_size=40,
    ),
    st.floats(0.05, 5.0),
)  # fmt: skip
def test_compiled_arc_is_arc_step_bit_for_bit(rows, wheelbase):
    # the goniometer's compiled crossing search moves the vehicles with arc(); its poses
    # must be the simulator's
    x, y, psi, gamma, v, dt = np.array(rows).T
    want = arc_step(x, y, psi, gamma, v, dt, wheelbase, wrap=False)
    got = np.array([arc(*row, wheelbase) for row in rows]).T
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)


def test_arc_step_is_reversible():
    rng = np.random.default_rng(1)
    x, y, p = rng.normal(size=(3, 100))
    g, v = rng.uniform(-1.4, 1.4, 100), rng.uniform(-2, 2, 100)
    x1, y1, p1 = arc_step(x, y, p, g, v, 0.7, L)
    x2, y2, p2 = arc_step(x1, y1, p1, g, -v, 0.7, L)
    np.testing.assert_allclose(x2, x, atol=1e-12)
    np.testing.assert_allclose(y2, y, atol=1e-12)
    np.testing.assert_allclose(np.sin(p2 - p), 0, atol=1e-12)


def test_straight_and_constant_arc_steps_are_exact():
    robot = replace(default_robot(), accel_max=None)
    gam = np.array([0.0, 0.3, -0.9, 1.2])
    s = initial_state(2.0, 3.0, 0.4, gam, v=0.8)
    s = replace(s, v=np.full(4, 0.8))
    for _ in range(150):  # 3 s
        s = step(robot, s, 0.8, 0.0)
    for j, g in enumerate(gam):
        xe, ye, pe = _circle_closed_form(2.0, 3.0, 0.4, g, 0.8, 3.0, L)
        assert abs(s.x[j] - xe) < 1e-10 and abs(s.y[j] - ye) < 1e-10
        assert abs(math.remainder(s.psi[j] - pe, 2 * math.pi)) < 1e-10
    assert math.isclose(s.t, 3.0)


def test_acceleration_limit_exact_distance_on_arc():
    robot = default_robot()  # accel 0.5 m/s²
    g = 0.5
    s = initial_state(0.0, 0.0, 0.0, g, v=0.0)
    for _ in range(100):  # 2 s; v reaches 0.6 at 1.2 s
        s = step(robot, s, 0.6, 0.0)
    dist = 0.5 * 0.5 * 1.2**2 + 0.6 * 0.8  # distance of C, independent
    assert math.isclose(s.v[0], 0.6, abs_tol=1e-12)
    # an arc at constant γ depends only on the distance travelled: closed form at v=1, t=dist
    xe, ye, pe = _circle_closed_form(0.0, 0.0, 0.0, g, 1.0, dist, L)
    assert abs(s.x[0] - xe) < 1e-10 and abs(s.y[0] - ye) < 1e-10
    assert abs(s.psi[0] - pe) < 1e-10


def _reference_ode(robot, x0, u, v_cmd, t_end, v0=0.0):
    """Independent reference: the same ODE integrated by DOP853 at tight tolerance."""
    tau, a = robot.steer_lag, robot.accel_max

    def f(t, z):
        _x, _y, psi, gref, gam, v = z
        dv = 0.0 if abs(v_cmd - v) < 1e-15 else math.copysign(a, v_cmd - v)
        return [
            v * math.cos(gam) * math.cos(psi),
            v * math.cos(gam) * math.sin(psi),
            v / robot.wheelbase * math.sin(gam),
            u,
            (gref - gam) / tau,
            dv,
        ]

    sol = solve_ivp(f, (0, t_end), [*x0, 0.0, 0.0, v0], method="DOP853", rtol=1e-13, atol=1e-13)
    return sol.y[:, -1]


def test_integrator_converges_at_second_order_to_reference():
    robot = default_robot()
    u, v_cmd, t_end = 0.5, 2.0, 0.6  # γ ramps through the lag, v accelerates (no limit hit)
    ref = _reference_ode(robot, (0.0, 0.0, 0.0), u, v_cmd, t_end, v0=0.3)
    errs = []
    subs = [1, 2, 4, 8, 16, 32]
    for sub in subs:
        s = initial_state(0.0, 0.0, 0.0, 0.0, v=0.3)
        for _ in range(30):
            s = step(robot, s, v_cmd, u, substeps=sub)
        errs.append(math.hypot(s.x[0] - ref[0], s.y[0] - ref[1]) + abs(s.psi[0] - ref[2]))
        assert abs(s.gamma[0] - ref[4]) < 1e-12  # the lag is integrated exactly
        assert abs(s.gamma_cmd[0] - ref[3]) < 1e-12
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders[:4] > 1.8), (errs, orders)
    # the default 1 kHz plant (20 sub-steps) is far below the localizer's mm floor
    s = initial_state(0.0, 0.0, 0.0, 0.0, v=0.3)
    for _ in range(30):
        s = step(robot, s, v_cmd, u)
    assert math.hypot(s.x[0] - ref[0], s.y[0] - ref[1]) < 1e-8


def test_lag_response_to_ramp_closed_form():
    robot = replace(default_robot(), accel_max=None)
    r, tau = 0.4, robot.steer_lag
    s = initial_state(0.0, 0.0, 0.0, 0.0, v=0.5)
    for k in range(1, 11):
        s = step(robot, s, 0.5, r)
        t = 0.02 * k
        assert math.isclose(s.gamma_cmd[0], r * t, abs_tol=1e-13)
        assert math.isclose(s.gamma[0], r * (t - tau * (1 - math.exp(-t / tau))), abs_tol=1e-13)


def test_rate_and_angle_limits_respected():
    rng = np.random.default_rng(7)
    for lag in (0.0, 0.05):
        robot = replace(default_robot(), steer_lag=lag)
        s = initial_state(0.0, 0.0, 0.0, rng.uniform(-1.4, 1.4, 50), v=1.0)
        umax, gmax = robot.steer_rate_max, robot.steer_max
        for _ in range(200):
            u = rng.uniform(-5, 5, 50)
            s1, tr = step(robot, s, 1.0, u, return_trajectory=True)
            h = tr.t[1] - tr.t[0]
            assert np.all(
                np.abs(np.diff(np.vstack([s.gamma, s1.gamma]), axis=0)) <= umax * 0.02 + 1e-12
            )
            assert np.all(np.abs(tr.gamma) <= gmax + 1e-12)
            assert np.all(np.abs(s1.gamma) <= gmax + 1e-12)
            assert np.all(np.abs(s1.gamma_cmd) <= gmax + 1e-12)
            # sub-step arcs are consistent with the boundary poses
            xe, ye, pe = tr.pose_at(np.arange(20)[:, None], np.arange(50)[None, :], h)
            np.testing.assert_allclose(xe, tr.x[1:], atol=1e-12)
            np.testing.assert_allclose(ye, tr.y[1:], atol=1e-12)
            np.testing.assert_allclose(pe, tr.psi[1:], atol=1e-12)
            s = s1


def test_servo_rate_clipped_when_far_from_its_reference():
    robot = default_robot()  # lag 0.05 s: a 0.5 rad offset would demand 10 rad/s
    s = initial_state(0.0, 0.0, 0.0, np.array([0.0, 0.2]), v=0.5)
    s = replace(s, gamma_cmd=np.array([0.5, -0.6]))
    umax = robot.steer_rate_max
    for _ in range(120):
        s1 = step(robot, s, 0.5, 0.0)
        dg = s1.gamma - s.gamma
        assert np.all(np.abs(dg) <= umax * 0.02 + 1e-12)
        s = s1
    # the wheel moves at the rate limit, then the lag settles on the reference
    np.testing.assert_allclose(s.gamma, [0.5, -0.6], atol=1e-6)
    s = replace(initial_state(0.0, 0.0, 0.0, 0.0, v=0.5), gamma_cmd=np.array([0.5]))
    for _ in range(10):
        s = step(robot, s, 0.5, 0.0)
    assert s.gamma[0] == pytest.approx(umax * 0.2, rel=1e-9)


def test_gamma_saturates_at_limit_and_turns_at_minimum_radius():
    robot = replace(default_robot(), accel_max=None, steer_lag=0.0)
    s = initial_state(0.0, 0.0, 0.0, 1.40, v=0.5)
    xs, ys = [], []
    for k in range(400):
        s = step(robot, s, 0.5, 10.0)  # demand far above the rate limit
        if k > 20:
            xs.append(s.x[0])
            ys.append(s.y[0])
    assert s.gamma[0] == robot.steer_max
    # after saturation O stays on a circle of radius L / tan γ_max (fit independently)
    xs, ys = np.array(xs), np.array(ys)
    a = np.column_stack([2 * xs, 2 * ys, np.ones_like(xs)])
    cx, cy, c = np.linalg.lstsq(a, xs**2 + ys**2, rcond=None)[0]
    radius = math.sqrt(c + cx**2 + cy**2)
    assert math.isclose(radius, L / math.tan(robot.steer_max), rel_tol=1e-9)


def test_reverse_motion():
    robot = replace(default_robot(), accel_max=None)
    s = initial_state(0.0, 0.0, 0.0, 0.3, v=-0.5)
    for _ in range(100):
        s = step(robot, s, -0.5, 0.0)
    xe, ye, pe = _circle_closed_form(0.0, 0.0, 0.0, 0.3, -0.5, 2.0, L)
    assert s.x[0] < 0 and s.psi[0] < 0  # backwards, and the heading turns clockwise
    assert abs(s.x[0] - xe) < 1e-10 and abs(s.y[0] - ye) < 1e-10 and abs(s.psi[0] - pe) < 1e-10


def test_vectorised_equals_one_by_one():
    robot = default_robot()
    rng = np.random.default_rng(3)
    n = 6
    s = initial_state(rng.normal(size=n), rng.normal(size=n), rng.normal(size=n), 0.1, v=0.2)
    singles = [initial_state(s.x[j], s.y[j], s.psi[j], 0.1, v=0.2) for j in range(n)]
    for _ in range(20):
        vc, u = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        s = step(robot, s, vc, u)
        singles = [step(robot, sj, vc[j], u[j]) for j, sj in enumerate(singles)]
    np.testing.assert_allclose(s.x, [sj.x[0] for sj in singles], atol=1e-14)
    np.testing.assert_allclose(s.gamma, [sj.gamma[0] for sj in singles], atol=1e-14)


def test_integrator_agrees_with_the_symbolic_model_at_random_states():
    import sympy as sp

    from tricycle_workbench.plant import kinematics

    psi, gam, v, lw = sp.symbols("psi gamma v L", real=True)
    rates = sp.lambdify((psi, gam, v, lw), kinematics.pose_rates(psi, gam, v, lw, xp=sp))
    rng = np.random.default_rng(11)
    x0, y0 = rng.normal(size=(2, 200))
    p0, g0, v0 = rng.uniform(-3, 3, 200), rng.uniform(-1.4, 1.4, 200), rng.uniform(-2, 2, 200)
    h = 1e-6
    # central difference of the exact arc = the symbolic velocity field (error O(h²))
    xa, ya, pa = arc_step(x0, y0, p0, g0, v0, -h, L, wrap=False)
    xb, yb, pb = arc_step(x0, y0, p0, g0, v0, h, L, wrap=False)
    xd, yd, pd = rates(p0, g0, v0, L)
    np.testing.assert_allclose((xb - xa) / (2 * h), xd, atol=1e-8)
    np.testing.assert_allclose((yb - ya) / (2 * h), yd, atol=1e-8)
    np.testing.assert_allclose((pb - pa) / (2 * h), pd, atol=1e-8)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12))
def test_step_chains_its_sub_step_arcs(seed, substeps):
    # every sub-step of the returned trajectory is the exact arc (arc_step) from the previous
    # sub-step's end with its own midpoint angle and mean speed: the chained sums of the
    # compiled step against arcs taken one after the other
    rng = np.random.default_rng(seed)
    n = 7
    robot = default_robot()
    state = initial_state(
        rng.uniform(-20, 20, n), rng.uniform(-20, 20, n), rng.uniform(-3.1, 3.1, n),
        rng.uniform(-1.2, 1.2, n), rng.uniform(-1.5, 1.5, n),
    )  # fmt: skip
    _, traj = step(
        robot, state, rng.uniform(-1.5, 1.5, n), rng.uniform(-1, 1, n), dt=0.1,
        substeps=substeps, return_trajectory=True,
    )  # fmt: skip
    h = 0.1 / substeps
    for k in range(substeps):
        x, y, psi = arc_step(
            traj.x[k], traj.y[k], traj.psi[k], traj.gamma[k], traj.v[k], h, robot.wheelbase,
            wrap=False,
        )  # fmt: skip
        np.testing.assert_allclose(x, traj.x[k + 1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(y, traj.y[k + 1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(psi, traj.psi[k + 1], rtol=0, atol=1e-12)
