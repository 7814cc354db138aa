"""Stability criteria of the linearised guidance loop, vectorised over entries and speeds.

Owns every number that ``tricycle check`` gates (SPEC §4.4), computed from the closed-loop
characteristic coefficients of the error dynamics, ``p = (1, p2, p1, p0)`` (the cubic
s³ + p2 s² + p1 s + p0 of :mod:`design.derivation`, e.g. (1, c, b v/L′, a v²/L′) for the
general law), and a first-order steering-servo lag τ:

- Routh–Hurwitz, numerically (:func:`hurwitz_values`, :func:`is_stable`: closed form for the
  cubic and for the quartic τ s⁴ + s³ + p2 s² + p1 s + p0; the symbolic conditions of any
  polynomial are :func:`tricycle_workbench.design.routh.hurwitz_conditions`);
- the closed-loop poles of the coefficients (:func:`closed_loop_poles`; τ = 0 is the ideal
  loop), and THE minimum damping ratio and minimum decay rate of a pole set
  (:func:`damping_and_decay`, 1/s, or 1/m with s = |v| μ);
- the exactly (zero-order-hold) discretised loop at a control period T: eigenvalues, and the
  damping and decay seen through s = ln(z) / T;
- the loop broken at the steering-rate input, K(s)G(s) = (p2 s² + p1 s + p0) / (s³ (τ s + 1))
  — general law (c s² + (b v/L′) s + a v²/L′) / s³, simple law
  ((b + v/L) s² + (aL + b)(v/L′) s + a v²/L′) / s³ (its γ feedback carries the v/L term) —
  gain-reduction margin (closed form), phase margin, gain crossover, delay margin
  min PM / ω_c; and the loop with only the pose-derived terms (ε, ξ) delayed,
  (p1 s + p0) / (s² (τ s² + s + p2)), with its own delay margin;
- stable sub-intervals of a scalar parameter (a speed) when the coefficients are polynomials
  in it (the exact, closed-form Routh boundaries used along the gain schedule);
- the same loop margins computed by python-control (``stability_margins``), used as the
  independent reference.

Why the coefficients suffice: the linearised plant is the integrator chain ε′ = v ξ,
ξ′ = (v/L′) γ, γ′ = u, so the ε-feedback contributes only to p0, the ξ-feedback only to p1 and
the γ-feedback only to p2. The test suite checks this against
:func:`design.derivation.plant_matrices` and :func:`design.derivation.feedback_row`.
"""

from functools import lru_cache

import numpy as np
from scipy.linalg import expm

__all__ = [
    "canonical_closed_loop",
    "closed_loop_poles",
    "damping_and_decay",
    "discrete_damping_and_decay",
    "discrete_poles",
    "gain_reduction_margin",
    "hurwitz_values",
    "intervals_of",
    "is_stable",
    "loop_margins",
    "loop_margins_control",
    "loop_transfer_functions",
    "stable_subintervals",
    "stable_subintervals_batch",
]

_TINY = 1e-300


def _p(p):
    p = np.asarray(p, dtype=float)
    if p.shape[-1] != 4:
        raise ValueError(f"closed-loop coefficients must have shape (..., 4), got {p.shape}")
    return p


def _polymul(a, b):
    """Product of polynomials (highest power first), broadcasting over leading axes."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    m, n = a.shape[-1], b.shape[-1]
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    out = np.zeros((*shape, m + n - 1))
    for i in range(m):
        out[..., i : i + n] += a[..., i : i + 1] * b
    return out


def _polyval(c, x):
    """Horner evaluation of polynomials ``c`` (..., m) at ``x`` (broadcast with c[..., 0])."""
    c = np.asarray(c)
    out = np.zeros(np.broadcast_shapes(c.shape[:-1], np.shape(x)), dtype=np.result_type(c, x))
    for i in range(c.shape[-1]):
        out = out * x + c[..., i]
    return out


def _roots(c):
    """Roots of polynomials ``c`` (..., m) with nonzero leading coefficient (companion eig)."""
    c = np.asarray(c, dtype=float)
    n = c.shape[-1] - 1
    lead = c[..., :1]
    lead = np.where(np.abs(lead) < _TINY, _TINY, lead)
    comp = np.zeros((*c.shape[:-1], n, n))
    comp[..., 0, :] = -c[..., 1:] / lead
    if n > 1:
        comp[..., np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.linalg.eigvals(comp)


def _char_poly(p, steer_lag):
    """Full characteristic polynomial: the cubic, or τ s⁴ + s³ + p2 s² + p1 s + p0."""
    p = _p(p)
    if steer_lag <= 0.0:
        return p
    tau = np.full((*p.shape[:-1], 1), float(steer_lag))
    return np.concatenate([tau, p], axis=-1)


def hurwitz_values(p, steer_lag=0.0):
    """The numeric Routh–Hurwitz quantities of the lagged loop, all positive iff stable.

    (The symbolic conditions of any polynomial, as relations, are
    :func:`tricycle_workbench.design.routh.hurwitz_conditions`.)

    Parameters
    ----------
    p : array_like, shape (..., 4)
        Monic closed-loop cubic (1, p2, p1, p0) [1, 1/s, 1/s², 1/s³].
    steer_lag : float
        Steering-servo time constant τ [s]; with τ > 0 the polynomial is
        τ s⁴ + s³ + p2 s² + p1 s + p0.

    Returns
    -------
    ndarray, shape (..., 4)
        Cubic: (p2, p1, p0, p2 p1 − p0). Quartic: (p2 − τ p1, p1, p0, (p2 − τ p1) p1 − p0)
        (with τ > 0 and the s³ coefficient 1 these are the Liénard–Chipart conditions).
    """
    p = _p(p)
    p2, p1, p0 = p[..., 1], p[..., 2], p[..., 3]
    d2 = p2 - steer_lag * p1
    return np.stack([d2, p1, p0, d2 * p1 - p0], axis=-1)


def is_stable(p, steer_lag=0.0):
    """True where every Hurwitz quantity of :func:`hurwitz_values` is strictly positive."""
    return np.all(hurwitz_values(p, steer_lag) > 0.0, axis=-1)


def gain_reduction_margin(p, steer_lag=0.0):
    """Gain-reduction margin of the conditionally stable type-3 loop, in closed form.

    The loop g·(p2 s² + p1 s + p0)/(s³(τ s + 1)) is stable exactly for g > p0 / (p1 (p2 − τ p1))
    (the last Hurwitz condition is linear in g; there is no upper limit), so this ratio is the
    factor by which the loop gain may fall before instability (< 1 iff stable).

    Returns
    -------
    ndarray
        gm_low [-]; ``inf`` where no positive gain stabilises (p1 ≤ 0 or p2 ≤ τ p1).
    """
    p = _p(p)
    p2, p1, p0 = p[..., 1], p[..., 2], p[..., 3]
    den = p1 * (p2 - steer_lag * p1)
    ok = (p1 > 0) & (p2 - steer_lag * p1 > 0) & (p0 > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ok, p0 / np.where(ok, den, 1.0), np.inf)


def closed_loop_poles(p, steer_lag=0.0):
    """Closed-loop poles of the characteristic coefficients (companion-matrix eigenvalues).

    Parameters
    ----------
    p : array_like, shape (..., 4)
        Monic closed-loop cubic (1, p2, p1, p0).
    steer_lag : float
        Servo time constant τ [s]; 0 is the ideal loop (the cubic's roots).

    Returns
    -------
    ndarray, complex, shape (..., 3) or (..., 4) with the servo lag
        Poles [1/s], unsorted. (The poles of a law variant's gains, closed form and sorted, as
        recorded in a gain table, are :func:`tricycle_workbench.design.placement.poles_of_gains`.)
    """
    return _roots(_char_poly(p, steer_lag))


def damping_and_decay(poles, speed=None):
    """Minimum damping ratio and minimum decay rate of a set of poles.

    Parameters
    ----------
    poles : array_like, complex, shape (..., n)
        Poles in 1/s.
    speed : array_like, optional
        Speed |v| [m/s]: when given, the decay is returned per metre (s = |v| μ).

    Returns
    -------
    zeta : ndarray
        min over poles of −Re(s)/|s| (1 for real stable poles, ≤ 0 for unstable poles; a pole
        at s = 0 counts as ζ = 0).
    decay : ndarray
        min over poles of −Re(s) [1/s], or that divided by |v| [1/m].
    """
    poles = np.asarray(poles, dtype=complex)
    mag = np.abs(poles)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(mag > 0, -poles.real / np.where(mag > 0, mag, 1.0), 0.0)
    decay = np.min(-poles.real, axis=-1)
    if speed is not None:
        decay = decay / np.abs(np.asarray(speed, dtype=float))
    return np.min(zeta, axis=-1), decay


def canonical_closed_loop(p, steer_lag=0.0):
    """State-space form (A, B, K) of the loop, similar to the plant in (ε_O, ξ, γ) for v ≠ 0.

    States z = (ε/(v²/L′), ξ/(v/L′), γ[, γ̇]) make the plant a triple integrator (plus the servo
    lag γ̈ = (u − γ̇)/τ), the same for every speed and gain, and the law u = −(p0, p1, p2[, 0]) z.

    Returns
    -------
    A : ndarray (n, n), B : ndarray (n, 1), K : ndarray (..., n)
    """
    p = _p(p)
    n = 3 if steer_lag <= 0.0 else 4
    A = np.zeros((n, n))
    A[0, 1] = A[1, 2] = 1.0
    B = np.zeros((n, 1))
    if n == 3:
        B[2, 0] = 1.0
    else:
        A[2, 3] = 1.0
        A[3, 3] = -1.0 / steer_lag
        B[3, 0] = 1.0 / steer_lag
    K = np.zeros((*p.shape[:-1], n))
    K[..., 0], K[..., 1], K[..., 2] = p[..., 3], p[..., 2], p[..., 1]
    return A, B, K


@lru_cache(maxsize=64)
def _zoh_cached(steer_lag, period):
    A, B, _ = canonical_closed_loop(np.zeros(4), steer_lag)
    return _zoh(A, B, period)


def _zoh(A, B, period):
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * period)
    return E[:n, :n], E[:n, n:]


def discrete_poles(p, steer_lag=0.0, period=0.02):
    """Eigenvalues of the exactly (zero-order hold) discretised closed loop.

    The law u[k] = −K x[k] is held over each control period T; the plant (with servo lag) is
    discretised exactly: x[k+1] = (Φ − Γ K) x[k], Φ = e^{AT}, Γ = ∫₀ᵀ e^{As} ds B.

    Parameters
    ----------
    p : array_like, shape (..., 4)
        Closed-loop cubic coefficients.
    steer_lag : float
        Servo time constant τ [s].
    period : float
        Control period T [s].

    Returns
    -------
    ndarray, complex, shape (..., n)
        z-plane eigenvalues (stable iff all |z| < 1).
    """
    _, _, K = canonical_closed_loop(p, steer_lag)
    Phi, Gam = _zoh_cached(float(steer_lag), float(period))
    return np.linalg.eigvals(Phi - Gam * K[..., None, :])


def discrete_damping_and_decay(z, period, speed=None):
    """Damping and decay of z-plane eigenvalues mapped back by s = ln(z) / T.

    Returns
    -------
    zeta, decay, radius : ndarray
        As :func:`damping_and_decay` for s = ln z / T (principal branch), and max |z|.
    """
    z = np.asarray(z, dtype=complex)
    radius = np.max(np.abs(z), axis=-1)
    with np.errstate(divide="ignore"):
        s = np.log(np.where(z == 0, _TINY, z)) / period
    zeta, decay = damping_and_decay(s, speed)
    return zeta, decay, radius


def loop_transfer_functions(p, steer_lag=0.0):
    """Numerator and denominator coefficients of the two broken loops (highest power first).

    Returns
    -------
    dict
        ``"whole"``: (p2 s² + p1 s + p0) / (s³ (τ s + 1)), every term delayed;
        ``"pose"``: (p1 s + p0) / (s² (τ s² + s + p2)), only the ε and ξ terms delayed, γ fed
        back undelayed from the encoder. Each value is ``(num, den)`` with shapes (..., m).
    """
    p = _p(p)
    shape = p.shape[:-1]
    one = np.ones((*shape, 1))
    zero = np.zeros((*shape, 1))
    tau = np.full((*shape, 1), float(steer_lag))
    if steer_lag > 0.0:
        den_w = np.concatenate([tau, one, zero, zero, zero], axis=-1)
        den_p = np.concatenate([tau, one, p[..., 1:2], zero, zero], axis=-1)
    else:
        den_w = np.concatenate([one, zero, zero, zero], axis=-1)
        den_p = np.concatenate([one, p[..., 1:2], zero, zero], axis=-1)
    return {"whole": (p[..., 1:], den_w), "pose": (p[..., 2:], den_p)}


def _abs2_in_w(c):
    """|P(jω)|² as a polynomial in W = ω² (highest first), for real polynomials ``c``."""
    m = c.shape[-1]
    deg = m - 1
    signs = np.array([(-1.0) ** (deg - i) for i in range(m)])
    q = _polymul(c, c * signs)  # P(s) P(-s), even in s, degree 2 deg
    even = q[..., ::2]  # coefficients of s^(2deg), s^(2deg-2), ..., s^0
    k = np.arange(deg, -1, -1)
    return even * ((-1.0) ** k)  # s^2 = -W


def _pad_left(c, m):
    pad = m - c.shape[-1]
    if pad <= 0:
        return c
    return np.concatenate([np.zeros((*c.shape[:-1], pad)), c], axis=-1)


def _crossovers(num, den):
    """Gain crossovers ω > 0 (|N/D| = 1) and the loop value there; NaN where none.

    Returns
    -------
    omega : ndarray (..., k) [rad/s]; value : complex ndarray (..., k)
    """
    fn = _abs2_in_w(num)
    fd = _abs2_in_w(den)
    m = max(fn.shape[-1], fd.shape[-1])
    f = _pad_left(fd, m) - _pad_left(fn, m)
    r = _roots(f)
    w = r.real
    ok = (np.abs(r.imag) <= 1e-7 * np.maximum(1.0, np.abs(r.real))) & (w > 0)
    w = np.where(ok, w, 1.0)
    # Two Newton steps on f(W) to polish the companion-matrix roots.
    dcoef = f[..., :-1] * np.arange(f.shape[-1] - 1, 0, -1)
    for _ in range(2):
        fv = _polyval(f[..., None, :], w)
        dv = _polyval(dcoef[..., None, :], w)
        step = np.where(np.abs(dv) > _TINY, fv / np.where(np.abs(dv) > _TINY, dv, 1.0), 0.0)
        w = np.where(ok, w - step, w)
    omega = np.sqrt(np.abs(w))
    s = 1j * omega
    val = _polyval(num[..., None, :], s) / _polyval(den[..., None, :], s)
    omega = np.where(ok, omega, np.nan)
    return omega, np.where(ok, val, np.nan)


def _margins_of(num, den, stable):
    omega, val = _crossovers(num, den)
    phi = np.mod(np.angle(val) + np.pi, 2.0 * np.pi)  # clockwise rotation to reach -1
    pm = np.where(phi > np.pi, phi - 2.0 * np.pi, phi)
    with np.errstate(invalid="ignore", divide="ignore"):
        dm_each = np.where(np.isfinite(omega), phi / omega, np.inf)
    dm = np.min(dm_each, axis=-1)
    pm_masked = np.where(np.isfinite(omega), pm, np.inf)
    idx = np.argmin(pm_masked, axis=-1)
    pm_min = np.take_along_axis(pm_masked, idx[..., None], axis=-1)[..., 0]
    wc = np.take_along_axis(omega, idx[..., None], axis=-1)[..., 0]
    pm_deg = np.degrees(np.where(np.isfinite(pm_min), pm_min, np.nan))
    dm = np.where(stable, dm, 0.0)
    return pm_deg, wc, dm


def loop_margins(p, steer_lag=0.0):
    """Loop margins of the guidance loop broken at the steering-rate input (closed forms).

    Parameters
    ----------
    p : array_like, shape (..., 4)
        Closed-loop cubic coefficients (1, p2, p1, p0).
    steer_lag : float
        Servo time constant τ [s].

    Returns
    -------
    dict of ndarray
        ``gm_low`` gain-reduction margin [-] (:func:`gain_reduction_margin`);
        ``pm_deg`` smallest phase margin over the gain crossovers [deg]; ``wc`` the crossover
        where it occurs [rad/s]; ``delay_margin`` min over crossovers of PM / ω_c with every
        term delayed [s]; ``pm_pose_deg``, ``wc_pose``, ``delay_margin_pose`` the same for the
        loop with only the pose-derived terms delayed. Delay margins are 0 where the closed
        loop is unstable. Crossovers are the positive real roots W = ω² of
        |N(jω)|² − |D(jω)|² (companion eigenvalues, Newton-polished).
    """
    p = _p(p)
    stable = is_stable(p, steer_lag)
    tfs = loop_transfer_functions(p, steer_lag)
    pm, wc, dm = _margins_of(*tfs["whole"], stable)
    pmp, wcp, dmp = _margins_of(*tfs["pose"], stable)
    return {
        "gm_low": gain_reduction_margin(p, steer_lag),
        "pm_deg": pm,
        "wc": wc,
        "delay_margin": dm,
        "pm_pose_deg": pmp,
        "wc_pose": wcp,
        "delay_margin_pose": dmp,
    }


def loop_margins_control(p, steer_lag=0.0):
    """The same margins computed by python-control's ``stability_margins`` (one loop at a time).

    Parameters
    ----------
    p : array_like, shape (4,)
        Closed-loop cubic coefficients of ONE loop.
    steer_lag : float
        Servo time constant τ [s].

    Returns
    -------
    dict
        ``gm_low``, ``pm_deg``, ``wc``, ``delay_margin``, ``pm_pose_deg``, ``wc_pose``,
        ``delay_margin_pose`` (delay margins = min over all returned crossovers of
        PM[rad] / ω_c, with PM taken in [0, 360) degrees).
    """
    # deferred: python-control takes about 1 s to import and only this reference engine
    # (``tricycle check --margins python-control``, the tests) needs it
    import control as ct

    p = _p(p)
    if p.ndim != 1:
        raise ValueError("loop_margins_control takes the coefficients of one loop")
    tfs = loop_transfer_functions(p, steer_lag)
    out = {}
    for key, suffix in (("whole", ""), ("pose", "_pose")):
        num, den = tfs[key]
        sys = ct.tf(np.trim_zeros(num, "f"), den)
        gm, pm, _sm, _wpc, wgc, _wms = ct.stability_margins(sys, returnall=True)
        pm = np.atleast_1d(np.asarray(pm, dtype=float))
        wgc = np.atleast_1d(np.asarray(wgc, dtype=float))
        if key == "whole":
            gm = np.atleast_1d(np.asarray(gm, dtype=float))
            low = gm[gm < 1.0]
            out["gm_low"] = float(np.max(low)) if low.size else np.inf
        if pm.size:
            i = int(np.argmin(pm))
            out["pm" + suffix + "_deg"] = float(pm[i])
            out["wc" + suffix] = float(wgc[i])
            out["delay_margin" + suffix] = float(np.min(np.radians(np.mod(pm, 360.0)) / wgc))
        else:
            out["pm" + suffix + "_deg"] = np.nan
            out["wc" + suffix] = np.nan
            out["delay_margin" + suffix] = np.inf
    return out


def _hurwitz_polys(p2, p1, p0, steer_lag):
    """The four Hurwitz conditions as polynomials in x, rows (m, k) each, highest first."""
    k = max(p2.shape[-1], p1.shape[-1], p0.shape[-1])
    p2, p1, p0 = (_pad_left(q, k) for q in (p2, p1, p0))
    d2 = p2 - steer_lag * p1
    last = _polymul(d2, p1)
    last = last - _pad_left(p0, last.shape[-1])
    return [d2, p1, p0, last]


def _real_roots_batch(c):
    """Real roots of many polynomials (rows of ``c``), NaN-padded to shape (m, k − 1).

    Rows are grouped by their true degree (exact leading zeros trimmed) and each group is
    solved at once by companion-matrix eigenvalues.
    """
    m, k = c.shape
    out = np.full((m, k - 1), np.nan)
    nonzero = c != 0.0
    lead = np.where(nonzero.any(axis=1), nonzero.argmax(axis=1), k)  # index of first nonzero
    for first in np.unique(lead):
        deg = k - 1 - first
        if deg < 1:
            continue
        rows = np.flatnonzero(lead == first)
        r = _roots(c[rows, first:])
        real = np.abs(r.imag) <= 1e-9 * np.maximum(1.0, np.abs(r.real))
        out[rows, :deg] = np.where(real, r.real, np.nan)
    return out


def stable_subintervals_batch(p_polys, steer_lag=0.0, lo=-np.inf, hi=np.inf):
    """Vectorised :func:`stable_subintervals`: cut points and stability of each sub-interval.

    Parameters
    ----------
    p_polys : sequence of three array_like, each (m, k)
        Rows of coefficients of p2(x), p1(x), p0(x) (highest power first).
    steer_lag : float
        Servo time constant τ [s].
    lo, hi : float
        Range of x (may be infinite), the same for every row.

    Returns
    -------
    edges : ndarray (m, n + 1)
        Sorted sub-interval ends per row, ``lo`` first and ``hi`` last (repeated ``hi`` pads
        rows with fewer cuts: those sub-intervals are empty).
    stable : ndarray of bool (m, n)
        Every Hurwitz condition positive inside the sub-interval (False for empty ones).
    """
    p2, p1, p0 = (np.atleast_2d(np.asarray(q, dtype=float)) for q in p_polys)
    conds = _hurwitz_polys(p2, p1, p0, steer_lag)
    roots = np.concatenate([_real_roots_batch(q) for q in conds], axis=1)
    scale = max([1.0, *(abs(x) for x in (lo, hi) if np.isfinite(x))])
    eps = 1e-9 * scale  # roots at the ends (e.g. v = 0 to rounding) are not cuts
    inside = (roots > lo + eps) & (roots < hi - eps)
    cuts = np.sort(np.where(inside, roots, np.inf), axis=1)
    m = cuts.shape[0]
    edges = np.concatenate([np.full((m, 1), lo), cuts, np.full((m, 1), hi)], axis=1)
    edges = np.where(np.isinf(edges) & (edges > 0), hi, edges)
    x0, x1 = edges[:, :-1], edges[:, 1:]
    span = 1.0 + np.max(np.where(np.isfinite(edges), np.abs(edges), 0.0), axis=1)[:, None]
    with np.errstate(invalid="ignore"):  # −inf + inf where a row has no cut: not selected
        mid = np.where(
            np.isfinite(x0) & np.isfinite(x1),
            0.5 * (x0 + x1),
            np.where(np.isfinite(x0), x0 + span, np.where(np.isfinite(x1), x1 - span, 0.0)),
        )
    ok = x1 > x0
    for q in conds:
        ok &= _polyval(q[:, None, :], mid) > 0
    return edges, ok


def stable_subintervals(p_polys, steer_lag=0.0, lo=-np.inf, hi=np.inf):
    """Sub-intervals of [lo, hi] where a loop with polynomial coefficients is stable (exact).

    Parameters
    ----------
    p_polys : sequence of three array_like
        Coefficients p2(x), p1(x), p0(x) as polynomials in a scalar x (highest power first).
    steer_lag : float
        Servo time constant τ [s].
    lo, hi : float
        Range of x (may be infinite).

    Returns
    -------
    list of (float, float)
        Maximal open intervals where every Hurwitz condition is positive, from the real roots
        of the Hurwitz polynomials (the Routh boundaries, closed form).
    """
    rows = [np.atleast_1d(np.asarray(q, dtype=float))[None, :] for q in p_polys]
    edges, ok = stable_subintervals_batch(rows, steer_lag, lo, hi)
    return intervals_of(edges[0], ok[0])


def intervals_of(edges, ok):
    """Merge the stable sub-intervals of one row of :func:`stable_subintervals_batch`."""
    out = []
    for x0, x1, good in zip(edges[:-1], edges[1:], ok, strict=True):
        if not good:
            continue
        if out and out[-1][1] == x0:
            out[-1] = (out[-1][0], float(x1))
        else:
            out.append((float(x0), float(x1)))
    return out
