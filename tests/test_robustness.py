"""Tests of design.robustness: mismatch coefficients, lag, exact schedule ranges, searches.

Independent references: eigenvalues of A_p(v, L′) − B_p K(v, L) from design.derivation's
plant and feedback row (numeric matrices, not our coefficient function); numpy.roots scans;
the SPEC closed forms ((18)/(19) for the fixed gains' speed interval); brute-force dense
minimisation.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.design import margins as mg
from tricycle_workbench.design import robustness as rb
from tricycle_workbench.design.derivation import feedback_row, plant_matrices

VARIANTS = ["11", "12", "13", "20", "21", "22"]


def _schedule(speeds, a, b, c):
    """A test-local, independent SPEC §10 schedule (forward speeds only, held at the ends)."""

    def sched(v):
        vc = np.clip(np.asarray(v, dtype=float), speeds[0], speeds[-1])
        cc = None if c is None else np.interp(vc, speeds, c)
        return np.interp(vc, speeds, a), np.interp(vc, speeds, b), cc

    return sched


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(VARIANTS),
    st.floats(0.05, 3.0),
    st.floats(0.05, 3.0),
    st.floats(0.05, 3.0),
    st.floats(-1.5, 1.5).filter(lambda x: abs(x) > 0.05),
    st.floats(0.5, 2.0),
    st.floats(0.9, 1.1),
)
def test_mismatch_coefficients_match_plant_and_feedback_row(variant, a, b, c, v, L, ratio):
    lp = L * ratio
    p = rb.coefficient_function(variant)(a, b, c, v, L, lp)
    A, B = plant_matrices(v, lp)
    K = feedback_row(variant, a, b, c, v, L)
    Acl = A - B @ K[None, :]
    ref = np.real(np.poly(np.linalg.eigvals(Acl)))
    assert np.allclose(p, ref, rtol=1e-7, atol=1e-9)
    # structure used by design.margins: the servo-lagged loop of the physical plant has the
    # same poles as the canonical form built from p alone
    tau = 0.05
    A4 = np.zeros((4, 4))
    A4[:3, :3], A4[:3, 3:] = A, B
    A4[3, :3], A4[3, 3] = -K / tau, -1 / tau
    ref4 = np.sort_complex(np.linalg.eigvals(A4))
    ours = np.sort_complex(mg.closed_loop_poles(p, tau))
    assert np.allclose(ours, ref4, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("variant", ["12", "20"])
def test_loop_transfer_functions_match_physical_plant(variant):
    # K (sI − A_p)^{-1} B_p / (τ s + 1) of the real plant equals the whole-loop N/D, and with
    # the γ term closed undelayed, the pose terms' loop equals the pose N/D.
    a, b, c, v, L, lp, tau = 0.6, 1.1, 1.7, 0.7, 1.0, 1.02, 0.05
    p = rb.coefficient_function(variant)(a, b, c, v, L, lp)
    A, B = plant_matrices(v, lp)
    K = feedback_row(variant, a, b, c, v, L)
    tfs = mg.loop_transfer_functions(p, tau)
    for s in (0.3j, 1.0 + 2.0j, 5.0j):
        G = np.linalg.solve(s * np.eye(3) - A, B)[:, 0] / (tau * s + 1)  # u -> x
        whole = K @ G
        pose = (K[:2] @ G[:2]) / (1 + K[2] * G[2])
        n, d = tfs["whole"]
        assert np.polyval(n, s) / np.polyval(d, s) == pytest.approx(whole, rel=1e-9)
        n, d = tfs["pose"]
        assert np.polyval(n, s) / np.polyval(d, s) == pytest.approx(pose, rel=1e-9)


def test_fixed_gain_interval_without_lag_is_spec_18_19():
    # The ideal loop (τ = 0, L′ = L): SPEC (18) 0 < v < b c / a for b > 0, (19) b c / a < v < 0
    # for b < 0 (general law); the simple law with a, b > 0: every v > 0.
    model = rb.LoopModel("12", 1.0)
    for a, b, c, v in ((0.6, 1.2, 0.7, 0.5), (0.6, -1.2, 0.7, -0.5), (2.0, 0.5, 3.0, 0.2)):
        lo, hi = rb.fixed_gain_interval(model, a, b, c, v)
        ref = sorted((0.0, b * c / a))
        assert lo == pytest.approx(ref[0], abs=1e-9)
        assert hi == pytest.approx(ref[1], rel=1e-9, abs=1e-9)
    assert rb.fixed_gain_interval(rb.LoopModel("20", 1.3), 0.7, 1.1, None, 0.4) == (0.0, np.inf)


def _spec_cubic(law, a, b, c, v, L):
    """The ideal closed loop's cubic typed from the SPEC (independent of the derivation)."""
    if law == "general":
        return np.array([1.0, c, b * v / L, a * v * v / L])
    return np.polymul([1.0, b, a * v], [1.0, v / L])


@settings(max_examples=60, deadline=None)
@given(
    a=st.floats(-2, 3),
    b=st.floats(-3, 3),
    c=st.floats(-2, 3),
    L=st.floats(0.3, 3.0),
    variant=st.sampled_from(VARIANTS),
    k=st.integers(0, 39),
)
def test_fixed_gain_interval_without_lag_vs_roots(a, b, c, L, variant, k):
    # numpy roots on a speed scan: every speed inside the interval is stable, and the run of
    # stable speeds around the reference speed (same sign) lies inside it.
    law = "general" if variant[0] == "1" else "simple"
    v = np.array([x for x in np.linspace(-4, 4, 41) if x != 0])
    v0 = float(v[k])
    lo, hi = rb.fixed_gain_interval(
        rb.LoopModel(variant, L), a, b, None if law == "simple" else c, v0
    )
    margin = np.array([np.roots(_spec_cubic(law, a, b, c, x, L)).real.max() for x in v])
    clear = (np.abs(margin) > 1e-6) & (np.minimum(np.abs(v - lo), np.abs(v - hi)) > 1e-6)
    inside = (v > lo) & (v < hi)
    assert np.all(margin[inside & clear] < 0), (lo, hi)
    if margin[k] < -1e-6:
        assert lo < v0 < hi
        j = k
        while j >= 0 and margin[j] < 0 and v[j] * v0 > 0:
            assert not clear[j] or inside[j], (v[j], lo, hi)
            j -= 1
        j = k
        while j < v.size and margin[j] < 0 and v[j] * v0 > 0:
            assert not clear[j] or inside[j], (v[j], lo, hi)
            j += 1


@pytest.mark.parametrize("variant", ["12", "20"])
def test_fixed_gain_interval_with_lag_matches_root_scan(variant):
    a, b, c, L, tau, lp = 0.8, 1.2, 2.0, 1.0, 0.25, 0.98
    model = rb.LoopModel(variant, L, steer_lag=tau)
    lo, hi = rb.fixed_gain_interval(model, a, b, c, 0.5, wheelbase_plant=lp)
    v = np.linspace(0.01, 12.0, 3000)
    p = rb.coefficient_function(variant)(a, b, c, v, L, lp)
    stable = np.array([np.roots([tau, *pk]).real.max() < 0 for pk in p])
    inside = (v > lo) & (v < hi)
    assert np.array_equal(stable, inside)


def test_envelope_pieces_both_directions():
    pieces = rb.envelope_pieces([-0.5, -0.1, 0.1, 0.3, 0.5], 0.1)
    assert pieces == [
        (pytest.approx(-0.55), -0.5, "beyond"),
        (-0.5, -0.1, "between entries"),
        (-0.1, 0.0, "toward zero"),
        (0.0, 0.1, "toward zero"),
        (0.1, 0.3, "between entries"),
        (0.3, 0.5, "between entries"),
        (0.5, pytest.approx(0.55), "beyond"),
    ]
    with_zero = rb.envelope_pieces([0.0, 0.5, 1.0], 0.0)
    assert with_zero == [(0.0, 0.5, "between entries"), (0.5, 1.0, "between entries")]


def test_schedule_unstable_between_stable_entries_is_exact():
    # Time-domain placement (real poles −0.3, −0.5, −0.5) at only 0.1 and 1.5 m/s: each entry
    # is stable (b c > a v), but the linearly interpolated gains are not in between.
    from tricycle_workbench.design.placement import place

    speeds = np.array([0.1, 1.5])
    a, b, c = place("12", [-0.3, -0.5, -0.5], speeds, 1.0)
    model = rb.LoopModel("12", 1.0)
    assert np.all(b * c > a * speeds)  # SPEC (18) at each entry
    sched = _schedule(speeds, a, b, c)
    bad = rb.schedule_unstable_ranges(model, sched, rb.envelope_pieces(speeds, 0.1))
    assert len(bad) == 1
    v = np.linspace(0.001, 1.65, 20001)
    aa, bb, cc = sched(v)
    unstable = bb * cc <= aa * v  # independent: (18) directly on the scheduled gains
    lo, hi = v[unstable].min(), v[unstable].max()
    assert bad[0][0] == pytest.approx(lo, abs=2e-4)
    assert bad[0][1] == pytest.approx(hi, abs=2e-4)


def test_schedule_unstable_ranges_with_lag_match_root_scan():
    from tricycle_workbench.design.placement import place

    speeds = np.array([0.2, 0.6, 1.0])
    a, b, c = place("20", [-2.0 + 2.0j, -2.0 - 2.0j], speeds, 1.0)
    tau = 0.4  # a slow servo destabilises the fast design above ~0.58 m/s
    model = rb.LoopModel("20", 1.0, steer_lag=tau)
    sched = _schedule(speeds, a, b, c)
    bad = rb.schedule_unstable_ranges(model, sched, rb.envelope_pieces(speeds, 0.5))
    v = np.linspace(1e-3, 1.5, 6001)
    aa, bb, _ = sched(v)
    p = rb.coefficient_function("20")(aa, bb, 0.0, v, 1.0, 1.0)
    unstable = np.array([np.roots([tau, *pk]).real.max() >= 0 for pk in p])
    inside = np.zeros_like(unstable)
    for lo, hi in bad:
        inside |= (v >= lo) & (v <= hi)
    assert unstable.any() and not unstable.all()
    assert np.array_equal(unstable, inside)


def test_minimise_on_pieces_matches_brute_force():
    from tricycle_workbench.design.placement import place

    speeds = np.array([0.1, 0.5, 1.0, 1.5])
    a, b, c = place("12", [-1.0, -0.8 + 0.6j, -0.8 - 0.6j], speeds, 1.0)
    model = rb.LoopModel("12", 1.0, steer_lag=0.05)
    sched = _schedule(speeds, a, b, c)

    def zeta(v):
        return model.metrics(*sched(v), v, which={"poles"})["zeta"]

    pieces = rb.envelope_pieces(speeds, 0.1)
    worst, v_worst, _ = rb.minimise_on_pieces(zeta, pieces)
    v = np.linspace(1e-4, 1.65, 200001)
    brute = zeta(v)
    assert worst == pytest.approx(brute.min(), abs=1e-6)
    assert v_worst == pytest.approx(v[np.argmin(brute)], abs=1e-3)


def test_minimise_on_interval_matches_brute_force():
    lo, hi = np.array([0.0, -1.0]), np.array([3.0, 1.0])

    def f(x):
        return np.cos(3 * x) + 0.1 * x

    best, xb = rb.minimise_on_interval(f, lo, hi)
    for i in range(2):
        x = np.linspace(lo[i], hi[i], 100001)
        assert best[i] == pytest.approx(f(x).min(), abs=1e-8)
        assert xb[i] == pytest.approx(x[np.argmin(f(x))], abs=1e-4)


@pytest.mark.parametrize("variant", ["20", "21", "22"])
def test_simple_law_loop_by_hand(variant):
    # Hand derivation (SPEC §4.2 laws linearised in (ε_O, ξ, γ), plant with L′): K = (a, aL + b,
    # b + v/L), so K(s)G(s) = ((b + v/L) s² + (aL + b) v/L′ s + a v²/L′) / s³, and with L′ = L
    # the cubic factors as (s² + b s + a v)(s + v/L) (SPEC (23), (24)).
    a, b, v, L, lp = 0.7, 1.3, 0.6, 1.1, 1.05
    p = rb.coefficient_function(variant)(a, b, None, v, L, lp)
    assert np.allclose(p, [1.0, b + v / L, (a * L + b) * v / lp, a * v**2 / lp])
    p_nom = rb.coefficient_function(variant)(a, b, None, v, L, L)
    assert np.allclose(p_nom, np.polymul([1, b, a * v], [1, v / L]))
