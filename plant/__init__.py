"""The physical truth: vehicle and sensor physics of the tricycle AGV.

``plant`` imports neither ``design`` nor ``validation``. It owns the robot parameters, the
nonlinear kinematics (written once, for numpy and sympy alike), actuators, odometry, the
rotating laser goniometer, reflector maps and reference paths.
"""

__all__ = []
