"""``tricycle tune``: a gain table over speed by pole placement (SPEC §4, §10).

Places the poles at every speed of a list or range (:func:`parse_speeds`; poles given as
complex literals, :func:`parse_poles`, or by damping and natural frequency) and writes a gain
table (``.json``/``.csv``/``.h`` by the suffix of ``-o``; without ``-o`` the table is printed,
:func:`~tricycle_workbench.design.export.table_text`). Bad input raises
:class:`~tricycle_workbench.core.errors.TricycleInputError` before anything is written; the
``tricycle`` main maps it to exit code 2 with a one-line message. The design core (sympy) is
imported inside the handler.
"""

import math
import sys

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import check_output
from tricycle_workbench.design.export import FORMATS, table_text, write_gain_table
from tricycle_workbench.validation.cli._options import VARIANTS, HelpFormatter, require_suffix

__all__ = ["parse_poles", "parse_speeds", "register"]

_MAX_SPEEDS = 1_000_000
_DESCRIPTIVE = ("zeta", "wn", "settling", "real_ratio")


def register(subparsers):
    """Add the ``tune`` sub-command to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``tricycle`` parser's sub-commands.
    """
    t = subparsers.add_parser(
        "tune",
        formatter_class=HelpFormatter,
        help="tune a gain table over speed by pole placement",
        description=(
            "Place the closed-loop poles at every speed and write a tricycle-gains/1 table "
            "(.json), a CSV (.csv) or a C header (.h). Poles are Python complex literals; a "
            "value starting with '-' needs the '=' form, e.g. --poles=-1,-0.8+0.6j,-0.8-0.6j "
            "or --speeds=-0.5:0.5:0.1. Cruise mode: guide C, v > 0, general law (default "
            "variant 12) or simple law (default 20). Manoeuvre mode: guide O, general law "
            "(11), forward and reverse."
        ),
        epilog="Exit codes: 0 table written or printed, 2 bad input (nothing written).",
    )
    t.add_argument("--mode", choices=("cruise", "manoeuvre"), required=True, help="mode")
    t.add_argument("--law", choices=("general", "simple"), default="general", help="law")
    t.add_argument(
        "--variant",
        choices=VARIANTS,
        default=None,
        help="law variant (default: 12 cruise/general, 20 cruise/simple, 11 manoeuvre)",
    )
    t.add_argument(
        "--poles",
        default=None,
        metavar="P1,P2[,P3]",
        help="poles: general law a real pole and a complex pair, simple law a pair "
        "or two reals (1/s in the time domain, 1/m in the distance domain; "
        "default: none, give --poles or --zeta)",
    )
    t.add_argument("--zeta", type=float, default=None, help="damping ratio of the pair")
    t.add_argument(
        "--wn",
        type=float,
        default=None,
        help="natural frequency of the pair [1/s or 1/m] (default: none)",
    )
    t.add_argument(
        "--settling",
        type=float,
        default=None,
        metavar="T",
        help="instead of --wn: 2%% settling time [s] (distance [m] in the distance "
        "domain) of the pair, wn = 4 / (zeta T) (default: none)",
    )
    t.add_argument(
        "--real-ratio",
        type=float,
        default=None,
        metavar="K",
        help="general law: real pole at -K wn (default when --zeta is given: 1)",
    )
    t.add_argument(
        "--speeds",
        required=True,
        metavar="LIST|START:STOP:STEP",
        help="speeds [m/s]: a comma list or an inclusive range",
    )
    t.add_argument(
        "--domain",
        choices=("time", "distance"),
        default="time",
        help="pole domain: time (1/s) or distance (1/m, s = |v| mu)",
    )
    t.add_argument(
        "--robot",
        default=None,
        metavar="FILE",
        help="tricycle-robot/1 file (default: the embedded default robot)",
    )
    t.add_argument(
        "-o",
        "--out",
        default=None,
        metavar="OUT.(json|csv|h)",
        help="output file (default: print the table to stdout)",
    )
    t.add_argument(
        "--prefix",
        default=None,
        help="C identifier prefix of a .h output (default: tricycle_<mode>)",
    )
    r = t.add_argument_group(
        "predicted response (linear loop with the servo lag, straight path)",
        "With --initial-offset the predicted response of every entry from (eps_G, xi, gamma) = "
        "(E0, XI0, 0) is printed and stored in a .json table under 'predicted': peak "
        "commanded and wheel steering rates, peak steering angle, overshoot of eps, error "
        "distance J = (1/|E0|) int |eps| |v| dt, 2%% settling distance, and the std of eps and "
        "xi_r under pose noise.",
    )
    r.add_argument(
        "--initial-offset",
        type=float,
        default=None,
        metavar="E0",
        help="design initial lateral offset eps_G(0) [m] (default: none, no prediction; "
        "0.2 is typical)",
    )
    r.add_argument(
        "--initial-heading",
        type=float,
        default=0.0,
        metavar="XI0",
        help="design initial heading error xi(0) [rad] (default: 0)",
    )
    r.add_argument(
        "--pose-noise",
        default=None,
        metavar="SIG_EPS,SIG_XI",
        help="std of the localizer's lateral [m] and heading [rad] errors, white at the "
        "control period (default: none, std 0)",
    )
    r.add_argument(
        "--noise-correlation",
        type=float,
        default=0.0,
        metavar="S",
        help="correlation time of first-order Gauss-Markov pose noise [s] (default: 0 = white)",
    )
    o = t.add_argument_group(
        "optimised poles (--optimize)",
        "Per speed, the poles (general law: a real pole and a complex pair, or three reals; "
        "simple law, cruise forward: a pair or two reals, with the -v/L pole) "
        "minimising the error distance J from --initial-offset (default 0.2 m) by an NLP in "
        "CasADi + Ipopt, under the robot's steering limits, overshoot, settling, damping and "
        "delay constraints, each as 'tricycle check' evaluates it; the table then passes "
        "'tricycle check' with the same thresholds (entries are added where the schedule "
        "fails). Exit 1 when the specification is infeasible.",
    )
    o.add_argument("--optimize", action="store_true", help="optimise the poles (no --poles/--zeta)")
    o.add_argument(
        "--rate-headroom",
        type=float,
        default=None,
        metavar="H",
        help="peak commanded steering rate <= H x steer_rate_max (default with --optimize: 0.8)",
    )
    o.add_argument(
        "--max-overshoot",
        type=float,
        default=None,
        metavar="F",
        help="overshoot of eps as a fraction of the offset (default: no bound)",
    )
    o.add_argument(
        "--max-settling-distance",
        type=float,
        default=None,
        metavar="D",
        help="2%% settling distance [m] (default: no bound)",
    )
    o.add_argument(
        "--min-damping",
        type=float,
        default=None,
        metavar="Z",
        help="damping of every closed-loop pole, as check evaluates it (default: 0.4)",
    )
    o.add_argument(
        "--delay",
        type=float,
        default=None,
        metavar="S",
        help="pose-only delay margin [s] (default: 0.02)",
    )
    o.add_argument(
        "--noise-weight",
        type=float,
        default=None,
        metavar="W",
        help="cost J + W x std(eps) / |E0| under --pose-noise (and --noise-correlation) [m] "
        "(default: 0, J alone)",
    )
    t.set_defaults(func=_handler)


# ---------------------------------------------------------------------------------------------
# argument parsing
# ---------------------------------------------------------------------------------------------
def parse_poles(text, source="--poles"):
    """Parse ``"P1,P2,P3"`` with :func:`complex` (never eval/sympify).

    Parameters
    ----------
    text : str
        Comma-separated Python complex literals; spaces are ignored.
    source : str
        Option named in the error message.

    Returns
    -------
    list of complex

    Raises
    ------
    TricycleInputError
        A part that is not a complex literal.
    """
    parts = [p.strip() for p in str(text).split(",")]
    out = []
    for p in parts:
        try:
            out.append(complex(p.replace(" ", "")))
        except ValueError:
            raise input_error(
                source,
                None,
                p,
                "Python complex literals separated by commas, e.g. --poles=-1,-0.8+0.6j,-0.8-0.6j",
            ) from None
    return out


def _float(text, source):
    try:
        x = float(text)
    except ValueError:
        raise input_error(source, None, text, "a number") from None
    if not math.isfinite(x):
        raise input_error(source, None, text, "a finite number")
    return x


def parse_speeds(text, source="--speeds"):
    """Parse a comma list or an inclusive ``START:STOP:STEP`` range of speeds [m/s].

    Parameters
    ----------
    text : str
        ``"0.2,0.4"`` or ``"0.1:1.5:0.1"`` (STOP included when the steps reach it).
    source : str
        Option named in the error message.

    Returns
    -------
    list of float

    Raises
    ------
    TricycleInputError
        Not a list of finite numbers, a malformed range, a STEP of 0 or away from STOP, or more
        than a million speeds.
    """
    text = str(text).strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise input_error(source, None, text, "START:STOP:STEP")
        start, stop, step = (_float(p, source) for p in parts)
        if step == 0 or (stop - start) * step < 0:
            raise input_error(source, None, text, "a STEP != 0 that goes from START towards STOP")
        steps = (stop - start) / step
        if not math.isfinite(steps) or steps > _MAX_SPEEDS:
            raise input_error(source, None, text, f"at most {_MAX_SPEEDS} speeds")
        count = math.floor(steps + 1e-9) + 1
        if count > _MAX_SPEEDS:
            raise input_error(source, None, text, f"at most {_MAX_SPEEDS} speeds")
        return [round(start + k * step, 12) + 0.0 for k in range(count)]
    if not text:
        raise input_error(source, None, text, "a comma list of speeds or START:STOP:STEP")
    return [_float(p.strip(), source) for p in text.split(",")]


def _poles_and_design(args):
    """The design poles and the ``design`` record of the table, from the pole options."""
    descriptive = [n for n in _DESCRIPTIVE if getattr(args, n) is not None]
    if args.poles is not None and descriptive:
        raise input_error(
            f"--{descriptive[0].replace('_', '-')}",
            None,
            getattr(args, descriptive[0]),
            "either --poles or --zeta/--wn, not both",
        )
    if args.poles is not None:
        return parse_poles(args.poles), {}
    if args.zeta is None:
        raise input_error("--poles", None, None, "--poles P1,P2[,P3] or --zeta Z --wn W")
    if (args.wn is None) == (args.settling is None):
        raise input_error("--wn", None, args.wn, "exactly one of --wn and --settling with --zeta")
    for name in _DESCRIPTIVE:
        x = getattr(args, name)
        if x is not None and not (math.isfinite(x) and x > 0):
            raise input_error(f"--{name.replace('_', '-')}", None, x, "a finite number > 0")
    from tricycle_workbench.design.placement import poles_from_spec

    poles = poles_from_spec(
        args.law,
        args.zeta,
        args.wn,
        real_ratio=args.real_ratio,
        settling=args.settling,
        source="--zeta",
    )
    return poles, {k: getattr(args, k) for k in _DESCRIPTIVE if getattr(args, k) is not None}


# ---------------------------------------------------------------------------------------------
# handler
# ---------------------------------------------------------------------------------------------
def _noise(args):
    """The pose noise of --pose-noise / --noise-correlation (None without --pose-noise)."""
    from tricycle_workbench.design.response import PoseNoise

    if args.pose_noise is None:
        if args.noise_correlation:
            raise input_error(
                "--noise-correlation", None, args.noise_correlation, "--pose-noise with it"
            )
        return None
    parts = [p.strip() for p in str(args.pose_noise).split(",")]
    if len(parts) != 2:
        raise input_error("--pose-noise", None, args.pose_noise, "SIG_EPS,SIG_XI (two numbers)")
    se, sx = (_float(p, "--pose-noise") for p in parts)
    tc = args.noise_correlation
    for name, x in (("--pose-noise", se), ("--pose-noise", sx), ("--noise-correlation", tc)):
        if not (math.isfinite(x) and x >= 0):
            raise input_error(name, None, x, "a finite number >= 0")
    return PoseNoise(se, sx, tc)


def _prediction_options(args):
    """(e0, xi0, noise) of the predicted-response options, checked; e0 None without them."""
    e0 = args.initial_offset
    if e0 is None:
        for name in ("pose_noise",):
            if getattr(args, name) is not None:
                raise input_error(
                    f"--{name.replace('_', '-')}",
                    None,
                    getattr(args, name),
                    "--initial-offset with it",
                )
        if args.initial_heading:
            raise input_error(
                "--initial-heading", None, args.initial_heading, "--initial-offset with it"
            )
        return None, 0.0, None
    if not math.isfinite(e0) or e0 == 0:
        raise input_error("--initial-offset", None, e0, "a finite offset != 0 [m]")
    if not math.isfinite(args.initial_heading) or abs(args.initial_heading) >= math.pi / 2:
        raise input_error(
            "--initial-heading",
            None,
            args.initial_heading,
            "a finite heading error |xi0| < pi/2 [rad]",
        )
    return e0, float(args.initial_heading), _noise(args)


def prediction_text(table, pred, e0, xi0, robot):
    """The per-entry predicted-response table printed by ``tune --initial-offset``."""
    deg = 180.0 / math.pi
    lines = [
        f"# predicted response from eps_G = {e0:g} m, xi = {xi0:g} rad, gamma = 0 (linear "
        f"loop, straight path, servo lag {robot.steer_lag:g} s; limits: steering rate "
        f"{robot.steer_rate_max * deg:g} deg/s, angle {robot.steer_max * deg:g} deg)",
        f"# {'speed_mps':>9} {'u_max':>9} {'rate_max':>9} {'steer_max':>9} {'overshoot':>9} "
        f"{'J':>8} {'settle':>8} {'std_eps':>9} {'std_xi_r':>9}",
        f"# {'':>9} {'[deg/s]':>9} {'[deg/s]':>9} {'[deg]':>9} {'[%]':>9} {'[m]':>8} "
        f"{'[m]':>8} {'[mm]':>9} {'[mrad]':>9}",
    ]
    for i, v in enumerate(table.speeds):
        if v == 0:
            lines.append(f"  {v:>9g}   (v = 0: no response)")
            continue
        lines.append(
            f"  {v:>9g} {pred['peak_rate_cmd'][i] * deg:>9.4g} "
            f"{pred['peak_rate_wheel'][i] * deg:>9.4g} {pred['peak_steer'][i] * deg:>9.4g} "
            f"{pred['overshoot'][i] * 100:>9.3g} {pred['error_distance'][i]:>8.4g} "
            f"{pred['settling_distance'][i]:>8.4g} {pred['std_eps'][i] * 1e3:>9.3g} "
            f"{pred['std_xi_r'][i] * 1e3:>9.3g}"
        )
    return "\n".join(lines) + "\n"


def _with_prediction(table, robot, e0, xi0, noise):
    import dataclasses

    from tricycle_workbench.design.response import predict_table, predicted_record

    pred = predict_table(table, robot, initial_offset=e0, initial_heading=xi0, noise=noise)
    record = predicted_record(
        table, robot, pred, initial_offset=e0, initial_heading=xi0, noise=noise
    )
    return dataclasses.replace(table, predicted=record), pred


_OPT_ONLY = (
    "rate_headroom",
    "max_overshoot",
    "max_settling_distance",
    "min_damping",
    "delay",
    "noise_weight",
)


def _optimize_handler(args):
    """``tune --optimize``: the NLP per speed, the report, the check with the same thresholds."""
    given = [n for n in _DESCRIPTIVE if getattr(args, n) is not None]
    if args.poles is not None or given:
        name = "--poles" if args.poles is not None else f"--{given[0].replace('_', '-')}"
        raise input_error(name, None, None, "no pole options with --optimize")
    if args.domain != "time":
        raise input_error("--domain", None, args.domain, "the time domain with --optimize")
    speeds = parse_speeds(args.speeds)
    e0 = 0.2 if args.initial_offset is None else args.initial_offset
    args.initial_offset = e0
    e0, xi0, noise = _prediction_options(args)
    import dataclasses

    from tricycle_workbench.design.check import Thresholds, check_table
    from tricycle_workbench.design.optimize import (
        Infeasible,
        OptimizeSpec,
        optimize_entries,
        optimize_table,
    )
    from tricycle_workbench.design.response import ResponseThresholds
    from tricycle_workbench.plant.robot import load_robot

    robot = load_robot(args.robot)
    th = Thresholds(
        min_damping=0.4 if args.min_damping is None else args.min_damping,
        delay=0.02 if args.delay is None else args.delay,
    )
    w = args.noise_weight
    if w is not None and not (math.isfinite(w) and w >= 0):
        raise input_error("--noise-weight", None, w, "a finite weight >= 0 [m]")
    if w and (noise is None or noise.zero):
        raise input_error("--noise-weight", None, w, "--pose-noise (not zero) with it")
    spec = OptimizeSpec(
        initial_offset=e0,
        initial_heading=xi0,
        rate_headroom=0.8 if args.rate_headroom is None else args.rate_headroom,
        max_overshoot=args.max_overshoot,
        max_settling_distance=args.max_settling_distance,
        min_damping=th.min_damping,
        delay=th.delay,
        wheelbase_tolerance=th.wheelbase_tolerance,
        noise_weight=0.0 if args.noise_weight is None else args.noise_weight,
        noise=noise,
    )
    resp = ResponseThresholds(
        initial_offset=e0,
        initial_heading=xi0,
        max_overshoot=spec.max_overshoot,
        rate_headroom=spec.rate_headroom,
        max_settling_distance=spec.max_settling_distance,
        noise=noise,
    )
    try:
        table, results = optimize_table(args.mode, args.law, args.variant, spec, speeds, robot)
        report = check_table(table, robot, th, response=resp)
        for _ in range(6):  # add entries where the interpolated schedule fails
            fails = [r for r in report.failures if r.where.startswith("schedule")]
            if report.passed or not fails:
                break
            lo, hi = float(min(table.speeds)), float(max(table.speeds))
            inside = set()
            for r in fails:  # one new entry per failing point (not two a millimetre/s apart)
                x = round(r.speed, 3)
                near = [y for y in (*table.speeds, *inside) if abs(y - x) < 2e-3]
                if lo < x < hi and not near:
                    inside.add(x)
            known = {r.speed: r for r in results}
            for r in fails:  # beyond the entries the gains are held: re-damp the end entry
                if lo < r.speed < hi or r.criterion not in ("damping", "discrete_damping"):
                    continue
                end = lo if abs(r.speed - lo) < abs(r.speed - hi) else hi
                boosted = dataclasses.replace(
                    spec, min_damping=min(known[end].zeta + th.min_damping - r.value + 0.01, 0.95)
                )
                (known[end],) = optimize_entries(table.variant, boosted, robot, [end])
            more = sorted(set(float(x) for x in table.speeds) | inside)
            table, results = optimize_table(
                args.mode, args.law, args.variant, spec, more, robot, known=known
            )
            report = check_table(table, robot, th, response=resp)
    except Infeasible as exc:
        sys.stderr.write(f"tricycle tune: infeasible: {exc}\n")
        return 1
    table, pred = _with_prediction(table, robot, e0, xi0, noise)
    text = optimize_text(table, results, spec, robot) + prediction_text(table, pred, e0, xi0, robot)
    n = sum(1 for r in report.results if r.gated)
    verdict = (
        f"# check with the same thresholds: {'PASS' if report.passed else 'FAILED'}: "
        f"{n - len(report.failures)} of {n} checks passed\n"
    )
    if args.out is not None:
        path = write_gain_table(table, args.out, prefix=args.prefix)
        print(
            f"tricycle tune: wrote {len(table)} optimised entries ({table.mode}, variant "
            f"({table.variant}), time domain) to {path}"
        )
    sys.stdout.write(text + verdict)
    for r in report.failures:
        sys.stdout.write(f"# FAIL {r.reason}\n")
    return 0 if report.passed else 1


def optimize_text(table, results, spec, robot):
    """The per-entry report of ``tune --optimize``: gains, poles, ζ, cost, active constraints."""
    deg = 180.0 / math.pi
    head = (
        f"# optimised {table.mode} table, law {table.law} ({table.variant}), wheelbase "
        f"{table.wheelbase:g} m: minimise J from e0 = {spec.initial_offset:g} m; steering rate "
        f"<= {spec.rate_headroom:g} x {robot.steer_rate_max * deg:g} deg/s, angle <= "
        f"{robot.steer_max * deg:g} deg, overshoot <= "
        f"{'-' if spec.max_overshoot is None else format(spec.max_overshoot, 'g')}, settling <= "
        f"{'-' if spec.max_settling_distance is None else format(spec.max_settling_distance, 'g')}"
        f" m, damping >= {spec.min_damping:g}, pose delay margin >= {spec.delay:g} s"
    )
    if table.law == "simple":
        head += "; the pole -v/L is the simple law's zero dynamics (not chosen)"
    cost = "J[m]"
    if spec.noise_weight > 0:
        cost = "cost[m]"
        head += (
            f"; cost = J + {spec.noise_weight:g} m x std(eps)/|e0| (pose noise "
            f"{spec.noise.sigma_eps:g} m, {spec.noise.sigma_xi:g} rad, correlation "
            f"{spec.noise.correlation_time:g} s)"
        )
    lines = [
        head,
        f"# {'speed_mps':>9} {'a':>10} {'b':>10} {'c':>10} {'zeta':>6} {cost:>7}  "
        "active constraints; closed-loop poles [1/s]",
    ]
    for r in results:
        poles = ", ".join(
            f"{p.real:.4g}" if p.imag == 0 else f"{p.real:.4g}{p.imag:+.4g}j" for p in r.poles
        )
        act = ",".join(r.active) or "none"
        c = "-" if math.isnan(r.c) else format(r.c, ">10.5g")
        lines.append(
            f"  {r.speed:>9g} {r.a:>10.5g} {r.b:>10.5g} {c:>10} {r.zeta:>6.3f} "
            f"{r.cost:>7.4g}  {act}; {poles}"
        )
    return "\n".join(lines) + "\n"


def _handler(args):
    if getattr(args, "optimize", False):
        if args.out is not None:
            require_suffix("-o", args.out, FORMATS, "a file name ending in .json, .csv or .h")
            check_output(args.out, "-o")
        return _optimize_handler(args)
    for name in _OPT_ONLY:
        if getattr(args, name) is not None:
            raise input_error(
                f"--{name.replace('_', '-')}", None, getattr(args, name), "--optimize with it"
            )
    if args.out is not None:
        require_suffix("-o", args.out, FORMATS, "a file name ending in .json, .csv or .h")
        check_output(args.out, "-o")
    if args.prefix is not None and (args.out is None or not args.out.lower().endswith(".h")):
        raise input_error("--prefix", None, args.prefix, "only with a .h output")
    poles, design = _poles_and_design(args)
    speeds = parse_speeds(args.speeds)
    e0, xi0, noise = _prediction_options(args)
    from tricycle_workbench.design.gains import tune
    from tricycle_workbench.plant.robot import load_robot

    robot = load_robot(args.robot)
    table = tune(
        args.mode, args.law, args.variant, poles, speeds, robot, args.domain, design=design
    )
    extra = ""
    if e0 is not None:
        table, pred = _with_prediction(table, robot, e0, xi0, noise)
        extra = prediction_text(table, pred, e0, xi0, robot)
    if args.out is None:
        sys.stdout.write(table_text(table) + extra)
        return 0
    path = write_gain_table(table, args.out, prefix=args.prefix)
    print(
        f"tricycle tune: wrote {len(table)} entries ({table.mode}, variant "
        f"({table.variant}), {table.pole_domain} domain) to {path}"
    )
    sys.stdout.write(extra)
    return 0
