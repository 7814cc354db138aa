"""Tests of design.response: the predicted response against independent computations
(python-control on design.linear systems, scipy's ODE solver, a Monte Carlo of the sampled
linear loop with pose noise) and the closed-loop poles of check's LoopModel."""

import dataclasses

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from tricycle_workbench.design import margins as mg
from tricycle_workbench.design.gains import tune
from tricycle_workbench.design.linear import law_ss, plant_ss
from tricycle_workbench.design.response import (
    PoseNoise,
    _expm,
    _propagate,
    closed_loop_matrices,
    noise_std,
    predict,
    predict_table,
)
from tricycle_workbench.design.robustness import LoopModel
from tricycle_workbench.plant.robot import default_robot

ROBOT = default_robot()
TAU = ROBOT.steer_lag
POLES = [-1.0, -0.8 + 0.6j, -0.8 - 0.6j]


@pytest.fixture(
    scope="module", params=[("cruise", "general"), ("cruise", "simple"), ("manoeuvre", "general")]
)
def table(request):
    mode, law = request.param
    speeds = [-0.8, -0.3, 0.4, 1.2] if mode == "manoeuvre" else [0.3, 0.8, 1.2]
    poles = POLES if law == "general" else POLES[1:]
    return tune(mode, law, None, poles, speeds, 1.0)


def _entry(t, i):
    c = None if t.c is None else float(t.c[i])
    return float(t.a[i]), float(t.b[i]), c, float(t.speeds[i])


def test_poles_are_checks_loop(table):
    c = None if table.c is None else table.c
    Acl, *_ = closed_loop_matrices(table.variant, table.a, table.b, c, table.speeds, 1.0, TAU)
    model = LoopModel(table.variant, 1.0, TAU)
    want = mg.closed_loop_poles(model.coefficients(table.a, table.b, c, table.speeds), TAU)
    got = np.linalg.eigvals(Acl)
    for g, w in zip(got, want, strict=True):
        assert np.sort_complex(g) == pytest.approx(np.sort_complex(w), rel=1e-7, abs=1e-9)


def _control_loop(t, i):
    """Independent: plant_ss in series with the servo 1/(τ s + 1), closed by law_ss."""
    a, b, c, v = _entry(t, i)
    servo = ct.ss(
        [[-1.0 / TAU]],
        [[1.0 / TAU]],
        [[1.0]],
        [[0.0]],
        inputs=["u"],
        outputs=["gamma_dot"],
        states=["w"],
        name="servo",
    )
    plant = plant_ss(v, 1.0)
    law = law_ss(t.variant, a, b, c, v, 1.0)
    law = ct.ss([], [], [], law.D, inputs=list(law.input_labels), outputs=["u"], name="k")
    sys = ct.interconnect(
        [servo, plant, law],
        inplist=[],
        outlist=["eps_O", "xi", "gamma", "u", "gamma_dot"],
        inputs=[],
        outputs=["eps_O", "xi", "gamma", "u", "gamma_dot"],
    )
    return sys, a, b, c, v


def test_response_matches_python_control(table):
    ell = table.guide_offset
    e0, xi0 = 0.2, 0.03
    got = predict(
        table.variant,
        table.a,
        table.b,
        table.c,
        table.speeds,
        1.0,
        steer_lag=TAU,
        initial_offset=e0,
        initial_heading=xi0,
    )
    for i in range(len(table)):
        sys, *_, v = _control_loop(table, i)
        x0 = {"eps_O": e0 - ell * xi0, "xi": xi0, "gamma": 0.0, "w": 0.0}
        X0 = [
            x0[s.split("_", 1)[1] if s.startswith(("servo_", "tricycle_")) else s]
            for s in sys.state_labels
        ]
        T = np.linspace(0.0, got["horizon"][i], 200001)
        r = ct.initial_response(sys, T, X0)
        y = r.outputs
        eps = y[0] + ell * y[1]
        assert got["peak_rate_cmd"][i] == pytest.approx(np.max(np.abs(y[3])), rel=1e-3)
        assert got["peak_rate_wheel"][i] == pytest.approx(np.max(np.abs(y[4])), rel=1e-3)
        assert got["peak_steer"][i] == pytest.approx(np.max(np.abs(y[2])), rel=1e-3)
        ov = max(0.0, -np.min(eps)) / e0
        assert got["overshoot"][i] == pytest.approx(ov, rel=1e-3, abs=1e-6)
        J = abs(v) * np.trapezoid(np.abs(eps), T) / e0
        assert got["error_distance"][i] == pytest.approx(J, rel=1e-4)
        out = np.flatnonzero(np.abs(eps) > 0.02 * e0)
        assert got["settling_distance"][i] == pytest.approx(abs(v) * T[out[-1]], rel=1e-3)


def test_error_distance_by_ode_quadrature():
    # Independent: scipy's adaptive ODE solver integrates the loop and ∫|ε_G| dt as a state.
    t = tune("cruise", "general", None, POLES, [0.6], 1.0)
    a, b, c, v = _entry(t, 0)
    Acl, *_ = closed_loop_matrices("12", a, b, c, v, 1.0, TAU)
    A = Acl[0]

    def f(_, z):
        x = z[:4]
        return np.concatenate([A @ x, [abs(x[0] + 1.0 * x[1])]])

    sol = solve_ivp(f, (0, 40.0), [-0.5, 0.0, 0.0, 0.0, 0.0], rtol=1e-10, atol=1e-12)
    J = v * sol.y[4, -1] / 0.5
    got = predict("12", a, b, c, v, 1.0, steer_lag=TAU, initial_offset=-0.5)
    assert got["error_distance"][0] == pytest.approx(J, rel=1e-4)


@pytest.mark.parametrize("tc", [0.0, 0.1])
def test_noise_std_matches_monte_carlo(tc):
    # Independent: python-control's c2d of the servo-lagged plant, the law closed by hand with
    # noisy measurements of ε_G and ξ, long runs; sample std within 5 %.
    t = tune("cruise", "general", None, POLES, [0.8], 1.0)
    a, b, c, v = _entry(t, 0)
    T = ROBOT.control_period
    noise = PoseNoise(0.01, 0.004, tc)
    se, sx = noise_std("12", a, b, c, v, 1.0, noise, steer_lag=TAU, period=T)
    servo_plant = ct.interconnect(
        [
            ct.ss(
                [[-1.0 / TAU]],
                [[1.0 / TAU]],
                [[1.0]],
                [[0.0]],
                inputs=["u"],
                outputs=["gamma_dot"],
                states=["w"],
                name="servo",
            ),
            plant_ss(v, 1.0),
        ],
        inplist=["u"],
        outlist=["eps_O", "xi", "gamma"],
        inputs=["u"],
        outputs=["eps_O", "xi", "gamma"],
    )
    d = ct.c2d(servo_plant, T, "zoh")
    Ad, Bd = np.asarray(d.A), np.asarray(d.B)[:, 0]
    Cd = np.asarray(d.C)
    Krow = law_ss("12", a, b, c, v, 1.0).D[0]  # u = D (eps_O, xi, gamma) = −K x
    rng = np.random.default_rng(7)
    runs, steps, burn = 64, 30000, 3000
    phi = np.exp(-T / tc) if tc else 0.0
    x = np.zeros((runs, Ad.shape[0]))
    n = np.zeros((runs, 2))
    eps_s, xir_s = [], []
    sig = np.array([noise.sigma_eps, noise.sigma_xi])
    for k in range(steps):
        w = rng.standard_normal((runs, 2)) * sig
        n = phi * n + np.sqrt(1 - phi**2) * w if tc else w
        y = x @ Cd.T  # eps_O, xi, gamma
        meas_eps_g = y[:, 0] + 1.0 * y[:, 1] + n[:, 0]
        meas = np.stack([meas_eps_g - 1.0 * (y[:, 1] + n[:, 1]), y[:, 1] + n[:, 1], y[:, 2]], 1)
        u = meas @ Krow
        x = x @ Ad.T + u[:, None] * Bd[None, :]
        if k >= burn:
            eps_s.append(y[:, 0] + y[:, 1])
            xir_s.append(y[:, 1] + y[:, 2])
    assert np.std(eps_s) == pytest.approx(se[0], rel=0.05)
    assert np.std(xir_s) == pytest.approx(sx[0], rel=0.05)


def test_predict_table_and_unstable_entries():
    t = tune("cruise", "general", None, POLES, [0.2, 0.5], 1.0)
    got = predict_table(t, ROBOT, initial_offset=0.2)
    assert got["error_distance"].shape == (2,) and np.all(np.isfinite(got["error_distance"]))
    assert np.all(got["std_eps"] == 0)
    bad = dataclasses.replace(t, c=np.array([1e-3, 1e-3]))
    got = predict_table(bad, ROBOT)
    assert np.all(np.isinf(got["error_distance"]))


def _stable_batch(m, seed, fastest=30.0):
    """Random closed loops of the chain with a lag: companion rows of stable quartics."""
    rng = np.random.default_rng(seed)
    roots = -rng.uniform(0.01, fastest, (m, 4))
    A = np.zeros((m, 4, 4))
    A[:, [0, 1, 2], [1, 2, 3]] = 1.0
    A[:, 3, :] = -np.array([np.poly(r)[:0:-1] for r in roots])
    return A


def test_batched_expm_matches_scipy():
    # 1-norms up to about 1e4 (a sampled step Acl·dt is far below)
    M = _stable_batch(200, 1, fastest=3.0) * np.geomspace(1e-3, 50.0, 200)[:, None, None]
    got = _expm(M)
    want = np.stack([expm(x) for x in M])
    scale = np.max(np.abs(want), axis=(1, 2), keepdims=True)
    assert np.max(np.abs(got - want) / scale) < 1e-10


def test_block_propagation_matches_step_by_step():
    A = _stable_batch(5, 2)
    x0 = np.tile([0.2, 0.0, 0.0, 0.0], (5, 1))
    horizon = np.full(5, 20.0)
    X, dt = _propagate(A, x0, horizon, 997)
    for i in range(5):
        phi = expm(A[i] * dt[i])
        x = x0[i].copy()
        want = np.empty((998, 4))
        for k in range(998):
            want[k] = x
            x = phi @ x
        assert np.max(np.abs(X[i] - want)) <= 1e-9 * np.max(np.abs(want))
