"""``tricycle check``: gate gain tables on stability margins (SPEC §4.4, §10).

Parses the options, merges them over the ``[tool.tricycle.check]`` thresholds with
:func:`~tricycle_workbench.design.thresholds.configured_thresholds` (the merge that
``check_table(config=...)`` uses too), runs
:func:`~tricycle_workbench.design.check.check_file` on each table and prints each report;
``--junit-xml`` also writes the JUnit XML of all of them (its path is checked before any work).
The exit code is 0 when every table passes, 1 when one fails; bad input raises and the main
maps it to 2. The pre-commit hook ``tricycle-check`` (``.pre-commit-hooks.yaml``) runs this
command on the staged gain tables.
"""

import sys
from dataclasses import fields

from tricycle_workbench.core.errors import TricycleInputError, input_error
from tricycle_workbench.core.fileio import atomic_write_text, dumps_json
from tricycle_workbench.design.thresholds import Thresholds, configured_thresholds
from tricycle_workbench.validation.cli._options import require_writable_file, writable_output

__all__ = ["register"]

_DEFAULTS = Thresholds()


def register(subparsers):
    """Add the ``check`` sub-command to ``subparsers``."""
    d = _DEFAULTS
    p = subparsers.add_parser(
        "check",
        help="gate gain tables on stability margins (exit 0 pass, 1 fail, 2 bad input)",
        description=(
            "Check tricycle-gains/1 tables on every criterion of SPEC §4.4: Routh–Hurwitz "
            "and damping/decay per entry and at every speed of the schedule envelope (exact "
            "Routh boundaries, worst point otherwise), the fixed gains' stable speed interval, "
            "wheelbase mismatch, the ZOH-sampled loop, and loop margins (gain-reduction, "
            "phase, crossover, whole-loop and pose-only delay margins), with the robot's "
            "steering-servo lag in the loop. Thresholds come from the options, else from "
            "[tool.tricycle.check] of the nearest pyproject.toml in the current folder or above "
            "(or --config FILE), else the defaults."
        ),
        epilog="Exit codes: 0 every check of every table passed, 1 a check failed, 2 "
        "unreadable or malformed input, or a table wheelbase that differs from the robot's.",
    )
    p.add_argument(
        "gains",
        metavar="GAINS.json",
        nargs="+",
        help="gain tables (tricycle-gains/1), each checked and reported in turn",
    )
    p.add_argument(
        "--robot",
        metavar="F",
        help="robot file (tricycle-robot/1): servo lag, control period and wheelbase "
        "(default: the embedded default robot's lag 0.05 s and period 0.02 s with the "
        "table's wheelbase)",
    )
    p.add_argument(
        "--min-damping",
        type=float,
        metavar="Z",
        help=f"minimum damping ratio of every closed-loop pole (default: {d.min_damping:g})",
    )
    p.add_argument(
        "--min-decay",
        type=float,
        metavar="RATE",
        help="minimum decay rate min(−Re s), 1/s or 1/m following the table's pole_domain "
        f"(default: {d.min_decay:g}, i.e. asymptotically stable)",
    )
    p.add_argument(
        "--speed-tolerance",
        type=float,
        metavar="F",
        help="relative speed tolerance: fixed gains stable on v(1±F), schedule envelope "
        f"widened by F (default: {d.speed_tolerance:g})",
    )
    p.add_argument(
        "--wheelbase-tolerance",
        type=float,
        metavar="F",
        help=f"plant wheelbase mismatch L′ in L(1±F) (default: {d.wheelbase_tolerance:g})",
    )
    p.add_argument(
        "--delay",
        type=float,
        metavar="S",
        help="latency of the pose-derived terms the loop must tolerate, seconds (default: "
        f"{d.delay:g} = one control period plus localizer processing; 0.125 = one head "
        "revolution without odometric propagation)",
    )
    p.add_argument(
        "--config",
        metavar="FILE",
        help="TOML file with the thresholds in [tool.tricycle.check] (default: the nearest "
        "pyproject.toml in the current folder or above, when there is one)",
    )
    p.add_argument(
        "--allow-wheelbase-mismatch",
        action="store_true",
        help="accept a robot whose wheelbase differs from the table's (default: refuse, exit 2)",
    )
    p.add_argument(
        "--margins",
        choices=("closed-form", "python-control"),
        default="closed-form",
        help="engine of the per-entry loop margins: vectorised closed forms, or python-control "
        "stability_margins entry by entry (default: closed-form)",
    )
    p.add_argument(
        "--format",
        choices=("text", "json"),
        default="text",
        help="output format; json takes one table (default: text)",
    )
    p.add_argument(
        "--junit-xml",
        metavar="FILE",
        help="also write a JUnit XML report to FILE: one test case per criterion and entry "
        "or schedule direction, failures with their reason, for CI dashboards (default: none)",
    )
    p.add_argument(
        "--failures-only",
        action="store_true",
        help="text output: print only the summary and the failures (default: every criterion)",
    )
    r = p.add_argument_group(
        "opt-in criteria on the predicted response",
        "Evaluated only when given (the response_* criteria of docs/check-criteria.md): the "
        "linear loop with the servo lag from (eps_G, xi, gamma) = (E0, XI0, 0), per entry and at "
        "the scheduled gains between entries.",
    )
    r.add_argument(
        "--initial-offset",
        type=float,
        metavar="E0",
        help="design initial offset [m]; switches on response_steer (peak |gamma| <= "
        "steer_max) (default: 0.2 when another option of this group is given, else off)",
    )
    r.add_argument(
        "--initial-heading", type=float, metavar="XI0", help="design xi(0) [rad] (default: 0)"
    )
    r.add_argument(
        "--max-overshoot",
        type=float,
        metavar="F",
        help="overshoot of eps as a fraction of |E0| (default: off)",
    )
    r.add_argument(
        "--rate-headroom",
        type=float,
        metavar="H",
        help="peak commanded |gamma_dot| <= H x the robot's steer_rate_max (default: off)",
    )
    r.add_argument(
        "--max-settling-distance",
        type=float,
        metavar="D",
        help="2%% settling distance [m] (default: off)",
    )
    r.add_argument(
        "--max-noise-std",
        type=float,
        metavar="S",
        help="std of eps [m] under --pose-noise (default: off)",
    )
    r.add_argument(
        "--pose-noise",
        metavar="SIG_EPS,SIG_XI",
        help="std of the localizer's lateral [m] and heading [rad] errors (default: none)",
    )
    r.add_argument(
        "--noise-correlation",
        type=float,
        default=0.0,
        metavar="S",
        help="correlation time of Gauss-Markov pose noise [s] (default: 0 = white)",
    )
    p.set_defaults(func=_handler)


_RESPONSE_OPTIONS = (
    "initial_offset",
    "initial_heading",
    "max_overshoot",
    "rate_headroom",
    "max_settling_distance",
    "max_noise_std",
    "pose_noise",
)


def _response(args):
    """The ResponseThresholds of the opt-in options, or None when none is given."""
    if all(getattr(args, n) is None for n in _RESPONSE_OPTIONS):
        if args.noise_correlation:
            raise TricycleInputError("--noise-correlation: needs --pose-noise")
        return None
    from tricycle_workbench.design.response import PoseNoise, ResponseThresholds

    noise = None
    if args.pose_noise is not None:
        parts = str(args.pose_noise).split(",")
        try:
            se, sx = (float(x) for x in parts)
        except ValueError:
            raise TricycleInputError(
                f"--pose-noise: {args.pose_noise!r}: expected SIG_EPS,SIG_XI (two numbers)"
            ) from None
        try:
            noise = PoseNoise(se, sx, args.noise_correlation)
        except TricycleInputError as exc:
            raise TricycleInputError(f"--pose-noise: {exc}") from None
    try:
        return ResponseThresholds(
            initial_offset=0.2 if args.initial_offset is None else args.initial_offset,
            initial_heading=args.initial_heading or 0.0,
            max_overshoot=args.max_overshoot,
            rate_headroom=args.rate_headroom,
            max_settling_distance=args.max_settling_distance,
            max_noise_std=args.max_noise_std,
            noise=noise,
        )
    except TricycleInputError as exc:
        raise TricycleInputError(str(exc).replace("response thresholds", "options", 1)) from None


def _handler(args):
    if args.format == "json" and len(args.gains) > 1:
        raise input_error("--format", None, "json", "one GAINS.json (or --format text)")
    if args.junit_xml is not None:
        require_writable_file("--junit-xml", args.junit_xml)
    options = {f.name: getattr(args, f.name, None) for f in fields(Thresholds)}
    try:
        th = configured_thresholds(True if args.config is None else args.config, options)
    except TricycleInputError as exc:
        raise TricycleInputError(str(exc).replace("thresholds", "options", 1)) from None
    response = _response(args)
    from tricycle_workbench.design.check import check_file  # numpy, sympy: not for --help
    from tricycle_workbench.design.check_report import junit_xml

    reports = []
    for gains in args.gains:
        report = check_file(
            gains,
            args.robot,
            th,
            allow_wheelbase_mismatch=args.allow_wheelbase_mismatch,
            margins=args.margins,
            response=response,
        )
        if args.format == "json":
            sys.stdout.write(dumps_json(report.to_dict()))
        else:
            sys.stdout.write(report.to_text(verbose=not args.failures_only))
        reports.append(report)
    if args.junit_xml is not None:
        with writable_output("--junit-xml", args.junit_xml):
            atomic_write_text(args.junit_xml, junit_xml(reports))
    return max(report.exit_code for report in reports)
