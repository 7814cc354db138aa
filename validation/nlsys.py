"""The nonlinear closed loop of a gain table as a python-control ``nlsys``.

Owns :func:`closed_loop_nlsys` (the loop as a ``control.NonlinearIOSystem`` with named signals,
for ``control.input_output_response``, ``control.linearize``, ``control.find_operating_point``)
and :func:`path_state` (its state on the path's steady reference, the usual initial state).

The loop, in the Frenet coordinates of the table's guide point G on a
:class:`~tricycle_workbench.plant.paths.Path` (a scenario leg from
:func:`tricycle_workbench.validation.scenarios.build_paths`, or a line / arc / clothoid chain of
:mod:`tricycle_workbench.plant.paths`), at a constant speed v of C:

- the kinematics: the Frenet rates of :func:`tricycle_workbench.design.curvature.frenet_rates`
  (derived from :mod:`tricycle_workbench.plant.kinematics`), with the robot's wheelbase and the
  path's curvature κ(s) relative to the chassis-forward direction;
- the law as the vehicle runs it: :mod:`tricycle_workbench.design.guidance_law` (the source
  of the exported C) with the inputs of
  :class:`tricycle_workbench.validation.controllers.LawController` (gains scheduled at v, the
  path references), fed with the exact errors (no localizer) and evaluated continuously (no
  sampling; the saturation's angle-limit clip still uses the control period T);
- the actuator of :mod:`tricycle_workbench.plant.vehicle`: the command plus the disturbance,
  clipped to ±``steer_rate_max``, integrates the servo reference ``gamma_cmd``, held at
  ±``steer_max``; the wheel follows it with the lag τ, γ̇ = (γ_cmd − γ)/τ clipped to
  ±``steer_rate_max`` (with τ = 0 the wheel is the reference: no ``gamma_cmd`` state).

Signals (the names of :func:`tricycle_workbench.design.linear.table_ss`, whose linear loop is
this one's linearisation on a straight path): states ``eps`` [m], ``xi`` [rad], ``gamma``
[rad], ``gamma_cmd`` [rad] (with the lag), ``s`` [m] (arc length of G's projection, in the
direction of travel); inputs ``eps_ref`` [m] (the law sees ε − eps_ref) and
``gamma_dot_dist`` [rad/s] (added to the command at the actuator); outputs ``eps``, ``xi_r``
= ξ + γ, ``gamma`` and ``u`` (the law's saturated command [rad/s]).
"""

import bisect
import dataclasses
import functools
import math

import control
import numpy as np
import sympy as sp

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design import curvature, guidance_law
from tricycle_workbench.design.gains import require_matching_wheelbase
from tricycle_workbench.design.linear import (
    TABLE_INPUTS,
    TABLE_OUTPUTS,
    TABLE_STATES,
    servo_lag_value,
)
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation.controllers import GuideErrors, LawController, LawParams

__all__ = ["closed_loop_nlsys", "path_state"]

_SOURCE = "closed_loop_nlsys"


@functools.cache
def _frenet_function():
    """``(ε, ξ, γ, v, L, ℓ, κ) -> (ε̇, ξ̇, ṡ)`` lambdified from the curvature derivation."""
    sy = curvature.symbols()
    args = [sy[k] for k in ("eps", "xi", "gamma", "v", "L", "l", "kappa")]
    return sp.lambdify(args, list(curvature.frenet_rates(None)), modules="math")


def _curvature_pieces(path):
    """Segment starts [m], start curvatures [1/m] and slopes [1/m²] in the direction of travel."""
    starts = np.concatenate([[0.0], np.cumsum([seg.length for seg in path.segments])[:-1]])
    k0 = [seg.k0 for seg in path.segments]
    dk = [(seg.k1 - seg.k0) / seg.length for seg in path.segments]
    return [float(x) for x in starts], k0, dk


def _robot_of(table, robot, source):
    """The robot (default: the embedded one with the table's wheelbase, as ``check``)."""
    if robot is None:
        return dataclasses.replace(default_robot(), wheelbase=float(table.wheelbase))
    require_matching_wheelbase(table, robot, source)
    return robot


def closed_loop_nlsys(
    table, path, speed, *, robot=None, servo_lag=True, params=None, name="closed_loop"
):
    """The nonlinear closed loop of a gain table on a path (see the module docstring).

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
        The gain table; its guide point, wheelbase and variant.
    path : tricycle_workbench.plant.paths.Path
        The guide point's path (``path.reverse`` for reverse travel).
    speed : float
        Speed of C [m/s], constant; > 0 on a forward path, < 0 on a reverse one.
    robot : tricycle_workbench.plant.robot.Robot, optional
        Actuator limits, servo lag and control period; its wheelbase must be the table's.
        Default: the embedded default robot with the table's wheelbase (as ``tricycle check``).
    servo_lag : bool or float
        ``True``: the robot's lag τ; ``False``: none; a number: τ [s].
    params : tricycle_workbench.validation.controllers.LawParams, optional
        The law's options (default :class:`LawParams()`, as ``tricycle validate``).
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        States ``eps, xi, gamma[, gamma_cmd], s``; inputs ``eps_ref, gamma_dot_dist``;
        outputs ``eps, xi_r, gamma, u``.

    Raises
    ------
    TricycleInputError
        A speed of the wrong sign for the path, a robot of another wheelbase, or a table
        the controller refuses on this path (e.g. the simple law in reverse).
    """
    robot = _robot_of(table, robot, _SOURCE)
    direction = -1.0 if path.reverse else 1.0
    try:
        v = float(speed)
    except (TypeError, ValueError):
        raise input_error(_SOURCE, "speed", speed, "a number [m/s]") from None
    if not (math.isfinite(v) and v * direction > 0):
        want = "< 0 on a reverse path" if path.reverse else "> 0 on a forward path"
        raise input_error(_SOURCE, "speed", speed, f"a finite speed {want} [m/s]")
    law = LawParams() if params is None else params
    if law.curvature_compensation:
        raise input_error(
            _SOURCE, "params.curvature_compensation", True,
            "False (the loop schedules the gains once, at the constant speed)",
        )  # fmt: skip
    tau = robot.steer_lag if servo_lag is True else servo_lag_value(servo_lag)
    ctrl = LawController(path, robot, table, law)
    a, b, c = ctrl.gains(np.array([v]))  # constant speed: scheduled once
    gains = {"a": float(a[0]), "b": float(b[0]), "c": None if c is None else float(c[0])}
    frenet = _frenet_function()
    wheelbase, offset = float(robot.wheelbase), float(table.guide_offset)
    umax, gmax, period = float(robot.steer_rate_max), float(robot.steer_max), robot.control_period
    lag = tau > 0
    starts, k0, dk = _curvature_pieces(path)

    def kappa_at(s):
        """Curvature at the projection, relative to the chassis-forward direction [1/m]."""
        i = max(bisect.bisect_right(starts, s) - 1, 0)
        return direction * (k0[i] + dk[i] * (s - starts[i]))

    def command(x, u):
        """The law's saturated command [rad/s] at state x and inputs u."""
        s, gamma = float(x[-1]), float(x[2])
        e = GuideErrors(s, float(x[0]) - float(u[0]), float(x[1]), kappa_at(s), None, None)
        sig = {**ctrl.law_inputs(e, gamma, v), **gains}
        demand = guidance_law.steering_rate(
            ctrl.variant, sig, wheelbase=ctrl.wheelbase, offset=ctrl.offset, exact=law.exact,
            feedforward=law.feedforward,
        )  # fmt: skip
        return float(
            guidance_law.saturate(demand, gamma, steer_rate_max=umax, steer_max=gmax, period=period)
        )

    def stop(angle, rate):
        """The rate of an angle held at ±steer_max (zero when pushing past the limit)."""
        return 0.0 if (angle >= gmax and rate > 0) or (angle <= -gmax and rate < 0) else rate

    def updfcn(_t, x, u, _params):
        eps, xi, gamma, s = float(x[0]), float(x[1]), float(x[2]), float(x[-1])
        u_in = min(max(command(x, u) + float(u[1]), -umax), umax)
        eps_dot, xi_dot, s_dot = frenet(eps, xi, gamma, v, wheelbase, offset, kappa_at(s))
        if lag:
            g_cmd = float(x[3])
            g_dot = min(max((g_cmd - gamma) / tau, -umax), umax)
            head = [eps_dot, xi_dot, g_dot, stop(g_cmd, u_in)]
        else:
            head = [eps_dot, xi_dot, stop(gamma, u_in)]
        return np.array([*head, direction * s_dot])

    def outfcn(_t, x, u, _params):
        return np.array([x[0], x[1] + x[2], x[2], command(x, u)])

    states = [*TABLE_STATES[: 4 if lag else 3], "s"]
    return control.nlsys(
        updfcn,
        outfcn,
        states=states,
        inputs=list(TABLE_INPUTS),
        outputs=list(TABLE_OUTPUTS),
        name=name,
    )


def path_state(table, path, *, s=0.0, eps=0.0, robot=None, servo_lag=True):
    """A state of :func:`closed_loop_nlsys` on the path's steady-arc reference at ``s``.

    ξ and γ are the steady-arc references of the guide point at the curvature κ(s)
    (:func:`tricycle_workbench.design.curvature.arc_reference`; 0 on a line), the servo
    reference equals γ, and the lateral error is ``eps``.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
    path : tricycle_workbench.plant.paths.Path
    s : float
        Arc length of the guide point's projection [m].
    eps : float
        Lateral error of the guide point [m].
    robot, servo_lag
        As :func:`closed_loop_nlsys` (they decide whether there is a ``gamma_cmd`` state).

    Returns
    -------
    ndarray
        ``(eps, xi, gamma[, gamma_cmd], s)``.
    """
    robot = _robot_of(table, robot, "path_state")
    tau = robot.steer_lag if servo_lag is True else servo_lag_value(servo_lag)
    kappa = (-1.0 if path.reverse else 1.0) * float(path.curvature(s))
    g, xi = curvature.arc_reference(
        kappa, float(table.wheelbase), table.guide_point, guide_offset=float(table.guide_offset)
    )
    g, xi = float(g), float(xi)
    return np.array([float(eps), xi, g, *([g] if tau > 0 else []), float(s)])
