"""Tests of tricycle_workbench.design.placement: the must-show pole-placement properties of issue 2.

For random stable pole sets, speeds (forward and reverse), both domains and every variant:
- the closed-loop polynomial of the tuned gains, written with the SPEC's formulas (general:
  [1, c, b v/L, a v²/L]; simple: (s² + b s + a v)(s + v/L)), has the requested coefficients
  (relative error <= 1e-12);
- its roots (numpy) equal the requested poles where these are >= 1e-3 apart (<= 1e-9);
- the eigenvalues of a finite-difference linearisation of the nonlinear closed loop
  (tests/test_derivation.numeric_jacobian, from plant.kinematics) match (<= 1e-6).
"""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_derivation import numeric_jacobian

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.placement import (
    characteristic_coefficients,
    pair_zeta_wn,
    place,
    poles_from_spec,
    poles_of_gains,
    validate_poles,
)

GENERAL = ("11", "12", "13")
SIMPLE = ("20", "21", "22")


@st.composite
def pole_sets(draw, law):
    """A stable, conjugate-closed pole set (as the user would give it)."""
    rate = st.floats(0.05, 4.0)
    if draw(st.booleans()):  # a complex pair
        sigma, omega = draw(rate), draw(st.floats(0.01, 4.0))
        pair = [complex(-sigma, omega), complex(-sigma, -omega)]
    else:  # two reals
        pair = [complex(-draw(rate), 0), complex(-draw(rate), 0)]
    if law == "simple":
        return pair
    return [complex(-draw(rate), 0), *pair]


def _spec_coefficients(law, a, b, c, v, L):
    if law == "general":
        return np.array([1.0, c, b * v / L, a * v * v / L])
    return np.polymul([1.0, b, a * v], [1.0, v / L])


def _match(requested, got, tol):
    """Each well-separated requested pole has a computed pole within tol."""
    req = np.asarray(requested)
    for i, p in enumerate(req):
        others = np.delete(req, i)
        if others.size and np.min(np.abs(others - p)) < 1e-3:
            continue
        assert np.min(np.abs(got - p)) <= tol * max(1.0, abs(p)), (p, got)


def _check(variant, law, poles, v, L, domain):
    a, b, c = place(variant, poles, v, L, domain)
    scale = abs(v) if domain == "distance" else 1.0
    time_poles = np.asarray(poles) * scale
    if law == "simple":
        time_poles = np.append(time_poles, -v / L)
        assert c is None
    want = np.real(np.poly(time_poles))
    got = _spec_coefficients(law, float(a), float(b), None if c is None else float(c), v, L)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
    # the package's own coefficient function agrees with the SPEC formulas
    np.testing.assert_allclose(characteristic_coefficients(variant, a, b, c, v, L), got, rtol=1e-13)
    _match(time_poles, np.roots(got), 1e-9)
    _match(time_poles, poles_of_gains(variant, a, b, c, v, L), 1e-9)
    # independent numeric linearisation of the nonlinear closed loop
    sep = min(abs(p - q) for i, p in enumerate(time_poles) for q in time_poles[i + 1 :])
    if sep >= 1e-2:
        J = numeric_jacobian(variant, float(a), float(b), 0.0 if c is None else float(c), v, L)
        eig = np.linalg.eigvals(J)
        _match(time_poles, eig, 1e-6)


speeds_any = st.floats(0.05, 3.0).flatmap(lambda s: st.sampled_from([s, -s]))


@settings(max_examples=150, deadline=None)
@given(
    variant=st.sampled_from(GENERAL),
    poles=pole_sets("general"),
    v=speeds_any,
    L=st.floats(0.3, 3.0),
    domain=st.sampled_from(["time", "distance"]),
)
def test_general_law_placement(variant, poles, v, L, domain):
    _check(variant, "general", poles, v, L, domain)


@settings(max_examples=150, deadline=None)
@given(
    variant=st.sampled_from(SIMPLE),
    poles=pole_sets("simple"),
    v=st.floats(0.05, 3.0),
    L=st.floats(0.3, 3.0),
    domain=st.sampled_from(["time", "distance"]),
)
def test_simple_law_placement(variant, poles, v, L, domain):
    _check(variant, "simple", poles, v, L, domain)


def test_vectorised_over_speeds_and_sign_of_b():
    v = np.array([-1.5, -0.5, 0.2, 1.0, 2.0])
    a, b, c = place("11", [-1, -0.8 + 0.6j, -0.8 - 0.6j], v, 1.2)
    assert a.shape == b.shape == c.shape == v.shape
    assert np.all(a > 0) and np.all(c > 0) and np.all(np.sign(b) == np.sign(v))
    # SPEC §4.1 closed forms, λ = 1, σ = 0.8, ω = 0.6
    np.testing.assert_allclose(c, 1 + 2 * 0.8)
    np.testing.assert_allclose(b, 1.2 * (2 * 0.8 + 0.8**2 + 0.6**2) / v)
    np.testing.assert_allclose(a, 1.2 * (0.8**2 + 0.6**2) / v**2)


def test_distance_domain_scaling_and_zero_speed():
    v = np.array([-1.0, -0.25, 0.0, 0.25, 1.0])
    a, b, c = place("11", [-1, -1 + 1j, -1 - 1j], v, 1.0, "distance")
    assert a[2] == b[2] == c[2] == 0.0
    np.testing.assert_allclose(a, np.abs(v) * a[-1])  # a ∝ |v|
    np.testing.assert_allclose(b, v * b[-1])  # b ∝ v
    np.testing.assert_allclose(c, np.abs(v) * c[-1])  # c ∝ |v|
    a, b, _ = place("20", [-1 + 1j, -1 - 1j], [0.0, 0.5], 1.0, "distance")
    assert a[0] == b[0] == 0.0 and a[1] > 0 and b[1] > 0


def test_bad_input():
    good = [-1, -0.8 + 0.6j, -0.8 - 0.6j]
    bad = [
        dict(poles=good, speeds=[0.0, 1.0]),  # v = 0 in the time domain
        dict(poles=[0.1, -1 + 1j, -1 - 1j], speeds=[1.0]),  # unstable
        dict(poles=[-1, -1 + 1j, -1 - 2j], speeds=[1.0]),  # not conjugate
        dict(poles=[-1, -2], speeds=[1.0]),  # wrong count
        dict(poles=[-1 + 1j, -1 - 1j, -1 + 2j], speeds=[1.0]),  # no real pole
        dict(poles=good, speeds=[float("nan")]),
        dict(poles=[float("inf"), -1, -2], speeds=[1.0]),
        dict(poles=good, speeds=[1.0], wheelbase=0.0),
        dict(poles=good, speeds=[1.0], wheelbase=float("nan")),
        dict(poles=good, speeds=[1.0], domain="space"),
    ]
    for kw in bad:
        kw = {"wheelbase": 1.0, "domain": "time", **kw}
        with pytest.raises(TricycleInputError):
            place("12", kw["poles"], kw["speeds"], kw["wheelbase"], kw["domain"])
    with pytest.raises(TricycleInputError, match="zero-dynamics"):
        place("20", [-1 + 1j, -1 - 1j], [-0.5, 0.5], 1.0)


def test_validate_poles_symmetrises():
    p = validate_poles("general", [-1 + 1e-14j, -0.5 + 1j, -0.5 - 1j])
    assert p[0].imag == 0 and p[1] == np.conj(p[2])


@settings(max_examples=60, deadline=None)
@given(
    zeta=st.floats(0.05, 3.0),
    wn=st.floats(0.05, 5.0),
    k=st.floats(0.1, 5.0),
)
def test_descriptive_spec_round_trip(zeta, wn, k):
    p = poles_from_spec("general", zeta, wn, real_ratio=k)
    assume(abs(zeta - 1) > 1e-6)
    # the pair's polynomial is s² + 2ζω_n s + ω_n² (independent definition)
    pair = p[1:]
    np.testing.assert_allclose(np.real(np.poly(pair)), [1, 2 * zeta * wn, wn * wn], rtol=1e-9)
    assert p[0] == pytest.approx(-k * wn)
    if zeta < 1:
        z, w = pair_zeta_wn(p)
        assert z == pytest.approx(zeta) and w == pytest.approx(wn)
    ps = poles_from_spec("simple", zeta, settling=4.0 / (zeta * wn))
    np.testing.assert_allclose(np.sort_complex(ps), np.sort_complex(pair), rtol=1e-9)
    with pytest.raises(TricycleInputError):
        poles_from_spec("simple", zeta, wn, real_ratio=k)


@settings(max_examples=40, deadline=None)
@given(
    variant=st.sampled_from(GENERAL),
    poles=pole_sets("general"),
    v=speeds_any,
    L=st.floats(0.3, 3.0),
)
def test_python_control_place_agrees(variant, poles, v, L):
    """python-control's place on the named StateSpace model gives our feedback row."""
    import control

    from tricycle_workbench.design.derivation import feedback_row
    from tricycle_workbench.design.linear import closed_loop_ss, plant_ss

    p = np.asarray(poles)
    sep = min(abs(x - y) for i, x in enumerate(p) for y in p[i + 1 :])
    assume(sep > 0.05)  # place() (Kautsky-Nichols) needs distinct poles
    plant = plant_ss(v, L)
    assert plant.state_labels == ["eps_O", "xi", "gamma"]
    assert plant.input_labels == ["gamma_dot"]
    K_ref = control.place(plant.A, plant.B, p)
    a, b, c = place(variant, poles, v, L)
    K = feedback_row(variant, float(a), float(b), float(c), v, L)
    np.testing.assert_allclose(K, K_ref[0], rtol=1e-7, atol=1e-9 * np.max(np.abs(K_ref)))
    cl = closed_loop_ss(variant, float(a), float(b), float(c), v, L)
    _match(p, control.poles(cl), 1e-7)


def test_statespace_outputs_and_step_response():
    import control

    from tricycle_workbench.design.linear import closed_loop_ss

    a, b, c = place("12", [-1, -0.8 + 0.6j, -0.8 - 0.6j], 0.5, 1.0)
    cl = closed_loop_ss("12", float(a), float(b), float(c), 0.5, 1.0, extra_outputs=True)
    assert cl.output_labels == ["eps_O", "xi", "gamma", "eps_C", "xi_r"]
    resp = control.step_response(cl, T=np.linspace(0, 40, 401))
    y = np.asarray(resp.outputs)[:, 0, -1]
    # unit steering-rate disturbance: the stable loop settles where A x + B = 0
    x_ss = np.linalg.solve(cl.A, -cl.B[:, 0])
    np.testing.assert_allclose(y[:3], x_ss, rtol=1e-3, atol=1e-6)


@settings(max_examples=150, deadline=None)
@given(
    a=st.floats(-5, 5),
    b=st.floats(-5, 5),
    c=st.floats(-5, 5),
    v=st.floats(-3, 3),
    L=st.floats(0.3, 3.0),
)
def test_poles_of_gains_vs_numpy_roots(a, b, c, v, L):
    """Closed-form cubic roots (any gains, stable or not) against numpy.roots."""
    coeffs = _spec_coefficients("general", a, b, c, v, L)
    want = np.roots(coeffs)
    got = poles_of_gains("11", a, b, c, v, L)
    assert got.shape == (3,)
    sep = min(abs(x - y) for i, x in enumerate(want) for y in want[i + 1 :])
    if sep > 1e-3:
        _match(want, got, 1e-8)
    # in every case the polynomial of the computed roots reproduces the coefficients
    np.testing.assert_allclose(
        np.real(np.poly(got)), coeffs, rtol=1e-7, atol=1e-9 * np.max(np.abs(coeffs))
    )
