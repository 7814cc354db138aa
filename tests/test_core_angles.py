import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.angles import mod_two_pi, wrap_angle, wrap_scalar


@settings(deadline=None)  # the first call loads the compiled kernel (numba) in this process
@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a):
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi
    # same direction: compare unit vectors, independent of the modulo arithmetic
    assert abs(math.cos(w) - math.cos(a)) < 1e-9 and abs(math.sin(w) - math.sin(a)) < 1e-9


def test_wrap_angle_half_open_and_arrays():
    assert wrap_angle(math.pi) == -math.pi
    assert wrap_angle(-math.pi) == -math.pi
    assert wrap_angle(-1e-300) <= 0.0
    out = wrap_angle(np.array([0.0, 3 * math.pi, -3 * math.pi, 2 * math.pi - 1e-17]))
    assert out.shape == (4,) and np.all(out < math.pi) and np.all(out >= -math.pi)


def _wrap_by_mod(a):
    """The definition: np.mod of a + π, shifted back, half-open at π (independent of the
    large-array path of wrap_angle)."""
    with np.errstate(invalid="ignore"):  # inf and NaN give NaN, as wrap_angle's
        r = np.mod(np.asarray(a, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
        return np.where(r >= np.pi, r - 2.0 * np.pi, r)


_SPECIAL = [
    s * math.pi + d
    for s in range(-6, 7)
    for d in (0.0, 1e-16, -1e-16, 4e-16, -4e-16, 1e-300, -1e-300)
] + [0.0, -0.0, math.inf, -math.inf, math.nan, 1e308, -1e308, 5e-324, -5e-324, 2e4, -2e4]


@given(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=64),
    st.sampled_from([(2048,), (32, 64), (4, 16, 32)]),
)
def test_wrap_angle_of_large_arrays_is_bit_for_bit_the_definition(values, shape):
    n = int(np.prod(shape))
    pool = np.array(values + _SPECIAL)
    rng = np.random.default_rng(len(values))
    x = np.concatenate([pool, rng.normal(0.0, 4.0, n)])[rng.permutation(n + pool.size)[:n]]
    x = x.reshape(shape)
    got, want = wrap_angle(x), _wrap_by_mod(x)
    assert got.shape == shape
    assert np.array_equal(got, want, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(want))


def test_wrap_angle_of_a_large_strided_view_and_of_every_boundary():
    x = np.array(_SPECIAL * 200)  # 20,400 values around every multiple of π
    want = _wrap_by_mod(x)
    assert np.array_equal(wrap_angle(x), want, equal_nan=True)
    view = np.tile(x, (3, 1)).T[::2, 1]  # non-contiguous
    assert np.array_equal(wrap_angle(view), want[::2], equal_nan=True)


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=1023))
def test_wrap_angle_of_small_arrays_and_wrap_scalar_are_bit_for_bit_the_definition(values):
    # the compiled path (below 1,024 angles) and the scalar the kernels use
    for x in (np.array(values), np.array(_SPECIAL)):
        want = _wrap_by_mod(x)
        got = wrap_angle(x)
        assert np.array_equal(got, want, equal_nan=True)
        assert np.array_equal(np.signbit(got), np.signbit(want))
        one = np.array([wrap_scalar(float(v)) for v in x])
        assert np.array_equal(one, want, equal_nan=True)
        assert np.array_equal(np.signbit(one), np.signbit(want))
        rem = np.array([mod_two_pi(float(v)) for v in x])  # the remainder alone
        with np.errstate(invalid="ignore"):  # the remainder of ±inf is NaN
            ref = np.mod(x, 2.0 * np.pi)
        assert np.array_equal(rem, ref, equal_nan=True)
        assert np.array_equal(np.signbit(rem), np.signbit(ref))
    assert isinstance(wrap_angle(values[0]), float)
    assert wrap_angle(np.array(values).reshape(1, -1)).shape == (1, len(values))
