"""Command line of ``tricycle derive`` and ``tricycle tune`` (SPEC §10).

``derive`` prints the derived closed-loop model of the law variants of a law and guide point:
the law, the state matrix, the characteristic polynomial (expanded and factored), its
coefficients, the poles where they have a closed form, the Routh array, the Routh–Hurwitz
conditions for v > 0 and v < 0, and the pole-placement formulas, as text, LaTeX or JSON.

``tune`` places the poles at every speed of a list or range and writes a gain table
(``.json``/``.csv``/``.h`` by the suffix of ``-o``; without ``-o`` the table is printed).
Bad input raises :class:`TricycleInputError` before anything is written; the
``tricycle`` main maps it to exit code 2 with a one-line message. Heavy modules (sympy and the
design core) are imported inside the handlers.
"""

import argparse
import math
import sys

from tricycle_workbench.core.errors import input_error

__all__ = ["parse_poles", "parse_speeds", "register", "table_text"]

_VARIANTS = ("11", "12", "13", "20", "21", "22")
_BY_LAW_GUIDE = {
    ("general", "O"): ("11",),
    ("general", "C"): ("12", "13"),
    ("simple", "C"): ("20", "21"),
    ("simple", "O"): ("22",),
}
_MAX_SPEEDS = 1_000_000


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Print every default, except where the help text already says it or there is none."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "(default" in text or action.default is None or action.required:
            return text
        return super()._get_help_string(action)


def register(subparsers):
    """Add the ``derive`` and ``tune`` sub-commands to ``subparsers``."""
    fmt = _HelpFormatter
    d = subparsers.add_parser(
        "derive",
        formatter_class=fmt,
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
        choices=_VARIANTS,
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
    d.set_defaults(func=_derive)

    t = subparsers.add_parser(
        "tune",
        formatter_class=fmt,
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
        choices=_VARIANTS,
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
    t.set_defaults(func=_tune)


# ---------------------------------------------------------------------------------------------
# argument parsing
# ---------------------------------------------------------------------------------------------
def parse_poles(text, source="--poles"):
    """Parse ``"P1,P2,P3"`` with :func:`complex` (never eval/sympify).

    Returns
    -------
    list of complex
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

    Returns
    -------
    list of float
    """
    text = str(text).strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise input_error(source, None, text, "START:STOP:STEP")
        start, stop, step = (_float(p, source) for p in parts)
        if step == 0 or (stop - start) * step < 0:
            raise input_error(source, None, text, "a STEP != 0 that goes from START towards STOP")
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > _MAX_SPEEDS:
            raise input_error(source, None, text, f"at most {_MAX_SPEEDS} speeds")
        return [round(start + k * step, 12) + 0.0 for k in range(count)]
    if not text:
        raise input_error(source, None, text, "a comma list of speeds or START:STOP:STEP")
    return [_float(p.strip(), source) for p in text.split(",")]


# ---------------------------------------------------------------------------------------------
# derive
# ---------------------------------------------------------------------------------------------
def _derive_report(variant, exact, guide_offset, mismatch):
    import sympy as sp
    from tricycle_workbench.design.derivation import LAWS, derive
    from tricycle_workbench.design.placement import placement_formulas
    from tricycle_workbench.design.routh import hurwitz_conditions, routh_array

    m = derive(variant, exact=exact, guide_offset=guide_offset, mismatch=mismatch)
    S = m.symbols
    s, v = S["s"], S["v"]
    vp, vn = sp.Symbol("v", positive=True), sp.Symbol("v", negative=True)
    expr = m.char_poly.as_expr()
    factors = [f for f, _ in sp.factor_list(expr, s)[1]]
    poles = []
    closed = True
    for f in factors:
        deg = sp.degree(f, s)
        if deg <= 2:
            poles += [sp.simplify(r) for r in sp.roots(sp.Poly(f, s))]
        else:
            closed = False
    report = {
        "variant": variant,
        "description": LAWS[variant],
        "law": m.law,
        "exact": exact,
        "mismatch": mismatch,
        "guide_offset": m.guide_offset,
        "states": list(m.states),
        "u": m.u,
        "f": m.f,
        "A": m.A,
        "char_poly": _ordered_poly(m.coefficients, s),
        "factored": m.factored(),
        "coefficients": list(m.coefficients),
        "poles": poles if closed else None,
        "routh": routh_array(m.coefficients),
        "hurwitz_pos": hurwitz_conditions(m.coefficients, {v: vp}),
        "hurwitz_neg": hurwitz_conditions(m.coefficients, {v: vn}),
    }
    if len(factors) > 1:  # conditions factor by factor (e.g. the simple law's (s + v/L))
        for key, sym in (("factor_hurwitz_pos", vp), ("factor_hurwitz_neg", vn)):
            conds = []
            for f in factors:
                c = sp.Poly(f, s).all_coeffs()
                sign = 1 if sp.sympify(c[0], strict=True).subs(v, sym).is_positive else -1
                fc = hurwitz_conditions([sign * x for x in c], {v: sym})
                if fc == [sp.false]:
                    conds = [f"never: the factor {f} has a root in the right half plane"]
                    break
                conds += fc
            report[key] = list(dict.fromkeys(conds))
    if not mismatch and guide_offset is None:
        names = ("a", "b", "c") if m.law == "general" else ("a", "b")
        for dom in ("time", "distance"):
            report[f"placement_{dom}"] = dict(
                zip(names, placement_formulas(variant, dom), strict=True)
            )
    return report


class _OrderedPoly:
    """A polynomial in s printed highest power first (text, LaTeX and JSON)."""

    def __init__(self, coefficients, s):
        import sympy as sp

        self.expr = sp.Add(*[cf * s**k for k, cf in enumerate(reversed(coefficients))])
        self.terms = [(cf, len(coefficients) - 1 - i) for i, cf in enumerate(coefficients)]

    def render(self, style):
        import sympy as sp

        parts = []
        for cf, k in self.terms:
            power = (
                "" if k == 0 else ("s" if k == 1 else (f"s^{k}" if style == "latex" else f"s**{k}"))
            )
            text = sp.latex(cf) if style == "latex" else str(cf)
            if cf == 1 and k:
                parts.append(power)
            elif cf != 0:
                body = (
                    text
                    if cf.is_Atom or cf.is_Pow
                    else (f"\\left({text}\\right)" if style == "latex" else f"({text})")
                )
                parts.append(
                    f"{body} {power}".strip()
                    if style == "latex"
                    else (f"{body}*{power}" if power else body)
                )
        return " + ".join(parts)


def _ordered_poly(coefficients, s):
    return _OrderedPoly(coefficients, s)


def _to_text(value, style):
    import sympy as sp

    if isinstance(value, _OrderedPoly):
        return value.render(style)
    if style == "latex":
        if isinstance(value, (list, tuple)):
            return ", ".join(_to_text(x, style) for x in value)
        return sp.latex(value) if isinstance(value, (sp.Basic, sp.MatrixBase)) else str(value)
    if isinstance(value, sp.MatrixBase):
        return str(value.tolist())
    if isinstance(value, (list, tuple)):
        return ", ".join(_to_text(x, style) for x in value)
    return str(value)


_LABELS = (
    ("u", "law u = gamma_dot (exact geometry)"),
    ("f", "closed loop x' = f(x), x = (eps_O, xi, gamma)"),
    ("A", "A = df/dx at x = 0"),
    ("char_poly", "characteristic polynomial det(sI - A)"),
    ("factored", "factored"),
    ("coefficients", "coefficients (s^3 ... s^0)"),
    ("poles", "poles"),
    ("routh", "Routh array (rows s^3 ... s^0)"),
    ("hurwitz_pos", "Routh-Hurwitz, v > 0"),
    ("hurwitz_neg", "Routh-Hurwitz, v < 0"),
    ("factor_hurwitz_pos", "Routh-Hurwitz factor by factor, v > 0"),
    ("factor_hurwitz_neg", "Routh-Hurwitz factor by factor, v < 0"),
)


def _placement_text(formulas, style):
    import sympy as sp

    if style == "latex":
        return ", ".join(f"{k} = {sp.latex(x)}" for k, x in formulas.items())
    return ", ".join(f"{k} = {x}" for k, x in formulas.items())


def _derive(args):
    import sympy as sp

    if args.variant is not None:
        from tricycle_workbench.design.derivation import guide_point_of, law_of

        if (law_of(args.variant), guide_point_of(args.variant)) != (args.law, args.guide):
            raise input_error(
                "--variant",
                None,
                args.variant,
                f"a variant of --law {args.law} --guide {args.guide} "
                f"({', '.join(_BY_LAW_GUIDE[(args.law, args.guide)])})",
            )
        variants = (args.variant,)
    else:
        variants = _BY_LAW_GUIDE[(args.law, args.guide)]
    if args.guide_offset is not None and not math.isfinite(args.guide_offset):
        raise input_error("--guide-offset", None, args.guide_offset, "a finite distance [m]")
    reports = [_derive_report(v, args.exact, args.guide_offset, args.mismatch) for v in variants]
    same = len({sp.srepr(sp.expand(r["char_poly"].expr)) for r in reports}) == 1
    if args.format == "json":
        from tricycle_workbench.core.fileio import dumps_json

        def conv(x):
            if isinstance(x, dict):
                return {k: conv(y) for k, y in x.items()}
            if isinstance(x, _OrderedPoly):
                return {"expr": x.render("text"), "latex": x.render("latex")}
            if isinstance(x, (list, tuple)):
                return [conv(y) for y in x]
            if isinstance(x, sp.MatrixBase):
                return [[str(y) for y in row] for row in x.tolist()]
            if isinstance(x, sp.Basic):
                return {"expr": str(x), "latex": sp.latex(x)}
            return x

        out = {
            "law": args.law,
            "guide": args.guide,
            "same_polynomial": same,
            "variants": [conv(r) for r in reports],
        }
        sys.stdout.write(dumps_json(out))
        return 0
    style = args.format
    lines = []
    for r in reports:
        head = f"Variant ({r['variant']}): {r['description']}"
        if r["exact"]:
            head += "  [exact variant]"
        if r["mismatch"]:
            head += "  [plant wheelbase L_p, controller L]"
        lines.append(head)
        lines.append(f"  guide offset l = {_to_text(r['guide_offset'], style)}")
        for key, label in _LABELS:
            if key not in r:
                continue
            value = r[key]
            if key == "poles" and value is None:
                value = "the three roots of the cubic (placed by a, b, c below)"
            lines.append(f"  {label}: {_to_text(value, style)}")
        for dom, unit in (("time", "1/s"), ("distance", "1/m, s = |v| mu")):
            if f"placement_{dom}" in r:
                lines.append(
                    f"  pole placement, {dom} domain ({unit}; e1 = sum p, e2 = sum p_i p_j, "
                    f"e3 = prod p): {_placement_text(r[f'placement_{dom}'], style)}"
                )
        lines.append("")
    if len(reports) > 1:
        names = ", ".join(f"({r['variant']})" for r in reports)
        lines.append(
            f"Variants {names} {'share' if same else 'do NOT share'} the same "
            "characteristic polynomial."
        )
    sys.stdout.write("\n".join(lines).rstrip("\n") + "\n")
    return 0


# ---------------------------------------------------------------------------------------------
# tune
# ---------------------------------------------------------------------------------------------
def _fmt_pole(p):
    if p.imag == 0:
        return f"{p.real:.6g}"
    return f"{p.real:.6g}{p.imag:+.6g}j"


def table_text(table):
    """Human-readable text of a gain table (what ``tune`` prints without ``-o``)."""
    unit = "1/s" if table.pole_domain == "time" else "1/m"
    design = ", ".join(_fmt_pole(complex(p["re"], p["im"])) for p in table.design["poles"])
    lines = [
        f"# tricycle-gains/1  mode {table.mode}, law {table.law}, variant ({table.variant}), "
        f"guide {table.guide_point} (offset {table.guide_offset:g} m), wheelbase "
        f"{table.wheelbase:g} m",
        f"# design poles [{unit}, {table.pole_domain} domain]: {design}",
        f"# {'speed_mps':>9} {'a':>12} {'b':>12} {'c':>12}   closed-loop poles [1/s]",
    ]
    for i, v in enumerate(table.speeds):
        c = "-" if table.c is None else f"{table.c[i]:12.6g}"
        poles = ", ".join(_fmt_pole(p) for p in table.poles[i])
        lines.append(f"  {v:9.4g} {table.a[i]:12.6g} {table.b[i]:12.6g} {c:>12}   {poles}")
    return "\n".join(lines) + "\n"


def _tune(args):
    from pathlib import Path

    from tricycle_workbench.design.export import FORMATS, write_gain_table
    from tricycle_workbench.design.gains import tune
    from tricycle_workbench.design.placement import poles_from_spec
    from tricycle_workbench.plant.robot import load_robot

    if args.out is not None and Path(args.out).suffix.lower() not in FORMATS:
        raise input_error("-o", None, args.out, "a file name ending in .json, .csv or .h")
    if args.prefix is not None and (args.out is None or not args.out.lower().endswith(".h")):
        raise input_error("--prefix", None, args.prefix, "only with a .h output")
    descriptive = [
        n for n in ("zeta", "wn", "settling", "real_ratio") if getattr(args, n) is not None
    ]
    if args.poles is not None and descriptive:
        raise input_error(
            f"--{descriptive[0].replace('_', '-')}",
            None,
            getattr(args, descriptive[0]),
            "either --poles or --zeta/--wn, not both",
        )
    if args.poles is not None:
        poles = parse_poles(args.poles)
        design = {}
    elif args.zeta is not None:
        if (args.wn is None) == (args.settling is None):
            raise input_error(
                "--wn", None, args.wn, "exactly one of --wn and --settling with --zeta"
            )
        for name in ("zeta", "wn", "settling", "real_ratio"):
            x = getattr(args, name)
            if x is not None and not (math.isfinite(x) and x > 0):
                raise input_error(f"--{name.replace('_', '-')}", None, x, "a finite number > 0")
        poles = poles_from_spec(
            args.law,
            args.zeta,
            args.wn,
            real_ratio=args.real_ratio,
            settling=args.settling,
            source="--zeta",
        )
        design = {
            k: getattr(args, k)
            for k in ("zeta", "wn", "settling", "real_ratio")
            if getattr(args, k) is not None
        }
    else:
        raise input_error("--poles", None, None, "--poles P1,P2[,P3] or --zeta Z --wn W")
    speeds = parse_speeds(args.speeds)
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
