"""Benchmark ``plant_vectorised``: simulated vehicle-seconds per wall second.

Ours: :func:`plant.vehicle.step` (1 kHz plant: 20 exact-arc sub-steps per 20 ms control
period, lagged steering servo) plus :meth:`plant.goniometer.Goniometer.detect` (8 reflectors
of the default lab, 8 Hz head, crossings by root finding), for 1 vehicle and for 1,000
vehicles stepped together as arrays, with steering-rate commands changing every period.

Baseline (what a user would do instead): the same open-loop kinematics (pose, servo
reference and lagged steering angle; no goniometer at all, which favours the baseline)
integrated vehicle by vehicle with ``scipy.integrate.solve_ivp`` (RK45), restarted at every
control period because the commands change there, at equal accuracy: the loosest
``rtol``/``atol`` in a ladder whose end-point error against a DOP853 reference at 1e-13 is
within 1 µm — our own error is measured the same way and reported.
"""

import math
import time
from dataclasses import replace

import numpy as np
from scipy.integrate import solve_ivp

from tricycle_workbench.plant.goniometer import Goniometer
from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.vehicle import initial_state, step

ROBOT = replace(default_robot(), accel_max=None)  # the ODE baseline has no speed ramp
TOL_M = 1e-6


def _commands(k, n):
    """Speed and steering-rate commands of period k for n vehicles (inside the limits)."""
    j = np.arange(n)
    u = 0.4 * np.sin(0.15 * k + 0.3 * j)
    v = 0.6 + 0.3 * np.cos(0.05 * k + 0.1 * j)
    return v, u


def _ours(n, t_sim, with_laser=True):
    periods = round(t_sim / ROBOT.control_period)
    s = initial_state(8.0, 4.0, 0.0, 0.0, v=0.6, n=n)
    gon = Goniometer(ROBOT, default_lab_map(), n)
    ndet = 0
    t0 = time.perf_counter()
    for k in range(periods):
        v, u = _commands(k, n)
        if with_laser:
            s, tr = step(ROBOT, s, v, u, return_trajectory=True)
            ndet += len(gon.detect(tr))
        else:
            s = step(ROBOT, s, v, u)
    wall = time.perf_counter() - t0
    return n * periods * ROBOT.control_period / wall, s, ndet


def _rhs(tau, wheelbase):
    def f(t, z, v, u):
        _, _, psi, gref, gam = z
        return [
            v * math.cos(gam) * math.cos(psi),
            v * math.cos(gam) * math.sin(psi),
            v / wheelbase * math.sin(gam),
            u,
            (gref - gam) / tau,
        ]

    return f


def _ivp_vehicle(j, n, periods, method, rtol, atol):
    f = _rhs(ROBOT.steer_lag, ROBOT.wheelbase)
    z = np.array([8.0, 4.0, 0.0, 0.0, 0.0])
    T = ROBOT.control_period
    for k in range(periods):
        v, u = _commands(k, n)
        sol = solve_ivp(f, (k * T, (k + 1) * T), z, method=method, rtol=rtol, atol=atol,
                        args=(float(v[j]), float(u[j])))  # fmt: skip
        z = sol.y[:, -1]
    return z


def run(quick: bool) -> dict:
    t1, t_many, n_many = (2.0, 0.6, 1000) if quick else (20.0, 5.0, 1000)
    n_base, t_base = (2, 1.0) if quick else (10, 5.0)

    ours_1, _, _ = _ours(1, t1)
    ours_1_kin, _, _ = _ours(1, t1, with_laser=False)
    ours_n, _, detn = _ours(n_many, t_many)
    ours_n_kin, _, _ = _ours(n_many, t_many, with_laser=False)

    # accuracy: our end pose and solve_ivp's against a tight DOP853 reference (vehicle 0)
    periods = round(t_base / ROBOT.control_period)
    ref = _ivp_vehicle(0, n_base, periods, "DOP853", 1e-13, 1e-13)
    s = initial_state(8.0, 4.0, 0.0, 0.0, v=0.6, n=n_base)
    for k in range(periods):
        v, u = _commands(k, n_base)
        s = step(ROBOT, s, v, u)
    err_ours = math.hypot(s.x[0] - ref[0], s.y[0] - ref[1])
    chosen, err_ivp = None, None
    for tol in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10):
        z = _ivp_vehicle(0, n_base, periods, "RK45", tol, tol * 1e-2)
        err = math.hypot(z[0] - ref[0], z[1] - ref[1])
        if err <= max(TOL_M, err_ours):
            chosen, err_ivp = tol, err
            break
    t0 = time.perf_counter()
    for j in range(n_base):
        _ivp_vehicle(j, n_base, periods, "RK45", chosen, chosen * 1e-2)
    base = n_base * t_base / (time.perf_counter() - t0)
    return {
        "vehicle_s_per_wall_s_1": ours_1,
        "vehicle_s_per_wall_s_1_kinematics_only": ours_1_kin,
        "vehicle_s_per_wall_s_1000": ours_n,
        "vehicle_s_per_wall_s_1000_kinematics_only": ours_n_kin,
        "solve_ivp_vehicle_s_per_wall_s": base,
        "ratio_1_vehicle": ours_1 / base,
        "detections_per_vehicle_s": detn / (n_many * t_many),
        "end_error_ours_m": err_ours,
        "end_error_solve_ivp_m": err_ivp,
        "solve_ivp_rtol": chosen,
        "baseline": (
            "scipy solve_ivp RK45 vehicle by vehicle, restarted every control period, "
            f"loosest rtol within {TOL_M:g} m of a DOP853 reference (kinematics only, "
            "no goniometer)"
        ),
        "ratio": ours_n / base,
    }


if __name__ == "__main__":
    for key, val in run(quick=True).items():
        print(f"{key}: {val}")
