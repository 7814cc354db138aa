"""python-control interop: the linearised error model as named ``control.StateSpace`` systems.

Owns the conversion of the derived linear model (:mod:`design.derivation`) into python-control
objects with named signals, so that ``control.step_response``, ``control.pzmap``,
``control.root_locus_map``, ``control.feedback`` etc. work on it directly:

- :func:`plant_ss`: the open-loop plant, states ``eps_O, xi, gamma``, input ``gamma_dot``,
  outputs the states (and optionally ``eps_C``, ``xi_r``);
- :func:`closed_loop_ss`: the closed loop of a law variant, with an additive steering-rate
  disturbance ``gamma_dot_dist`` as input (u = −K x + d);
- :func:`lane_change_ss`: the same closed loop with the reference line's lateral shift
  ``lane_offset`` as input and the guide point's offset ``eps_G`` as output (the initial-offset
  and lane-change responses of :mod:`tricycle_workbench.design.plots`);
- :func:`law_ss`: the linearised law as a static gain ``x → gamma_dot``;
- :func:`table_ss` and :func:`table_tf` (``GainTable.to_ss`` / ``GainTable.to_tf``): the closed
  loop of a gain table at a speed, gains scheduled by the table's rule, with or without the
  first-order steering-servo lag ``tricycle check`` assumes, in the guide point's coordinates
  (states ``eps, xi, gamma[, gamma_cmd]``, inputs ``eps_ref, gamma_dot_dist``, outputs
  ``eps, xi_r, gamma, u``: :data:`TABLE_STATES`, :data:`TABLE_INPUTS`,
  :data:`TABLE_OUTPUTS`), and its transfer function from one input to one output. The
  nonlinear loop with the same signal names is
  :func:`tricycle_workbench.validation.nlsys.closed_loop_nlsys`.

Units: metres, radians, seconds; ``v`` [m/s], wheelbases [m].
"""

import control
import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design.derivation import feedback_row, guide_point_of, plant_matrices
from tricycle_workbench.design.response import closed_loop_matrices
from tricycle_workbench.plant.robot import default_robot

__all__ = [
    "INPUT",
    "STATES",
    "TABLE_INPUTS",
    "TABLE_OUTPUTS",
    "TABLE_STATES",
    "closed_loop_ss",
    "lane_change_ss",
    "law_ss",
    "plant_ss",
    "servo_lag_value",
    "table_ss",
    "table_tf",
]

STATES = ("eps_O", "xi", "gamma")
INPUT = "gamma_dot"
#: States of :func:`table_ss`: the guide point's ε [m], ξ [rad], γ [rad], and with the servo
#: lag the servo's reference angle ``gamma_cmd`` = γ + τ γ̇ [rad] (the state of
#: :mod:`tricycle_workbench.plant.vehicle`).
TABLE_STATES = ("eps", "xi", "gamma", "gamma_cmd")
#: Inputs of :func:`table_ss`: the lateral-error reference [m] (the law steers ε to it; a
#: measurement offset n on ε acts as ``eps_ref`` = −n) and an additive steering-rate
#: disturbance at the actuator [rad/s].
TABLE_INPUTS = ("eps_ref", "gamma_dot_dist")
#: Outputs of :func:`table_ss`: ε [m], ξ_r = ξ + γ [rad], γ [rad], the law's command u [rad/s].
TABLE_OUTPUTS = ("eps", "xi_r", "gamma", "u")


def _scalar(x, name, positive=False, nonzero=False):
    try:
        x = float(x)
    except (TypeError, ValueError):
        raise input_error(None, name, x, "a number") from None
    if not np.isfinite(x) or (positive and x <= 0) or (nonzero and x == 0):
        want = "a finite number" + (" > 0" if positive else "") + (" != 0" if nonzero else "")
        raise input_error(None, name, x, want)
    return x


def _outputs(wheelbase, extra):
    C = np.eye(3)
    names = list(STATES)
    if extra:
        # eps_C = eps_O + L xi, xi_r = xi + gamma (linearised (9), (10))
        C = np.vstack([C, [1.0, wheelbase, 0.0], [0.0, 1.0, 1.0]])
        names += ["eps_C", "xi_r"]
    return C, names


def plant_ss(v, wheelbase, *, wheelbase_plant=None, extra_outputs=False, name="tricycle"):
    """Linearised tricycle error model about straight-line travel.

    Parameters
    ----------
    v : float
        Speed of C [m/s] (any sign).
    wheelbase : float
        Controller's wheelbase L [m] (used only for the ``eps_C`` output).
    wheelbase_plant : float, optional
        The vehicle's true wheelbase L_p [m]; default ``wheelbase``.
    extra_outputs : bool
        Also output ``eps_C`` and ``xi_r``.
    name : str
        System name.

    Returns
    -------
    control.StateSpace
        States ``eps_O`` [m], ``xi`` [rad], ``gamma`` [rad]; input ``gamma_dot`` [rad/s].
    """
    _, wheelbase, A, B = _checked_plant(v, wheelbase, wheelbase_plant)
    C, outs = _outputs(wheelbase, extra_outputs)
    return control.ss(
        A,
        B,
        C,
        np.zeros((C.shape[0], 1)),
        states=list(STATES),
        inputs=[INPUT],
        outputs=outs,
        name=name,
    )


def law_ss(variant, a, b, c, v, wheelbase, *, name="law"):
    """The linearised law u = −K x as a static python-control system (inputs: the states)."""
    K = feedback_row(
        variant, a, b, c, _scalar(v, "v"), _scalar(wheelbase, "wheelbase", positive=True)
    )
    return control.ss([], [], [], -K.reshape(1, 3), inputs=list(STATES), outputs=[INPUT], name=name)


def _loop(variant, a, b, c, v, wheelbase, wheelbase_plant):
    """Checked v and L, the plant (A_p, B_p) at wheelbase L′ and the law's row K at L."""
    v, wheelbase, A, B = _checked_plant(v, wheelbase, wheelbase_plant)
    return v, wheelbase, A, B, feedback_row(variant, a, b, c, v, wheelbase)


def _checked_plant(v, wheelbase, wheelbase_plant):
    """Checked v and L, and the plant (A_p, B_p) at the vehicle's wheelbase L′ (default L)."""
    v = _scalar(v, "v")
    wheelbase = _scalar(wheelbase, "wheelbase", positive=True)
    lp = (
        wheelbase
        if wheelbase_plant is None
        else _scalar(wheelbase_plant, "wheelbase_plant", positive=True)
    )
    A, B = plant_matrices(v, lp)
    return v, wheelbase, A, B


def closed_loop_ss(
    variant, a, b, c, v, wheelbase, *, wheelbase_plant=None, extra_outputs=False, name=None
):
    """Closed loop of a law variant: A_p − B_p K, with a steering-rate disturbance input.

    Parameters
    ----------
    variant : str
        ``"11"`` … ``"22"``.
    a, b, c : float
        Gains (``c`` ignored for the simple law).
    v : float
        Speed [m/s].
    wheelbase : float
        Controller's wheelbase L [m].
    wheelbase_plant : float, optional
        Vehicle's wheelbase L_p [m] (wheelbase mismatch); default ``wheelbase``.
    extra_outputs : bool
        Also output ``eps_C`` and ``xi_r``.
    name : str, optional
        Default ``"closed_loop_<variant>"``.

    Returns
    -------
    control.StateSpace
        States ``eps_O, xi, gamma``; input ``gamma_dot_dist`` [rad/s]; outputs the states.
    """
    v, wheelbase, A, B, K = _loop(variant, a, b, c, v, wheelbase, wheelbase_plant)
    C, outs = _outputs(wheelbase, extra_outputs)
    return control.ss(
        A - B @ K.reshape(1, 3),
        B,
        C,
        np.zeros((C.shape[0], 1)),
        states=list(STATES),
        inputs=["gamma_dot_dist"],
        outputs=outs,
        name=name or f"closed_loop_{variant}",
    )


def lane_change_ss(variant, a, b, c, v, wheelbase, *, wheelbase_plant=None, name=None):
    """Closed loop of a law variant driven by a shift of the reference line (a lane change).

    The state is (ε_O, ξ, γ) (SPEC §3), the plant :func:`design.derivation.plant_matrices`
    (wheelbase L′) and the law the row :func:`design.derivation.feedback_row` (wheelbase L),
    so ẋ = (A_p − B_p K) x + B_p k_ε r: the input r [m] shifts the reference line to the left
    (every law sees ε_G − r). The outputs are ε_G = ε_O + ℓ ξ (ℓ = L for the guide point C,
    0 for O), ξ and γ. (:func:`closed_loop_ss` is the same loop driven by a steering-rate
    disturbance.)

    Parameters
    ----------
    variant : str
        Law variant ``"11"`` … ``"22"``.
    a, b : float
        Gains.
    c : float or None
        Third gain (``None`` for the simple law).
    v : float
        Speed of C [m/s].
    wheelbase : float
        The controller's wheelbase L [m].
    wheelbase_plant : float, optional
        The vehicle's true wheelbase L′ [m] (default L).
    name : str, optional
        Default ``"lane_change_<variant>"``.

    Returns
    -------
    control.StateSpace
        States ``eps_O, xi, gamma``; input ``lane_offset`` [m]; outputs ``eps_G`` [m],
        ``xi``, ``gamma`` [rad].
    """
    v, wheelbase, A_p, B_p, K = _loop(variant, a, b, c, v, wheelbase, wheelbase_plant)
    ell = wheelbase if guide_point_of(variant) == "C" else 0.0
    C = np.array([[1.0, ell, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    return control.ss(
        A_p - B_p @ K[None, :],
        B_p * K[0],
        C,
        np.zeros((3, 1)),
        states=list(STATES),
        inputs=["lane_offset"],
        outputs=["eps_G", "xi", "gamma"],
        name=name or f"lane_change_{variant}",
    )


def servo_lag_value(servo_lag):
    """The servo time constant τ [s] meant by a ``servo_lag`` argument.

    Parameters
    ----------
    servo_lag : bool or float
        ``True``: the embedded default robot's lag (what ``tricycle check`` uses without
        ``--robot``); ``False``: none (τ = 0, the ideal loop of the table's poles); a number:
        that τ ≥ 0 [s] (e.g. ``robot.steer_lag``).

    Returns
    -------
    float
        τ [s].
    """
    if servo_lag is True:
        return float(default_robot().steer_lag)
    if servo_lag is False:
        return 0.0
    try:
        tau = float(servo_lag)
    except (TypeError, ValueError):
        raise input_error(None, "servo_lag", servo_lag, "True, False or a time [s]") from None
    if not (np.isfinite(tau) and tau >= 0):
        raise input_error(None, "servo_lag", servo_lag, "True, False or a finite time >= 0 [s]")
    return tau


def _table_speed(table, speed):
    """Checked speed [m/s]: nonzero, of a direction the table has entries for."""
    v = _scalar(speed, "speed", nonzero=True)
    speeds = np.asarray(table.speeds, dtype=float)
    if not np.any(np.sign(v) * speeds > 0) and not np.any(speeds == 0):
        raise input_error(
            None, "speed", v,
            f"a speed of the table's direction ({table.mode} table with speeds "
            f"{speeds.min():g}…{speeds.max():g} m/s)",
        )  # fmt: skip
    if table.law == "simple" and v < 0:
        raise input_error(
            None, "speed", v, "v > 0 for the simple law (its zero-dynamics pole −v/L)"
        )
    return v


def table_ss(table, speed, *, servo_lag=True, wheelbase_plant=None, name=None):
    """The linearised closed loop of a gain table at one speed, with named signals.

    The gains are the table's schedule at ``speed`` (:meth:`GainTable.schedule`, the rule
    ``check`` and the C header use). The loop is the one ``check`` evaluates
    (:func:`design.response.closed_loop_matrices`: the plant (ε_O, ξ, γ) with wheelbase L′,
    the law's row at the table's L, and the servo γ̈ = (u − γ̇)/τ), written in the guide point's
    coordinates ε = ε_O + ℓ ξ and, with the lag, ``gamma_cmd`` = γ + τ γ̇ (the servo's
    reference angle, which integrates u). The law sees ε − ``eps_ref``; ``gamma_dot_dist``
    adds to u at the actuator. Without the lag its poles are the table's (interpolated
    between entries); with it, ``check``'s four closed-loop poles.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
        The gain table.
    speed : float
        Speed of C [m/s], nonzero, of a direction the table has entries for.
    servo_lag : bool or float
        See :func:`servo_lag_value` (default ``True``: the default robot's τ, as ``check``).
    wheelbase_plant : float, optional
        The vehicle's wheelbase L′ [m]; default the table's L.
    name : str, optional
        Default ``"table_<variant>"``.

    Returns
    -------
    control.StateSpace
        States :data:`TABLE_STATES` (without ``gamma_cmd`` when τ = 0), inputs
        :data:`TABLE_INPUTS`, outputs :data:`TABLE_OUTPUTS`.
    """
    v = _table_speed(table, speed)
    tau = servo_lag_value(servo_lag)
    L = float(table.wheelbase)
    lp = L if wheelbase_plant is None else _scalar(wheelbase_plant, "wheelbase_plant", True)
    a, b, c = table.schedule(v)
    acl, _, b_u, k_row = closed_loop_matrices(table.variant, a, b, c, v, L, tau, lp)
    n = acl.shape[-1]
    T = np.eye(n)  # z = T x: x = (ε_O, ξ, γ[, γ̇]) → z = (ε, ξ, γ[, γ + τ γ̇])
    T[0, 1] = float(table.guide_offset)
    if n == 4:
        T[3, 2], T[3, 3] = 1.0, tau
    Ti = np.linalg.inv(T)
    K = k_row[0] @ Ti  # u = −K z: the law in the guide point's coordinates
    Bu = T @ b_u
    C = np.zeros((4, n))
    C[0, 0] = C[1, 1] = C[1, 2] = C[2, 2] = 1.0
    C[3] = -K
    D = np.zeros((4, 2))
    D[3, 0] = K[0]
    return control.ss(
        T @ acl[0] @ Ti,
        np.hstack([Bu * K[0], Bu]),
        C,
        D,
        states=list(TABLE_STATES[:n]),
        inputs=list(TABLE_INPUTS),
        outputs=list(TABLE_OUTPUTS),
        name=name or f"table_{table.variant}",
    )


def table_tf(table, speed, *, input="eps_ref", output="eps", servo_lag=True, wheelbase_plant=None):
    """Transfer function of :func:`table_ss` from one input to one output.

    Parameters
    ----------
    table, speed, servo_lag, wheelbase_plant
        As :func:`table_ss`.
    input : str
        One of :data:`TABLE_INPUTS` (default the lateral-error reference ``eps_ref``).
    output : str
        One of :data:`TABLE_OUTPUTS` (default ``eps``).

    Returns
    -------
    control.TransferFunction
        SISO, named ``<output>/<input>``, full order (no pole-zero cancellation).
    """
    if input not in TABLE_INPUTS:
        raise input_error(None, "input", input, " or ".join(TABLE_INPUTS))
    if output not in TABLE_OUTPUTS:
        raise input_error(None, "output", output, " or ".join(TABLE_OUTPUTS))
    sys = table_ss(table, speed, servo_lag=servo_lag, wheelbase_plant=wheelbase_plant)
    tf = control.ss2tf(sys[output, input])
    num, den = np.asarray(tf.num[0][0], dtype=float), np.asarray(tf.den[0][0], dtype=float)
    # the conversion leaves round-off (~1e-15) where a coefficient is exactly zero
    num = np.where(np.abs(num) <= 1e-12 * np.max(np.abs(num), initial=0.0), 0.0, num)
    num = np.trim_zeros(num, "f") if np.any(num) else np.zeros(1)
    return control.tf(num, den, inputs=input, outputs=output, name=f"{output}/{input}")
