"""Tests of tricycle_workbench.design.frenet_loop (the ideal continuous-time closed loop)."""

import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.frenet_loop import (
    ContinuousLoop,
    continuous_closed_loop,
    frenet_closed_loop,
)
from tricycle_workbench.design.gains import tune
from tricycle_workbench.plant.paths import chain, line, paper_track

SPEEDS = np.round(np.arange(0.1, 1.51, 0.1), 10)


def _table(sigma=0.8, omega=0.6):
    poles = [complex(-sigma, omega), complex(-sigma, -omega)]
    return tune("cruise", "simple", "20", poles, SPEEDS, 1.0)


def test_continuous_loop_small_offset_matches_closed_form():
    # straight line, law (20) exact: ε'' + b ε' + a v ε = 0 for small ε (poles -σ ± jω)
    sigma, omega, v = 0.8, 0.6, 0.5
    table = _table(sigma, omega)
    path = chain((5.0, 6.0), 0.0, [line(20.0)])
    e0 = 1e-4
    t, q = continuous_closed_loop(table, path, v, [e0, 0.0, 0.0, 0.0], 8.0, dt=0.01)
    # ξ_r(0) = 0 -> ε'(0) = 0
    closed = e0 * np.exp(-sigma * t) * (np.cos(omega * t) + sigma / omega * np.sin(omega * t))
    np.testing.assert_allclose(q[:, 0], closed, atol=1e-9)
    assert q[-1, 3] == pytest.approx(v * 8.0, rel=1e-6)  # s advances at v (ξ ≈ 0)


def test_math_and_casadi_backends_agree_on_the_paper_track():
    table = _table()
    path = paper_track()
    f_ca = frenet_closed_loop(table, path, 0.2, backend="casadi")
    f_py = frenet_closed_loop(table, path, 0.2, backend="math")
    for q in ([0.1, -0.2, 0.3, 0.5], [0.0, 0.1, -0.1, 3.0], [-0.05, 0.0, 0.2, 6.5]):
        np.testing.assert_allclose(np.asarray(f_ca(q)).ravel(), f_py(*q), rtol=1e-12, atol=1e-14)
    loop = ContinuousLoop(table, path, 0.2, 1.0, dt=0.05, rhs=f_ca)
    assert loop.run([0.1, 0.0, 0.0, 0.0]).shape == (21, 4)
    with pytest.raises(TricycleInputError, match="backend"):
        frenet_closed_loop(table, path, 0.2, backend="numpy")
