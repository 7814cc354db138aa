"""Routh–Hurwitz: the Routh array, right-half-plane root counts, stability conditions.

Owns the Routh array of a polynomial with numeric or symbolic coefficients (highest power
first), including the two special cases: a zero in the first column of a non-zero row (the ε
method: the zero is replaced by a small positive ε) and a row of zeros (replaced by the
coefficients of the derivative of the auxiliary polynomial formed from the row above). sympy
1.14 has no Routh tool; this is it.

:func:`rhp_root_count` counts roots with Re > 0 exactly: numeric coefficients are converted
to exact rationals, ε is a positive symbol and the sign of every first-column entry is taken in
the limit ε → 0⁺. :func:`hurwitz_conditions` turns the first column and the coefficient signs
into simplified relations, e.g. the paper's (18) and (19) from the cubic of (17).
"""

import itertools
import numbers

import numpy as np
import sympy as sp

__all__ = ["EPSILON", "hurwitz_conditions", "rhp_root_count", "routh_array"]

EPSILON = sp.Symbol("epsilon", positive=True)


def _is_symbolic(coeffs):
    return any(isinstance(c, sp.Basic) and not c.is_number for c in coeffs)


def _routh_rows(coeffs, eps, is_zero, simplify):
    """Core algorithm on a list of coefficients; returns the list of rows."""
    n = len(coeffs) - 1
    width = n // 2 + 1
    zero = coeffs[0] * 0

    def padded(seq):
        seq = list(seq)
        return seq + [zero] * (width - len(seq))

    rows = [padded(coeffs[0::2]), padded(coeffs[1::2])]
    for k in range(2, n + 1):
        prev, prev2 = rows[-1], rows[-2]
        if all(is_zero(x) for x in prev):
            # Zero row: auxiliary polynomial from the row above (powers n-k+2, n-k, ...).
            order = n - (k - 2)
            deriv = [prev2[j] * (order - 2 * j) for j in range(width)]
            rows[-1] = prev = padded([simplify(x) for x in deriv])
        if is_zero(prev[0]):
            prev = rows[-1] = [eps, *prev[1:]]
        new = [
            simplify((prev[0] * prev2[j + 1] - prev2[0] * prev[j + 1]) / prev[0])
            for j in range(width - 1)
        ]
        rows.append(padded(new))
    return rows


def routh_array(coeffs, eps=None, *, tol=1e-12):
    """The Routh array of a polynomial.

    Parameters
    ----------
    coeffs : sequence
        Coefficients, highest power first (numbers or sympy expressions); the leading
        coefficient must be non-zero.
    eps : number or sympy.Symbol, optional
        Value substituted for a zero in the first column: default the positive symbol
        :data:`EPSILON` for symbolic input, ``1e-9 × max|coeff|`` for numeric input.
    tol : float
        Numeric input only: entries with ``|x| <= tol × max|coeff|`` count as zero.

    Returns
    -------
    sympy.Matrix or ndarray
        ``(n + 1) × (n // 2 + 1)`` array; row k belongs to the power s^(n−k). A sympy Matrix
        when any coefficient is a symbolic expression, a float ndarray otherwise.
    """
    coeffs = list(coeffs)
    if len(coeffs) < 2:
        raise ValueError("routh_array: need a polynomial of degree >= 1")
    if _is_symbolic(coeffs):
        coeffs = [sp.sympify(c, strict=True) for c in coeffs]
        if sp.simplify(coeffs[0]) == 0:
            raise ValueError("routh_array: leading coefficient is zero")
        eps = EPSILON if eps is None else sp.sympify(eps, strict=True)
        rows = _routh_rows(coeffs, eps, lambda x: sp.simplify(x) == 0, sp.cancel)
        return sp.Matrix(rows)
    values = np.asarray(coeffs, dtype=float)
    scale = float(np.max(np.abs(values)))
    if not np.all(np.isfinite(values)) or values[0] == 0:
        raise ValueError("routh_array: coefficients must be finite with a non-zero leading one")
    eps = 1e-9 * scale if eps is None else float(eps)
    rows = _routh_rows(
        [float(x) for x in values], eps, lambda x: abs(x) <= tol * scale, lambda x: x
    )
    return np.array(rows, dtype=float)


def _exact(c):
    if isinstance(c, sp.Basic):
        return c
    if isinstance(c, numbers.Integral):
        return sp.Integer(int(c))
    if isinstance(c, numbers.Real):
        if not np.isfinite(c):
            raise ValueError(f"rhp_root_count: non-finite coefficient {c!r}")
        return sp.Rational(float(c))  # the exact binary value of the float
    raise TypeError(f"rhp_root_count: coefficient {c!r} is not a real number")


def _limit_sign(expr, eps):
    """Sign of a rational function of ``eps`` as ``eps → 0⁺``."""
    num, den = sp.fraction(sp.cancel(sp.together(expr)))

    def lowest(p):
        poly = sp.Poly(p, eps)
        if poly.is_zero:
            return 0
        return sp.sign(poly.terms()[-1][1])

    sn, sd = lowest(num), lowest(den)
    return int(sn * sd)


def rhp_root_count(coeffs):
    """Number of roots with a strictly positive real part (Routh, exact arithmetic).

    Roots at the origin are removed first; roots on the imaginary axis are not counted.

    Parameters
    ----------
    coeffs : sequence of real numbers or sympy numbers
        Coefficients, highest power first.

    Returns
    -------
    int
    """
    exact = [_exact(c) for c in coeffs]
    while exact and exact[0] == 0:
        exact.pop(0)
    while len(exact) > 1 and exact[-1] == 0:  # roots at s = 0
        exact.pop()
    if not exact:
        raise ValueError("rhp_root_count: zero polynomial")
    if any(not c.is_number for c in exact):
        raise ValueError("rhp_root_count: coefficients must be numbers")
    if len(exact) == 1:
        return 0
    rows = _routh_rows(exact, EPSILON, lambda x: sp.cancel(x) == 0, sp.cancel)
    signs = [_limit_sign(r[0], EPSILON) for r in rows]
    return sum(1 for s0, s1 in itertools.pairwise(signs) if s0 * s1 < 0)


def _simplify_relation(expr, known, signs):
    """``expr > 0`` as a simplified relation, dropping factors of known sign."""
    expr = sp.factor(sp.cancel(expr.subs({k: sg * p for k, (p, sg) in known.items()})))
    sign = 1
    keep = []
    for fac in sp.Mul.make_args(expr):
        if fac.is_positive:
            continue
        if fac.is_negative:
            sign = -sign
            continue
        back = sp.expand(fac.subs({p: sg * k for k, (p, sg) in known.items()}))
        base, exp = fac.as_base_exp()
        if exp.is_integer and sp.expand(base) in signs:
            if exp.is_odd and signs[sp.expand(base)] < 0:
                sign = -sign
            continue
        if back in signs:
            sign *= signs[back]
            continue
        base, exp = fac.as_base_exp()
        if exp.is_integer and exp.is_even and base.is_nonzero:
            continue
        if exp.is_integer and exp.is_odd:
            fac = base
        keep.append(fac)
    body = sp.expand(sp.Mul(*keep))
    body = sp.expand(body.subs({p: sg * k for k, (p, sg) in known.items()}))
    if body.is_number:
        return sp.true if sign * body > 0 else sp.false
    pos = sp.Add(*[t for t in sp.Add.make_args(body) if not t.could_extract_minus_sign()])
    neg = -sp.Add(*[t for t in sp.Add.make_args(body) if t.could_extract_minus_sign()])
    if sign > 0:
        return sp.Gt(pos, neg) if neg != 0 else sp.Gt(pos, 0)
    return sp.Gt(neg, pos) if neg != 0 else sp.Lt(pos, 0)


def hurwitz_conditions(coeffs, assumptions=None):
    """Necessary and sufficient conditions for all roots to have Re < 0, simplified.

    The conditions are: every coefficient has the sign of the leading one, and every entry of
    the Routh array's first column has that sign. Each ``x > 0`` is simplified by dropping
    factors of known sign (from the symbols' assumptions or from earlier conditions of the form
    ``symbol > 0``), and rewritten as ``p > q`` / ``p < q``. Duplicates and relations that are
    always true are removed.

    Parameters
    ----------
    coeffs : sequence of sympy expressions
        Coefficients, highest power first; the leading one must be positive (e.g. monic).
    assumptions : dict, optional
        Substitutions applied first, e.g. ``{v: v_pos}`` with ``v_pos`` a positive symbol.

    Returns
    -------
    list of sympy relations
    """
    coeffs = [sp.sympify(c, strict=True) for c in coeffs]
    if assumptions:
        coeffs = [c.subs(assumptions) for c in coeffs]
    if not coeffs[0].is_positive:
        raise ValueError("hurwitz_conditions: the leading coefficient must be positive")
    column = list(routh_array(coeffs)[:, 0])
    candidates = coeffs[1:] + column[1:]
    known = {}
    signs = {}  # expanded expression -> +1 / -1 established by an earlier condition
    out = []
    # Simple sign conditions first, so that later ones can use them.
    candidates.sort(key=lambda e: sp.count_ops(e))
    for expr in candidates:
        if EPSILON in sp.sympify(expr, strict=True).free_symbols:
            expr = sp.limit(expr, EPSILON, 0, "+")
        rel = _simplify_relation(expr, known, signs)
        if rel is sp.true:
            continue
        if rel is sp.false:
            return [sp.false]
        if rel not in out:
            out.append(rel)
        if rel.rhs == 0:
            signs[sp.expand(rel.lhs)] = 1 if isinstance(rel, sp.StrictGreaterThan) else -1
        if rel.rhs == 0 and rel.lhs.is_Symbol and rel.lhs not in known:
            sg = 1 if isinstance(rel, sp.StrictGreaterThan) else -1
            known[rel.lhs] = (sp.Symbol(f"_{rel.lhs.name}_pos", positive=True), sg)
    return out
