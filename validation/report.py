"""The validation report: our law and the peers next to the paper's figures.

Owns the report dictionary that ``tricycle validate --format json`` prints (the contract of
issue 6: ``scenario``, ``runs``, ``seed``, ``metrics``, ``legs``, ``peers``, ``peer_legs``,
and ``paper`` when the scenario compares with the paper, ...), its text table, the single-run
comparison (one run per controller with common random numbers) that the command line and the
notebooks share, the summary of a Monte Carlo campaign (:func:`summarise_campaign`) and the
report's ``settings`` (:func:`run_settings`).
"""

import math

from tricycle_workbench.validation import metrics as M
from tricycle_workbench.validation.closed_loop import SimulationOptions, run_rng, simulate

__all__ = [
    "PEERS",
    "assemble",
    "format_table",
    "report_from_results",
    "run_settings",
    "single_runs",
    "summarise_campaign",
    "summarise_single",
]

PEERS = ("pure-pursuit", "stanley")
_ROWS = (
    ("max_lateral_error_after_transient_m", "max |ε| after transient", "mm", 1e3),
    ("rms_lateral_error_after_transient_m", "rms ε after transient", "mm", 1e3),
    ("max_wheel_orientation_error_after_transient_deg", "max |ξ_r| after transient", "deg", 1.0),
    ("max_lateral_error_m", "max |ε| over the whole run", "mm", 1e3),
    ("settling_distance_m", "settling distance (last exit from 2 % band)", "m", 1.0),
    ("transient_end_distance_m", "distance to the first 10 % crossing", "m", 1.0),
    ("final_lateral_error_m", "final |ε| (at the end)", "mm", 1e3),
    ("final_heading_error_deg", "final |ξ| (at the end)", "deg", 1.0),
    ("localizer_mean_abs_lateral_error_m", "localizer mean |e_lat|, every sample", "mm", 1e3),
    ("localizer_std_lateral_error_m", "localizer std |e_lat|, every sample", "mm", 1e3),
    ("localizer_max_lateral_error_m", "localizer max |e_lat|, every sample", "mm", 1e3),
    ("paper_localizer_mean_abs_lateral_error_m", "localizer mean |e_lat|, at marks", "mm", 1e3),
    ("paper_localizer_std_abs_lateral_error_m", "localizer std |e_lat|, at marks", "mm", 1e3),
    ("paper_localizer_max_abs_lateral_error_m", "localizer max |e_lat|, at marks", "mm", 1e3),
    ("time_at_steer_rate_limit_s", "time at steering-rate limit", "s", 1.0),
    ("time_at_steer_rate_limit_fraction", "  fraction of the run", "%", 1e2),
    ("time_at_steer_angle_limit_s", "time at steering-angle limit", "s", 1.0),
    ("time_at_steer_angle_limit_fraction", "  fraction of the run", "%", 1e2),
    ("peak_commanded_steer_rate_degps", "peak |γ̇| commanded", "deg/s", 1.0),
    ("peak_wheel_steer_rate_degps", "peak |γ̇| of the wheel", "deg/s", 1.0),
    ("peak_steer_angle_deg", "peak |γ|", "deg", 1.0),
    ("stable", "stable", "", None),
)
_COLUMN = {"law": "our law", "pure-pursuit": "pure pursuit", "stanley": "Stanley"}

_PAPER_NOTE = (
    "the paper's experiment (SPEC §8: simple law (20), 0.2 m/s, arc R 1.24 m + 3 m, 110 mm "
    "initial offset); the same numbers for every scenario, for side-by-side reading; its "
    "localizer figures are measured at tracer marks, so they face the paper_localizer_* ones"
)
_MARKS_NOTE = (
    "localizer |e_lat|: 'every sample' = every control sample; 'at marks' = one mark per mark\n"
    "period from each leg's start plus the ground truth's error (settings: ground_truth), as the\n"
    "paper measured it (its figures face these)"
)


def single_runs(spec, inputs):
    """One run per controller of ``spec`` (common random numbers), keeping the time series.

    Parameters
    ----------
    spec : tricycle_workbench.validation.campaign.CampaignSpec
        Scenario, controllers, seed and options.
    inputs : dict
        :func:`tricycle_workbench.validation.campaign.load_inputs` of ``spec``.

    Returns
    -------
    dict of str to tricycle_workbench.validation.closed_loop.ClosedLoopResult
        Keyed by controller kind (``"law"``, ``"pure-pursuit"``, ``"stanley"``).
    """
    out = {}
    for k in spec.controllers:
        out[k] = simulate(
            inputs["scenario"],
            inputs["robot"],
            inputs["gains"],
            k,
            n=1,
            rng=run_rng(spec.seed, 0),
            reflector_map=inputs["map"],
            errors=inputs["errors"],
            options=SimulationOptions(randomise=spec.randomise, pose_feedback=spec.pose_feedback),
        )
    return out


def summarise_single(results):
    """Per-controller ``(metrics, legs)`` of single runs.

    Parameters
    ----------
    results : dict of str to ClosedLoopResult
        One run each (:func:`single_runs`).

    Returns
    -------
    dict of str to (dict, dict)
        Run metrics and per-leg metrics of each controller.
    """
    out = {}
    for kind, res in results.items():
        run, legs = res.metrics()
        out[kind] = (run[0], {leg: v[0] for leg, v in legs.items()})
    return out


def summarise_campaign(result, kinds):
    """Per-controller ``(metrics, legs)`` distributions of a Monte Carlo campaign.

    Parameters
    ----------
    result : tricycle_workbench.validation.campaign.CampaignResult
        :func:`~tricycle_workbench.validation.campaign.run_campaign`'s result.
    kinds : sequence of str
        Controller kinds to summarise (``"law"`` and the peers).

    Returns
    -------
    dict of str to (dict, dict)
        :func:`~tricycle_workbench.validation.metrics.summarise_runs` of the run metrics and of
        each leg's metrics, per controller.
    """
    summary = {}
    for k in kinds:
        legs = {leg: M.summarise_runs(v) for leg, v in result.per_run_legs(k).items()}
        summary[k] = (M.summarise_runs(result.per_run_metrics(k)), legs)
    return summary


def _pole_text(p):
    if isinstance(p, dict):
        re, im = float(p.get("re", 0.0)), float(p.get("im", 0.0))
    else:
        c = complex(p)
        re, im = c.real, c.imag
    return f"{re:g}" if im == 0 else f"{re:g}{im:+g}j"


def run_settings(inputs, spec):
    """The ``settings`` of a report: what was simulated, in words and numbers.

    Parameters
    ----------
    inputs : dict
        :func:`tricycle_workbench.validation.campaign.load_inputs` of ``spec``.
    spec : tricycle_workbench.validation.campaign.CampaignSpec
        The campaign (or single run).

    Returns
    -------
    dict
        ``scenario_source``, ``errors``, ``pose_feedback``, ``wheelbase_m``,
        ``control_period_s``, ``ground_truth`` (the marks of the ``paper_localizer_*``
        figures), ``legs``, ``gains_<mode>`` for each gain table, ``initial``, and
        ``randomise`` when ``spec.runs > 1``.
    """
    sc = inputs["scenario"]
    robot = inputs["robot"]
    gt = inputs["errors"].ground_truth
    out = {
        "scenario_source": sc.source,
        "errors": inputs["errors"].name,
        "pose_feedback": spec.pose_feedback,
        "wheelbase_m": robot.wheelbase,
        "control_period_s": robot.control_period,
        "ground_truth": (
            f"a mark every {gt.mark_period:g} s, position sigma {1e3 * gt.position_sigma:g} mm"
        ),
        "legs": "; ".join(
            f"{leg.name}: {leg.mode}, guide {leg.guide_point}, "
            f"{'reverse' if leg.path.reverse else 'forward'}, "
            f"{min(leg.speed.v):g}-{max(leg.speed.v):g} m/s"
            for leg in sc.legs
        ),
    }
    for mode, table in inputs["gains"].items():
        poles = table.design.get("poles") if isinstance(table.design, dict) else None
        if isinstance(poles, list):
            txt = ", ".join(_pole_text(p) for p in poles)
        else:
            txt = str(table.design)
        out[f"gains_{mode}"] = (
            f"law {table.law} ({table.variant}), guide {table.guide_point}, "
            f"{table.pole_domain}-domain poles {txt} {table.design.get('unit', '')}".rstrip()
        )
    out["initial"] = (
        f"lateral {sc.initial.lateral_offset:g} m, heading "
        f"{math.degrees(sc.initial.heading_error):g} deg"
    )
    if spec.runs > 1:
        out["batch_size"] = spec.batch_size
        rs = sc.randomise
        out["randomise"] = (
            f"sigma lateral {rs.lateral_offset_sigma:g} m, heading "
            f"{math.degrees(rs.heading_error_sigma):g} deg, along {rs.along_sigma:g} m"
        )
    return out


def assemble(scenario, runs, seed, summary, settings=None, compare_paper=False):
    """The report dictionary from per-controller summaries (``"law"`` must be present).

    Parameters
    ----------
    scenario : str
        Scenario name.
    runs, seed : int
        Campaign size and seed.
    summary : dict of str to (dict, dict)
        Metrics and per-leg metrics of each controller (numbers for one run, distributions
        ``{"median", "p95", "max"}`` for several).
    settings : dict, optional
        Settings to report.
    compare_paper : bool
        Add the paper's figures (``paper``, ``paper_note``): the scenario compares with the
        paper (its ``compare_paper`` field).
    """
    peers = [k for k in summary if k != "law"]
    report = {"scenario": scenario, "runs": runs, "seed": seed}
    if settings is not None:
        report["settings"] = settings
    report["metrics"], report["legs"] = summary["law"]
    report["peers"] = {k: summary[k][0] for k in peers}
    report["peer_legs"] = {k: summary[k][1] for k in peers}
    if compare_paper:
        report["paper"] = {k: v for k, v in M.PAPER_FIGURES.items() if v is not None}
        report["paper_note"] = _PAPER_NOTE
    return report


def report_from_results(results, *, seed=0, settings=None):
    """The report of single runs (:func:`single_runs`), ready for :func:`format_table`."""
    scenario = next(iter(results.values())).scenario
    return assemble(
        scenario.name, 1, seed, summarise_single(results), settings, scenario.compare_paper
    )


def _cell(value, scale):
    if value is None:
        return "n/a"
    if isinstance(value, bool) or scale is None:
        return "yes" if value else "NO"
    if isinstance(value, dict):
        parts = [_cell(value.get(k), scale) for k in ("median", "p95", "max")]
        return " / ".join(parts)
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    return f"{value * scale:.2f}" if abs(value * scale) < 1000 else f"{value * scale:.3g}"


def _leg_line(m):
    """One leg's row of the text report (missing figures are left out)."""
    parts = [
        ("max |ε| after the transient", "max_lateral_error_after_transient_m", "mm", 1e3),
        ("max |ε| over the whole leg", "max_lateral_error_m", "mm", 1e3),
        ("settling distance (2 %)", "settling_distance_m", "m", 1.0),
        ("final |ε|", "final_lateral_error_m", "mm", 1e3),
        ("final |ξ|", "final_heading_error_deg", "deg", 1.0),
        ("at rate limit", "time_at_steer_rate_limit_s", "s", 1.0),
        ("at angle limit", "time_at_steer_angle_limit_s", "s", 1.0),
        ("peak |γ̇| cmd", "peak_commanded_steer_rate_degps", "deg/s", 1.0),
        ("peak |γ|", "peak_steer_angle_deg", "deg", 1.0),
    ]
    text = []
    for label, key, unit, scale in parts:
        if key in m:
            cell = _cell(m[key], scale)
            text.append(f"{label} {cell}" if cell == "n/a" else f"{label} {cell} {unit}")
    return ", ".join([*text, f"stable {_cell(m['stable'], None)}"])


def format_table(report):
    """The text table of a report (the dict printed by ``--format json``)."""
    cols = [("law", report["metrics"])]
    cols += [(k, v) for k, v in report.get("peers", {}).items()]
    paper = report.get("paper")
    headers = ["metric", "unit"] + [_COLUMN.get(k, k) for k, _ in cols]
    if paper:
        headers.append("paper (§8)")
    rows = []
    for key, label, unit, scale in _ROWS:
        row = [label, unit] + [_cell(m.get(key), scale) for _, m in cols]
        if paper:
            pv = paper.get(key)
            row.append("" if pv is None else ("yes" if pv is True else _cell(pv, scale)))
        rows.append(row)
    widths = [max(len(str(r[i])) for r in [headers, *rows]) for i in range(len(headers))]
    rows = [r for r, (key, *_) in zip(rows, _ROWS, strict=True) if any(key in m for _, m in cols)]
    lines = []
    title = f"scenario {report['scenario']}: {report['runs']} run(s), seed {report['seed']}"
    if report["runs"] > 1:
        title += "  (cells: median / p95 / max over runs)"
    lines.append(title)
    fmt = "  ".join(f"{{:<{w}}}" if i < 2 else f"{{:>{w}}}" for i, w in enumerate(widths))
    lines.append(fmt.format(*headers))
    lines.append("  ".join("-" * w for w in widths))
    for r in rows:
        lines.append(fmt.format(*r))
    lines.append("")
    lines.append(_MARKS_NOTE)
    for name, legs in [("our law", report.get("legs", {}))]:
        if len(legs) > 1:
            lines.append("")
            lines.append(f"per leg ({name}):")
            for leg, m in legs.items():
                lines.append(f"  {leg}: " + _leg_line(m))
    flags = []
    for kind, m in cols:
        for flag in ("failsafe_stop", "diverged", "timed_out"):
            v = m.get(flag)
            if v:
                flags.append(
                    f"{_COLUMN.get(kind, kind)}: {flag} ({v if v is not True else 1} run(s))"
                )
    if flags:
        lines.append("")
        lines.append("flags: " + "; ".join(flags))
    s = report.get("settings", {})
    if s:
        lines.append("")
        lines.append(
            "settings: " + ", ".join(f"{k} {v}" for k, v in s.items() if not isinstance(v, dict))
        )
    if report.get("figures"):
        lines.append("")
        lines.append("figures written:")
        lines.extend(f"  {f}" for f in report["figures"])
    return "\n".join(lines)
