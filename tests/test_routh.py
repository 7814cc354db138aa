"""Tests of design.routh: textbook polynomials, numpy roots, and the paper's (18)/(19)."""

import numpy as np
import pytest
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tricycle_workbench.design.derivation import derive
from tricycle_workbench.design.routh import EPSILON, hurwitz_conditions, rhp_root_count, routh_array

# (coefficients, roots with Re > 0) from control textbooks (Ogata, Nise) and factorised forms.
TEXTBOOK = [
    ([1, 2, 3, 4, 5], 2),  # Ogata: two sign changes
    ([1, 2, 3, 6, 5, 3], 2),  # Nise: zero in the first column (ε method)
    ([1, 7, 6, 42, 8, 56], 0),  # Nise: row of zeros, roots ±j√2, ±j2 on the axis
    ([1, 2, 8, 12, 20, 16, 16], 0),  # Ogata: row of zeros, four roots on the imaginary axis
    ([1, 3, 3, 1], 0),  # (s + 1)³
    ([1, -4, 1, 6], 2),  # (s − 2)(s − 3)(s + 1)
    ([1, 0, 0, 0, -1], 1),  # s⁴ − 1: roots ±1, ±j (row of zeros)
    ([1, 1, 1, 1], 0),  # (s + 1)(s² + 1)
    ([1, 0, 3, 2], 2),  # s³ + 3s + 2: zero in the first column
    ([1, 1, 2, 2, 3, 5], 2),
    ([1, 0, -1, 0], 1),  # s(s² − 1): root at the origin removed
    ([2, -2], 1),
]


@pytest.mark.parametrize(("coeffs", "count"), TEXTBOOK)
def test_textbook_polynomials(coeffs, count):
    assert rhp_root_count(coeffs) == count
    assert rhp_root_count([-x for x in coeffs]) == count  # sign of the leading term


def test_symbolic_cubic_first_column():
    a0, a1, a2, a3 = sp.symbols("a0 a1 a2 a3", positive=True)
    R = routh_array([a0, a1, a2, a3])
    assert R.shape == (4, 2)
    want = [a0, a1, (a1 * a2 - a0 * a3) / a1, a3]  # textbook formula for a cubic
    for got, exp in zip(R[:, 0], want, strict=True):
        assert sp.simplify(got - exp) == 0


def test_numeric_epsilon_and_zero_row():
    R = routh_array([1, 2, 3, 6, 5, 3], eps=1e-6)
    assert R[2, 0] == pytest.approx(1e-6)  # the zero replaced by ε
    R = routh_array([1, 2, 8, 12, 20, 16, 16])
    # zero row at s^3 replaced by the derivative of 2s⁴ + 12s² + 16: 8s³ + 24s
    np.testing.assert_allclose(R[3, :2], [8.0, 24.0])
    S = routh_array(sp.Matrix([1, 2, 3, 6, 5, 3]) * sp.Symbol("k", positive=True))
    assert EPSILON in S.free_symbols


def test_paper_conditions_18_and_19():
    m = derive("11")
    S = m.symbols
    a, b, c = S["a"], S["b"], S["c"]
    vp = sp.Symbol("v", positive=True)
    vn = sp.Symbol("v", negative=True)
    c18 = _canon(hurwitz_conditions(m.coefficients, {S["v"]: vp}))
    assert c18 == _canon([a > 0, b > 0, c > 0, b * c > a * vp])
    c19 = _canon(hurwitz_conditions(m.coefficients, {S["v"]: vn}))
    assert c19 == _canon([a > 0, b < 0, c > 0, b * c < a * vn])


def _canon(relations):
    """Each strict relation as the expression that must be > 0."""
    out = set()
    for r in relations:
        assert isinstance(r, (sp.StrictGreaterThan, sp.StrictLessThan))
        d = r.lhs - r.rhs if isinstance(r, sp.StrictGreaterThan) else r.rhs - r.lhs
        out.add(sp.expand(d))
    return out


@settings(max_examples=60, deadline=None)
@given(
    a=st.floats(-3, 3),
    b=st.floats(-3, 3),
    c=st.floats(-3, 3),
    v=st.floats(-2, 2),
    L=st.floats(0.3, 3),
)
def test_conditions_agree_with_roots(a, b, c, v, L):
    m = derive("11")
    S = m.symbols
    coeffs = [1.0, c, b * v / L, a * v * v / L]
    roots = np.roots(coeffs)
    assume(np.min(np.abs(roots.real)) > 1e-6)
    stable = bool(np.all(roots.real < 0))
    if v == 0:
        return
    vs = sp.Symbol("v", positive=True) if v > 0 else sp.Symbol("v", negative=True)
    conds = hurwitz_conditions(m.coefficients, {S["v"]: vs})
    subs = {S["a"]: a, S["b"]: b, S["c"]: c, vs: v, S["L"]: L}
    assert all(bool(cd.subs(subs)) for cd in conds) == stable


poly = st.lists(st.integers(-9, 9), min_size=2, max_size=8).filter(lambda p: p[0] != 0)


@settings(max_examples=150, deadline=None)
@given(p=poly)
def test_integer_polynomials_vs_numpy(p):
    roots = np.roots(p)
    # on the imaginary axis numpy cannot decide the sign: skip those
    assume(roots.size == 0 or np.min(np.abs(roots.real)) > 1e-5 * max(1, np.max(np.abs(roots))))
    assert rhp_root_count(p) == int(np.sum(roots.real > 0))


@settings(max_examples=100, deadline=None)
@given(roots=st.lists(st.complex_numbers(max_magnitude=5), min_size=1, max_size=3))
def test_mirror_pairs_and_float_coefficients(roots):
    # polynomials with symmetric root pairs ±r produce zero rows; build from known roots
    r = np.asarray(roots)
    assume(np.all(np.abs(r.real) > 1e-2) and np.all(np.abs(r) > 1e-2))
    full = np.concatenate([r, np.conj(r)])
    coeffs = np.real(np.poly(full))
    assert rhp_root_count(coeffs) == int(np.sum(full.real > 0))
    mirrored = np.real(np.poly(np.concatenate([full, -full])))
    mirrored[1::2] = 0.0  # an even polynomial exactly: the Routh array has a zero row
    assert rhp_root_count(mirrored) == full.size
