"""The report of the stability-margin gate: result rows, verdict, text and JSON renderings.

Owns :class:`CriterionResult` (one criterion evaluated at one place) and :class:`CheckReport`
(every row of a check, its verdict and exit code — 0 all gated criteria pass, 1 one failed —
and its renderings: :meth:`CheckReport.to_text`, one row per entry with failed cells starred,
the schedule's worst points and every failure in words; :meth:`CheckReport.to_dict`, the
``tricycle-check/1`` JSON document). The per-entry columns and their headers come from
:data:`tricycle_workbench.design.criteria.CRITERIA`.
"""

import math
from dataclasses import asdict, dataclass, field

from tricycle_workbench.design.criteria import CRITERIA
from tricycle_workbench.design.thresholds import Thresholds

__all__ = ["CheckReport", "CriterionResult"]


@dataclass(frozen=True)
class CriterionResult:
    """One criterion evaluated at one place.

    Attributes
    ----------
    where : str
        ``"entry v=1.20 m/s"`` or ``"schedule forward"`` / ``"schedule reverse"``.
    criterion : str
        Name, e.g. ``"routh"``, ``"damping"``, ``"delay_margin_pose"``.
    value : float
        Measured value (the worst one for a search).
    threshold : str or None
        The requirement, e.g. ``">= 0.4"`` (``None``: reported, not gated).
    unit : str
        Unit of value and threshold.
    passed : bool
    speed : float or None
        Speed of the entry, or of the worst point [m/s].
    reason : str or None
        For a failure, the reason in words.
    detail : dict
        Extra figures (worst L′, unstable ranges, …), JSON-ready.
    """

    where: str
    criterion: str
    value: float
    threshold: str | None
    unit: str
    passed: bool
    speed: float | None = None
    reason: str | None = None
    detail: dict = field(default_factory=dict)

    @property
    def gated(self):
        """True when the criterion decides the verdict."""
        return self.threshold is not None


@dataclass(frozen=True)
class CheckReport:
    """Result of :func:`check_table`.

    Attributes
    ----------
    source : str
        The table's file name (or ``"<table>"``).
    table : dict
        Summary: mode, law, variant, pole_domain, wheelbase_m, n_entries.
    robot : dict
        steer_lag_s, control_period_s, wheelbase_plant_m.
    thresholds : Thresholds
    results : tuple of CriterionResult
    entries : tuple of dict
        Per entry: speed, closed-loop poles (labelled), stable speed interval.
    notes : tuple of str
    """

    source: str
    table: dict
    robot: dict
    thresholds: Thresholds
    results: tuple
    entries: tuple
    notes: tuple = ()

    @property
    def passed(self):
        """True when every gated criterion passed."""
        return all(r.passed for r in self.results if r.gated)

    @property
    def failures(self):
        """The gated criteria that failed."""
        return [r for r in self.results if r.gated and not r.passed]

    @property
    def exit_code(self):
        """0 when all gated criteria pass, else 1."""
        return 0 if self.passed else 1

    def to_dict(self):
        """JSON-ready dictionary (no NaN: non-finite numbers become strings)."""
        return _jsonable(
            {
                "schema": "tricycle-check/1",
                "source": self.source,
                "passed": self.passed,
                "table": self.table,
                "robot": self.robot,
                "thresholds": asdict(self.thresholds),
                "n_checks": sum(1 for r in self.results if r.gated),
                "n_failed": len(self.failures),
                "failures": [r.reason for r in self.failures],
                "results": [{**asdict(r), "gated": r.gated} for r in self.results],
                "entries": list(self.entries),
                "notes": list(self.notes),
            }
        )

    def to_text(self, verbose=True):
        """Human-readable report: one row per entry (failed cells starred), the schedule's
        worst points, then every failure in words."""
        t, r, th = self.table, self.robot, self.thresholds
        unit = "1/m" if t["pole_domain"] == "distance" else "1/s"
        lines = [
            f"{self.source}: {t['law']} law ({t['variant']}), {t['mode']}, "
            f"{t['n_entries']} entries, {t['pole_domain']} domain, L = {t['wheelbase_m']:g} m",
            f"robot: servo lag {r['steer_lag_s']:g} s, control period "
            f"{r['control_period_s']:g} s, plant L' = {r['wheelbase_plant_m']:g} m",
            f"thresholds: damping >= {th.min_damping:g}, decay >= {th.min_decay:g} {unit} "
            f"(and > 0), speed tolerance {th.speed_tolerance:g}, wheelbase tolerance "
            f"{th.wheelbase_tolerance:g}, pose delay margin >= {th.delay:g} s",
            "",
        ]
        if verbose:
            lines += [*self._entry_table(), "", *self._schedule_table(), ""]
        for note in self.notes:
            lines.append(f"note: {note}")
        fails = self.failures
        for res in fails:
            lines.append(f"FAIL {res.reason}")
        n = sum(1 for res in self.results if res.gated)
        lines.append(f"{'PASS' if not fails else 'FAILED'}: {n - len(fails)} of {n} checks passed")
        return "\n".join(lines) + "\n"

    def _entry_table(self):
        th = self.thresholds
        cols = [(c.name, c.header(th)) for c in CRITERIA if c.column is not None]
        rows = {}
        for res in self.results:
            if res.where.startswith("entry"):
                rows.setdefault(res.speed, {})[res.criterion] = res
        head = f"{'v[m/s]':>8} " + " ".join(f"{h:>11}" for _, h in cols) + "  result"
        out = [head, "-" * len(head)]
        for speed, row in rows.items():
            cells, ok = [], True
            for key, _ in cols:
                res = row.get(key)
                if res is None:
                    cells.append(f"{'-':>11}")
                    continue
                bad = res.gated and not res.passed
                ok &= not bad
                cells.append(f"{_fmt(res.value) + ('*' if bad else ''):>11}")
            out.append(f"{speed:>8.3g} " + " ".join(cells) + f"  {'pass' if ok else 'FAIL'}")
        return out

    def _schedule_table(self):
        head = (
            f"{'schedule':<9} {'criterion':<20} {'worst':>12} {'at v[m/s]':>10} "
            f"{'threshold':>10}  result"
        )
        out = [head, "-" * len(head)]
        for res in self.results:
            if not res.where.startswith("schedule"):
                continue
            val = _fmt(res.value) + ("" if res.unit in ("-", "") else f" {res.unit}")
            at = "-" if res.speed is None or math.isnan(res.speed) else f"{res.speed:.4g}"
            out.append(
                f"{res.where.split()[1]:<9} {res.criterion:<20} {val:>12} {at:>10} "
                f"{res.threshold:>10}  {'pass' if res.passed else 'FAIL'}"
            )
        return out


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, complex):
        return {"re": _jsonable(obj.real), "im": _jsonable(obj.imag)}
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        obj = obj.item()
        if isinstance(obj, complex):
            return _jsonable(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return "nan" if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def _fmt(x):
    if x is None:
        return "-"
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if 0.9999 < x < 1.0:
        return f"1-{1.0 - x:.1e}"
    return f"{x:.4g}"
