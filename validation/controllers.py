"""Runtime guidance controllers: our laws (11)–(13), (20)–(22).

Owns :class:`ControlOutput`, the :class:`Controller` protocol, the shared error measurement
(:func:`guide_errors`, SPEC §4.1 sign conventions), the steering-rate saturation
(:func:`saturate_rate`), :class:`LawParams` and :class:`LawController`. The factory of every
kind (our law and the peers of :mod:`tricycle_workbench.validation.peers`) is
:func:`tricycle_workbench.validation.controller_factory.make_controller`.

A controller runs in discrete time: the harness calls :meth:`Controller.command` once per
control period T with the localizer's pose estimate of O (propagated by odometry) and the
encoders' γ and v, and holds the returned steering-rate demand for the period (zero-order
hold). Nothing inside reads ground truth. Everything is vectorised over N runs.

Sign conventions (SPEC §4.1). Errors are those of the guided point G (ℓ ahead of O on the
chassis axis) w.r.t. its projection on the path: ε > 0 left of the *chassis-forward*
direction θ_p (opposite to the direction of travel when the path is reversed), ξ = ψ − θ_p,
ξ_r = ξ + γ, κ the curvature relative to θ_p. In reverse (v < 0), a vehicle to the left of
its path (ε > 0) therefore still gets ``γ̇ = −a ε …`` with a > 0 and b < 0 (b ∝ 1/v).

Gain scheduling. Gains come from a :class:`tricycle_workbench.design.gains.GainTable` through
``GainTable.schedule`` (SPEC §10 rule) evaluated at the *measured* speed, with its sign forced
to the path's direction of travel (``v_sched = ±|v_meas|``), so that encoder noise around a
stop never selects the other direction's gains. At |v| below the table's first entry the
nearest entry is held (the schedule rule); in the distance domain gains vanish at v = 0 and
the law holds the steering.

Curved paths (SPEC §4.3, derived in :mod:`tricycle_workbench.design.curvature`). General law:
``γ̇ = γ̇_ref − a ε − b' (ξ − ξ_ref) − c' (γ − γ_ref)`` with the exact reference of the guide
point along the path (``LawParams.references="path"``: for C the filter dγ/ds = κ − sin γ/L,
continuous through curvature jumps, which converges to SPEC's steady-arc values on long
arcs; for O atan(κL)) or SPEC's steady-arc references at the projection's curvature
(``"arc"``, exact on constant arcs only), optionally with the gains re-placed
for the curvature so that the straight-line poles hold on the arc
(``LawParams.curvature_compensation``, via :func:`design.curvature.gains_for_arc`).
Simple law (20)/(21): the feedforward ``+κ v cos ξ_r / (1 − κ ε_C)``
(``LawParams.feedforward``); with ``LawParams.exact`` (default) the compensation is
``(v/L) sin γ`` and the (ε_C, ξ_r) error dynamics are κ-independent; the paper's linear
``(v/L) γ`` leaves a steady offset on arcs (:func:`design.curvature.simple_law_arc_equilibrium`).
(22) guides O and tracks the O references.

The law's arithmetic (feedback, feedforward, saturation) is
:mod:`tricycle_workbench.design.guidance_law`, the single source from which ``tricycle export``
also generates the C the truck runs (:mod:`tricycle_workbench.design.codegen`);
:meth:`LawController.steer` is that stage, which software in the loop replaces by the C
(:mod:`tricycle_workbench.validation.sil`).

Saturation (documented behaviour, :func:`saturate_rate`): the demand is clipped to
±``steer_rate_max`` and, inside that, to the rate that keeps the *measured* γ within
±``steer_max`` at the end of the period: ``u ∈ [(−γ_max − γ)/T, (γ_max − γ)/T]``. The law has
no internal state (γ is measured), so saturation causes no wind-up; ``ControlOutput.saturated``
flags the periods where a limit was active.

The simple law refuses reverse travel: the controller raises
:class:`TricycleInputError` for a reversed path or a table with v < 0 entries,
and :meth:`LawController.command` raises when a measured speed is below
``-LawParams.reverse_speed_tolerance`` (speeds in [−tol, 0] count as 0).
"""

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design import curvature, guidance_law

__all__ = [
    "ControlOutput",
    "Controller",
    "GuideErrors",
    "LawController",
    "LawParams",
    "guide_errors",
    "guide_offset_of",
    "saturate_rate",
]

_SOURCE = "tricycle_workbench.validation.controllers"


@dataclass(frozen=True)
class ControlOutput:
    """One period's command and the controller's own error estimates (arrays (N,)).

    Attributes
    ----------
    u_cmd : ndarray
        Steering-rate demand [rad/s], already saturated (:func:`saturate_rate`).
    lateral : ndarray
        Estimated lateral error ε of the guided point [m] (left of θ_p positive).
    xi : ndarray
        Estimated orientation error ξ = ψ − θ_p [rad].
    xi_r : ndarray
        Estimated drive-wheel orientation error ξ + γ [rad].
    s : ndarray
        Arc length of the guided point's projection [m].
    done : ndarray of bool
        End of path reached (s ≥ length − end tolerance).
    saturated : ndarray of bool
        A rate or angle limit clipped the demand this period.
    """

    u_cmd: np.ndarray
    lateral: np.ndarray
    xi: np.ndarray
    xi_r: np.ndarray
    s: np.ndarray
    done: np.ndarray
    saturated: np.ndarray


@runtime_checkable
class Controller(Protocol):
    """What the closed-loop harness drives (see module docstring)."""

    name: str
    guide_point: str
    path: object

    def reset(self, n):
        """Forget the projection hints; prepare for ``n`` runs."""

    def command(self, t, x_hat, y_hat, psi_hat, gamma_meas, v_meas):
        """Return the :class:`ControlOutput` for this period."""


@dataclass(frozen=True)
class GuideErrors:
    """Errors of a guide point w.r.t. a path (arrays (N,)), SPEC §4.1 conventions.

    Attributes
    ----------
    s : ndarray
        Arc length of the projection (direction of travel) [m].
    lateral : ndarray
        ε [m], left of the chassis-forward direction positive.
    xi : ndarray
        ξ = ψ − θ_p [rad].
    kappa : ndarray
        Curvature at the projection relative to θ_p [1/m].
    x, y : ndarray
        Guide point [m].
    """

    s: np.ndarray
    lateral: np.ndarray
    xi: np.ndarray
    kappa: np.ndarray
    x: np.ndarray
    y: np.ndarray


def guide_errors(path, x_o, y_o, psi, offset, s_hint=None):
    """Project the guide point at ``offset`` ahead of O on ``path``.

    Parameters
    ----------
    path : tricycle_workbench.plant.paths.Path
    x_o, y_o, psi : array_like (N,)
        Pose of O [m, m, rad].
    offset : float
        Distance ℓ of the guide point ahead of O [m].
    s_hint : array_like (N,), optional
        Previous projections (tracking search window).

    Returns
    -------
    GuideErrors
    """
    psi = np.asarray(psi, dtype=float)
    gx = np.asarray(x_o, dtype=float) + offset * np.cos(psi)
    gy = np.asarray(y_o, dtype=float) + offset * np.sin(psi)
    pr = path.project(gx, gy, s_hint=s_hint, psi=psi)
    return GuideErrors(pr.s, pr.lateral, pr.xi, pr.kappa, gx, gy)


def guide_offset_of(guide_point, wheelbase):
    """ℓ of a guide point: L for ``"C"``, 0 for ``"O"`` [m]."""
    if guide_point == "C":
        return float(wheelbase)
    if guide_point == "O":
        return 0.0
    raise input_error(_SOURCE, "guide_point", guide_point, '"C" or "O"')


def saturate_rate(u, gamma_meas, robot):
    """Apply the actuator limits to a steering-rate demand (vectorised).

    ``u`` is clipped to ±``robot.steer_rate_max`` and, within that, to the rate that keeps
    γ inside ±``robot.steer_max`` after one control period. The rate limit always wins.

    Parameters
    ----------
    u : array_like
        Demand [rad/s].
    gamma_meas : array_like
        Measured steering angle [rad].
    robot : tricycle_workbench.plant.robot.Robot

    Returns
    -------
    tuple of ndarray
        ``(u_sat [rad/s], saturated (bool))``.
    """
    u = np.asarray(u, dtype=float)
    g = np.asarray(gamma_meas, dtype=float)
    out = guidance_law.saturate(
        u, g, steer_rate_max=robot.steer_rate_max, steer_max=robot.steer_max,
        period=robot.control_period,
    )  # fmt: skip
    return out, out != u


@dataclass(frozen=True)
class LawParams:
    """Options of our laws at run time.

    Parameters
    ----------
    exact : bool
        Simple law: compensation (v/L) sin γ (exact variant) instead of (v/L) γ.
    feedforward : bool
        Simple law (20)/(21): curvature feedforward κ v cos ξ_r / (1 − κ ε_C).
    references : {"path", "arc", "none"}
        General law and (22). ``"path"`` (default): the exact reference of the guide point
        along the path (:func:`design.curvature.reference_profile`: for C the filter
        dγ/ds = κ − sin γ/L, for O atan(κL)) with its feedforward γ̇_ref = (dγ_ref/ds) ṡ;
        ``"arc"``: the steady-arc references of SPEC §4.3 at the projection's κ (exact on
        constant arcs only: on clothoids at low speed they leave a large offset); ``"none"``.
    curvature_compensation : bool
        General law: re-place the gains on arcs so the straight-line poles hold
        (:func:`tricycle_workbench.design.curvature.gains_for_arc`).
    end_tolerance : float
        ``done`` when the projection is within this of the path's end [m].
    reverse_speed_tolerance : float
        Simple law: measured speeds below −tol raise; in [−tol, 0] they count as 0 [m/s].
    window : float
        Projection search half-window around the previous projection [m].
    """

    exact: bool = True
    feedforward: bool = True
    references: str = "path"
    curvature_compensation: bool = False
    end_tolerance: float = 0.005
    reverse_speed_tolerance: float = 0.01
    window: float = 0.5


class LawController:
    """Our general or simple law driven by a gain table (see module docstring).

    Parameters
    ----------
    path : tricycle_workbench.plant.paths.Path
        The guided point's path.
    robot : tricycle_workbench.plant.robot.Robot
        Actuator limits and control period (the law uses the table's wheelbase).
    table : tricycle_workbench.design.gains.GainTable
    params : LawParams
    name : str
    """

    def __init__(self, path, robot, table, params=None, name=None):
        self.path = path
        self.robot = robot
        self.table = table
        self.params = LawParams() if params is None else params
        self.variant = str(table.variant)
        self.law = table.law
        self.guide_point = table.guide_point
        self.offset = float(table.guide_offset)
        self.wheelbase = float(table.wheelbase)
        self.direction = -1.0 if path.reverse else 1.0
        self.name = name or f"law-{self.variant}"
        speeds = np.asarray(table.speeds, dtype=float)
        if self.law == "simple" and (path.reverse or np.any(speeds < 0)):
            raise input_error(
                _SOURCE,
                "law",
                f"simple (variant {self.variant}) on a reverse path",
                "the general law in reverse: the simple law's zero-dynamics pole −v/L is "
                "unstable for v < 0 whatever a, b (SPEC §4.2)",
            )
        if not np.any(self.direction * speeds > 0) and not np.any(speeds == 0):
            raise input_error(
                _SOURCE,
                "gains",
                f"{table.mode} table with speeds {speeds.min():g}…{speeds.max():g} m/s",
                f"entries with {'v < 0' if path.reverse else 'v > 0'} for a "
                f"{'reverse' if path.reverse else 'forward'} path",
            )
        if self.variant in ("20", "21") and not math.isclose(self.offset, self.wheelbase):
            raise input_error(
                _SOURCE, "guide_offset", self.offset, f"ℓ = L = {self.wheelbase} for variant 20/21"
            )
        if self.params.references not in ("path", "arc", "none"):
            raise input_error(
                _SOURCE, "references", self.params.references, '"path", "arc" or "none"'
            )
        self._profile = None
        if (
            self.params.references == "path"
            and self.variant in ("11", "12", "13", "22")
            and self.guide_point in ("C", "O")
            and math.isclose(self.offset, guide_offset_of(self.guide_point, self.wheelbase))
        ):
            self._profile = curvature.reference_profile(path, self.wheelbase, self.guide_point)
        self._hint = None

    def reset(self, n):
        """Forget projection hints (a new batch of ``n`` runs)."""
        self._hint = None
        self._n = int(n)

    def gains(self, v_meas):
        """Scheduled gains at the measured speeds -> ``(a, b, c or None)``."""
        speed = np.abs(np.asarray(v_meas, dtype=float))
        # at a stop, a tiny speed of the path's direction selects that direction's entries
        v_sched = self.direction * np.where(speed > 0, speed, 1e-12)
        return self.table.schedule(v_sched)

    def errors(self, x_hat, y_hat, psi_hat):
        """:class:`GuideErrors` of the table's guide point (updates the projection hint)."""
        e = guide_errors(self.path, x_hat, y_hat, psi_hat, self.offset, s_hint=self._hint)
        self._hint = e.s
        return e

    def law_inputs(self, e, gamma_meas, v):
        """The law's inputs (:data:`design.guidance_law.LAW_INPUTS` but the gains) at ``e``.

        ``v`` is the measured speed (clamped to ≥ 0 for the simple law); the references and
        their slope are the path's (zeros for (20)/(21), which use the feedforward instead).
        """
        zero = np.zeros_like(e.lateral)
        sig = {"eps": e.lateral, "xi": e.xi, "gamma": gamma_meas, "v": v, "kappa": e.kappa}
        sig.update(gamma_ref=zero, xi_ref=zero, dgamma_ref_ds=zero, direction=self.direction)
        if self.variant in ("11", "12", "13", "22"):
            sig.update(self._reference_inputs(e))
        return sig

    def _reference_inputs(self, e):
        """γ_ref, ξ_ref and dγ_ref/ds at the projections."""
        zero = np.zeros_like(e.lateral)
        if self._profile is not None:
            g_ref, xi_ref, dgds = self._profile.at(e.s)
            return {"gamma_ref": g_ref, "xi_ref": xi_ref, "dgamma_ref_ds": dgds}
        if self.params.references == "none":
            return {"gamma_ref": zero, "xi_ref": zero, "dgamma_ref_ds": zero}
        g_ref, xi_ref = curvature.arc_reference(
            _feasible(e.kappa, self.offset), self.wheelbase, self.guide_point,
            guide_offset=self.offset,
        )  # fmt: skip
        return {"gamma_ref": g_ref, "xi_ref": xi_ref, "dgamma_ref_ds": zero}

    def steer(self, sig):
        """Schedule, law and saturation: the law inputs -> ``(u_sat, saturated)``.

        The arithmetic is :func:`design.guidance_law.steering_rate` (the single source the
        exported C is generated from) and :func:`saturate_rate`. Software-in-the-loop
        replaces this method by the exported C
        (:class:`tricycle_workbench.validation.sil.CLawController`).
        """
        p = self.params
        v, kappa = sig["v"], sig["kappa"]
        a, b, c = self.gains(v)
        if self.law == "general" and p.curvature_compensation:
            nz = v != 0
            v_eff = np.where(nz, v, self.direction)
            a2, b2, c2 = curvature.gains_for_arc(
                self.variant, a, b, c, v_eff, self.wheelbase, np.where(nz, kappa, 0.0)
            )
            a, b, c = np.where(nz, a2, a), np.where(nz, b2, b), np.where(nz, c2, c)
        u = guidance_law.steering_rate(
            self.variant, {**sig, "a": a, "b": b, "c": c}, wheelbase=self.wheelbase,
            offset=self.offset, exact=p.exact, feedforward=p.feedforward,
        )  # fmt: skip
        return saturate_rate(u, sig["gamma"], self.robot)

    def command(self, t, x_hat, y_hat, psi_hat, gamma_meas, v_meas):
        """One period's steering-rate demand (vectorised over runs).

        Parameters
        ----------
        t : float
            Time [s] (unused by the law; part of the protocol).
        x_hat, y_hat, psi_hat : array_like (N,)
            Estimated pose of O [m, m, rad].
        gamma_meas, v_meas : array_like (N,)
            Steering and traction encoders [rad, m/s].

        Returns
        -------
        ControlOutput

        Raises
        ------
        TricycleInputError
            Simple law with a measured speed below ``-reverse_speed_tolerance``.
        """
        p = self.params
        g = np.asarray(gamma_meas, dtype=float)
        v = np.asarray(v_meas, dtype=float)
        if self.law == "simple":
            if np.any(v < -p.reverse_speed_tolerance):
                raise input_error(
                    _SOURCE,
                    "v_meas",
                    float(np.min(v)),
                    "v >= 0: the simple law cannot run in reverse (SPEC §4.2)",
                )
            v = np.maximum(v, 0.0)
        e = self.errors(x_hat, y_hat, psi_hat)
        sig = self.law_inputs(e, g, v)
        u_sat, sat = self.steer(sig)
        done = e.s >= self.path.length - p.end_tolerance
        return ControlOutput(u_sat, e.lateral, e.xi, e.xi + g, e.s, done, sat)


def _feasible(kappa, offset):
    """Clip |κ ℓ| below 1 so the references stay defined off a feasible path."""
    if offset == 0:
        return kappa
    lim = (1.0 - 1e-6) / offset
    return np.clip(kappa, -lim, lim)
