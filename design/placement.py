"""Pole placement for the guidance laws, and the inverse (gains → poles, ζ, ω_n, stable speeds).

Owns the coefficient-matching equations: for every variant the characteristic polynomial of
:func:`design.derivation.derive` is equated, coefficient by coefficient, to the polynomial of the
requested poles, written with their elementary symmetric functions e₁ = Σp, e₂ = Σpᵢpⱼ,
e₃ = Πp (real for a conjugate-closed set). sympy solves the system once per variant and domain;
the solution is lambdified and evaluated over whole speed arrays at once.

- General law (3 gains): requested poles = one real pole and a complex pair (or three reals).
- Simple law (2 gains): requested poles = a complex pair or two reals; the third closed-loop
  pole is the zero dynamics −v/L, which the coefficient matching must (and does) reproduce.
- Time domain: poles in 1/s. Distance domain: poles μ in 1/m, s = |v| μ, substituted
  symbolically before solving, so v = 0 is a regular point (all gains vanish there).

Also: descriptive specifications (ζ, ω_n, real-pole ratio, 2 % settling time or distance) and
the inverse of :func:`place` for the ideal loop, :func:`poles_of_gains` (closed-form roots in a
canonical order, the poles a gain table records). Damping and decay of a pole set are
:func:`tricycle_workbench.design.margins.damping_and_decay`; the stable speed interval of fixed
gains (Routh–Hurwitz (18)/(19), with or without servo lag) is
:func:`tricycle_workbench.design.robustness.fixed_gain_interval`.
"""

import math
from functools import cache

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.lazy import lazy_module
from tricycle_workbench.design.derivation import derive, law_of

sp = lazy_module("sympy")

__all__ = [
    "DOMAINS",
    "MAX_GAIN",
    "MAX_SPEED",
    "characteristic_coefficients",
    "desired_coefficients",
    "pair_zeta_wn",
    "place",
    "placement_formulas",
    "poles_from_spec",
    "poles_of_gains",
    "validate_poles",
]

DOMAINS = ("time", "distance")
#: Largest speed magnitude a table may be tuned for [m/s] (pallet trucks run below 3 m/s).
MAX_SPEED = 10.0
#: Largest gain magnitude :func:`place` returns (beyond it the poles are absurd for the speed).
MAX_GAIN = 1e12


# ---------------------------------------------------------------------------------------------
# Pole sets
# ---------------------------------------------------------------------------------------------
def validate_poles(law, poles, *, source=None, field="poles", tol=1e-9):
    """Check a requested pole set and return it conjugate-symmetrised.

    Parameters
    ----------
    law : str
        ``"general"`` (3 poles: a real pole and a complex pair, or three reals) or
        ``"simple"`` (2 poles: a complex pair or two reals).
    poles : sequence of complex
        Requested poles [1/s or 1/m].
    source, field : str, optional
        For error messages.
    tol : float
        Relative tolerance on conjugate pairs and on the imaginary part of real poles.

    Returns
    -------
    ndarray of complex, shape (k,)

    Raises
    ------
    TricycleInputError
        Wrong count, non-finite values, Re ≥ 0, or a complex pole without its conjugate.
    """
    want = {"general": 3, "simple": 2}[law]
    try:
        p = np.asarray([complex(x) for x in poles], dtype=complex)
    except (TypeError, ValueError):
        raise input_error(source, field, poles, "complex numbers") from None
    shown = ", ".join(_fmt_complex(x) for x in p)
    if p.size != want:
        what = "a real pole and a complex pair" if want == 3 else "a complex pair or two reals"
        raise input_error(source, field, shown, f"{want} poles for the {law} law ({what})")
    if not np.all(np.isfinite(p)):
        raise input_error(source, field, shown, "finite poles")
    if np.any(p.real >= 0):
        bad = _fmt_complex(p[np.argmax(p.real)])
        raise input_error(source, field, bad, "poles with Re < 0 (stable)")
    scale = float(np.max(np.abs(p)))
    p = np.where(np.abs(p.imag) <= tol * scale, p.real + 0j, p)
    out = []
    rest = list(p)
    while rest:
        x = rest.pop(0)
        if x.imag == 0:
            out.append(complex(x.real, 0.0))
            continue
        k = int(np.argmin([abs(y - np.conj(x)) for y in rest])) if rest else -1
        if k < 0 or abs(rest[k] - np.conj(x)) > tol * scale:
            raise input_error(
                source,
                field,
                shown,
                f"complex poles in conjugate pairs ({_fmt_complex(x)} has no partner)",
            )
        y = rest.pop(k)
        re, im = 0.5 * (x.real + y.real), 0.5 * abs(x.imag - y.imag)
        out += [complex(re, im), complex(re, -im)]
    if law == "general" and sum(1 for x in out if x.imag == 0) < 1:
        raise input_error(source, field, shown, "at least one real pole for the general law")
    return np.asarray(out, dtype=complex)


def _fmt_complex(z):
    z = complex(z)
    if z.imag == 0:
        return f"{z.real:g}"
    return f"{z.real:g}{z.imag:+g}j"


def poles_from_spec(law, zeta, wn=None, *, real_ratio=None, settling=None, source=None):
    """Poles from a descriptive specification.

    The pair has damping ζ and natural frequency ω_n: −ζω_n ± jω_n√(1−ζ²) (two reals
    −ω_n(ζ ± √(ζ²−1)) when ζ ≥ 1). The general law adds a real pole −K ω_n (``real_ratio`` K,
    default 1). Instead of ω_n a 2 % settling time (or distance, in the distance domain)
    T_s may be given: ω_n = 4 / (ζ T_s).

    Parameters
    ----------
    law : str
        ``"general"`` or ``"simple"``.
    zeta : float
        Damping ratio ζ > 0.
    wn : float, optional
        Natural frequency ω_n > 0 [1/s or 1/m].
    real_ratio : float, optional
        K > 0 (general law only; default 1).
    settling : float, optional
        2 % settling time [s] or distance [m] (exclusive with ``wn``).
    source : str, optional
        For messages (e.g. ``"--zeta"``).

    Returns
    -------
    ndarray of complex
    """

    def num(value, name):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or not math.isfinite(value) or value <= 0:
            raise input_error(source, name, value, "a finite number > 0")
        return float(value)

    zeta = num(zeta, "zeta")
    if (wn is None) == (settling is None):
        raise input_error(source, "wn", wn, "exactly one of wn and settling")
    wn = num(wn, "wn") if wn is not None else 4.0 / (zeta * num(settling, "settling"))
    if zeta < 1.0:
        pair = [complex(-zeta * wn, wn * math.sqrt(1 - zeta * zeta))]
        pair.append(pair[0].conjugate())
    else:
        r = wn * math.sqrt(zeta * zeta - 1.0)
        pair = [complex(-zeta * wn + r, 0.0), complex(-zeta * wn - r, 0.0)]
    if law == "simple":
        if real_ratio is not None:
            raise input_error(
                source,
                "real_ratio",
                real_ratio,
                "no real-pole ratio for the simple law (its third pole is the zero dynamics −v/L)",
            )
        return np.asarray(pair)
    k = 1.0 if real_ratio is None else num(real_ratio, "real_ratio")
    return np.asarray([complex(-k * wn, 0.0), *pair])


def desired_coefficients(poles):
    """Monic polynomial coefficients of a pole set, highest first (real for conjugate sets)."""
    return np.real(np.poly(np.asarray(poles, dtype=complex)))


def _elementary(poles):
    p = np.asarray(poles, dtype=complex)
    e1 = np.sum(p)
    e2 = sum(p[i] * p[j] for i in range(p.size) for j in range(i + 1, p.size))
    e3 = np.prod(p) if p.size == 3 else 0.0
    return float(np.real(e1)), float(np.real(e2)), float(np.real(e3))


def pair_zeta_wn(poles):
    """Damping ratio and natural frequency of the least-damped complex pair.

    Parameters
    ----------
    poles : array_like of complex, shape (..., k)

    Returns
    -------
    zeta, wn : ndarray, shape (...)
        NaN where there is no complex pole.
    """
    p = np.asarray(poles, dtype=complex)
    mag = np.abs(p)
    cplx = p.imag != 0
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(cplx, -p.real / np.where(mag > 0, mag, 1.0), np.inf)
    idx = np.argmin(z, axis=-1)
    zeta = np.take_along_axis(z, idx[..., None], axis=-1)[..., 0]
    wn = np.take_along_axis(mag, idx[..., None], axis=-1)[..., 0]
    none = ~np.any(cplx, axis=-1)
    return np.where(none, np.nan, zeta), np.where(none, np.nan, wn)


# ---------------------------------------------------------------------------------------------
# Symbolic solution, once per variant and domain
# ---------------------------------------------------------------------------------------------
@cache
def _solution(variant, domain):
    model = derive(variant)
    S = model.symbols
    a, b, c, v, L, s = S["a"], S["b"], S["c"], S["v"], S["L"], S["s"]
    e1, e2, e3 = sp.symbols("e1 e2 e3", real=True)
    if law_of(variant) == "general":
        target = sp.Poly(s**3 - e1 * s**2 + e2 * s - e3, s)
        unknowns = (a, b, c)
    else:
        target = sp.Poly(sp.expand((s**2 - e1 * s + e2) * (s + v / L)), s)
        unknowns = (a, b)
    eqs = [sp.Eq(x, y) for x, y in zip(model.coefficients, target.all_coeffs(), strict=True)]
    sols = sp.solve(eqs, unknowns, dict=True)
    if len(sols) != 1:  # pragma: no cover - the matching equations are linear in the gains
        raise RuntimeError(f"coefficient matching for ({variant}) has {len(sols)} solutions")
    sol = sols[0]
    exprs = [sol[x] for x in unknowns]
    if domain == "distance":
        speed = sp.Abs(v)
        exprs = [
            sp.simplify(x.subs({e1: speed * e1, e2: speed**2 * e2, e3: speed**3 * e3}))
            for x in exprs
        ]
    return tuple(exprs), sp.lambdify((e1, e2, e3, v, L), exprs, "numpy")


def placement_formulas(variant, domain="time"):
    """The symbolic gains of :func:`place`: tuple of sympy expressions in e1, e2, e3, v, L.

    ``(a, b, c)`` for the general law, ``(a, b)`` for the simple law.
    """
    return _solution(str(variant), domain)[0]


@cache
def _coefficient_function(variant):
    model = derive(variant)
    S = model.symbols
    return sp.lambdify((S["a"], S["b"], S["c"], S["v"], S["L"]), model.coefficients, "numpy")


def _fmt_poles(p):
    return ", ".join(_fmt_complex(z) for z in p)


def _finite(values, source, field):
    arr = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].flat[0]
        raise input_error(source, field, float(bad), "finite numbers")
    return arr


def _check_wheelbase(wheelbase, source=None):
    wb = np.asarray(wheelbase, dtype=float)
    if not np.all(np.isfinite(wb)) or np.any(wb <= 0):
        raise input_error(
            source,
            "wheelbase",
            float(np.min(wb)) if wb.size else wheelbase,
            "a finite wheelbase L > 0 [m]",
        )
    return wb


def place(variant, poles, speeds, wheelbase, domain="time", *, source=None):
    """Gains that place the closed-loop poles, vectorised over speeds.

    Parameters
    ----------
    variant : str
        ``"11"`` … ``"22"``.
    poles : sequence of complex
        General law: one real pole and a complex pair (or three reals); simple law: a complex
        pair or two reals. [1/s] in the time domain, [1/m] in the distance domain.
    speeds : float or array_like
        Speeds v [m/s]. Time domain: v ≠ 0. Simple law: v > 0 (v ≥ 0 in the distance domain).
    wheelbase : float
        Controller wheelbase L [m].
    domain : {"time", "distance"}
        Unit of the poles.
    source : str, optional
        For error messages.

    Returns
    -------
    a, b : ndarray
        Shape of ``speeds``.
    c : ndarray or None
        ``None`` for the simple law.
    """
    variant = str(variant)
    law = law_of(variant)
    if domain not in DOMAINS:
        raise input_error(source, "domain", domain, "'time' or 'distance'")
    p = validate_poles(law, poles, source=source)
    v = _finite(speeds, source, "speeds")
    wb = _check_wheelbase(wheelbase, source)
    if domain == "time" and np.any(v == 0):
        raise input_error(
            source,
            "speeds",
            0.0,
            "no v = 0 in the time domain (gains a ∝ 1/v², b ∝ 1/v are "
            "undefined there; use the distance domain, or leave v = 0 out)",
        )
    if law == "simple" and np.any(v < 0):
        raise input_error(
            source,
            "speeds",
            float(np.min(v)),
            "v > 0 for the simple law (in reverse its zero-"
            "dynamics pole −v/L is unstable whatever a, b; use the general law)",
        )
    if np.any(np.abs(v) > MAX_SPEED):
        raise input_error(
            source, "speeds", float(v.flat[np.argmax(np.abs(v))]),
            f"speeds within ±{MAX_SPEED:g} m/s (a pallet truck)",
        )
    with np.errstate(all="ignore"):
        e1, e2, e3 = _elementary(p)
        gains = _solution(variant, domain)[1](e1, e2, e3, v, wb)
        shape = np.broadcast_shapes(v.shape, wb.shape)
        gains = [np.broadcast_to(np.asarray(g, dtype=float), shape).copy() for g in gains]
    bad = ~np.all([np.isfinite(g) & (np.abs(g) <= MAX_GAIN) for g in gains], axis=0)
    if np.any(bad):
        at = float(np.broadcast_to(v, shape)[bad].flat[0])
        raise input_error(
            source, "poles", _fmt_poles(p),
            f"poles that give gains of at most {MAX_GAIN:g} in magnitude (at v = {at:g} m/s "
            "they overflow: poles too fast for this speed, or a speed too close to 0)",
        )
    if law == "simple":
        return gains[0], gains[1], None
    return gains[0], gains[1], gains[2]


def characteristic_coefficients(variant, a, b, c, v, wheelbase):
    """Closed-loop characteristic polynomial of given gains, vectorised.

    Parameters
    ----------
    variant : str
    a, b, c : float or array_like
        Gains (``c`` ignored for the simple law: ``None`` or NaN).
    v : float or array_like
        Speed [m/s].
    wheelbase : float or array_like
        L [m] (plant and controller).

    Returns
    -------
    ndarray, shape (..., 4)
        Monic, highest power first (general: [1, c, b v/L, a v²/L]; simple: the expansion of
        (s² + b s + a v)(s + v/L)).
    """
    variant = str(variant)
    if c is None or law_of(variant) == "simple":
        c = 0.0
    args = [np.asarray(x, dtype=float) for x in (a, b, c, v, wheelbase)]
    shape = np.broadcast_shapes(*(x.shape for x in args))
    out = _coefficient_function(variant)(*args)
    return np.stack([np.broadcast_to(np.asarray(x, dtype=float), shape) for x in out], axis=-1)


def _cubic_roots(coeffs):
    """Roots of monic real cubics (..., 4), vectorised closed form, sorted canonically.

    One real root from Cardano's formula (trigonometric form when all three are real, then the
    largest in magnitude, for a stable deflation), two Newton steps on the cubic, deflation to
    a quadratic (stable formula), and one Newton step on every root. About 10× faster than
    companion-matrix eigenvalues over 10⁴ speeds; the tests compare both with numpy.
    """
    c = np.asarray(coeffs, dtype=float)
    # scale s = rho z so that the coefficients are O(1): no underflow or overflow
    rho = np.maximum.reduce(
        [np.abs(c[..., 1]), np.sqrt(np.abs(c[..., 2])), np.cbrt(np.abs(c[..., 3]))]
    )
    zero = rho == 0
    rho = np.where(zero, 1.0, rho)
    p2, p1, p0 = c[..., 1] / rho, c[..., 2] / rho / rho, c[..., 3] / rho / rho / rho
    shift = p2 / 3.0
    P = p1 - p2 * shift
    Q = (2.0 * shift * shift - p1) * shift + p0
    D = (0.5 * Q) ** 2 + (P / 3.0) ** 3
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # one real root when D > 0
        u = np.cbrt(-0.5 * Q - np.where(Q >= 0, 1.0, -1.0) * np.sqrt(np.maximum(D, 0.0)))
        t_one = np.where(u != 0, u - P / (3.0 * np.where(u != 0, u, 1.0)), 0.0)
        # three real roots when D <= 0 (P <= 0): the largest in magnitude
        m = 2.0 * np.sqrt(np.maximum(-P / 3.0, 0.0))
        arg = np.where(m > 0, 3.0 * Q / (np.where(m > 0, P, -1.0) * np.where(m > 0, m, 1.0)), 0.0)
        theta = np.arccos(np.clip(arg, -1.0, 1.0)) / 3.0
        t_three = m * np.cos(np.where(Q <= 0, theta, theta + 2.0 * np.pi / 3.0))
        r = np.where(D > 0, t_one, t_three) - shift
        for _ in range(2):  # Newton polish of the real root
            f = ((r + p2) * r + p1) * r + p0
            df = (3.0 * r + 2.0 * p2) * r + p1
            step = np.where(df != 0, f / np.where(df != 0, df, 1.0), 0.0)
            r = np.where(np.isfinite(step), r - step, r)
        q1 = p2 + r
        # deflation by the constant term, except where it is subnormal (a few bits of
        # precision): there forward synthetic division, exact to rounding for so small a root
        q0 = np.where(
            (r != 0) & (np.abs(p0) >= np.finfo(float).tiny),
            -p0 / np.where(r != 0, r, 1.0),
            p1 + r * q1,
        )
    pair = _quadratic_roots(q1, q0)
    roots = np.concatenate([(r + 0j)[..., None], pair], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        f = ((roots + p2[..., None]) * roots + p1[..., None]) * roots + p0[..., None]
        df = (3.0 * roots + 2.0 * p2[..., None]) * roots + p1[..., None]
        step = np.where(df != 0, f / np.where(df != 0, df, 1.0), 0.0)
        polished = roots - step
    # keep a Newton step only where it does not make the residual worse (multiple roots)
    with np.errstate(invalid="ignore", over="ignore"):
        fp = ((polished + p2[..., None]) * polished + p1[..., None]) * polished + p0[..., None]
    roots = np.where(np.isfinite(polished) & (np.abs(fp) <= np.abs(f)), polished, roots)
    roots = np.where(zero[..., None], 0.0, roots * rho[..., None])
    return _canonical(roots)


def _canonical(roots):
    """Sort poles: real ones first (ascending), then complex ones by real part, +im first."""
    roots = np.asarray(roots, dtype=complex)
    order = np.lexsort((-roots.imag, roots.real, roots.imag != 0), axis=-1)
    return np.take_along_axis(roots, order, axis=-1)


def _quadratic_roots(q1, q0):
    """Roots of s² + q1 s + q0 (real arrays), numerically stable, shape (..., 2)."""
    disc = q1 * q1 - 4.0 * q0
    sq = np.sqrt(np.abs(disc))
    q = -0.5 * (q1 + np.where(q1 >= 0, 1.0, -1.0) * sq)
    safe = np.where(q != 0, q, 1.0)
    real = np.stack([q, np.where(q != 0, q0 / safe, 0.0)], axis=-1) + 0j
    cplx = np.stack([-0.5 * q1 + 0.5j * sq, -0.5 * q1 - 0.5j * sq], axis=-1)
    return np.where((disc >= 0)[..., None], real, cplx)


def poles_of_gains(variant, a, b, c, v, wheelbase):
    """Closed-loop poles of a law variant's gains in the ideal loop [1/s], vectorised.

    The inverse of :func:`place`, and the poles a gain table records: no servo lag, plant
    wheelbase = controller wheelbase, closed-form roots in a canonical order. For the simple
    law the poles are those of the two factors (s² + b s + a v) and (s + v/L) (the
    factorisation is :func:`design.derivation.derive`'s result, checked by the tests),
    otherwise the closed-form roots of the cubic (Cardano, Newton-polished). The poles of any
    characteristic coefficients, with the servo lag, are
    :func:`tricycle_workbench.design.margins.closed_loop_poles`.

    Returns
    -------
    ndarray of complex, shape (..., 3)
        Real poles first (ascending), then complex pairs (+im first).
    """
    variant = str(variant)
    if law_of(variant) == "simple":
        a, b, v, wb = (np.asarray(x, dtype=float) for x in (a, b, v, wheelbase))
        shape = np.broadcast_shapes(a.shape, b.shape, v.shape, wb.shape)
        a, b, v, wb = (np.broadcast_to(x, shape) for x in (a, b, v, wb))
        pair = _quadratic_roots(b, a * v)
        out = np.concatenate([pair, (-v / wb)[..., None] + 0j], axis=-1)
        return _canonical(out)
    coeffs = characteristic_coefficients(variant, a, b, c, v, wheelbase)
    return _cubic_roots(coeffs)
