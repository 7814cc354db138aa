"""The noise–bandwidth trade-off: closed-loop error versus a scale factor on the design poles.

Owns the sweep behind the README's noise–bandwidth table (issue 12) and the curve the tuning
optimiser is compared with (issue 13): for each scale factor k, every gain table of the
scenario re-tuned by pole placement with its design poles multiplied by k (same law, variant,
domain and speeds: :func:`scaled_table`), a Monte Carlo campaign of the scenario with the
laser localizer in the loop, and per scale

- the distribution over runs (median, p95, max) of the max and the RMS of the true lateral
  error ε after the transient (the definitions of :mod:`tricycle_workbench.validation.metrics`),
- the number of stable runs,
- the linear prediction of the std of ε caused by the localizer's pose noise
  (:func:`tricycle_workbench.design.response.noise_std`, the ZOH-sampled loop with the servo
  lag), for a pose noise measured on the simulation itself (:func:`measure_pose_noise`: std and
  correlation time of the localizer's lateral and heading errors).

Common random numbers: every scale runs the same campaign settings (seed, batch size), so run i
of every scale starts from the same initial condition with the same per-run error draws; only
the gains differ. The figure (:func:`fig_noise_bandwidth`), the JSON/CSV/Markdown table and
the command line ``python -m tricycle_workbench.validation.noise_bandwidth`` are here too.
"""

import argparse
import csv
import io
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tricycle_workbench.core.angles import wrap_angle
from tricycle_workbench.core.errors import TricycleInputError, input_error
from tricycle_workbench.core.fileio import (
    atomic_write_bytes,
    atomic_write_text,
    check_output,
    dumps_json,
)
from tricycle_workbench.design.gains import tune
from tricycle_workbench.design.placement import place, poles_of_gains
from tricycle_workbench.design.response import PoseNoise, noise_std
from tricycle_workbench.validation.campaign import CampaignSpec, load_inputs, run_batch
from tricycle_workbench.validation.closed_loop import SimulationOptions, run_rng, simulate
from tricycle_workbench.validation.metrics import PAPER_FIGURES, distribution

__all__ = [
    "DEFAULT_SCALES",
    "OUTPUT_FILES",
    "NoiseBandwidthResult",
    "ScalePoint",
    "equivalent_scale",
    "evaluate_tables",
    "fig_noise_bandwidth",
    "main",
    "markdown_table",
    "measure_pose_noise",
    "pose_noise_of",
    "scaled_table",
    "sweep",
    "table_rows",
    "table_rows_of",
    "write_outputs",
]

#: Scale factors of the default sweep: 0.25× … 4× in steps of √2.
DEFAULT_SCALES = tuple(2.0 ** (k / 2) for k in range(-4, 5))
#: Files written by :func:`write_outputs`.
OUTPUT_FILES = {
    "json": "noise_bandwidth.json",
    "csv": "noise_bandwidth.csv",
    "markdown": "noise_bandwidth.md",
    "figure": "noise_bandwidth.png",
}
_MAX = "max_lateral_error_after_transient_m"
#: Relative tolerance of a table's gains against its design poles placed again.
_DESIGN_RTOL = 1e-9
_COLUMNS = (
    "scale",
    "max_eps_median_m",
    "max_eps_p95_m",
    "rms_eps_median_m",
    "rms_eps_p95_m",
    "transient_end_median_m",
    "stable_runs",
    "runs",
    "predicted_std_eps_m",
)


def _design_poles(table):
    return [complex(p["re"], p["im"]) for p in table.design.get("poles", [])]


def scaled_table(table, scale, *, source="gain table"):
    """The table re-tuned with its design poles multiplied by ``scale``.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
        A table tuned by pole placement: its recorded design poles, placed at every speed, give
        its gains.
    scale : float
        Factor k > 0 on every design pole (a bandwidth factor: time constants divided by k).
    source : str
        For error messages.

    Returns
    -------
    GainTable
        Same mode, law, variant, domain, speeds and wheelbase; design poles k × the table's.

    Raises
    ------
    TricycleInputError
        A scale that is not a finite number > 0; a table whose gains are not its design poles
        placed at every speed (an optimised or hand-edited table: its entries have no common
        design poles to scale).
    """
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise input_error(source, "scale", scale, "a finite pole scale factor > 0")
    poles = _design_poles(table)
    consistent = bool(poles) and "optimize" not in table.design
    if consistent:
        gains = place(table.variant, poles, table.speeds, table.wheelbase, table.pole_domain)
        have = (table.a, table.b, table.c)
        for want, got in zip(gains, have, strict=True):
            if want is None:
                continue
            consistent &= bool(np.allclose(got, want, rtol=_DESIGN_RTOL, atol=0.0))
    if not consistent:
        raise input_error(
            source, "design.poles", table.design.get("poles"),
            "a table tuned by pole placement (its design poles placed at every speed give its "
            "gains); an optimised or hand-edited table has no common poles to scale",
        )  # fmt: skip
    return tune(
        table.mode,
        table.law,
        table.variant,
        [scale * p for p in poles],
        table.speeds,
        table.wheelbase,
        table.pole_domain,
        source=source,
    )


def _autocorrelation_time(x, mask, period):
    """Lag [s] where the pooled normalised autocovariance of ``x`` first drops below 1/e.

    The crossing is interpolated linearly in log ρ between the two lags around it, so that a
    Gauss–Markov process of correlation time τ gives τ, and white noise (ρ(1) ≤ 0) gives 0.

    ``x`` (N, T) is centred already; only pairs of samples that are both in ``mask`` count.
    Returns the longest lag evaluated (half the longest run) when it never drops below 1/e.
    """
    n_t = x.shape[1]
    size = 1 << math.ceil(math.log2(2 * n_t))
    xz = np.where(mask, x, 0.0)
    fx = np.fft.rfft(xz, size, axis=1)
    fm = np.fft.rfft(mask.astype(float), size, axis=1)
    num = np.fft.irfft(fx * np.conj(fx), size, axis=1)[:, :n_t].sum(axis=0)
    pairs = np.rint(np.fft.irfft(fm * np.conj(fm), size, axis=1)[:, :n_t]).sum(axis=0)
    longest = max(int(mask.sum(axis=1).max()) // 2, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        acov = num[:longest] / pairs[:longest]
    rho = acov / acov[0]
    below = np.flatnonzero(~(rho >= math.exp(-1.0)))
    if not below.size:
        return longest * period
    j = int(below[0])
    hi = math.log(rho[j - 1])
    lo = math.log(rho[j]) if rho[j] > 0 else -math.inf
    # log-linear interpolation of the crossing (exact for a Gauss–Markov process)
    return (j - 1 + (hi + 1.0) / (hi - lo)) * period


def pose_noise_of(lateral, heading, mask, period):
    """A :class:`~tricycle_workbench.design.response.PoseNoise` fitted to localizer errors.

    The std are taken about the mean over every sample of every run (a per-run bias, such as
    a reflector survey error, counts as noise: to the loop it is one that never decorrelates
    within the run); the correlation time is the lag where the pooled autocovariance of the
    lateral error first drops below 1/e (interpolated; 0 for white noise).

    Parameters
    ----------
    lateral : ndarray (N, T)
        Localizer lateral error of the guided point (estimated − true) [m].
    heading : ndarray (N, T)
        Localizer heading error (estimated − true) [rad].
    mask : ndarray of bool (N, T)
        Samples that count (NaN samples are dropped too).
    period : float
        Sample period [s].

    Returns
    -------
    PoseNoise
    """
    lat = np.asarray(lateral, dtype=float)
    head = np.asarray(heading, dtype=float)
    m = np.asarray(mask, bool) & np.isfinite(lat) & np.isfinite(head)
    if not m.any():
        raise input_error("pose noise", "mask", 0, "at least one finite localizer sample")
    lat_c = np.where(m, lat - lat[m].mean(), 0.0)
    head_c = np.where(m, head - head[m].mean(), 0.0)
    sig_lat = float(np.sqrt((lat_c[m] ** 2).mean()))
    sig_head = float(np.sqrt((head_c[m] ** 2).mean()))
    tc = _autocorrelation_time(lat_c, m, float(period)) if sig_lat > 0 else 0.0
    return PoseNoise(sigma_eps=sig_lat, sigma_xi=sig_head, correlation_time=tc)


def measure_pose_noise(result):
    """The localizer's pose noise in a closed-loop result, pooled over its legs and runs.

    Parameters
    ----------
    result : tricycle_workbench.validation.closed_loop.ClosedLoopResult

    Returns
    -------
    PoseNoise
        Lateral error of each leg's guided point, heading error ψ̂ − ψ, on every sample where
        a leg is driven (:func:`pose_noise_of`).
    """
    lat = np.zeros(result.x.shape)
    mask = np.zeros(result.x.shape, dtype=bool)
    for k in range(len(result.scenario.legs)):
        tr = result.truth(k)
        lat = np.where(tr.active, tr.loc_lat, lat)
        mask |= tr.active
    head = wrap_angle(result.psi_hat - result.psi)
    return pose_noise_of(lat, head, mask, result.robot.control_period)


@dataclass(frozen=True)
class ScalePoint:
    """The campaign of one pole scale factor.

    Parameters
    ----------
    scale : float
        Factor k on the design poles.
    poles : dict
        ``mode -> list of complex``: the scaled design poles (the table's domain unit).
    max_eps, rms_eps : ndarray (N,)
        Per run: max and RMS of |ε| after the transient [m].
    transient_end : ndarray (N,)
        Per run: the distance to the end of the transient (the metrics'
        ``transient_end_distance_m``) [m]; NaN = the transient never ended.
    stable : ndarray of bool (N,)
        Per run: the metrics' ``stable``.
    predicted_std_eps : float
        Linear prediction of the std of ε under the pose noise, first leg's mode and speed
        [m] (inf: the sampled loop is unstable).
    """

    scale: float
    poles: dict
    max_eps: np.ndarray
    rms_eps: np.ndarray
    transient_end: np.ndarray
    stable: np.ndarray
    predicted_std_eps: float

    @property
    def stable_runs(self):
        """Number of stable runs."""
        return int(np.count_nonzero(self.stable))


@dataclass(frozen=True)
class NoiseBandwidthResult:
    """A noise–bandwidth sweep.

    Parameters
    ----------
    scenario : str
        Scenario name.
    errors : str
        Error model name.
    runs, seed, batch_size : int
        Campaign settings (the same at every scale).
    pose_noise : PoseNoise
        Pose noise of the predictions.
    speed : float
        Speed of the predictions (the first leg's slowest commanded speed, signed) [m/s].
    points : tuple of ScalePoint
        In the order of the scales.
    transient_floor : float
        10 % of the nominal initial offset [m]: the max |ε| after the transient of a run that
        settles is at least about this much (the transient ends when |ε| first falls below 10 %
        of its initial value, or below the run's rms localizer error when that is larger).
    paper_max : float or None
        The paper's measured max |ε| after the transient [m] when the scenario compares with
        the paper.
    """

    scenario: str
    errors: str
    runs: int
    seed: int
    batch_size: int
    pose_noise: PoseNoise
    speed: float
    points: tuple
    transient_floor: float
    paper_max: float | None

    def best_scale(self, key="max_eps", stat="median"):
        """The scale whose ``stat`` of ``key`` (``"max_eps"`` / ``"rms_eps"``) is least."""
        vals = [_stat(getattr(p, key), stat) for p in self.points]
        return self.points[int(np.argmin(vals))].scale


def _stat(values, stat):
    v = distribution([float(x) for x in values])[stat]
    return math.inf if v is None else v


def _predicted_std(tables, inputs, noise):
    leg = inputs["scenario"].legs[0]
    table = tables[leg.mode]
    robot = inputs["robot"]
    v = leg.speed.v_min * (-1.0 if leg.path.reverse else 1.0)
    a, b, c = table.schedule(np.array([v]))
    std, _ = noise_std(
        table.variant, a, b, c, np.array([v]), table.wheelbase, noise,
        steer_lag=float(robot.steer_lag), period=float(robot.control_period),
    )  # fmt: skip
    return float(std[0]), v


def _point(spec, inputs, tables, scale, pose_noise):
    """The campaign of ``spec`` with ``tables``: a :class:`ScalePoint` and the prediction speed."""
    inp = dict(inputs, gains=tables)
    rows = []
    for b, runs in spec.batches():
        rows.extend(r["metrics"] for _, r in run_batch(spec, "law", b, runs, inp))
    std, speed = _predicted_std(tables, inputs, pose_noise)
    ends = [r["transient_end_distance_m"] for r in rows]
    point = ScalePoint(
        scale=scale,
        poles={m: _design_poles(t) for m, t in tables.items()},
        max_eps=np.array([r[_MAX] for r in rows], float),
        rms_eps=np.array([r["rms_lateral_error_after_transient_m"] for r in rows], float),
        transient_end=np.array([np.nan if x is None else x for x in ends], float),
        stable=np.array([bool(r["stable"]) for r in rows]),
        predicted_std_eps=std,
    )
    return point, speed


def equivalent_scale(table, base, speed):
    """The pole scale factor of ``base`` that a table's poles amount to at one speed.

    The geometric mean of the ratio of the pole magnitudes of the two tables' gains at
    ``speed`` in the ideal loop (for the general law the cube root of the ratio of the
    characteristic polynomials' constant terms; for the simple law the zero-dynamics pole −v/L,
    which no gain moves, is left out). ``scaled_table(base, k)`` gives exactly k.

    Parameters
    ----------
    table, base : tricycle_workbench.design.gains.GainTable
        Same law variant.
    speed : float
        Speed [m/s] (≠ 0).

    Returns
    -------
    float
    """
    if table.variant != base.variant:
        raise input_error("equivalent_scale", "variant", table.variant, f"{base.variant!r}")
    mags = []
    for t in (table, base):
        a, b, c = t.schedule(np.array([speed]))
        p = poles_of_gains(t.variant, a, b, c, np.array([speed]), t.wheelbase)[0]
        if t.law == "simple":
            p = np.delete(p, np.argmin(np.abs(p + speed / t.wheelbase)))
        mags.append(np.abs(p))
    return float(np.exp(np.mean(np.log(mags[0]) - np.log(mags[1]))))


def evaluate_tables(spec, tables, *, errors=None, pose_noise=None, scale=math.nan):
    """The campaign of ``spec`` with given tables (e.g. an optimised one), like a sweep point.

    Parameters
    ----------
    spec : CampaignSpec
        The same settings as the sweep it is compared with (common random numbers).
    tables : dict
        ``mode -> GainTable``.
    errors : ErrorModel, optional
        Replaces the error model of ``spec``.
    pose_noise : PoseNoise, optional
        For the predicted std (default: none, the prediction is 0).
    scale : float
        Recorded as the point's scale (e.g. :func:`equivalent_scale`).

    Returns
    -------
    ScalePoint
    """
    inputs = load_inputs(spec)
    if errors is not None:
        inputs = dict(inputs, errors=errors)
    noise = PoseNoise() if pose_noise is None else pose_noise
    return _point(replace(spec, controllers=("law",)), inputs, dict(tables), scale, noise)[0]


def sweep(spec, scales=DEFAULT_SCALES, *, errors=None, tables=None, pose_noise=None,
          progress=None):  # fmt: skip
    """Run the noise–bandwidth sweep.

    Parameters
    ----------
    spec : tricycle_workbench.validation.campaign.CampaignSpec
        Scenario, runs, seed, batch size, robot, map, gain-table and error-model files (the
        scales share these settings: common random numbers). ``controllers`` is ignored (our
        law only).
    scales : sequence of float
        Pole scale factors, each > 0.
    errors : tricycle_workbench.plant.error_model.ErrorModel, optional
        Replaces the error model of ``spec``.
    tables : dict, optional
        ``mode -> GainTable``: the base tables (default: those of ``spec``).
    pose_noise : PoseNoise, optional
        Pose noise of the predictions; default measured (:func:`measure_pose_noise`) on the
        first batch of the base tables (scale 1; the same runs as that batch of the campaign).
    progress : callable, optional
        Called with a one-line message after every scale.

    Returns
    -------
    NoiseBandwidthResult
    """
    inputs = load_inputs(spec)
    if errors is not None:
        inputs = dict(inputs, errors=errors)
    base = dict(inputs["gains"] if tables is None else tables)
    if pose_noise is None:
        b0, runs0 = spec.batches()[0]
        res = simulate(
            inputs["scenario"], inputs["robot"], base, "law", n=len(runs0),
            rng=run_rng(spec.seed, b0), reflector_map=inputs["map"], errors=inputs["errors"],
            options=SimulationOptions(randomise=spec.randomise, pose_feedback=spec.pose_feedback),
        )  # fmt: skip
        pose_noise = measure_pose_noise(res)
    spec = replace(spec, controllers=("law",))
    points = []
    speed = 0.0
    for k in scales:
        scaled = {m: scaled_table(t, k, source=f"{m} table") for m, t in base.items()}
        point, speed = _point(spec, inputs, scaled, float(k), pose_noise)
        points.append(point)
        if progress is not None:
            row = table_rows_of(point)
            progress(
                f"scale {k:.3g}: max |eps| median {1e3 * row['max_eps_median_m']:.1f} mm, "
                f"rms median {1e3 * row['rms_eps_median_m']:.2f} mm, "
                f"stable {point.stable_runs}/{point.stable.size}"
            )
    return NoiseBandwidthResult(
        scenario=inputs["scenario"].name,
        errors=inputs["errors"].name,
        runs=spec.runs,
        seed=spec.seed,
        batch_size=spec.batch_size,
        pose_noise=pose_noise,
        speed=speed,
        points=tuple(points),
        transient_floor=0.1 * abs(inputs["scenario"].initial.lateral_offset),
        paper_max=PAPER_FIGURES[_MAX] if inputs["scenario"].compare_paper else None,
    )


def table_rows_of(point):
    """One row of the table (:data:`_COLUMNS`) for a :class:`ScalePoint`; None = undefined."""
    dmax = distribution([float(x) for x in point.max_eps])
    drms = distribution([float(x) for x in point.rms_eps])
    dend = distribution([None if math.isnan(x) else float(x) for x in point.transient_end])
    std = point.predicted_std_eps
    return {
        "scale": point.scale,
        "max_eps_median_m": dmax["median"],
        "max_eps_p95_m": dmax["p95"],
        "rms_eps_median_m": drms["median"],
        "rms_eps_p95_m": drms["p95"],
        "transient_end_median_m": dend["median"],
        "stable_runs": point.stable_runs,
        "runs": int(point.stable.size),
        "predicted_std_eps_m": std if math.isfinite(std) else None,
    }


def table_rows(result):
    """The table: one dict per scale (keys :data:`_COLUMNS`, metres)."""
    return [table_rows_of(p) for p in result.points]


def _m(x):
    return "—" if x is None else f"{x:.2f}"


def _mm(x, digits=1):
    return "—" if x is None else f"{1e3 * x:.{digits}f}"


def markdown_table(result):
    """The table as Markdown (mm), with a caption line naming the settings."""
    pn = result.pose_noise
    lines = [
        f"{result.scenario}, errors `{result.errors}`, {result.runs} runs per scale (seed "
        f"{result.seed}, common random numbers); measured pose noise σ_ε = "
        f"{1e3 * pn.sigma_eps:.2f} mm, σ_ξ = {1e3 * pn.sigma_xi:.2f} mrad, correlation "
        f"{pn.correlation_time:.2f} s; prediction at v = {result.speed:g} m/s.",
        "",
        "| pole scale | max \\|ε\\| median [mm] | max \\|ε\\| p95 [mm] | rms ε median [mm] "
        "| rms ε p95 [mm] | end of transient, median [m] | stable runs | predicted std ε [mm] |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in table_rows(result):
        lines.append(
            f"| {r['scale']:.3g}× | {_mm(r['max_eps_median_m'])} | {_mm(r['max_eps_p95_m'])} "
            f"| {_mm(r['rms_eps_median_m'], 2)} | {_mm(r['rms_eps_p95_m'], 2)} "
            f"| {_m(r['transient_end_median_m'])} | {r['stable_runs']}/{r['runs']} "
            f"| {_mm(r['predicted_std_eps_m'], 2)} |"
        )
    return "\n".join(lines) + "\n"


def _result_dict(result):
    pn = result.pose_noise
    return {
        "scenario": result.scenario,
        "errors": result.errors,
        "runs": result.runs,
        "seed": result.seed,
        "batch_size": result.batch_size,
        "prediction_speed_mps": result.speed,
        "transient_floor_m": result.transient_floor,
        "paper_max_eps_m": result.paper_max,
        "pose_noise": {
            "sigma_eps_m": pn.sigma_eps,
            "sigma_xi_rad": pn.sigma_xi,
            "correlation_time_s": pn.correlation_time,
        },
        "best_scale": {
            "max_eps_median": result.best_scale("max_eps"),
            "rms_eps_median": result.best_scale("rms_eps"),
        },
        "points": [
            {
                **table_rows_of(p),
                "design_poles": {
                    m: [{"re": z.real, "im": z.imag} for z in poles] for m, poles in p.poles.items()
                },
                "per_run_max_eps_m": [float(x) for x in p.max_eps],
                "per_run_rms_eps_m": [float(x) for x in p.rms_eps],
                "per_run_transient_end_m": [
                    None if math.isnan(x) else float(x) for x in p.transient_end
                ],
                "per_run_stable": [bool(x) for x in p.stable],
            }
            for p in result.points
        ],
    }


def fig_noise_bandwidth(result):
    """Max and RMS of ε after the transient and the transient's length versus the pole scale.

    Parameters
    ----------
    result : NoiseBandwidthResult

    Returns
    -------
    matplotlib.figure.Figure
        Left: max |ε| after the transient (median, p95; stable runs annotated; the 10 % floor
        and the paper's figure as lines); middle: RMS ε after the transient and the linear
        prediction of the noise-induced std; right: median distance to the end of the transient
        (what bandwidth buys). Log-scale factor axis.
    """
    rows = table_rows(result)
    k = np.array([r["scale"] for r in rows])

    def col(name, unit=1e3):
        return np.array([np.nan if r[name] is None else unit * r[name] for r in rows])

    fig = Figure(figsize=(14.0, 4.5), dpi=110, layout="constrained")
    ax, ax2, ax3 = fig.subplots(1, 3)
    for a, stem, title in (
        (ax, "max_eps", r"max $|\varepsilon|$ after the transient"),
        (ax2, "rms_eps", r"RMS $\varepsilon$ after the transient"),
    ):
        a.plot(k, col(f"{stem}_median_m"), "o-", label="median")
        a.plot(k, col(f"{stem}_p95_m"), "s--", label="p95")
        a.set_ylabel("[mm]")
        a.set_title(title)
    ax3.plot(k, col("transient_end_median_m", 1.0), "o-", color="C2", label="median")
    ax3.set_ylabel("[m]")
    ax3.set_title("distance to the end of the transient")
    for a in (ax, ax2, ax3):
        a.set_xscale("log", base=2)
        a.set_xticks(k, [f"{x:.3g}" for x in k])
        a.axvline(1.0, color="0.6", lw=0.8)
        a.set_xlabel("scale factor on the design poles")
        a.grid(alpha=0.3)
    ax2.plot(k, col("predicted_std_eps_m"), "^:", label="predicted std (linear, pose noise)")
    ax.axhline(1e3 * result.transient_floor, color="0.5", ls=":", lw=1.0,
               label="10 % of the initial offset (end of the transient)")  # fmt: skip
    if result.paper_max is not None:
        ax.axhline(1e3 * result.paper_max, color="C3", ls="-.", lw=1.0, label="the paper, measured")
    for x, y, r in zip(k, col("max_eps_median_m"), rows, strict=True):
        if np.isfinite(y):
            ax.annotate(f"{r['stable_runs']}/{r['runs']}", (x, y), textcoords="offset points",
                        xytext=(0, 6), ha="center", fontsize=7)  # fmt: skip
    ax.legend(fontsize=8, title="annotated: stable runs", title_fontsize=7)
    ax2.legend(fontsize=8)
    ax3.legend(fontsize=8)
    fig.suptitle(f"{result.scenario}, errors {result.errors}: noise versus bandwidth "
                 f"({result.runs} runs per point)")  # fmt: skip
    return fig


def write_outputs(result, out_dir):
    """Write the JSON, CSV and Markdown tables and the PNG figure atomically into ``out_dir``.

    Returns
    -------
    list of str
        The files written (:data:`OUTPUT_FILES`).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for r in table_rows(result):
        writer.writerow({c: "" if r[c] is None else r[c] for c in _COLUMNS})
    fig = fig_noise_bandwidth(result)
    FigureCanvasAgg(fig)
    png = io.BytesIO()
    fig.savefig(png, format="png")
    texts = {
        "json": dumps_json(_result_dict(result)),
        "csv": buf.getvalue(),
        "markdown": markdown_table(result),
    }
    written = []
    for key, name in OUTPUT_FILES.items():
        path = out / name
        if key == "figure":
            atomic_write_bytes(path, png.getvalue())
        else:
            atomic_write_text(path, texts[key])
        written.append(str(path))
    return written


def _scales(text):
    try:
        vals = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise input_error("--scales", None, text, "comma-separated numbers > 0") from None
    if not vals or not all(math.isfinite(x) and x > 0 for x in vals):
        raise input_error("--scales", None, text, "comma-separated numbers > 0")
    return vals


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m tricycle_workbench.validation.noise_bandwidth",
        description="Max and RMS lateral error after the transient versus a scale factor on "
        "the design poles (Monte Carlo per scale, common random numbers).",
    )
    p.add_argument("--scenario", default="paper-track", help="embedded scenario or file")
    p.add_argument("--errors", default=None, help="error model (name or file; default: the "
                   "scenario's)")  # fmt: skip
    p.add_argument("--gains-cruise", default=None, help="base cruise table (default: scenario's)")
    p.add_argument("--gains-manoeuvre", default=None, help="base manoeuvre table")
    p.add_argument("--robot", default=None, help="robot file (default: the scenario's)")
    p.add_argument("--scales", default=",".join(f"{k:.6g}" for k in DEFAULT_SCALES),
                   help="comma-separated pole scale factors")  # fmt: skip
    p.add_argument("--runs", type=int, default=20, help="Monte Carlo runs per scale")
    p.add_argument("--seed", type=int, default=0, help="campaign seed")
    p.add_argument("--batch-size", type=int, default=None, help="runs per batch (default: all)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def main(argv=None):
    """Command line; returns the exit code (0 written, 2 bad input).

    Parameters
    ----------
    argv : list of str, optional
        Default ``sys.argv[1:]``.
    """
    args = _parser().parse_args(argv)
    try:
        if args.runs < 1:
            raise input_error("--runs", None, args.runs, "an integer >= 1")
        if args.batch_size is not None and args.batch_size < 1:
            raise input_error("--batch-size", None, args.batch_size, "an integer >= 1")
        scales = _scales(args.scales)
        check_output(args.out, "--out", folder=True)
        spec = CampaignSpec(
            scenario=args.scenario, runs=args.runs, seed=args.seed,
            batch_size=args.batch_size or args.runs, robot=args.robot, errors=args.errors,
            gains_cruise=args.gains_cruise, gains_manoeuvre=args.gains_manoeuvre,
        )  # fmt: skip
        say = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
        result = sweep(spec, scales, progress=say)
        for path in write_outputs(result, args.out):
            print(f"wrote {path}")
        print(markdown_table(result), end="")
    except TricycleInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
