import math

import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.plant.odometry import OdometryErrors, dead_reckon, sample_odometry
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.vehicle import initial_state, step


def test_default_odometry_is_exact():
    s = initial_state(0.0, 0.0, 0.0, np.linspace(-1, 1, 5), v=np.linspace(-0.5, 1.5, 5))
    v, g = sample_odometry(default_robot(), s)
    np.testing.assert_array_equal(v, s.v)
    np.testing.assert_array_equal(g, s.gamma)


def test_per_run_scale_and_bias_statistics():
    rng = np.random.default_rng(0)
    n = 20000
    err = OdometryErrors(traction_scale_sigma=0.003, steer_bias_sigma=math.radians(0.1))
    run = err.draw(rng, n)
    s = initial_state(0.0, 0.0, 0.0, 0.2, v=1.0, n=n)
    v, g = sample_odometry(default_robot(), s, err, rng, run)
    # the per-run values are applied exactly (no noise configured) ...
    np.testing.assert_allclose(v, 1.0 + run.traction_scale, atol=1e-15)
    np.testing.assert_allclose(g, 0.2 + run.steer_bias, atol=1e-15)
    # ... and drawn with the requested spread (4-sigma bounds of the sample std)
    assert abs(np.std(v - 1.0) / 0.003 - 1) < 4 / math.sqrt(2 * n)
    assert abs(np.std(g - 0.2) / math.radians(0.1) - 1) < 4 / math.sqrt(2 * n)


def test_noise_and_quantisation():
    rng = np.random.default_rng(1)
    n = 20000
    err = OdometryErrors(
        traction_noise_sigma=0.005, steer_noise_sigma=1e-3, steer_quantum=1e-4, traction_quantum=0
    )
    s = initial_state(0.0, 0.0, 0.0, 0.3, v=0.8, n=n)
    v, g = sample_odometry(default_robot(), s, err, rng, err.draw(rng, n))
    assert abs(np.std(v) / (0.8 * 0.005) - 1) < 0.02
    q = g / 1e-4
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)  # multiples of the quantum
    assert abs(np.mean(g) - 0.3) < 4 * 1e-3 / math.sqrt(n) + 1e-5


def test_negative_sigma_refused():
    with pytest.raises(TricycleInputError, match="steer_noise_sigma"):
        OdometryErrors(steer_noise_sigma=-1.0)


def test_dead_reckoning_with_exact_odometry_reproduces_the_truth():
    robot = default_robot()
    s = initial_state(1.0, 2.0, 0.3, 0.0, v=0.0)
    xd, yd, pd = s.x, s.y, s.psi
    for k in range(300):
        u = 0.4 * math.sin(0.05 * k)
        # the plant's sub-steps hold γ nearly constant; dead reckoning on the 50 Hz samples
        v, g = sample_odometry(robot, s)
        xd, yd, pd = dead_reckon(xd, yd, pd, v, g, robot.control_period, robot.wheelbase)
        s = step(robot, s, 0.8, u)
    # dead reckoning holds γ over a period while the truth ramps it: an O(T) drift bound
    assert math.hypot(xd[0] - s.x[0], yd[0] - s.y[0]) < 0.02
    # on a constant arc it is exact: closed-form circle of radius L / tan γ
    x, y, p = dead_reckon(0.0, 0.0, 0.0, 0.5, 0.5, math.pi, 1.0)
    r = 1.0 / math.tan(0.5)
    phi = 0.5 * math.sin(0.5) * math.pi
    assert math.isclose(x, r * math.sin(phi), abs_tol=1e-12)
    assert math.isclose(y, r - r * math.cos(phi), abs_tol=1e-12)
    assert math.isclose(p, phi, abs_tol=1e-12)
