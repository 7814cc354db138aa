"""EKF localizer (SPEC §7.4 (b)): the update against a hand-written Kalman step, convergence."""

import math

import numpy as np

from tricycle_workbench.plant.goniometer import Goniometer, LaserErrors
from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.vehicle import initial_state, step
from tricycle_workbench.validation.localizer.dynamic import EST_FIX, EST_REJECTED, LocalizerConfig
from tricycle_workbench.validation.localizer.ekf import EKFLocalizer

ROBOT = default_robot()
LAB = default_lab_map()


def h_of(state, refl):
    """Measurement function written independently: bearing of refl from P at the state."""
    x, y, psi = state
    p = ROBOT.laser_offset
    px, py = x + p * math.cos(psi), y + p * math.sin(psi)
    return math.atan2(refl[1] - py, refl[0] - px) - psi


def test_single_update_matches_textbook_kalman_step():
    loc = EKFLocalizer(ROBOT, LAB, 2, LocalizerConfig(quantisation_correction=False))
    x0 = np.array([6.0, 5.0])
    y0 = np.array([4.0, 6.0])
    psi0 = np.array([0.2, -1.0])
    loc.reset(x0, y0, psi0)
    cov0 = loc.cov.copy()
    k = 4  # reflector index
    refl = LAB.xy[k]
    # a reading 2 mrad off the prediction of run 0 and 1 mrad off for run 1
    z = np.array([h_of((x0[j], y0[j], psi0[j]), refl) for j in range(2)]) + np.array([2e-3, -1e-3])
    st = loc.update(np.array([True, True]), 0.0, np.mod(z, 2 * np.pi), reflector=np.array([k, k]))
    assert (st == EST_FIX).all()
    r = loc.sigma_bearing**2
    for j in range(2):
        s0 = np.array([x0[j], y0[j], psi0[j]])
        eps = 1e-7
        hrow = np.array(
            [(h_of(s0 + e, refl) - h_of(s0 - e, refl)) / (2 * eps) for e in np.eye(3) * eps]
        )
        pj = cov0[j]
        s = hrow @ pj @ hrow + r
        gain = pj @ hrow / s
        innov = math.remainder(z[j] - h_of(s0, refl), 2 * math.pi)
        ref_state = s0 + gain * innov
        ref_cov = (np.eye(3) - np.outer(gain, hrow)) @ pj
        np.testing.assert_allclose([loc.x[j], loc.y[j], loc.psi[j]], ref_state, atol=1e-9)
        np.testing.assert_allclose(loc.cov[j], ref_cov, rtol=1e-5, atol=1e-14)


def test_gate_rejects_far_reading():
    loc = EKFLocalizer(ROBOT, LAB, 1)
    loc.reset(6.0, 4.0, 0.0)
    loc.cov[:] = np.diag([1e-6, 1e-6, 1e-8])  # well localised: a tight gate
    z = h_of((6.0, 4.0, 0.0), LAB.xy[0]) + math.radians(3.0)  # no reflector there
    far = [abs(math.remainder(z - h_of((6.0, 4.0, 0.0), r), 2 * math.pi)) for r in LAB.xy]
    assert min(far) > math.radians(1.0)
    st = loc.update(np.array([True]), 0.0, np.array([np.mod(z, 2 * np.pi)]))
    assert st[0] == EST_REJECTED
    assert (loc.x, loc.y) == (6.0, 4.0)


def test_converges_from_a_wrong_initial_pose():
    """Exact odometry, moving at 1 m/s, initial error 3 cm / 0.5°: after 1 s the EKF error
    is sub-millimetre and inside its own 3σ."""
    rng = np.random.default_rng(0)
    n = 6
    x0, y0 = rng.uniform(6, 8, n), rng.uniform(4, 5, n)
    psi0 = rng.uniform(-0.2, 0.2, n)
    state = initial_state(x0, y0, psi0, 0.05, v=1.0, n=n)
    gon = Goniometer(ROBOT, LAB, n, LaserErrors(), rng, rng.uniform(0, 2 * np.pi, n))
    loc = EKFLocalizer(ROBOT, LAB, n)
    loc.reset(x0 + 0.03, y0 - 0.02, psi0 + math.radians(0.5))
    for _ in range(50):
        new, traj = step(ROBOT, state, 1.0, 0.0, 0.02, return_trajectory=True)
        loc.set_odometry(state.v, state.gamma)
        loc.process(*(lambda d: (d.run, d.t, d.bearing))(gon.detect(traj)))
        loc.propagate(new.t)
        state = new
    est = loc.estimate()
    err = np.hypot(est.x - state.x, est.y - state.y)
    assert err.max() < 1e-3
    sd = np.sqrt(est.cov[:, 0, 0] + est.cov[:, 1, 1])
    assert (err < 3 * sd + 1e-4).all()
    assert np.abs(np.angle(np.exp(1j * (est.psi - state.psi)))).max() < 1e-3
