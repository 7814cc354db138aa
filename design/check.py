"""The stability-margin gate: the runner :func:`check_table` (the command is ``tricycle check``).

Owns the evaluation of the criteria of :data:`tricycle_workbench.design.criteria.CRITERIA` on
a gain table (SPEC §4.4): which loop is evaluated where (per entry at its own speed with its
fixed gains; along each direction's schedule envelope at the exact Routh boundaries and worst
points), the failure reasons in words, and the notes. Every result row is built from its
:class:`~tricycle_workbench.design.criteria.Criterion` (name, requirement, unit), so a row
cannot carry a criterion that is not in the table. The numbers come from
:mod:`tricycle_workbench.design.margins` and :mod:`tricycle_workbench.design.robustness`; the
table's loading, validation and schedule rule from :mod:`tricycle_workbench.design.gains`; the
thresholds from :mod:`tricycle_workbench.design.thresholds`; the report and its renderings from
:mod:`tricycle_workbench.design.check_report`. :class:`Thresholds`, :func:`load_config`,
:class:`CheckReport` and :class:`CriterionResult` are re-exported here (the documented import
of users' test suites).

Without ``--robot`` the embedded default robot's servo lag and control period are used with the
table's own wheelbase; with ``--robot`` a table tuned for another wheelbase is refused (exit 2)
unless ``--allow-wheelbase-mismatch`` is given, in which case the robot's wheelbase is the
plant's nominal L′.
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design import robustness as rb
from tricycle_workbench.design.check_report import CheckReport, CriterionResult
from tricycle_workbench.design.criteria import criterion
from tricycle_workbench.design.gains import load_gain_table, require_matching_wheelbase
from tricycle_workbench.design.margins import loop_margins_control
from tricycle_workbench.design.response import predict
from tricycle_workbench.design.thresholds import Thresholds, configured_thresholds, load_config
from tricycle_workbench.plant.robot import default_robot, load_robot

__all__ = [
    "CheckReport",
    "CriterionResult",
    "Thresholds",
    "check_file",
    "check_table",
    "load_config",
]


def _where(v):
    return f"entry v={v:.2f} m/s"


def _interval_words(lo, hi):
    if math.isnan(lo):
        return "unstable at every nearby speed"
    if lo >= 0.0 and math.isinf(hi):
        return "stable for every v > 0"
    if hi <= 0.0 and math.isinf(lo):
        return "stable for every v < 0"
    if lo >= 0.0:
        return f"unstable above {hi:.3g} m/s"
    if hi <= 0.0:
        return f"unstable below {lo:.3g} m/s"
    return f"stable only for {lo:.3g} < v < {hi:.3g} m/s"


def _routh_reason(law, tau, v, a, b, c, p, lo, hi):
    """Why the Hurwitz conditions fail, in the law's own gains where possible."""
    p2, p1, p0 = float(p[1]), float(p[2]), float(p[3])
    if law == "general" and tau == 0.0 and a > 0 and c > 0:
        if v > 0:
            head = f"b·c = {b * c:.3g} < a·v = {a * v:.3g}"
        else:
            head = f"|b|·c = {abs(b) * c:.3g} < a·|v| = {a * abs(v):.3g}"
    elif law == "general" and a > 0 and c > 0:
        lhs = (c - tau * p1) * abs(b)
        head = (
            f"with the servo lag τ = {tau:g} s, (c − τ·b v/L′)·|b| = {lhs:.3g} ≤ a·|v| = "
            f"{a * abs(v):.3g}"
        )
    elif law == "simple" and v < 0:
        head = f"the zero-dynamics pole −v/L = {-v:.3g} 1/s is unstable in reverse"
    else:
        d2 = p2 - tau * p1
        lag = f" (servo lag τ = {tau:g} s)" if tau else ""
        if d2 <= 0:
            head = f"Hurwitz condition p2 − τ·p1 = {d2:.3g} ≤ 0{lag}"
        else:
            head = f"Hurwitz condition (p2 − τ·p1)·p1 = {d2 * p1:.3g} ≤ p0 = {p0:.3g}{lag}"
    return f"{_where(v)}: {head}, {_interval_words(lo, hi)}"


def _label_poles(poles, law, v, lp, tau):
    """Closed-loop poles as dicts, the simple law's zero dynamics and the servo pole labelled."""
    poles = np.asarray(poles, dtype=complex)
    labels = [""] * poles.size
    if tau > 0:
        labels[int(np.argmin(np.abs(poles + 1.0 / tau)))] = "servo lag"
    if law == "simple":
        order = np.argsort(np.abs(poles + v / lp))
        for k in order:
            if not labels[int(k)]:
                labels[int(k)] = "zero dynamics −v/L"
                break
    return [
        {"re": float(z.real), "im": float(z.imag), "kind": lab}
        for z, lab in zip(poles, labels, strict=True)
    ]


@dataclass(frozen=True)
class _Setup:
    """What every criterion of one check needs, derived once from the table and the robot."""

    table: object
    th: Thresholds
    model: object
    lp0: float
    tau: float
    period: float
    samples: int
    response: object = None
    limits: tuple = (math.inf, math.inf)

    @property
    def wheelbase(self):
        return float(self.table.wheelbase)

    @property
    def unit(self):
        return "1/m" if self.table.pole_domain == "distance" else "1/s"

    @property
    def wheelbase_range(self):
        tol = self.th.wheelbase_tolerance
        return self.lp0 * (1 - tol), self.lp0 * (1 + tol)

    def decay_ok(self, d):
        return (d > 0) & (d >= self.th.min_decay)

    def row(self, name, where, value, passed, speed, reason=None, **detail):
        """One result row of the criterion ``name`` of :data:`~.criteria.CRITERIA`.

        Requirement and unit come from the criterion; ``reason`` is kept for a failure only.
        """
        crit = criterion(name)
        place = where.split()[0]
        if place not in crit.places:
            raise KeyError(f"criterion {name!r} is not evaluated per {place}")
        return CriterionResult(
            where=where,
            criterion=name,
            value=float(value),
            threshold=crit.requirement(self.th, self.response),
            unit=crit.unit_in(self.table.pole_domain),
            passed=bool(passed),
            speed=None if speed is None else float(speed),
            reason=None if passed else reason,
            detail=detail,
        )


def _entry_checks(s, speeds, A, B, C, margins):
    """Rows of the per-entry criteria, the entries' pole reports, and notes."""

    th, model, law, L, lp0, tau = s.th, s.model, s.table.law, s.wheelbase, s.lp0, s.tau
    period, unit = s.period, s.unit
    decay_ok = s.decay_ok
    lo_l, hi_l = s.wheelbase_range
    results, entries, notes = [], [], []
    moving = speeds != 0.0
    if not np.all(moving):
        notes.append(
            "entries at v = 0 (the law holds the steering at standstill) are checked through "
            "the schedule on either side, not on their own"
        )
    iv = np.flatnonzero(moving)
    v, a, b, c = speeds[iv], A[iv], B[iv], C[iv]
    met = model.metrics(a, b, c, v) if iv.size else {}
    if margins not in ("closed-form", "python-control"):
        raise input_error(None, "margins", margins, "'closed-form' or 'python-control'")
    if margins == "python-control" and iv.size:
        pc = [loop_margins_control(pk, tau) for pk in model.coefficients(a, b, c, v)]
        for key in pc[0]:
            met[key] = np.array([row[key] for row in pc], dtype=float)
        met["delay_margin"] = np.where(met["stable"], met["delay_margin"], 0.0)
        met["delay_margin_pose"] = np.where(met["stable"], met["delay_margin_pose"], 0.0)
    p = model.coefficients(a, b, c, v) if iv.size else np.zeros((0, 4))
    lo_l, hi_l = lp0 * (1 - th.wheelbase_tolerance), lp0 * (1 + th.wheelbase_tolerance)
    if iv.size:
        lo_b, hi_b = np.full(iv.size, lo_l), np.full(iv.size, hi_l)

        def wb_metric(name):
            return lambda lp: model.metrics(
                a[:, None], b[:, None], c[:, None], v[:, None], lp, which={"poles"}
            )[name]

        wb_zeta, wb_zeta_at = rb.minimise_on_interval(wb_metric("zeta"), lo_b, hi_b)
        wb_decay, wb_decay_at = rb.minimise_on_interval(wb_metric("decay"), lo_b, hi_b)
        iv_lo, iv_hi = rb.fixed_gain_intervals(model, a, b, None if law == "simple" else c, v)
    for k in range(iv.size):
        vk, ak, bk, ck = float(v[k]), float(a[k]), float(b[k]), float(c[k])
        w = _where(vk)
        lo, hi = float(iv_lo[k]), float(iv_hi[k])
        stable = bool(met["stable"][k])
        gm = float(met["gm_low"][k])
        results.append(
            s.row(
                "routh",
                w,
                gm,
                stable,
                vk,
                _routh_reason(law, tau, vk, ak, bk, ck, p[k], lo, hi),
                stable_interval=[lo, hi],
            )
        )
        tol = th.speed_tolerance
        if math.isnan(lo) or not lo < vk < hi:
            head = -math.inf
        else:
            head = min((vk - lo) / abs(vk), (hi - vk) / abs(vk))
        need = sorted((vk * (1 - tol), vk * (1 + tol)))
        results.append(
            s.row(
                "speed_tolerance",
                w,
                head,
                head > tol,
                vk,
                f"{w}: fixed gains {_interval_words(lo, hi)}, not all of "
                f"{need[0]:.3g}…{need[1]:.3g} m/s (±{100 * tol:g} %)",
                stable_interval=[lo, hi],
            )
        )
        zk, dk = float(met["zeta"][k]), float(met["decay"][k])
        poles = met["poles"][k]
        results.append(
            s.row(
                "damping",
                w,
                zk,
                zk >= th.min_damping,
                vk,
                f"{w}: damping ratio ζ = {zk:.3g} < {th.min_damping:g}",
            )
        )
        slow = poles[int(np.argmin(-poles.real))]
        why = ""
        if law == "simple" and abs(slow + vk / lp0) <= 0.05 * abs(vk / lp0):
            why = f", limited by the zero-dynamics pole −v/L = {-vk / L:.3g} 1/s"
        results.append(
            s.row(
                "decay",
                w,
                dk,
                bool(decay_ok(dk)) and stable,
                vk,
                f"{w}: decay rate {dk:.3g} {unit} < {th.min_decay:g} {unit}{why}",
            )
        )
        wz, wd = float(wb_zeta[k]), float(wb_decay[k])
        pct = f"±{100 * th.wheelbase_tolerance:g} %"
        results.append(
            s.row(
                "wheelbase_damping",
                w,
                wz,
                wz >= th.min_damping,
                vk,
                f"{w}: with plant wheelbase L′ = {wb_zeta_at[k]:.4g} m ({pct} of "
                f"{lp0:g} m) damping ratio ζ = {wz:.3g} < {th.min_damping:g}",
                worst_wheelbase_m=float(wb_zeta_at[k]),
            )
        )
        results.append(
            s.row(
                "wheelbase_decay",
                w,
                wd,
                bool(decay_ok(wd)),
                vk,
                f"{w}: with plant wheelbase L′ = {wb_decay_at[k]:.4g} m ({pct} of "
                f"{lp0:g} m) decay rate {wd:.3g} {unit} "
                + ("(unstable)" if wd <= 0 else f"< {th.min_decay:g} {unit}"),
                worst_wheelbase_m=float(wb_decay_at[k]),
            )
        )
        rad = float(met["radius"][k])
        zd, dd = float(met["zeta_d"][k]), float(met["decay_d"][k])
        results.append(
            s.row(
                "discrete_stability",
                w,
                rad,
                rad < 1.0,
                vk,
                f"{w}: sampled at T = {period:g} s (ZOH) an eigenvalue has |z| = {rad:.4g} ≥ 1",
            )
        )
        results.append(
            s.row(
                "discrete_damping",
                w,
                zd,
                zd >= th.min_damping,
                vk,
                f"{w}: sampled at T = {period:g} s damping ratio of ln(z)/T is ζ = {zd:.3g} "
                f"< {th.min_damping:g}",
            )
        )
        results.append(
            s.row(
                "discrete_decay",
                w,
                dd,
                bool(decay_ok(dd)) and rad < 1,
                vk,
                f"{w}: sampled at T = {period:g} s decay rate −ln|z|/T = {dd:.3g} {unit} "
                f"< {th.min_decay:g} {unit}",
            )
        )
        results.append(s.row("gain_reduction_margin", w, gm, True, vk))
        results.append(s.row("phase_margin", w, met["pm_deg"][k], True, vk))
        results.append(s.row("crossover", w, met["wc"][k], True, vk))
        results.append(s.row("delay_margin", w, met["delay_margin"][k], True, vk))
        dmp = float(met["delay_margin_pose"][k])
        results.append(
            s.row(
                "delay_margin_pose",
                w,
                dmp,
                dmp >= th.delay,
                vk,
                f"{w}: with only the pose terms (ε, ξ) delayed the loop "
                + (
                    "is unstable even without delay"
                    if dmp <= 0
                    else f"tolerates {dmp:.3g} s < {th.delay:g} s of latency"
                ),
                pm_pose_deg=float(met["pm_pose_deg"][k]),
                wc_pose=float(met["wc_pose"][k]),
            )
        )
        entries.append(
            {
                "speed_mps": vk,
                "poles": _label_poles(poles, law, vk, lp0, tau),
                "stable_interval_mps": [lo, hi],
            }
        )
    return results, entries, notes


def _schedule_checks(s, direction, pieces):
    """Rows of the along-the-schedule criteria for one direction's envelope pieces."""

    th, model, lp0, period, unit = s.th, s.model, s.lp0, s.period, s.unit
    decay_ok = s.decay_ok
    lo_l, hi_l = s.wheelbase_range
    samples, domain = s.samples, s.table.pole_domain
    results = []
    sched = s.table.schedule

    def metric(name, sign=1.0, which=None):
        def f(vv):
            aa, bb, cc = sched(vv)
            return sign * model.metrics(aa, bb, cc, vv, which=which)[name]

        return f

    w = f"schedule {direction}"
    span = f"{min(pc[0] for pc in pieces):.3g}…{max(pc[1] for pc in pieces):.3g} m/s"

    def ctx(speed, pieces=pieces):
        rank = {"between entries": 0, "beyond": 1, "toward zero": 2}
        for v0, v1, kind in sorted(pieces, key=lambda item: rank[item[2]]):
            if min(v0, v1) <= speed <= max(v0, v1):
                if kind == "between entries":
                    return f"between entries {v0:.3g} and {v1:.3g} m/s"
                if kind == "beyond":
                    return f"held beyond the last entry, up to {v1 if v1 else v0:.3g} m/s"
                return "held toward zero"
        return ""

    grid = rb.sweep_grid(pieces, samples)
    aa, bb, cc = sched(grid["v"])
    swept = model.metrics(aa, bb, cc, grid["v"])  # one sweep shared by every criterion

    def search(name, sign=1.0, which=None, include=None, grid=grid, swept=swept):
        val, at, _ = rb.refine_on_pieces(
            metric(name, sign, which), grid, sign * swept[name], include=include
        )
        return sign * val, at

    bad = rb.schedule_unstable_ranges(model, sched, pieces)
    gm_w, gm_at = search("gm_low", -1.0, set())
    words = "; ".join(
        f"unstable for {lo:.4g} < v < {hi:.4g} m/s ({ctx(0.5 * (lo + hi))})" for lo, hi in bad
    )
    results.append(
        s.row(
            "routh",
            w,
            gm_w,
            not bad,
            gm_at,
            f"{w} ({span}): scheduled gains {words}",
            unstable_ranges_mps=[list(x) for x in bad],
        )
    )
    # wheelbase mismatch: every Hurwitz condition is monotone in L′ (linear after
    # multiplying by L′²), so stability on L(1 ± tol) is decided exactly at the two ends
    wb_bad, wb_gm, wb_at, wb_lp = [], -np.inf, np.nan, lp0
    for lp in (lo_l, hi_l):
        m_lp = dataclasses.replace(model, wheelbase_plant=lp)
        wb_bad += rb.schedule_unstable_ranges(m_lp, sched, pieces)
        g = m_lp.metrics(aa, bb, cc, grid["v"], which=set())["gm_low"]
        j = np.unravel_index(np.argmax(g), g.shape)
        if g[j] > wb_gm:
            wb_gm, wb_at, wb_lp = float(g[j]), float(grid["v"][j]), lp
    wb_bad = rb.merge_ranges(wb_bad)
    wb_words = "; ".join(
        f"unstable for {lo:.4g} < v < {hi:.4g} m/s ({ctx(0.5 * (lo + hi))})" for lo, hi in wb_bad
    )
    results.append(
        s.row(
            "wheelbase_routh",
            w,
            wb_gm,
            not wb_bad,
            wb_at,
            f"{w}: with plant wheelbase L′ = L(1 ± {th.wheelbase_tolerance:g}) the "
            f"scheduled gains are {wb_words}",
            unstable_ranges_mps=[list(x) for x in wb_bad],
            worst_wheelbase_m=wb_lp,
        )
    )
    z_w, z_at = search("zeta", which={"poles"})
    results.append(
        s.row(
            "damping",
            w,
            z_w,
            z_w >= th.min_damping,
            z_at,
            f"{w}: scheduled gains at v = {z_at:.4g} m/s ({ctx(z_at)}) have damping ratio "
            f"ζ = {z_w:.3g} < {th.min_damping:g}",
        )
    )
    toward = np.array([pc[2] == "toward zero" for pc in pieces])
    dec_mask = ~toward if domain == "time" else np.ones(len(pieces), dtype=bool)
    if dec_mask.any():
        d_w, d_at = search("decay", which={"poles"}, include=dec_mask)
        results.append(
            s.row(
                "decay",
                w,
                d_w,
                bool(decay_ok(d_w)) and not bad,
                d_at,
                f"{w}: scheduled gains at v = {d_at:.4g} m/s ({ctx(d_at)}) have decay "
                f"rate {d_w:.3g} {unit} < {th.min_decay:g} {unit}",
            )
        )
    r_w, r_at = search("radius", -1.0, {"discrete"}, dec_mask if dec_mask.any() else None)
    r_ok, r_why = r_w < 1.0, f"an eigenvalue |z| = {r_w:.6g} ≥ 1"
    if not dec_mask.all():  # |z| → 1 as v → 0: test the sign of −ln|z| / (T |v|) there instead

        def per_metre(vv):
            aa, bb, cc = sched(vv)
            dd = model.metrics(aa, bb, cc, vv, which={"discrete"})["decay_d"]
            return dd / np.abs(vv)

        per_m = swept["decay_d"] / np.abs(grid["v"])
        z_d, z_at = rb.refine_on_pieces(per_metre, grid, per_m, include=~dec_mask)[:2]
        if z_d <= 0.0:
            r_ok, r_at = False, z_at
            r_why = f"an eigenvalue outside the unit circle (−ln|z|/(T|v|) = {z_d:.3g} 1/m)"
    results.append(
        s.row(
            "discrete_stability",
            w,
            r_w,
            r_ok,
            r_at,
            f"{w}: sampled at T = {period:g} s, the scheduled gains at v = {r_at:.4g} m/s "
            f"({ctx(r_at)}) have {r_why}",
        )
    )
    zd_w, zd_at = search("zeta_d", which={"discrete"})
    results.append(
        s.row(
            "discrete_damping",
            w,
            zd_w,
            zd_w >= th.min_damping,
            zd_at,
            f"{w}: sampled at T = {period:g} s, the scheduled gains at v = {zd_at:.4g} m/s "
            f"({ctx(zd_at)}) have damping ratio ζ = {zd_w:.3g} < {th.min_damping:g}",
        )
    )
    if dec_mask.any():
        dd_w, dd_at = search("decay_d", which={"discrete"}, include=dec_mask)
        results.append(
            s.row(
                "discrete_decay",
                w,
                dd_w,
                bool(decay_ok(dd_w)) and r_w < 1.0,
                dd_at,
                f"{w}: sampled at T = {period:g} s, the scheduled gains at v = "
                f"{dd_at:.4g} m/s ({ctx(dd_at)}) have decay rate {dd_w:.3g} {unit} "
                f"< {th.min_decay:g} {unit}",
            )
        )
    dm_w, dm_at = search("delay_margin_pose", which={"margins"})
    results.append(
        s.row(
            "delay_margin_pose",
            w,
            dm_w,
            dm_w >= th.delay,
            dm_at,
            f"{w}: scheduled gains at v = {dm_at:.4g} m/s ({ctx(dm_at)}) "
            + (
                "are unstable (no pose latency is tolerated)"
                if dm_w <= 0
                else f"tolerate only {dm_w:.3g} s < {th.delay:g} s of pose latency"
            ),
        )
    )
    return results


_RESPONSE_WORDS = {
    "response_overshoot": ("overshoot", "overshoot of ε {x:.3g} of |e0| > {bound:g}"),
    "response_rate": (
        "peak_rate_cmd",
        "peak commanded steering rate {x:.3g} × steer_rate_max > headroom {bound:g}",
    ),
    "response_steer": ("peak_steer", "peak steering angle {x:.3g} × steer_max > 1"),
    "response_settling": ("settling_distance", "settling distance {x:.4g} m > {bound:g} m"),
    "response_noise_std": ("std_eps", "std of ε under pose noise {x:.3g} m > {bound:g} m"),
}


def _response_values(s, a, b, c, v):
    """The opt-in criteria's values at gains/speeds (arrays), from design.response.predict."""
    r = s.response
    pred = predict(
        s.table.variant,
        a,
        b,
        None if s.table.law == "simple" else c,
        v,
        s.wheelbase,
        steer_lag=s.tau,
        initial_offset=r.initial_offset,
        initial_heading=r.initial_heading,
        wheelbase_plant=s.lp0,
        noise=r.noise,
        period=s.period,
    )
    rate_max, steer_max = s.limits
    out = {}
    for name, (key, _) in _RESPONSE_WORDS.items():
        x = np.asarray(pred[key], dtype=float)
        if name == "response_rate":
            x = x / rate_max
        elif name == "response_steer":
            x = x / steer_max
        out[name] = x
    return out


def _response_checks(s, speeds, A, B, C):
    """Rows of the opt-in predicted-response criteria: per entry, then along the schedule
    between the entries of each direction (scheduled gains, 9 points between neighbours)."""
    active = [n for n in _RESPONSE_WORDS if criterion(n).active(s.response)]
    if not active:
        return []
    r = s.response
    e0 = f"from e0 = {r.initial_offset:g} m"

    def bound(name):
        crit = criterion(name)
        return crit.bound if crit.opt_threshold is None else getattr(r, crit.opt_threshold)

    results = []
    iv = np.flatnonzero(speeds != 0.0)
    vals = _response_values(s, A[iv], B[iv], C[iv], speeds[iv]) if iv.size else {}
    for k, i in enumerate(iv):
        vk = float(speeds[i])
        w = _where(vk)
        for name in active:
            x = float(vals[name][k])
            ok = x <= bound(name)
            words = _RESPONSE_WORDS[name][1].format(x=x, bound=bound(name))
            results.append(s.row(name, w, x, ok, vk, f"{w}: predicted {e0}: {words}"))
    for direction, sign in (("forward", 1.0), ("reverse", -1.0)):
        vs = np.sort(speeds[(speeds * sign) > 0])
        if vs.size == 0:
            continue
        grid = [vs[:1]] + [np.linspace(vs[k], vs[k + 1], 11)[1:] for k in range(vs.size - 1)]
        grid = np.concatenate(grid)
        aa, bb, cc = s.table.schedule(grid)
        cc = np.zeros_like(aa) if cc is None else cc
        vals = _response_values(s, aa, bb, cc, grid)
        w = f"schedule {direction}"
        for name in active:
            x = np.where(np.isfinite(vals[name]), vals[name], np.inf)
            j = int(np.argmax(x))
            ok = x[j] <= bound(name)
            words = _RESPONSE_WORDS[name][1].format(x=float(x[j]), bound=bound(name))
            results.append(
                s.row(
                    name,
                    w,
                    float(x[j]),
                    ok,
                    float(grid[j]),
                    f"{w}: scheduled gains at v = {grid[j]:.4g} m/s, predicted {e0}: {words}",
                )
            )
    return results


def check_table(
    table,
    robot=None,
    thresholds=None,
    *,
    config=False,
    source=None,
    allow_wheelbase_mismatch=False,
    samples=16,
    margins="closed-form",
    response=None,
):
    """Check a gain table on every criterion of SPEC §4.4.

    By default no file is read: the thresholds are ``thresholds``, else the defaults of
    :class:`Thresholds` (SPEC §10), whatever a pyproject.toml says. With ``config=True`` the
    thresholds are those of ``tricycle check`` run in the current folder without threshold
    options: ``[tool.tricycle.check]`` of the nearest pyproject.toml at or above it, over the
    defaults; with ``config=PATH`` those of ``tricycle check --config PATH``. Both go through
    the same :func:`~tricycle_workbench.design.thresholds.configured_thresholds`, so a pytest
    gate written with ``config=True`` and the CI job's ``tricycle check`` give the same report.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
        The table (e.g. from :func:`tricycle_workbench.design.gains.load_gain_table`).
    robot : tricycle_workbench.plant.robot.Robot, optional
        The vehicle: servo lag, control period and wheelbase. ``None`` = the embedded default
        robot's lag and period with the table's own wheelbase.
    thresholds : Thresholds, optional
        The thresholds; ``None`` = :class:`Thresholds()` or, with ``config``, the configured
        ones. Not together with ``config``.
    config : bool or str or Path
        ``False`` (default): read no file. ``True``: ``[tool.tricycle.check]`` of the nearest
        pyproject.toml in the current folder or above (none: the defaults). A path: that TOML
        file (``[tool.tricycle.check]`` or top-level keys), which must exist.
    source : str, optional
        Name of the table for messages.
    allow_wheelbase_mismatch : bool
        Accept a robot whose wheelbase differs from the table's (the robot's is then the
        plant's nominal L′); otherwise such a robot raises.
    samples : int
        Sweep points per schedule piece before refinement.
    margins : {"closed-form", "python-control"}
        Engine of the per-entry loop margins: the vectorised closed forms of
        :func:`design.margins.loop_margins`, or python-control's ``stability_margins`` entry by
        entry (:func:`design.margins.loop_margins_control`; the two agree to 1e-6 in the tests).
        The schedule's worst-point search always uses the closed forms.
    response : tricycle_workbench.design.response.ResponseThresholds, optional
        The opt-in criteria on the predicted response (``response_*`` of
        :data:`~tricycle_workbench.design.criteria.CRITERIA`); ``None``: not evaluated.

    Returns
    -------
    CheckReport

    Raises
    ------
    TricycleInputError
        The table's wheelbase differs from the robot's (naming the file and ``wheelbase_m``),
        or the configuration file is missing or bad (naming the file and the key).
    TypeError
        Both ``thresholds`` and ``config`` given.

    Examples
    --------
    In a user's test suite, with the thresholds the CI job's ``tricycle check`` reads from the
    project's pyproject.toml (pytest runs from the project's root)::

        from tricycle_workbench.design.check import check_table
        from tricycle_workbench.design.gains import load_gain_table

        def test_gains_are_safe():
            report = check_table(load_gain_table("gains.json"), config=True)
            assert report.passed, report.to_text(verbose=False)

    or with explicit thresholds, ignoring any file:
    ``check_table(table, thresholds=Thresholds(delay=0.05))``.
    """
    if config is not False and thresholds is not None:
        raise TypeError("check_table: give thresholds or config, not both")
    th = configured_thresholds(config) if thresholds is None else thresholds
    src = "<table>" if source is None else str(source)
    if robot is None:
        base = default_robot()
        lp0 = float(table.wheelbase)
        tau, period = float(base.steer_lag), float(base.control_period)
        limits = (float(base.steer_rate_max), float(base.steer_max))
    else:
        limits = (float(robot.steer_rate_max), float(robot.steer_max))
        if not allow_wheelbase_mismatch:
            require_matching_wheelbase(table, robot, src)
        lp0 = float(robot.wheelbase)
        tau, period = float(robot.steer_lag), float(robot.control_period)
    domain = table.pole_domain
    law, L = table.law, float(table.wheelbase)
    model = rb.LoopModel(table.variant, L, tau, period, domain, lp0)
    speeds = np.asarray(table.speeds, dtype=float)
    A, B = np.asarray(table.a, dtype=float), np.asarray(table.b, dtype=float)
    C = np.zeros_like(A) if table.c is None else np.asarray(table.c, dtype=float)
    s = _Setup(table, th, model, lp0, tau, period, samples, response, limits)
    results, entries, notes = _entry_checks(s, speeds, A, B, C, margins)
    all_pieces = rb.envelope_pieces(speeds, th.speed_tolerance)
    for direction, pieces in (
        ("forward", [pc for pc in all_pieces if pc[1] > 0]),
        ("reverse", [pc for pc in all_pieces if pc[0] < 0]),
    ):
        if pieces:
            results += _schedule_checks(s, direction, pieces)
    if response is not None:
        results += _response_checks(s, speeds, A, B, C)
        noise = response.noise
        notes.append(
            f"predicted response (opt-in criteria) from eps_G = {response.initial_offset:g} m, "
            f"xi = {response.initial_heading:g} rad in the linear loop with the servo lag; "
            f"steering limits {math.degrees(limits[0]):g} deg/s, {math.degrees(limits[1]):g} deg"
            + (
                ""
                if noise is None
                else f"; pose noise {noise.sigma_eps:g} m, {noise.sigma_xi:g} rad, "
                f"correlation time {noise.correlation_time:g} s"
            )
        )
    if domain == "time":
        notes.append(
            "time-domain table: the decay requirement is not applied in the held region "
            "toward zero (every decay rate tends to 0 as v → 0)"
        )
    return CheckReport(
        source=src,
        table={
            "mode": table.mode,
            "law": law,
            "variant": table.variant,
            "pole_domain": domain,
            "wheelbase_m": L,
            "n_entries": int(speeds.size),
        },
        robot={"steer_lag_s": tau, "control_period_s": period, "wheelbase_plant_m": lp0},
        thresholds=th,
        results=tuple(results),
        entries=tuple(entries),
        notes=tuple(notes),
    )


def check_file(
    path,
    robot_path=None,
    thresholds=None,
    *,
    config=False,
    allow_wheelbase_mismatch=False,
    margins="closed-form",
    response=None,
):
    """Load a gain table (and a robot file) and :func:`check_table` it.

    Parameters
    ----------
    path : str or Path
        ``tricycle-gains/1`` JSON file.
    robot_path : str or Path, optional
        ``tricycle-robot/1`` file; ``None`` = default robot dynamics, table's wheelbase.
    thresholds : Thresholds, optional
        As in :func:`check_table`.
    config : bool or str or Path
        As in :func:`check_table` (default ``False``: no file is read).
    allow_wheelbase_mismatch : bool
    margins : {"closed-form", "python-control"}
        As in :func:`check_table`.
    response : ResponseThresholds, optional
        As in :func:`check_table`.

    Returns
    -------
    CheckReport

    Raises
    ------
    TricycleInputError
        Unreadable or malformed file, or a wheelbase that differs from the robot's.
    """
    table = load_gain_table(path)
    robot = None if robot_path is None else load_robot(robot_path)
    return check_table(
        table,
        robot,
        thresholds,
        config=config,
        source=str(path),
        allow_wheelbase_mismatch=allow_wheelbase_mismatch,
        margins=margins,
        response=response,
    )
