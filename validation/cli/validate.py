"""``tricycle validate``: closed-loop validation of gain tables (SPEC §8, §10).

Runs a scenario (embedded name or ``tricycle-scenario/1`` file) with our law and the peers on
the same plant, localizer and paths, prints the metrics (text table or the ``--format json``
contract of issue 6), writes the figures and the per-run time series
(:mod:`tricycle_workbench.validation.timeseries`, the first ``--timeseries-runs`` runs) into
``--out`` and exits 1 when a run of our law is
unstable (diverged, stopped by the fail-safe, timed out, or never settled), 0 otherwise, 2 on
bad input. With ``--runs N > 1`` it runs a Monte Carlo campaign
(:mod:`tricycle_workbench.validation.campaign`) and reports median / 95th percentile / maximum
of every metric. The report is assembled by :mod:`tricycle_workbench.validation.report`.

JSON contract (one object on stdout)::

    {"scenario": NAME, "runs": N, "seed": S, "settings": {...},
     "metrics": {<metric>: number | {"median", "p95", "max"}, ..., "stable": bool},
     "legs": {LEG: {<metric>: ...}},
     "peers": {"pure-pursuit": {<metric>: ...}, "stanley": {...}},
     "peer_legs": {"pure-pursuit": {LEG: {...}}, ...},
     "paper": {<metric>: number (the paper's experimental figure, SPEC §8)} (only when the
               scenario compares with the paper, its compare_paper field),
     "figures": [PNG files written],
     "timeseries": {"folder", "runs", "files", "bytes"} (only with --out), "exit_code": 0 | 1,
     "sil": {...} (only with --law-c: the C files per mode, the modes left to Python, the
             largest trajectory / heading / steering / metric difference to the Python law)}

The simulation, the campaign, matplotlib and the report are imported inside the handler so that
``tricycle --help`` stays fast.
"""

import sys
from dataclasses import replace

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import atomic_write_text, check_output, dumps_json
from tricycle_workbench.validation.cli._options import add_seed

__all__ = ["register"]


def register(subparsers):
    """Add the ``validate`` sub-command to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``tricycle`` parser's sub-commands.

    Returns
    -------
    argparse.ArgumentParser
        The ``validate`` parser.
    """
    p = subparsers.add_parser(
        "validate",
        help="closed-loop validation of gain tables on named scenarios (localizer in the loop)",
        description=(
            "Simulate a scenario in closed loop (plant, laser goniometer, dynamic localizer, "
            "odometry, actuator limits) with our guidance law and the peers (pure pursuit, "
            "Stanley), print the metrics next to the paper's figures and write the figures. "
            "Exit 1 when a run of our law is unstable."
        ),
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
    p.add_argument(
        "--robot",
        default=None,
        help="robot file (default: the scenario's robot field, else the embedded robot)",
    )
    p.add_argument("--map", default=None, help="reflector map file (default: the scenario's)")
    p.add_argument(
        "--errors", default=None, help="error model: default|paper|none|FILE (default: scenario's)"
    )
    p.add_argument("--runs", type=int, default=1, help="number of runs (>1: Monte Carlo)")
    add_seed(p, "random seed")
    p.add_argument(
        "--batch-size",
        type=int,
        default=None,
        help="runs simulated together (vectorised; part of the random stream) (default: the "
        "fastest for --runs, --workers and the controllers, recorded in campaign.json and "
        "reused by --resume; pass it to reproduce a campaign with other --workers)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: the CPUs this process may use)",
    )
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
    p.add_argument(
        "--law-c",
        action="append",
        default=None,
        metavar="FILE.c",
        help="software in the loop: compile this exported law (`tricycle export -o FILE.c`) "
        "with the system cc and run it in place of the Python law for its table's mode (once "
        "per mode; other modes run the Python law); prints the largest difference to the "
        "Python law's run",
    )
    p.add_argument("--no-figures", action="store_true", help="do not write figures")
    p.add_argument(
        "--timeseries-runs",
        type=int,
        default=_TIMESERIES_RUNS,
        metavar="K",
        help="with --out: write the time series (CSV, one file per run and controller, "
        f"DIR/timeseries/<controller>/run_<i>.csv) of the first K runs; 0 = none "
        f"(default: {_TIMESERIES_RUNS})",
    )
    p.add_argument("--format", choices=("text", "json"), default="text", help="output format")
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress on stderr (a bar on a terminal, a line every 10 s in a log)",
    )
    p.set_defaults(func=_handler)
    return p


def _parse_peers(text, known):
    """``--peers``: a comma-separated subset of ``known``, or ``none`` (or empty) for none."""
    if text in ("none", ""):
        return ()
    out = tuple(p.strip() for p in text.split(",") if p.strip())
    for p in out:
        if p not in known:
            raise input_error(
                "--peers", None, p, f"a comma-separated subset of {', '.join(known)} or 'none'"
            )
    return out


#: Default ``--timeseries-runs``: a few runs to look at, not a campaign's worth of CSV.
_TIMESERIES_RUNS = 10
#: Default batch size with ``--scheduler`` (a cluster of unknown size).
_SCHEDULER_BATCH = 100
#: Upper bounds of the counts (memory and time: a batch is simulated as one array, a run
#: takes about a second; 10**9 runs would never end).
_MAX = {"--runs": 100_000, "--workers": 256, "--batch-size": 10_000, "--budget-runs": 1000,
        "--timeseries-runs": 100_000}  # fmt: skip


def _at_least_one(option, value):
    hi = _MAX.get(option)
    if value < 1 or (hi is not None and value > hi):
        expected = "an integer >= 1" if hi is None else f"an integer in [1, {hi}]"
        raise input_error(option, None, value, expected)


def _write_timeseries(spec, inputs, single, out_dir, k):
    """Time series of the first ``k`` runs of each controller into ``out_dir``.

    A single run's come from its simulation; a campaign's were written by the batches that
    simulated them (:func:`~tricycle_workbench.validation.campaign.run_campaign`); a batch
    whose files are missing (a resumed campaign, a cluster run) is simulated again with the
    campaign's random stream: the same runs.
    """
    from tricycle_workbench.validation.campaign import run_batch
    from tricycle_workbench.validation.timeseries import run_file, write_timeseries

    files = []
    if single is not None:
        for res in single.values():
            files += write_timeseries(res, out_dir)
    else:
        for b, runs in spec.batches():
            if runs[0] >= k:
                break
            for kind in spec.controllers:
                paths = [run_file(out_dir, kind, i) for i in runs if i < k]
                if not all(p.exists() for p in paths):  # the batch again, the same stream
                    run_batch(spec, kind, b, runs, inputs, timeseries=(out_dir, k))
                files += paths
    return {
        "folder": f"{out_dir}/timeseries",
        "runs": min(k, spec.runs),
        "files": len(files),
        "bytes": sum(f.stat().st_size for f in files),
    }


def _handler(args):
    if args.list:
        from tricycle_workbench.validation.scenarios import list_scenarios

        for name, desc in list_scenarios():
            print(f"{name:18s} {desc}")
        return 0
    _at_least_one("--runs", args.runs)
    if args.workers is not None:
        _at_least_one("--workers", args.workers)
    if args.batch_size is not None:
        _at_least_one("--batch-size", args.batch_size)
    _at_least_one("--budget-runs", args.budget_runs)
    if args.timeseries_runs != 0:
        _at_least_one("--timeseries-runs", args.timeseries_runs)
    if args.resume and args.out is None:
        raise input_error("--resume", None, True, "an --out folder holding the campaign")
    if args.out is not None:
        check_output(args.out, "--out", folder=True)
    from tricycle_workbench.validation import campaign
    from tricycle_workbench.validation import report as R

    workers = args.workers or min(campaign.default_workers(), _MAX["--workers"])
    peers = _parse_peers(args.peers, R.PEERS)
    kinds = ("law", *peers)
    spec = campaign.CampaignSpec(
        scenario=args.scenario,
        controllers=kinds,
        runs=args.runs,
        seed=args.seed,
        batch_size=min(args.batch_size or 1, args.runs),
        robot=args.robot,
        map=args.map,
        gains_cruise=args.gains_cruise,
        gains_manoeuvre=args.gains_manoeuvre,
        errors=args.errors,
        randomise=args.runs > 1,
        pose_feedback=args.pose_feedback,
    )
    inputs = campaign.load_inputs(spec)
    if args.batch_size is None:
        size = campaign.recorded_batch_size(args.out) if args.resume else None
        if size is None and args.scheduler is not None:
            size = _SCHEDULER_BATCH  # the cluster's size is not known here
        elif size is None:
            steps = campaign.run_steps(inputs)
            size = campaign.default_batch_size(args.runs, workers, len(kinds), steps)
            size = min(size, _MAX["--batch-size"])
        spec = replace(spec, batch_size=min(size, args.runs))
    single = wall_time = sil_report = None
    if args.law_c:
        from tricycle_workbench.validation.sil import run_sil

        if args.runs != 1 or args.scheduler is not None or args.resume:
            raise input_error("--law-c", None, args.law_c, "a single run (--runs 1, no --resume)")
        single, sil_report = run_sil(spec, inputs, args.law_c)
        summary = R.summarise_single(single)
    elif args.runs == 1 and args.scheduler is None and not args.resume:
        campaign.tune_controllers(spec, inputs, workers)  # the peers' fits side by side
        single = campaign.single_runs(spec, inputs, workers)
        summary = R.summarise_single(single)
    else:
        res = campaign.run_campaign(
            spec,
            args.out,
            workers=workers,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=not args.no_progress,
            timeseries_runs=args.timeseries_runs if args.out is not None else 0,
        )
        summary = R.summarise_campaign(res, kinds)
        wall_time = round(res.wall_time, 3)
    report = R.assemble(
        inputs["scenario"].name,
        args.runs,
        args.seed,
        summary,
        settings=R.run_settings(inputs, spec),
        compare_paper=inputs["scenario"].compare_paper,
    )
    if wall_time is not None:
        report["wall_time_s"] = wall_time
    if sil_report is not None:
        report["sil"] = sil_report
    if args.out is not None and args.timeseries_runs > 0:
        report["timeseries"] = _write_timeseries(
            spec, inputs, single, args.out, args.timeseries_runs
        )
    figures = []
    if args.out is not None and not args.no_figures:
        from tricycle_workbench.validation.plots import write_figures

        if single is None:
            nominal = campaign.CampaignSpec(**{**spec.__dict__, "runs": 1, "randomise": False})
            single = campaign.single_runs(nominal, inputs, workers)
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
            progress=not args.no_progress,
        )
    code = 0 if report["metrics"]["stable"] else 1
    report["exit_code"] = code
    if args.out is not None:
        atomic_write_text(f"{args.out}/report.json", dumps_json(report))
    if args.format == "json":
        sys.stdout.write(dumps_json(report))
    else:
        print(R.format_table(report))
        if sil_report is not None:
            from tricycle_workbench.validation.sil import format_sil

            print()
            print(format_sil(sil_report))
        if "budget" in report:
            from tricycle_workbench.validation.budget import format_budget

            print()
            print(format_budget(report["budget"]))
        if code:
            print("\nUNSTABLE: at least one run of our law did not converge (exit 1)")
    return code
