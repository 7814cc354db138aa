"""The derivation report: what ``tricycle derive`` prints about a law variant (SPEC §3, §10).

Owns the report of one law variant (:func:`derive_report`: the law, the closed loop, its state
matrix, the characteristic polynomial expanded and factored, its coefficients, the poles where
they have a closed form, the Routh array, the Routh–Hurwitz conditions for v > 0 and v < 0,
factor by factor when the polynomial factors, and the pole-placement formulas) and its
renderings: text or LaTeX (:func:`report_text`) and the JSON document (:func:`report_json`).
The characteristic polynomial is printed highest power first.
"""

import sympy as sp

from tricycle_workbench.design.derivation import LAWS, derive
from tricycle_workbench.design.placement import placement_formulas
from tricycle_workbench.design.routh import hurwitz_conditions, routh_array

__all__ = ["derive_report", "report_json", "report_text", "same_polynomial"]


def derive_report(variant, exact=False, guide_offset=None, mismatch=False):
    """The report of one law variant (the arguments are those of :func:`derive`).

    Parameters
    ----------
    variant : str
        Law variant, ``"11"`` … ``"22"``.
    exact : bool
        Exact variant of the simple law.
    guide_offset : float, optional
        Generalised guide point at this distance from O [m].
    mismatch : bool
        Keep the plant wheelbase ``L_p`` distinct from the controller's ``L``.

    Returns
    -------
    dict
        Keys ``variant``, ``description``, ``law``, ``exact``, ``mismatch``, ``guide_offset``,
        ``states``, ``u``, ``f``, ``A``, ``char_poly``, ``factored``, ``coefficients``,
        ``poles`` (None without a closed form), ``routh``, ``hurwitz_pos``, ``hurwitz_neg``;
        ``factor_hurwitz_pos`` and ``factor_hurwitz_neg`` when the polynomial factors;
        ``placement_time`` and ``placement_distance`` without mismatch and guide offset.
    """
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
        "char_poly": _OrderedPoly(m.coefficients, s),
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


def same_polynomial(reports):
    """Whether the reports (:func:`derive_report`) share one characteristic polynomial."""
    return len({sp.srepr(sp.expand(r["char_poly"].expr)) for r in reports}) == 1


class _OrderedPoly:
    """A polynomial in s printed highest power first (text, LaTeX and JSON)."""

    def __init__(self, coefficients, s):
        self.expr = sp.Add(*[cf * s**k for k, cf in enumerate(reversed(coefficients))])
        self.terms = [(cf, len(coefficients) - 1 - i) for i, cf in enumerate(coefficients)]

    def render(self, style):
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


# ---------------------------------------------------------------------------------------------
# JSON
# ---------------------------------------------------------------------------------------------
def _json_value(x):
    if isinstance(x, dict):
        return {k: _json_value(y) for k, y in x.items()}
    if isinstance(x, _OrderedPoly):
        return {"expr": x.render("text"), "latex": x.render("latex")}
    if isinstance(x, (list, tuple)):
        return [_json_value(y) for y in x]
    if isinstance(x, sp.MatrixBase):
        return [[str(y) for y in row] for row in x.tolist()]
    if isinstance(x, sp.Basic):
        return {"expr": str(x), "latex": sp.latex(x)}
    return x


def report_json(law, guide, reports):
    """The JSON document of ``tricycle derive --format json``.

    Parameters
    ----------
    law : str
        ``"general"`` or ``"simple"``.
    guide : str
        Guide point, ``"C"`` or ``"O"``.
    reports : list of dict
        :func:`derive_report` of each variant.

    Returns
    -------
    dict
        ``law``, ``guide``, ``same_polynomial`` and ``variants`` (every expression as
        ``{"expr", "latex"}``, matrices as lists of rows of strings), ready for
        :func:`~tricycle_workbench.core.fileio.dumps_json`.
    """
    return {
        "law": law,
        "guide": guide,
        "same_polynomial": same_polynomial(reports),
        "variants": [_json_value(r) for r in reports],
    }


# ---------------------------------------------------------------------------------------------
# text and LaTeX
# ---------------------------------------------------------------------------------------------
def _to_text(value, style):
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
    if style == "latex":
        return ", ".join(f"{k} = {sp.latex(x)}" for k, x in formulas.items())
    return ", ".join(f"{k} = {x}" for k, x in formulas.items())


def report_text(reports, style="text"):
    """The text of ``tricycle derive`` (``--format text`` or ``latex``).

    Parameters
    ----------
    reports : list of dict
        :func:`derive_report` of each variant.
    style : {"text", "latex"}
        Plain sympy expressions or LaTeX.

    Returns
    -------
    str
        One block per variant, then (several variants) whether they share the characteristic
        polynomial; ends with one newline.
    """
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
        same = same_polynomial(reports)
        names = ", ".join(f"({r['variant']})" for r in reports)
        lines.append(
            f"Variants {names} {'share' if same else 'do NOT share'} the same "
            "characteristic polynomial."
        )
    return "\n".join(lines).rstrip("\n") + "\n"
