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
- :func:`law_ss`: the linearised law as a static gain ``x → gamma_dot``.

Units: metres, radians, seconds; ``v`` [m/s], wheelbases [m].
"""

import control
import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design.derivation import feedback_row, guide_point_of, plant_matrices

__all__ = ["INPUT", "STATES", "closed_loop_ss", "lane_change_ss", "law_ss", "plant_ss"]

STATES = ("eps_O", "xi", "gamma")
INPUT = "gamma_dot"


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
