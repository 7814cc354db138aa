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
def _handler(args):
    if args.out is not None:
        require_suffix("-o", args.out, FORMATS, "a file name ending in .json, .csv or .h")
        check_output(args.out, "-o")
    if args.prefix is not None and (args.out is None or not args.out.lower().endswith(".h")):
        raise input_error("--prefix", None, args.prefix, "only with a .h output")
    poles, design = _poles_and_design(args)
    speeds = parse_speeds(args.speeds)
    from tricycle_workbench.design.gains import tune
    from tricycle_workbench.plant.robot import load_robot

    robot = load_robot(args.robot)
    table = tune(
        args.mode, args.law, args.variant, poles, speeds, robot, args.domain, design=design
    )
    if args.out is None:
        sys.stdout.write(table_text(table))
        return 0
    path = write_gain_table(table, args.out, prefix=args.prefix)
    print(
        f"tricycle tune: wrote {len(table)} entries ({table.mode}, variant "
        f"({table.variant}), {table.pole_domain} domain) to {path}"
    )
    return 0
