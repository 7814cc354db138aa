"""A gain table's predicted response verified on the nonlinear closed loop (issue #13, 3(b)).

This module owns the comparison of what ``design.response`` predicts for a table entry (the
linear loop with the servo lag, at the entry's constant speed, from (ε_G, ξ, γ) = (e0, 0, 0))
with what the table does on the nonlinear closed loop with the dynamic localizer in the loop
(:func:`tricycle_workbench.validation.closed_loop.simulate`, the scenario's error model). The
scenario must start, at one constant speed, with a straight at least three predicted 2 %
settling distances long, from a lateral offset e0 of the guided point and no heading or steering
error; what follows the straight (an arc, say) is driven too. Two measurements per run:

- the **saturated fraction**: the share of the run's driving samples (every leg) at which the
  commanded steering rate is at the robot's limit, |u| ≥ steer_rate_max;
- the **error distance on the first straight**, J = (1/|e0|) ∫ |ε_G| |v| dt [m] over the samples
  whose true projection lies on the first segment (rectangle rule at the control period; ε_G the
  true lateral error of the guided point, |v| the true traction speed), against the predicted J
  of the gains the schedule gives at the leg's speed.

The prediction holds at constant speed, while the harness starts every run at a standstill; with
``start_at_speed`` (the default) the traction reaches the commanded speed at once (the robot's
``accel_max`` set to ``None``) so that the transient measured is the one predicted. With the
traction limit kept, the first metres are driven on the slower entries of the schedule.

Units: metres, seconds, radians.
"""

import math
from dataclasses import dataclass, replace

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design.gains import require_matching_wheelbase
from tricycle_workbench.design.response import predict
from tricycle_workbench.validation.closed_loop import run_rng, simulate

__all__ = [
    "MIN_SETTLING_DISTANCES",
    "TuningCheck",
    "error_distance",
    "saturated_fraction",
    "verify_table",
]

#: Shortest first straight, in predicted 2 % settling distances.
MIN_SETTLING_DISTANCES = 3.0


@dataclass(frozen=True)
class TuningCheck:
    """Predicted and measured response of one table entry (arrays (N,) over the runs).

    Parameters
    ----------
    speed : float
        Signed speed of the verified leg [m/s].
    initial_offset : float
        e0, the scenario's lateral offset of the guided point [m].
    straight_length : float
        Length of the first straight [m].
    predicted : dict
        ``design.response.predict`` of the scheduled gains at ``speed`` (floats; the keys of
        :data:`tricycle_workbench.design.response.METRICS`).
    error_distance : ndarray
        Measured J on the first straight [m].
    saturated_fraction : ndarray
        Share of the driving samples with the steering-rate command at its limit [-].
    completed : ndarray of bool
        The run finished every leg without fail-safe stop, divergence or time-out.
    """

    speed: float
    initial_offset: float
    straight_length: float
    predicted: dict
    error_distance: np.ndarray
    saturated_fraction: np.ndarray
    completed: np.ndarray

    @property
    def error_distance_ratio(self):
        """Measured over predicted J, per run [-]."""
        return self.error_distance / self.predicted["error_distance"]

    def passed(self, max_saturated=0.02, rel_tol=0.15):
        """Per run: completed, saturated fraction ≤ ``max_saturated``, J within ``rel_tol``.

        Parameters
        ----------
        max_saturated : float
            Largest share of the run at the rate limit [-].
        rel_tol : float
            Largest |J_measured / J_predicted − 1| [-].
        """
        return (
            self.completed
            & (self.saturated_fraction <= max_saturated)
            & (np.abs(self.error_distance_ratio - 1.0) <= rel_tol)
        )

    def to_dict(self):
        """JSON-ready summary: prediction, per-run measurements, median and p95."""
        out = {
            "speed_mps": self.speed,
            "initial_offset_m": self.initial_offset,
            "straight_length_m": self.straight_length,
            "predicted": {k: float(v) for k, v in self.predicted.items()},
            "runs": int(self.completed.size),
            "completed": int(np.sum(self.completed)),
        }
        for name, arr in (
            ("error_distance_m", self.error_distance),
            ("error_distance_ratio", self.error_distance_ratio),
            ("saturated_fraction", self.saturated_fraction),
        ):
            out[name] = {
                "per_run": [float(x) for x in arr],
                "median": float(np.median(arr)),
                "p95": float(np.percentile(arr, 95)),
            }
        return out


def error_distance(eps, v, mask, dt, initial_offset):
    """J = (1/|e0|) Σ |ε| |v| dt over the masked samples, per run (rectangle rule).

    Parameters
    ----------
    eps : ndarray (N, T)
        Lateral error of the guided point [m] (NaN outside ``mask`` allowed).
    v : ndarray (N, T)
        Speed [m/s].
    mask : ndarray of bool (N, T)
        Samples counted.
    dt : float
        Sample period [s].
    initial_offset : float
        e0 ≠ 0 [m].

    Returns
    -------
    ndarray (N,)
        [m].
    """
    w = np.where(mask, np.abs(np.where(mask, eps, 0.0)) * np.abs(v), 0.0)
    return np.sum(w, axis=1) * float(dt) / abs(float(initial_offset))


def saturated_fraction(limited, active):
    """Share of the active samples with the steering-rate command at its limit, per run.

    Parameters
    ----------
    limited : ndarray of bool (N, T)
        Rate command at the limit (:attr:`ClosedLoopResult.rate_limited
        <tricycle_workbench.validation.closed_loop.ClosedLoopResult.rate_limited>`).
    active : ndarray of bool (N, T)
        Driving samples.

    Returns
    -------
    ndarray (N,)
        [-]; NaN for a run with no active sample.
    """
    n = np.sum(active, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.sum(limited & active, axis=1) / n, np.nan)


def _check_scenario(scenario):
    """The verified leg's signed speed, its straight length and e0, or an input error."""
    src = scenario.source
    ini = scenario.initial
    if ini.lateral_offset == 0:
        raise input_error(src, "initial.lateral_offset_m", 0.0, "an offset e0 ≠ 0 [m]")
    if ini.heading_error != 0:
        raise input_error(
            src,
            "initial.heading_error_deg",
            math.degrees(ini.heading_error),
            "0 (the design initial condition is (e0, 0, 0))",
        )
    if ini.steer not in (None, 0.0):  # None: the reference, 0 on the first straight
        raise input_error(
            src, "initial.steer", math.degrees(ini.steer), "0 (the design initial condition)"
        )
    leg = scenario.legs[0]
    first = leg.path.segments[0]
    if first[0] != "line":
        raise input_error(src, "legs[0].path.segments[0].type", first[0], "'line'")
    knots = [s for s in leg.speed.s if s < first[1]]
    speeds = {float(v) for v in leg.speed.at([*knots, first[1]])}
    if len(speeds) != 1:
        raise input_error(
            src, "legs[0].speed", sorted(speeds), "one constant speed over the first straight"
        )
    v = speeds.pop()
    return (-v if leg.path.reverse else v), float(first[1]), float(ini.lateral_offset)


def verify_table(
    scenario,
    robot,
    gains,
    *,
    runs=1,
    seed=0,
    errors=None,
    reflector_map=None,
    options=None,
    start_at_speed=True,
):
    """Run ``scenario`` with ``gains`` and compare the measured with the predicted response.

    Parameters
    ----------
    scenario : tricycle_workbench.validation.scenarios.Scenario
        See the module docstring for what it must be.
    robot : tricycle_workbench.plant.robot.Robot
    gains : dict
        ``{mode: GainTable}``; leg 0's mode is the table verified.
    runs : int
        Number of runs N (one vectorised batch).
    seed : int
        Seed of the batch (:func:`~tricycle_workbench.validation.closed_loop.run_rng`).
    errors : tricycle_workbench.plant.error_model.ErrorModel, optional
        Default: the scenario's.
    reflector_map : tricycle_workbench.plant.maps.ReflectorMap, optional
        Default: the scenario's.
    options : tricycle_workbench.validation.closed_loop.SimulationOptions, optional
    start_at_speed : bool
        Drive with unlimited traction acceleration (see the module docstring).

    Returns
    -------
    TuningCheck

    Raises
    ------
    TricycleInputError
        A scenario of the wrong shape, a table for another wheelbase, or a first straight
        shorter than :data:`MIN_SETTLING_DISTANCES` predicted settling distances.
    """
    v, straight, e0 = _check_scenario(scenario)
    table = gains.get(scenario.legs[0].mode)
    if table is None:
        raise input_error("verify_table", f"gains.{scenario.legs[0].mode}", None, "a gain table")
    require_matching_wheelbase(table, robot, scenario.source)
    a, b, c = table.schedule(v)
    pred = predict(
        table.variant,
        a,
        b,
        c,
        v,
        table.wheelbase,
        steer_lag=float(robot.steer_lag),
        initial_offset=e0,
        period=float(robot.control_period),
    )
    pred = {k: float(np.asarray(val).reshape(-1)[0]) for k, val in pred.items()}
    need = MIN_SETTLING_DISTANCES * pred["settling_distance"]
    if not straight >= need:
        raise input_error(
            scenario.source,
            "legs[0].path.segments[0].length_m",
            straight,
            f">= {MIN_SETTLING_DISTANCES:g} predicted settling distances = {need:.4g} m",
        )
    sim_robot = replace(robot, accel_max=None) if start_at_speed else robot
    res = simulate(
        scenario,
        sim_robot,
        gains,
        n=runs,
        rng=run_rng(seed),
        errors=errors,
        reflector_map=reflector_map,
        options=options,
    )
    truth = res.truth(0)
    on_straight = truth.active & (truth.s < straight)
    driving = res.leg >= 0
    completed = np.all(res.leg_done, axis=1) & ~res.failsafe & ~res.diverged & ~res.timed_out
    return TuningCheck(
        speed=v,
        initial_offset=e0,
        straight_length=straight,
        predicted=pred,
        error_distance=error_distance(truth.eps, res.v, on_straight, robot.control_period, e0),
        saturated_fraction=saturated_fraction(res.rate_limited, driving),
        completed=completed,
    )
