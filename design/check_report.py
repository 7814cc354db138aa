"""The report of the stability-margin gate: result rows, verdict, text and JSON renderings.

Owns :class:`CriterionResult` (one criterion evaluated at one place) and :class:`CheckReport`
(every row of a check, its verdict and exit code — 0 all gated criteria pass, 1 one failed —
and its renderings: :meth:`CheckReport.to_text`, one row per entry with failed cells starred,
the schedule's worst points and every failure in words; :meth:`CheckReport.to_dict`, the
``tricycle-check/1`` JSON document), and :func:`junit_xml`, the JUnit XML of one or more
reports for CI dashboards (one test case per criterion and place). The per-entry columns come from
:data:`tricycle_workbench.design.criteria.CRITERIA`: each is headed by its criterion's name in
words above the criterion's short header (``routh`` over ``gm<1``).
"""

import math
import textwrap
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field

from tricycle_workbench.design.criteria import CRITERIA, OPT_IN_OPTIONS
from tricycle_workbench.design.thresholds import Thresholds

__all__ = ["CheckReport", "CriterionResult", "junit_xml"]

#: Width of a per-entry column of the text report [characters].
_WIDTH = 12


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

    def _junit_suite(self):
        """The ``<testsuite>`` element of :func:`junit_xml` and its skipped count."""
        suite = ET.Element("testsuite", name=self.source)
        props = ET.SubElement(suite, "properties")
        for key, value in asdict(self.thresholds).items():
            ET.SubElement(props, "property", name=f"threshold.{key}", value=f"{value:g}")
        for key, value in self.robot.items():
            ET.SubElement(props, "property", name=f"robot.{key}", value=f"{value:g}")
        rows, places = {}, {}
        for res in self.results:
            rows[res.where, res.criterion] = res
            places.setdefault(res.where, None)
        ran = {res.criterion for res in self.results}
        n_tests = n_skipped = 0
        for where in places:
            place = where.split()[0]
            for crit in CRITERIA:
                if place not in crit.places:
                    continue
                n_tests += 1
                case = ET.SubElement(
                    suite, "testcase", classname=f"{self.source}: {where}", name=crit.name, time="0"
                )
                res = rows.get((where, crit.name))
                if res is None:
                    n_skipped += 1
                    if crit.opt_in is not None and crit.name not in ran:
                        why = f"opt-in criterion, not requested ({OPT_IN_OPTIONS[crit.opt_in]})"
                    else:
                        why = "not evaluated at this place (see the report's notes)"
                    ET.SubElement(case, "skipped", message=why)
                elif not res.gated:
                    n_skipped += 1
                    value = _fmt(res.value) + ("" if res.unit in ("-", "") else f" {res.unit}")
                    ET.SubElement(case, "skipped", message=f"reported, not gated: {value}")
                elif not res.passed:
                    fail = ET.SubElement(case, "failure", message=res.reason, type=crit.name)
                    fail.text = (
                        f"{crit.name} at {where}: value {_fmt(res.value)} {res.unit}, "
                        f"required {res.threshold}\n{res.reason}\n"
                    )
        suite.attrib.update(_junit_counts(n_tests, len(self.failures), n_skipped))
        return suite, n_skipped

    def to_text(self, verbose=True):
        """Human-readable report: one row per entry (failed cells starred), the schedule's
        worst points, then every failure in words, each ending with its criterion's name in
        brackets (``FAIL entry v=0.10 m/s: damping ratio ζ = 0.3 < 0.4 [damping]``)."""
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
            lines.append(f"FAIL {res.reason} [{res.criterion}]")
        n = sum(1 for res in self.results if res.gated)
        lines.append(f"{'PASS' if not fails else 'FAILED'}: {n - len(fails)} of {n} checks passed")
        return "\n".join(lines) + "\n"

    def _entry_table(self):
        th = self.thresholds
        cols = [c for c in CRITERIA if c.column is not None]
        heads = [[*textwrap.wrap(c.name.replace("_", " "), _WIDTH), c.header(th)] for c in cols]
        heads = [["v", "[m/s]"], *heads]
        depth = max(len(h) for h in heads)
        heads = [[""] * (depth - len(h)) + h for h in heads]
        out = [
            f"{heads[0][i]:>8} " + " ".join(f"{h[i]:>{_WIDTH}}" for h in heads[1:])
            for i in range(depth)
        ]
        out[-1] += "  result"
        out.append("-" * len(out[-1]))
        rows = {}
        for res in self.results:
            if res.where.startswith("entry"):
                rows.setdefault(res.speed, {})[res.criterion] = res
        for speed, row in rows.items():
            cells, ok = [], True
            for c in cols:
                res = row.get(c.name)
                if res is None:
                    cells.append(f"{'-':>{_WIDTH}}")
                    continue
                bad = res.gated and not res.passed
                ok &= not bad
                cells.append(f"{_fmt(res.value) + ('*' if bad else ''):>{_WIDTH}}")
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


def junit_xml(reports):
    """JUnit XML of one or more checks, for CI dashboards (GitHub Actions, GitLab, Jenkins).

    One ``<testsuite>`` per report, named after the table's file; in it one ``<testcase>`` per
    criterion and place: ``classname`` is ``"<file>: <place>"`` (``"gains.json: entry v=1.20
    m/s"``, ``"gains.json: schedule forward"``), ``name`` is the criterion
    (:data:`~tricycle_workbench.design.criteria.CRITERIA`). A failed gated criterion holds a
    ``<failure>`` whose ``message`` is the reason in words; a reported-not-gated criterion, an
    opt-in criterion that was not requested and a criterion not evaluated at that place are
    ``<skipped>`` with the reason as ``message``. So per suite ``tests`` − ``skipped`` is the
    report's ``n_checks`` and ``failures`` its ``n_failed``. The thresholds and the robot are
    the suite's ``<properties>``.

    Parameters
    ----------
    reports : sequence of CheckReport

    Returns
    -------
    str
        The XML document (UTF-8 declaration, ends with a newline).
    """
    root = ET.Element("testsuites", name="tricycle check")
    n_tests = n_failed = n_skipped = 0
    for report in reports:
        suite, skipped = report._junit_suite()
        root.append(suite)
        n_tests += int(suite.get("tests"))
        n_failed += len(report.failures)
        n_skipped += skipped
    root.attrib.update(_junit_counts(n_tests, n_failed, n_skipped))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def _junit_counts(tests, failures, skipped):
    return {
        "tests": str(tests),
        "failures": str(failures),
        "errors": "0",
        "skipped": str(skipped),
        "time": "0",
    }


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
