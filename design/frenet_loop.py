"""The ideal continuous-time closed loop in Frenet coordinates, and its integrator.

Owns :func:`frenet_closed_loop` (the rates of
:func:`tricycle_workbench.design.curvature.frenet_rates` with a gain table's law
:func:`~tricycle_workbench.design.curvature.arc_law` substituted, on a path's piecewise-linear
curvature), :class:`ContinuousLoop` (fixed-step RK4 compiled as one CasADi ``mapaccum``) and
:func:`continuous_closed_loop`. Exact pose feedback, no localizer, no sampling, no actuator
limits: the reference the localizer-in-the-loop harness
(:mod:`tricycle_workbench.validation.closed_loop`) is compared with in the tests, and the
subject of the ``closed_loop`` benchmark (against python-control). Needs only the curvature
derivation, a :class:`~tricycle_workbench.plant.paths.Path` and a
:class:`~tricycle_workbench.design.gains.GainTable`.
"""

import bisect

import casadi as ca
import numpy as np
import sympy as sp

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design.curvature import arc_law, frenet_rates, symbols

__all__ = ["ContinuousLoop", "continuous_closed_loop", "frenet_closed_loop"]


def _curvature_pieces(path):
    """Segment starts, start curvatures and curvature slopes of a path (public Segment data)."""
    starts, k0, dk = [], [], []
    s = 0.0
    for seg in path.segments:
        starts.append(s)
        k0.append(seg.k0)
        dk.append((seg.k1 - seg.k0) / seg.length)
        s += seg.length
    sign = -1.0 if path.reverse else 1.0  # curvature relative to the chassis-forward direction
    return starts, [sign * k for k in k0], [sign * d for d in dk]


def frenet_closed_loop(table, path, speed, *, exact=True, backend="casadi"):
    """The continuous-time closed loop in Frenet coordinates, as a function of the state.

    State ``q = (ε, ξ, γ, s)`` of the table's guide point on ``path`` at constant speed
    ``speed``; the rates are :func:`tricycle_workbench.design.curvature.frenet_rates` with
    the law :func:`tricycle_workbench.design.curvature.arc_law` of the table's variant
    substituted for ``u`` (gains scheduled at ``speed``), κ(s) the path's curvature
    (chassis-forward sign). This is the exact closed loop with exact pose feedback (no
    localizer), no sampling and no actuator limits; both our integrator and the
    python-control reference integrate it.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
    path : tricycle_workbench.plant.paths.Path
    speed : float
        Signed speed of C [m/s].
    exact : bool
        Simple law's exact variant.
    backend : {"casadi", "math"}
        ``"casadi"``: a ``casadi.Function`` of an SX vector (4,); ``"math"``: a Python function
        of four floats returning a list (the fastest form for a scalar ODE solver).

    Returns
    -------
    callable
        ``rhs(q) -> q̇``.
    """
    sy = symbols()
    a, b, c = table.schedule(np.asarray([float(speed)]))
    subs = {
        sy["a"]: float(np.asarray(a)[0]),
        sy["b"]: float(np.asarray(b)[0]),
        sy["v"]: float(speed),
        sy["L"]: float(table.wheelbase),
    }
    if c is not None:
        subs[sy["c"]] = float(np.asarray(c)[0])
    eps_dot, xi_dot, s_dot = frenet_rates(table.guide_point)
    u = arc_law(str(table.variant), exact=exact)
    rates = [e.subs(sy["u"], u).subs(subs) for e in (eps_dot, xi_dot, u)]
    rates = [*rates, s_dot.subs(subs)]
    args = [sy["eps"], sy["xi"], sy["gamma"], sy["kappa"]]
    starts, k0, dk = _curvature_pieces(path)
    if backend == "casadi":
        mods = [{n: getattr(ca, n) for n in ("sin", "cos", "tan", "asin", "atan", "sqrt")}, "math"]
        f = sp.lambdify(args, rates, modules=mods)
        q = ca.SX.sym("q", 4)
        kap = k0[0] + dk[0] * (q[3] - starts[0])
        for i in range(1, len(starts)):
            kap = ca.if_else(q[3] >= starts[i], k0[i] + dk[i] * (q[3] - starts[i]), kap)
        out = f(q[0], q[1], q[2], kap)
        return ca.Function("frenet_rhs", [q], [ca.vertcat(*out)])
    if backend == "math":
        f = sp.lambdify(args, rates, modules="math")

        def rhs(e, x, g, s):
            i = max(bisect.bisect_right(starts, s) - 1, 0)
            return f(e, x, g, k0[i] + dk[i] * (s - starts[i]))

        return rhs
    raise input_error("frenet_closed_loop", "backend", backend, "'casadi' or 'math'")


class ContinuousLoop:
    """The continuous-time closed loop (:func:`frenet_closed_loop`) with its integrator built
    once: classical RK4 at a fixed step compiled as one CasADi ``mapaccum`` (all steps in one
    call of CasADi's virtual machine), reusable for many initial states.

    Parameters
    ----------
    table, path, speed, exact
        See :func:`frenet_closed_loop`.
    t_end : float
        Duration [s].
    dt : float
        RK4 step [s] (20 ms: ε within ~1e-9 m of a 1 ms RK4 solution on the paper track; the
        ``closed_loop`` benchmark measures it).
    exact : bool
        Simple law's exact variant.
    rhs : casadi.Function, optional
        A prebuilt :func:`frenet_closed_loop` (``backend="casadi"``) to reuse.
    """

    def __init__(self, table, path, speed, t_end, *, dt=2e-2, exact=True, rhs=None):
        f = frenet_closed_loop(table, path, speed, exact=exact) if rhs is None else rhs
        x = ca.SX.sym("x", 4)
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        step = ca.Function("rk4", [x], [x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])
        self.n_steps = round(t_end / dt)
        self.dt = dt
        self.t = dt * np.arange(self.n_steps + 1)
        self._traj = step.mapaccum("rk4_all", self.n_steps)

    def run(self, q0):
        """Integrate from ``q0 = (ε, ξ, γ, s)`` -> ``q`` of shape (K+1, 4) at ``self.t``."""
        q0 = np.asarray(q0, float)
        q = np.asarray(self._traj(ca.DM(q0))).T
        return np.vstack([q0[None, :], q])


def continuous_closed_loop(table, path, speed, q0, t_end, *, dt=2e-2, exact=True, rhs=None):
    """One integration of the continuous-time closed loop (see :class:`ContinuousLoop`).

    Returns
    -------
    t : ndarray (K+1,)
    q : ndarray (K+1, 4)
        ``(ε, ξ, γ, s)`` [m, rad, rad, m].
    """
    loop = ContinuousLoop(table, path, speed, t_end, dt=dt, exact=exact, rhs=rhs)
    return loop.t, loop.run(q0)
