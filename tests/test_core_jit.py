import math

import numba
import numpy as np

from tricycle_workbench.core import jit


def test_kernel_compiles_with_numpys_error_model():
    @jit.kernel
    def ratio(a, b):
        return a / b

    assert ratio(1.0, 0.0) == math.inf and math.isnan(ratio(0.0, 0.0))  # no ZeroDivisionError
    assert ratio(np.float64(3.0), 4.0) == 0.75


def test_kernel_without_a_writable_cache_compiles_in_memory(monkeypatch):
    # numba raises when no cache directory can be found (read-only install and home): the
    # kernel must still compile, without a cache, instead of failing at import
    real = numba.njit
    calls = []

    def njit(**options):
        calls.append(options)
        if options.get("cache"):
            raise RuntimeError("cannot cache function 'f': no locator available for file 'x'")
        return real(**options)

    monkeypatch.setattr(jit.numba, "njit", njit)

    @jit.kernel
    def twice(x):
        return 2.0 * x

    assert twice(1.5) == 3.0
    assert [c.get("cache", False) for c in calls] == [True, False]
    assert all(c["error_model"] == "numpy" and c["nogil"] for c in calls)


def test_nan_max_and_nan_min_are_numpys_maximum_and_minimum():
    vals = [0.0, -0.0, 1.5, -2.0, math.inf, -math.inf, math.nan, 5e-324]
    for a in vals:
        for b in vals:
            for ours, theirs in ((jit.nan_max, np.maximum), (jit.nan_min, np.minimum)):
                got, want = ours(a, b), float(theirs(a, b))
                assert (math.isnan(got) and math.isnan(want)) or got == want, (a, b)


def test_nan_clip_is_numpys_clip():
    vals = [0.0, -0.0, 1.5, -2.0, 1e9, -1e9, math.inf, -math.inf, math.nan, 5e-324]
    for v in vals:
        got, want = jit.nan_clip(v, 1e8), float(np.clip(v, -1e8, 1e8))
        same = got == want and math.copysign(1.0, got) == math.copysign(1.0, want)
        assert (math.isnan(got) and math.isnan(want)) or same, v
