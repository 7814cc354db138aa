"""Tests of tricycle_workbench.design.margins against independent computations.

References: python-control ``stability_margins``; numpy.roots; scipy ZOH discretisation of the
plant in (ε_O, ξ, γ) from design.derivation; closed forms of SPEC §4.1/§4.4; a time-domain
simulation of the closed loop with an exact transport delay; Padé closed-loop eigenvalues.
"""

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import cont2discrete

from tricycle_workbench.design import margins as m


def _coeffs_from_poles(lam, sigma, omega):
    """Monic cubic with roots −λ, −σ ± jω (SPEC §4.1 placement)."""
    return np.real(np.poly([-lam, -sigma + 1j * omega, -sigma - 1j * omega]))


poles_st = st.tuples(st.floats(0.2, 5.0), st.floats(0.2, 5.0), st.floats(0.0, 5.0))  # λ, σ, ω
lag_st = st.sampled_from([0.0, 0.02, 0.05, 0.1])


def test_gain_reduction_margin_spec_example():
    # SPEC §4.4: poles −1, −0.8 ± 0.6j give gm_low = 0.148: analytically 1/(2.6·2.6).
    p = _coeffs_from_poles(1.0, 0.8, 0.6)
    assert np.allclose(p, [1, 2.6, 2.6, 1.0])
    gm = m.gain_reduction_margin(p)
    assert gm == pytest.approx(1 / 6.76, rel=1e-12)
    assert round(float(gm), 3) == 0.148
    gm_ct, *_ = ct.stability_margins(ct.tf([2.6, 2.6, 1.0], [1, 0, 0, 0]))
    assert gm == pytest.approx(gm_ct, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(poles_st, lag_st)
def test_margins_agree_with_python_control(poles, tau):
    p = _coeffs_from_poles(*poles)
    ours = m.loop_margins(p, tau)
    ref = m.loop_margins_control(p, tau)
    if not m.is_stable(p, tau):  # the lag may destabilise: delay margins are then 0
        assert ours["delay_margin"] == 0.0
        return
    for key in ("gm_low", "pm_deg", "wc", "delay_margin", "pm_pose_deg", "wc_pose"):
        assert float(ours[key]) == pytest.approx(ref[key], rel=1e-6, abs=1e-9), key
    assert float(ours["delay_margin_pose"]) == pytest.approx(ref["delay_margin_pose"], rel=1e-6)


def test_margins_vectorised_equal_scalar():
    rng = np.random.default_rng(1)
    P = np.array([_coeffs_from_poles(*x) for x in rng.uniform(0.2, 3.0, (50, 3))])
    vec = m.loop_margins(P, 0.05)
    for i in range(0, 50, 7):
        one = m.loop_margins(P[i], 0.05)
        for key, val in one.items():
            assert vec[key][i] == pytest.approx(float(val), rel=1e-12)


def test_gain_reduction_is_where_scaled_loop_goes_unstable():
    # Scale the loop gain by g: stable iff g > gm_low (roots by numpy, independent of Hurwitz).
    p = _coeffs_from_poles(1.0, 0.8, 0.6)
    for tau in (0.0, 0.05):
        gm = float(m.gain_reduction_margin(p, tau))
        for g, expect in ((gm * 0.98, False), (gm * 1.02, True), (50.0, True)):
            poly = np.concatenate([[tau] if tau else [], [1.0], g * p[1:]])
            assert (np.roots(poly).real.max() < 0) == expect


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.floats(-3, 5), min_size=3, max_size=3),
    lag_st,
)
def test_hurwitz_matches_roots(coeffs, tau):
    p = np.array([1.0, *coeffs])
    poly = np.concatenate([[tau] if tau else [], p])
    r = np.roots(poly)
    margin = r.real.max()
    if abs(margin) < 1e-6:
        return  # numerically marginal
    assert bool(m.is_stable(p, tau)) == (margin < 0)
    assert bool(np.all(m.hurwitz_values(p, tau) > 0)) == (margin < 0)
    ours = np.sort_complex(m.closed_loop_poles(p, tau))
    assert np.allclose(ours, np.sort_complex(r), atol=1e-6 * max(1.0, np.abs(r).max()))


def test_damping_and_decay_known_poles():
    poles = np.array([-1.0, -0.8 + 0.6j, -0.8 - 0.6j])
    zeta, decay = m.damping_and_decay(poles)
    assert zeta == pytest.approx(0.8)  # cos of the pair's angle: 0.8 / 1
    assert decay == pytest.approx(0.8)
    zeta_m, decay_m = m.damping_and_decay(poles, speed=-0.5)
    assert zeta_m == pytest.approx(0.8)
    assert decay_m == pytest.approx(1.6)  # 0.8 1/s at 0.5 m/s = 1.6 1/m
    z, d = m.damping_and_decay(np.array([0.1 + 1j, -2.0]))
    assert z < 0 and d == pytest.approx(-0.1)


def test_damping_and_decay_batch_against_definition():
    # Batches of pole sets (the former placement twin's test): ζ = min −Re/|s|, decay =
    # min −Re, against the definition evaluated pole by pole.
    poles = np.array([[-1, -0.8 + 0.6j, -0.8 - 0.6j], [-2, -3, 0.5]])
    zeta, decay = m.damping_and_decay(poles)
    np.testing.assert_allclose(zeta, [0.8, -1.0])
    np.testing.assert_allclose(decay, [0.8, -0.5])
    ref = [min(-p.real / abs(p) for p in row) for row in poles]
    np.testing.assert_allclose(zeta, ref)
    # a pole at the origin counts as undamped (ζ = 0) and not decaying
    zeta0, decay0 = m.damping_and_decay(np.array([0.0, -1.0 + 1.0j, -1.0 - 1.0j]))
    assert zeta0 == 0.0 and decay0 == 0.0


@settings(max_examples=40, deadline=None)
@given(poles_st, st.sampled_from([0.0, 0.05]), st.floats(0.2, 2.0), st.sampled_from([0.02, 0.1]))
def test_discrete_poles_match_zoh_of_physical_plant(poles, tau, v, period):
    # Independent path: the plant in (ε_O, ξ, γ) from design.derivation, its ZOH by scipy,
    # and the general-law feedback row; eigenvalues must equal ours (similarity invariant).
    from tricycle_workbench.design.derivation import feedback_row, plant_matrices

    lam, sigma, omega = poles
    L = 1.0
    c = lam + 2 * sigma
    b = L * (2 * sigma * lam + sigma**2 + omega**2) / v
    a = L * lam * (sigma**2 + omega**2) / v**2
    A, B = plant_matrices(v, L)
    K = feedback_row("11", a, b, c, v, L)
    if tau:
        A = np.block([[A, B], [np.zeros((1, 4))]])
        A[3, 3] = -1 / tau
        B = np.array([[0.0], [0.0], [0.0], [1 / tau]])
        K = np.concatenate([K, [0.0]])
    Phi, Gam, *_ = cont2discrete((A, B, np.eye(A.shape[0]), 0 * B), period, method="zoh")
    ref = np.sort_complex(np.linalg.eigvals(Phi - Gam @ K[None, :]))
    p = np.array([1.0, c, b * v / L, a * v**2 / L])
    ours = np.sort_complex(m.discrete_poles(p, tau, period))
    assert np.allclose(ours, ref, atol=1e-8)


def test_discrete_damping_maps_back_for_small_period():
    p = _coeffs_from_poles(1.0, 0.8, 0.6)
    z = m.discrete_poles(p, 0.0, 1e-4)
    zeta, decay, radius = m.discrete_damping_and_decay(z, 1e-4)
    assert radius < 1
    assert zeta == pytest.approx(0.8, rel=1e-3)
    assert decay == pytest.approx(0.8, rel=1e-3)


def _simulate_delayed(p, tau, delay, pose_only, periods=60.0):
    """Exact-delay simulation (Heun, fixed step, history buffer) of the canonical loop.

    Returns the ratio of the peak state norm in the last quarter of the run to the peak in the
    second quarter (> 1: growing, < 1: decaying).
    """
    A, B, K = m.canonical_closed_loop(p, tau)
    n = A.shape[0]
    wc = float(m.loop_margins(p, tau)["wc_pose" if pose_only else "wc"])
    t_end = periods * 2 * np.pi / wc
    steps_per_delay = 100
    h = delay / steps_per_delay
    n_steps = int(t_end / h)
    mask = np.array([1.0, 1.0, 0.0, 0.0][:n]) if pose_only else np.ones(n)
    kd, kn = K * mask, K * (1 - mask)
    z = np.zeros((n_steps + 1, n))
    z[0, 0] = 1.0
    hist = lambda k: z[k - steps_per_delay] if k >= steps_per_delay else z[0]  # noqa: E731
    for k in range(n_steps):
        u0 = -kd @ hist(k) - kn @ z[k]
        f0 = A @ z[k] + B[:, 0] * u0
        pred = z[k] + h * f0
        u1 = -kd @ hist(k + 1) - kn @ pred
        f1 = A @ pred + B[:, 0] * u1
        z[k + 1] = z[k] + 0.5 * h * (f0 + f1)
    norm = np.linalg.norm(z, axis=1)
    q = n_steps // 4
    return norm[3 * q :].max() / norm[q : 2 * q].max()


@pytest.mark.parametrize("pose_only", [False, True])
@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_delay_margins_by_simulation(pose_only, tau):
    p = _coeffs_from_poles(1.0, 0.8, 0.6)
    dm = float(m.loop_margins(p, tau)["delay_margin_pose" if pose_only else "delay_margin"])
    assert _simulate_delayed(p, tau, 0.9 * dm, pose_only) < 1.0
    assert _simulate_delayed(p, tau, 1.1 * dm, pose_only) > 1.0


@pytest.mark.parametrize("pose_only", [False, True])
def test_delay_margins_by_pade(pose_only):
    # Padé (order 12) closed-loop eigenvalues: stable just below the margin, unstable above.
    p = _coeffs_from_poles(2.0, 1.0, 1.5)
    tau = 0.05
    dm = float(m.loop_margins(p, tau)["delay_margin_pose" if pose_only else "delay_margin"])
    tfs = m.loop_transfer_functions(p, tau)
    num, den = tfs["pose" if pose_only else "whole"]
    loop = ct.tf(np.trim_zeros(num, "f"), den)
    for factor, stable in ((0.97, True), (1.03, False)):
        pn, pd = ct.pade(factor * dm, 12)
        cl = ct.feedback(loop * ct.tf(pn, pd), 1)
        assert (np.max(cl.poles().real) < 0) == stable


def test_stable_subintervals_general_law_closed_form():
    # Fixed gains a, b, c > 0 without lag: stable exactly for 0 < v < b c / a (SPEC (18)).
    a, b, c, L = 0.6, 1.2, 0.7, 1.0
    p_polys = ([c], [b / L, 0.0], [a / L, 0.0, 0.0])  # p2 = c, p1 = b v/L, p0 = a v²/L
    ivs = m.stable_subintervals(p_polys)
    assert len(ivs) == 1
    lo, hi = ivs[0]
    assert lo == pytest.approx(0.0, abs=1e-12)
    assert hi == pytest.approx(b * c / a)
    # reverse gains (b < 0): stable for b c / a < v < 0 (SPEC (19))
    ivs = m.stable_subintervals(([c], [-b / L, 0.0], [a / L, 0.0, 0.0]))
    assert ivs == [(pytest.approx(-b * c / a), pytest.approx(0.0, abs=1e-12))]


def test_stable_subintervals_with_lag_match_dense_scan():
    a, b, c, L, tau = 0.6, 1.2, 2.0, 1.0, 0.3
    p_polys = ([c], [b / L, 0.0], [a / L, 0.0, 0.0])
    ivs = m.stable_subintervals(p_polys, tau, lo=-5.0, hi=5.0)
    v = np.linspace(-5, 5, 4001)
    stable = np.array([np.roots([tau, 1, c, b * x / L, a * x**2 / L]).real.max() < 0 for x in v])
    inside = np.zeros_like(stable)
    for lo, hi in ivs:
        inside |= (v > lo) & (v < hi)
    assert np.array_equal(stable, inside)
    assert len(ivs) == 1 and ivs[0][1] < b * c / a  # the lag shrinks the interval
