"""``tricycle derive``: the derived closed-loop model of a guidance law (SPEC §3, §10).

Prints the derived closed-loop model of the law variants of a law and guide point: the law, the
state matrix, the characteristic polynomial (expanded and factored), its coefficients, the poles
where they have a closed form, the Routh array, the Routh–Hurwitz conditions for v > 0 and
v < 0, and the pole-placement formulas, as text, LaTeX or JSON
(:mod:`tricycle_workbench.design.report`). This module checks the options against each other;
sympy and the design core are imported inside the handler.
"""

import math
import sys

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import dumps_json
from tricycle_workbench.validation.cli._options import VARIANTS, HelpFormatter

__all__ = ["register"]

_BY_LAW_GUIDE = {
    ("general", "O"): ("11",),
    ("general", "C"): ("12", "13"),
    ("simple", "C"): ("20", "21"),
    ("simple", "O"): ("22",),
}


def register(subparsers):
    """Add the ``derive`` sub-command to ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``tricycle`` parser's sub-commands.
    """
    d = subparsers.add_parser(
        "derive",
        formatter_class=HelpFormatter,
        help="derive the linearised closed-loop error dynamics of a guidance law",
        description=(
            "Derive, with sympy, from the tricycle kinematics (plant.kinematics), the "
            "closed-loop error dynamics of the law variants of a law and guide point "
            "(general: (11) guide O, (12), (13) guide C; simple: (20), (21) guide C, (22) "
            "guide O): state matrix, characteristic polynomial, Routh array, Routh-Hurwitz "
            "conditions for v > 0 and v < 0, and the pole-placement formulas."
        ),
    )
    d.add_argument("--law", choices=("general", "simple"), default="general", help="law")
    d.add_argument("--guide", choices=("C", "O"), default="C", help="guide point")
    d.add_argument(
        "--variant",
        choices=VARIANTS,
        default=None,
        help="only this variant (default: every variant of --law and --guide)",
    )
    d.add_argument(
        "--guide-offset",
        type=float,
        default=None,
        metavar="L_M",
        help="generalised guide point at this distance from O [m] "
        "(default: the variant's own point, 0 for O, L for C)",
    )
    d.add_argument(
        "--exact",
        action="store_true",
        help="exact variant: (v/L) sin(gamma) compensation in the simple law",
    )
    d.add_argument(
        "--mismatch",
        action="store_true",
        help="keep the plant wheelbase L_p distinct from the controller's L",
    )
    d.add_argument(
        "--format", choices=("text", "latex", "json"), default="text", help="output format"
    )
    d.set_defaults(func=_handler)


def _variants(args):
    """The variants to derive: ``--variant`` (checked against ``--law``/``--guide``) or all."""
    if args.variant is None:
        return _BY_LAW_GUIDE[(args.law, args.guide)]
    from tricycle_workbench.design.derivation import guide_point_of, law_of

    if (law_of(args.variant), guide_point_of(args.variant)) != (args.law, args.guide):
        raise input_error(
            "--variant",
            None,
            args.variant,
            f"a variant of --law {args.law} --guide {args.guide} "
            f"({', '.join(_BY_LAW_GUIDE[(args.law, args.guide)])})",
        )
    return (args.variant,)


def _handler(args):
    variants = _variants(args)
    if args.guide_offset is not None and not math.isfinite(args.guide_offset):
        raise input_error("--guide-offset", None, args.guide_offset, "a finite distance [m]")
    from tricycle_workbench.design.report import derive_report, report_json, report_text

    reports = [derive_report(v, args.exact, args.guide_offset, args.mismatch) for v in variants]
    if args.format == "json":
        sys.stdout.write(dumps_json(report_json(args.law, args.guide, reports)))
        return 0
    sys.stdout.write(report_text(reports, args.format))
    return 0
