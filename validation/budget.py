"""Error budget: the contribution of each error source to the post-transient lateral error.

This module owns the decomposition of an error model into *sources* and the budget runs: the
scenario is simulated with every source off (the floor: ideal odometry, point reflectors, a
head encoder of 2³¹ counts), then with one source switched on at a time, then with all of
them (the scenario's model), each with the same seeds (common random numbers). A source is a
group of fields of :class:`plant.error_model.ErrorModel` that differ from the ideal model
(mean and per-run spread of one quantity together); the head-encoder quantisation of SPEC §5
is the source ``"quantisation"``.

The contribution of a source is the difference it makes to the true lateral error: ε(t) with
the source on minus ε(t) with every source off, on the same seeds and initial conditions, over
the post-transient samples (the deterministic decay of the initial offset cancels). Sources
that act independently and small add in quadrature (``rss`` of the single-source
contributions versus the ``all`` row's contribution); a large difference means that they
interact.
"""

import dataclasses
import math

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.plant.error_model import ideal_error_model
from tricycle_workbench.validation.closed_loop import SimulationOptions, run_rng, simulate
from tricycle_workbench.validation.metrics import transient_end_index
from tricycle_workbench.validation.progress import Progress

__all__ = ["MAX_BUDGET_RUNS", "SOURCES", "budget", "format_budget", "sources_of"]

#: Most runs per budget configuration (each configuration is one vectorised batch).
MAX_BUDGET_RUNS = 1000

#: Source name -> (section, fields) of ErrorModel; "quantisation" is the head encoder.
SOURCES = {
    "quantisation": ("robot", ("encoder_counts",)),
    "survey": ("laser", ("survey_sigma",)),
    "bearing_jitter": ("laser", ("bearing_jitter",)),
    "time_jitter": ("laser", ("time_jitter",)),
    "mounting_yaw": ("laser", ("mounting_yaw",)),
    "reflector_width": ("laser", ("reflector_width", "detection")),
    "missed_detections": ("laser", ("miss_probability",)),
    "spurious_reflections": ("laser", ("spurious_rate",)),
    "beam_divergence": ("laser", ("beam_divergence", "detection")),
    "encoder_eccentricity": ("laser", ("encoder_eccentricity",)),
    "rate_ripple": ("laser", ("rate_ripple", "ripple_harmonic")),
    "head_tilt": (
        "laser",
        ("tilt_sigma", "tilt_correlation", "mounting_roll", "mounting_pitch", "head_height"),
    ),
    "latch_latency": ("laser", ("latch_latency",)),
    "latch_jitter": ("laser", ("latch_jitter",)),
    "traction_scale": ("odometry", ("traction_scale", "traction_scale_sigma")),
    "traction_noise": ("odometry", ("traction_noise_sigma",)),
    "traction_bias": ("odometry", ("traction_bias",)),
    "traction_quantum": ("odometry", ("traction_quantum",)),
    "steer_bias": ("odometry", ("steer_bias", "steer_bias_sigma")),
    "steer_noise": ("odometry", ("steer_noise_sigma",)),
    "steer_quantum": ("odometry", ("steer_quantum",)),
}
_FINE_COUNTS = 2**31
_KEYS = (
    "max_lateral_error_after_transient_m",
    "rms_lateral_error_after_transient_m",
    "max_wheel_orientation_error_after_transient_deg",
    "localizer_mean_abs_lateral_error_m",
    "localizer_max_lateral_error_m",
)


def sources_of(model):
    """Names of the sources that are on in ``model`` (quantisation always is)."""
    ideal = ideal_error_model()
    on = ["quantisation"]
    for name, (section, fields) in SOURCES.items():
        if section == "robot":
            continue
        a, b = getattr(model, section), getattr(ideal, section)
        if any(getattr(a, f) != getattr(b, f) for f in fields):
            on.append(name)
    return on


def _only(model, robot, name):
    """(ErrorModel, Robot) with only source ``name`` of ``model`` on (None = all off)."""
    ideal = ideal_error_model()
    fine = dataclasses.replace(robot, encoder_counts=_FINE_COUNTS)
    if name is None:
        return dataclasses.replace(ideal, name="none"), fine
    section, fields = SOURCES[name]
    if section == "robot":
        return dataclasses.replace(ideal, name=name), robot
    part = dataclasses.replace(
        getattr(ideal, section), **{f: getattr(getattr(model, section), f) for f in fields}
    )
    return dataclasses.replace(ideal, **{section: part}, name=name), fine


def budget(
    scenario,
    robot,
    gains,
    model,
    *,
    runs=8,
    seed=0,
    reflector_map=None,
    controller="law",
    progress=False,
):
    """Run the error budget of ``scenario``.

    Parameters
    ----------
    scenario : tricycle_workbench.validation.scenarios.Scenario
    robot : tricycle_workbench.plant.robot.Robot
    gains : dict
        ``{mode: GainTable}``.
    model : tricycle_workbench.plant.error_model.ErrorModel
        The full error model (its non-ideal sources are budgeted).
    runs : int
        Runs per configuration (vectorised; randomised initial conditions when > 1).
    seed : int
    reflector_map : tricycle_workbench.plant.maps.ReflectorMap, optional
    controller : str
    progress : bool
        Progress on stderr (:class:`~tricycle_workbench.validation.progress.Progress`),
        counting runs over every configuration.

    Returns
    -------
    dict
        ``{"runs", "seed", "rows": [{"source", <metric>: median over runs, ...,
        "contribution_rms_m", "contribution_max_m"}], "rss_contribution_rms_m"}`` with rows
        ``none``, each source, ``all``; metrics in metres / degrees. The contribution of a
        row is ε(t) of that row minus ε(t) of the ``none`` row (same seeds, same initial
        conditions) on the common post-transient samples: rms and max, median over runs.

    Raises
    ------
    TricycleInputError
        ``runs`` not an integer in [1, :data:`MAX_BUDGET_RUNS`].
    """
    if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= MAX_BUDGET_RUNS:
        raise input_error("budget", "runs", runs, f"an integer in [1, {MAX_BUDGET_RUNS}]")
    rows = []
    base = None
    configs = [("none", None)] + [(s, s) for s in sources_of(model)] + [("all", "all")]
    bar = Progress(len(configs) * runs, "tricycle validate: error budget", enabled=progress)
    for label, name in configs:
        if name == "all":
            m, r = model, robot
        else:
            m, r = _only(model, robot, name)
        res = simulate(
            scenario,
            r,
            gains,
            controller,
            n=runs,
            rng=run_rng(seed, 0),
            reflector_map=reflector_map,
            errors=m,
            options=SimulationOptions(randomise=runs > 1),
        )
        per_run, _ = res.metrics()
        row = {"source": label}
        for key in _KEYS:
            vals = [p[key] for p in per_run if p[key] is not None]
            row[key] = float(np.median(vals)) if vals else None
        row["stable_runs"] = sum(1 for p in per_run if p["stable"])
        eps, window = _eps_after(res)
        if base is None:
            base = (eps, window)
        d_rms, d_max = _contribution(eps, window, *base)
        row["contribution_rms_m"] = d_rms
        row["contribution_max_m"] = d_max
        rows.append(row)
        bar.add(runs)
    singles = rows[1:-1]
    rss = math.sqrt(sum((r["contribution_rms_m"] or 0.0) ** 2 for r in singles))
    return {
        "runs": runs,
        "seed": seed,
        "controller": controller,
        "rows": rows,
        "rss_contribution_rms_m": rss,
    }


def _eps_after(res):
    """True ε of the guided point over every leg (N, T) and the post-transient window mask."""
    n, t_len = res.x.shape
    eps = np.full((n, t_len), np.nan)
    window = np.zeros((n, t_len), bool)
    for k in range(len(res.scenario.legs)):
        tr = res.truth(k)
        eps = np.where(tr.active, tr.eps, eps)
        idx, _ = transient_end_index(tr.eps, tr.active & np.isfinite(tr.eps))
        window |= tr.active & (np.arange(t_len)[None, :] >= idx[:, None])
    return eps, window


def _contribution(eps, window, eps0, window0):
    """Median over runs of the rms and max of ε − ε_floor on the common post-transient samples
    (same seeds and initial conditions: the difference is the source's contribution)."""
    t_len = min(eps.shape[1], eps0.shape[1])
    both = window[:, :t_len] & window0[:, :t_len]
    d = np.where(both, eps[:, :t_len] - eps0[:, :t_len], 0.0)
    cnt = np.maximum(both.sum(axis=1), 1)
    rms = np.sqrt((d**2).sum(axis=1) / cnt)
    mx = np.abs(d).max(axis=1)
    return float(np.median(rms)), float(np.median(mx))


def format_budget(result):
    """Text table of a :func:`budget` result (mm and degrees)."""
    head = (
        f"error budget ({result['runs']} run(s) per row, seed {result['seed']}; medians over runs; "
        "one source on at a time)"
    )
    cols = ("source", "contrib rms", "contrib max", "max|ε|", "max|ξ_r|", "loc mean", "loc max",
            "stable")  # fmt: skip
    units = ("", "mm", "mm", "mm", "deg", "mm", "mm", "")
    lines = [head, "  ".join(f"{c:>14}" for c in cols), "  ".join(f"{u:>14}" for u in units)]
    for r in result["rows"]:

        def f(key, scale, r=r):
            v = r[key]
            return "n/a" if v is None else f"{v * scale:.3f}"

        cells = (
            r["source"],
            f("contribution_rms_m", 1e3),
            f("contribution_max_m", 1e3),
            f("max_lateral_error_after_transient_m", 1e3),
            f("max_wheel_orientation_error_after_transient_deg", 1.0),
            f("localizer_mean_abs_lateral_error_m", 1e3),
            f("localizer_max_lateral_error_m", 1e3),
            f"{r['stable_runs']}/{result['runs']}",
        )
        lines.append("  ".join(f"{c:>14}" for c in cells))
    rss = 1e3 * result["rss_contribution_rms_m"]
    lines.append(
        f"root-sum-square of the single-source contributions (rms): {rss:.3f} mm "
        "(compare with the 'all' row)"
    )
    return "\n".join(lines)
