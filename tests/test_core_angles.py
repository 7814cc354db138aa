import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from tricycle_workbench.core.angles import wrap_angle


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
