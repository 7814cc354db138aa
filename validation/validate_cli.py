"""Command line of ``tricycle validate``: closed-loop validation of gain tables (SPEC §10).

Runs a scenario (embedded name or ``tricycle-scenario/1`` file) with our law and the peers on
the same plant, localizer and paths, prints the metrics (text table or the ``--format json``
contract of issue 6), writes the figures into ``--out`` and exits 1 when a run of our law is
unstable (diverged, stopped by the fail-safe, timed out, or never settled), 0 otherwise, 2 on
bad input. With ``--runs N > 1`` it runs a Monte Carlo campaign (:mod:`validation.campaign`)
and reports median / 95th percentile / maximum of every metric.

JSON contract (one object on stdout)::

    {"scenario": NAME, "runs": N, "seed": S, "settings": {...},
     "metrics": {<metric>: number | {"median", "p95", "max"}, ..., "stable": bool},
     "legs": {LEG: {<metric>: ...}},
     "peers": {"pure-pursuit": {<metric>: ...}, "stanley": {...}},
     "peer_legs": {"pure-pursuit": {LEG: {...}}, ...},
     "paper": {<metric>: number (the paper's experimental figure, SPEC §8)},
     "figures": [PNG files written], "exit_code": 0 | 1}

Heavy modules are imported inside the handler so that ``tricycle --help`` stays fast.
"""

import argparse
import math
import sys

__all__ = ["register"]


def register(subparsers):
    """Add the ``validate`` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        "validate",
        help="closed-loop validation of gain tables on named scenarios (localizer in the loop)",
        description=(
            "Simulate a scenario in closed loop (plant, laser goniometer, dynamic localizer, "
            "odometry, actuator limits) with our guidance law and the peers (pure pursuit, "
            "Stanley), print the metrics next to the paper's figures and write the figures. "
            "Exit 1 when a run of our law is unstable."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--list", action="store_true", help="list the embedded scenarios and exit")
    p.add_argument(
        "--scenario", default="paper-track", help="embedded scenario name or scenario file"
    )
    p.add_argument(
        "--gains-cruise", default=None, help="cruise gain table (default: the scenario's)"
    )
    p.add_argument(
        "--gains-manoeuvre", default=None, help="manoeuvre gain table (default: the scenario's)"
    )
    p.add_argument("--robot", default=None, help="robot file (default: the embedded robot)")
    p.add_argument("--map", default=None, help="reflector map file (default: the scenario's)")
    p.add_argument(
        "--errors", default=None, help="error model: default | none | FILE (default: scenario's)"
    )
    p.add_argument("--runs", type=int, default=1, help="number of runs (>1: Monte Carlo)")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument(
        "--batch-size", type=int, default=100, help="runs simulated together (vectorised)"
    )
    p.add_argument("--workers", type=int, default=1, help="local worker processes")
    p.add_argument(
        "--scheduler", default=None, help="Dask scheduler address (optional extra 'cluster')"
    )
    p.add_argument(
        "--resume", action="store_true", help="resume the campaign in --out (no run lost)"
    )
    p.add_argument("--out", default=None, help="output folder (figures, per-run results)")
    p.add_argument(
        "--peers",
        default="pure-pursuit,stanley",
        help="comma-separated peers to compare with, or 'none'",
    )
    p.add_argument(
        "--pose-feedback",
        choices=("localizer", "exact"),
        default="localizer",
        help="pose fed to the controllers: the dynamic localizer's estimate, or the exact "
        "pose (ideal localization, to separate guidance from localization errors)",
    )
    p.add_argument(
        "--budget",
        action="store_true",
        help="also run the error budget (sources switched on one at a time)",
    )
    p.add_argument("--budget-runs", type=int, default=4, help="runs per error-budget configuration")
    p.add_argument("--no-figures", action="store_true", help="do not write figures")
    p.add_argument("--format", choices=("text", "json"), default="text", help="output format")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=handler)
    return p


def _peers(arg):
    from tricycle_workbench.validation.report import PEERS

    from tricycle_workbench.core.errors import input_error

    if arg in ("none", ""):
        return ()
    out = tuple(p.strip() for p in arg.split(",") if p.strip())
    for p in out:
        if p not in PEERS:
            raise input_error(
                "--peers", None, p, f"a comma-separated subset of {', '.join(PEERS)} or 'none'"
            )
    return out


def _pole_text(p):
    if isinstance(p, dict):
        re, im = float(p.get("re", 0.0)), float(p.get("im", 0.0))
    else:
        c = complex(p)
        re, im = c.real, c.imag
    return f"{re:g}" if im == 0 else f"{re:g}{im:+g}j"


def _settings(inputs, spec):
    sc = inputs["scenario"]
    robot = inputs["robot"]
    out = {
        "scenario_source": sc.source,
        "errors": inputs["errors"].name,
        "pose_feedback": spec.pose_feedback,
        "wheelbase_m": robot.wheelbase,
        "control_period_s": robot.control_period,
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
        rs = sc.randomise
        out["randomise"] = (
            f"sigma lateral {rs.lateral_offset_sigma:g} m, heading "
            f"{math.degrees(rs.heading_error_sigma):g} deg, along {rs.along_sigma:g} m"
        )
    return out


def handler(args):
    """Run ``tricycle validate``; returns the exit code."""
    from tricycle_workbench.core.errors import input_error
    from tricycle_workbench.core.fileio import atomic_write_text, dumps_json

    if args.list:
        from tricycle_workbench.validation.scenarios import list_scenarios

        for name, desc in list_scenarios():
            print(f"{name:18s} {desc}")
        return 0
    if args.runs < 1:
        raise input_error("--runs", None, args.runs, "an integer >= 1")
    if args.workers < 1:
        raise input_error("--workers", None, args.workers, "an integer >= 1")
    if args.batch_size < 1:
        raise input_error("--batch-size", None, args.batch_size, "an integer >= 1")
    if args.resume and args.out is None:
        raise input_error("--resume", None, True, "an --out folder holding the campaign")
    from tricycle_workbench.validation import campaign
    from tricycle_workbench.validation import metrics as M
    from tricycle_workbench.validation import report as R

    peers = _peers(args.peers)
    kinds = ("law", *peers)
    spec = campaign.CampaignSpec(
        scenario=args.scenario,
        controllers=kinds,
        runs=args.runs,
        seed=args.seed,
        batch_size=min(args.batch_size, args.runs),
        robot=args.robot,
        map=args.map,
        gains_cruise=args.gains_cruise,
        gains_manoeuvre=args.gains_manoeuvre,
        errors=args.errors,
        randomise=args.runs > 1,
        pose_feedback=args.pose_feedback,
    )
    inputs = campaign.load_inputs(spec)
    single = wall_time = None
    if args.runs == 1 and args.scheduler is None and not args.resume:
        single = R.single_runs(spec, inputs)
        summary = R.summarise_single(single)
    else:
        res = campaign.run_campaign(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=not args.no_progress,
        )
        summary = {}
        for k in kinds:
            legs = {leg: M.summarise_runs(v) for leg, v in res.per_run_legs(k).items()}
            summary[k] = (M.summarise_runs(res.per_run_metrics(k)), legs)
        wall_time = round(res.wall_time, 3)
    report = R.assemble(
        inputs["scenario"].name, args.runs, args.seed, summary, settings=_settings(inputs, spec)
    )
    if wall_time is not None:
        report["wall_time_s"] = wall_time
    figures = []
    if args.out is not None and not args.no_figures:
        from tricycle_workbench.validation.plots import write_figures

        if single is None:
            nominal = campaign.CampaignSpec(**{**spec.__dict__, "runs": 1, "randomise": False})
            single = R.single_runs(nominal, inputs)
        figures = write_figures(single, args.out)
    report["figures"] = figures
    if args.budget:
        from tricycle_workbench.validation.budget import budget

        report["budget"] = budget(
            inputs["scenario"],
            inputs["robot"],
            inputs["gains"],
            inputs["errors"],
            runs=args.budget_runs,
            seed=args.seed,
            reflector_map=inputs["map"],
        )
    code = 0 if report["metrics"]["stable"] else 1
    report["exit_code"] = code
    if args.out is not None:
        atomic_write_text(f"{args.out}/report.json", dumps_json(report))
    if args.format == "json":
        sys.stdout.write(dumps_json(report))
    else:
        print(R.format_table(report))
        if "budget" in report:
            from tricycle_workbench.validation.budget import format_budget

            print()
            print(format_budget(report["budget"]))
        if code:
            print("\nUNSTABLE: at least one run of our law did not converge (exit 1)")
    return code
