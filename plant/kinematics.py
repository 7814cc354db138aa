"""Tricycle kinematics without slip (SPEC §2, the paper's eq. (8)), written once.

Every function takes an array module ``xp`` (``numpy`` by default, or ``sympy`` for the
symbolic derivation in ``design``), so the numeric simulator and the symbolic model are the
same code. State: pose of O ``(x_O, y_O, ψ)`` and steering angle γ; input: speed v of the
drive-wheel centre C along its rolling direction and steering rate u = γ̇.
"""

import numpy as np

__all__ = [
    "heading_rate",
    "point_on_axis",
    "point_velocity_chassis",
    "pose_rates",
    "speed_and_yaw_rate",
]


def heading_rate(gamma, v, wheelbase, xp=np):
    """Yaw rate ψ̇ = (v / L) sin γ [rad/s].

    Parameters
    ----------
    gamma : float or array_like or sympy expression
        Steering angle γ [rad].
    v : float or array_like or sympy expression
        Speed of C along the wheel's rolling direction [m/s].
    wheelbase : float or sympy expression
        Distance O–C, L [m].
    xp : module
        ``numpy`` or ``sympy``.
    """
    return v / wheelbase * xp.sin(gamma)


def speed_and_yaw_rate(gamma, v, wheelbase, xp=np):
    """Speed of O along the chassis axis and yaw rate: ``(v cos γ [m/s], ψ̇ [rad/s])``.

    Parameters
    ----------
    gamma, v, wheelbase, xp
        As in :func:`heading_rate`.
    """
    return v * xp.cos(gamma), heading_rate(gamma, v, wheelbase, xp)


def pose_rates(psi, gamma, v, wheelbase, xp=np):
    """Time derivative of the pose of O: ``(ẋ_O, ẏ_O, ψ̇)``.

    Parameters
    ----------
    psi : float or array_like or sympy expression
        Heading ψ of the chassis axis [rad].
    gamma, v, wheelbase, xp
        As in :func:`heading_rate`.

    Returns
    -------
    tuple
        ``(ẋ_O [m/s], ẏ_O [m/s], ψ̇ [rad/s])``.
    """
    ground, omega = speed_and_yaw_rate(gamma, v, wheelbase, xp)
    return ground * xp.cos(psi), ground * xp.sin(psi), omega


def point_on_axis(x_o, y_o, psi, offset, xp=np):
    """World position of the chassis-axis point at distance ``offset`` ahead of O.

    ``offset = L`` gives C, ``offset = laser_offset`` gives the laser head P, 0 gives O.

    Returns
    -------
    tuple
        ``(x [m], y [m])``.
    """
    return x_o + offset * xp.cos(psi), y_o + offset * xp.sin(psi)


def point_velocity_chassis(gamma, v, offset, wheelbase, xp=np):
    """Velocity of the chassis-axis point at ``offset`` from O, in the chassis frame.

    Returns
    -------
    tuple
        ``(u_x, u_y)`` [m/s] = ``(v cos γ, offset·ψ̇)``.
    """
    return v * xp.cos(gamma), offset * heading_rate(gamma, v, wheelbase, xp)
