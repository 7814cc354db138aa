"""Gain tables over speed: tuning, the schedule rule, and the strict ``tricycle-gains/1`` format.

Owns :class:`GainTable` (one law variant, one mode, gains and closed-loop poles per speed),
:func:`tune` (pole placement over a speed list, mode rules), :meth:`GainTable.schedule` (the
SPEC §10 schedule rule, the same as the C header of :mod:`design.export` and ``check``), the
JSON form (:meth:`GainTable.to_dict`, :func:`gain_table_from_dict`, :func:`load_gain_table`)
and :func:`require_matching_wheelbase`.

Modes (SPEC §1, §4): **cruise** = guide point C, v > 0 (v ≥ 0 in the distance domain), general
law (default variant (12), whose error signals ε_C and ξ both come from the pose, so the
steering encoder enters only through c γ) or simple law (default (20), the paper's); (22) is the
simple law written in ε_O and is accepted in cruise too. **manoeuvre** = guide point O, general
law (11), forward and reverse (b takes the sign of v).

Schedule rule: gains are linear in v between neighbouring entries of the same direction, never
across v = 0; beyond the last entry of a direction, and between zero and the entry nearest
zero, the nearest entry's gains are held. Entries with v = 0 belong to both directions; a
measured v = 0 uses the forward side. When a direction has no entries at all, the entry nearest
zero (of the other direction) is held. A NaN speed gives NaN gains.
"""

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import (
    check_fields,
    load_json,
    require_number,
    require_range,
)
from tricycle_workbench.core.jit import kernel
from tricycle_workbench.design.derivation import LAWS, guide_point_of, law_of
from tricycle_workbench.design.placement import (
    DOMAINS,
    MAX_GAIN,
    MAX_SPEED,
    place,
    poles_of_gains,
    validate_poles,
)
from tricycle_workbench.design.response import check_optimize_record, check_predicted
from tricycle_workbench.plant.robot import ROBOT_RANGES

__all__ = [
    "DEFAULT_VARIANT",
    "GAINS_REQUIRED",
    "GAINS_SCHEMA",
    "MODES",
    "MODE_VARIANTS",
    "POLES_RTOL",
    "GainTable",
    "gain_table_from_dict",
    "load_gain_table",
    "require_matching_wheelbase",
    "schedule_arrays",
    "tune",
]

GAINS_SCHEMA = "tricycle-gains/1"
#: Top-level fields every ``tricycle-gains/1`` file must have.
GAINS_REQUIRED = (
    "schema",
    "mode",
    "law",
    "variant",
    "guide_point",
    "guide_offset_m",
    "wheelbase_m",
    "pole_domain",
    "design",
    "entries",
)
MODES = ("cruise", "manoeuvre")
MODE_VARIANTS = {"cruise": ("12", "13", "20", "21", "22"), "manoeuvre": ("11",)}
DEFAULT_VARIANT = {("cruise", "general"): "12", ("cruise", "simple"): "20"}
DEFAULT_VARIANT[("manoeuvre", "general")] = "11"
POLE_UNITS = {"time": "1/s", "distance": "1/m"}
#: Relative tolerance of an entry's recorded ``poles`` against the poles recomputed from its
#: a, b, c (:func:`design.placement.poles_of_gains`).
POLES_RTOL = 1e-6
_PERMS = np.array([(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)])
_DESIGN_KEYS = ("unit", "poles", "zeta", "wn", "real_ratio", "settling", "optimize")
_ZERO_DYNAMICS = (
    "v > 0 for the simple law (in reverse its zero-dynamics pole −v/L is unstable whatever "
    "a, b; use the general law in manoeuvre mode)"
)


def schedule_arrays(speeds, values, query):
    """The SPEC §10 schedule rule on one gain array (vectorised; the C header's twin).

    Parameters
    ----------
    speeds : ndarray, shape (n,)
        Table speeds, sorted ascending, unique [m/s].
    values : ndarray, shape (n,)
        Gain at each speed.
    query : float or array_like
        Measured speeds [m/s].

    Returns
    -------
    ndarray
        Scheduled gain, shape of ``query``.
    """
    return _schedule(speeds, np.asarray(values, dtype=float)[None], query)[0]


def _schedule(speeds, rows, query):
    """:func:`schedule_arrays` of several gain arrays ``rows`` (G, n) at once: (G, *shape)."""
    xs = np.ascontiguousarray(speeds, dtype=float)
    q = np.asarray(query, dtype=float)
    n = xs.size
    first_fwd = int(np.searchsorted(xs, 0.0, side="left"))  # first index with speed >= 0
    last_rev = int(np.searchsorted(xs, 0.0, side="right")) - 1  # last index with speed <= 0
    fwd = (first_fwd, n - 1) if first_fwd < n else (0, n - 1)
    rev = (0, last_rev) if last_rev >= 0 else (0, n - 1)
    out = np.empty((rows.shape[0], q.size))
    _schedule_kernel(
        xs, np.ascontiguousarray(rows, dtype=float), np.ascontiguousarray(q).reshape(-1),
        *fwd, *rev, out,
    )  # fmt: skip
    return out.reshape((rows.shape[0], *q.shape))


@kernel
def _schedule_kernel(xs, ys, q, lo_f, hi_f, lo_r, hi_r, out):
    """The schedule rule per query: the table's entries of the query's direction (speeds ≥ 0
    forward, ≤ 0 reverse: ``lo_f..hi_f``, ``lo_r..hi_r``), held beyond their ends and
    interpolated linearly inside, ``y_j + t (y_{j+1} − y_j)`` with t = (q − x_j)/(x_{j+1} −
    x_j); NaN for a NaN query. ``ys`` (G, n) gain rows, ``out`` (G, N)."""
    for r in range(q.shape[0]):
        v = q[r]
        if v >= 0.0:
            lo, hi = lo_f, hi_f
        elif v < 0.0:
            lo, hi = lo_r, hi_r
        else:
            out[:, r] = math.nan
            continue
        if hi == lo:
            out[:, r] = ys[:, lo]
            continue
        if v <= xs[lo]:
            out[:, r] = ys[:, lo]
            continue
        if v >= xs[hi]:
            out[:, r] = ys[:, hi]
            continue
        j = lo  # the last entry with speed <= v (searchsorted right, minus one)
        while j + 1 < hi and xs[j + 1] <= v:
            j += 1
        t = (v - xs[j]) / (xs[j + 1] - xs[j])
        for g in range(ys.shape[0]):
            out[g, r] = ys[g, j] + t * (ys[g, j + 1] - ys[g, j])


@dataclass(frozen=True, eq=False)
class GainTable:
    """Gains of one law variant over speed, with the closed-loop poles at every entry.

    Parameters
    ----------
    mode : str
        ``"cruise"`` or ``"manoeuvre"``.
    law : str
        ``"general"`` or ``"simple"``.
    variant : str
        The paper's equation the gains are written for (``"11"`` … ``"22"``).
    guide_point : str
        ``"C"`` or ``"O"``.
    guide_offset : float
        Distance ℓ of the guide point from O [m] (0 for O, L for C).
    wheelbase : float
        Controller wheelbase L [m].
    pole_domain : str
        ``"time"`` (poles in 1/s) or ``"distance"`` (poles in 1/m) of the design.
    design : dict
        The pole specification as given (JSON-ready), with ``unit`` and resolved ``poles``.
    speeds : ndarray, shape (n,)
        Sorted ascending, unique [m/s].
    a, b : ndarray, shape (n,)
        Gains.
    c : ndarray, shape (n,) or None
        Third gain; ``None`` for the simple law.
    poles : ndarray of complex, shape (n, 3)
        Closed-loop poles at each speed [1/s], whatever the design domain (the simple law's
        zero-dynamics pole −v/L included).
    """

    mode: str
    law: str
    variant: str
    guide_point: str
    guide_offset: float
    wheelbase: float
    pole_domain: str
    design: dict = field(repr=False)
    speeds: np.ndarray = field(repr=False)
    a: np.ndarray = field(repr=False)
    b: np.ndarray = field(repr=False)
    c: np.ndarray | None = field(repr=False)
    poles: np.ndarray = field(repr=False)
    predicted: dict | None = field(default=None, repr=False)

    def __len__(self):
        return int(np.asarray(self.speeds).size)

    def schedule(self, speed):
        """Gains at measured speeds by the SPEC §10 schedule rule (vectorised).

        Parameters
        ----------
        speed : float or array_like
            Measured speed [m/s].

        Returns
        -------
        a, b : ndarray
            Shape of ``speed``.
        c : ndarray or None
            ``None`` for the simple law.
        """
        rows = self._gain_rows
        out = _schedule(self.speeds, rows, speed)
        return out[0], out[1], (out[2] if rows.shape[0] == 3 else None)

    @functools.cached_property
    def _gain_rows(self):
        """``a, b`` (and ``c``) stacked (G, n) for :func:`_schedule`."""
        gains = (self.a, self.b) if self.c is None else (self.a, self.b, self.c)
        return np.ascontiguousarray(np.stack([np.asarray(g, dtype=float) for g in gains]))

    def to_ss(self, speed, *, servo_lag=True, wheelbase_plant=None, name=None):
        """The linearised closed loop at ``speed`` as a named ``control.StateSpace``.

        See :func:`tricycle_workbench.design.linear.table_ss` (states ``eps, xi, gamma`` and
        with the servo lag ``gamma_cmd``; inputs ``eps_ref, gamma_dot_dist``; outputs
        ``eps, xi_r, gamma, u``).

        Parameters
        ----------
        speed : float
            Speed of C [m/s] (gains by :meth:`schedule`).
        servo_lag : bool or float
            ``True``: the default robot's lag τ, as ``check`` without ``--robot``;
            ``False``: none (the loop of :attr:`poles`); a number: τ [s].
        wheelbase_plant : float, optional
            The vehicle's wheelbase L′ [m]; default :attr:`wheelbase`.
        name : str, optional
            System name.

        Returns
        -------
        control.StateSpace
        """
        # deferred: python-control costs ~1 s to import, and loading or checking a table
        # (tricycle check, tune, export, the controllers) never needs it
        from tricycle_workbench.design import linear

        return linear.table_ss(
            self, speed, servo_lag=servo_lag, wheelbase_plant=wheelbase_plant, name=name
        )

    def to_tf(self, speed, *, input="eps_ref", output="eps", servo_lag=True,
              wheelbase_plant=None):  # fmt: skip
        """Transfer function of :meth:`to_ss` from ``input`` to ``output``.

        See :func:`tricycle_workbench.design.linear.table_tf`; the default is the lateral-error
        reference ``eps_ref`` [m] to the guide point's ε [m] (a measurement offset n on ε is
        ``eps_ref`` = −n; ``input="gamma_dot_dist"`` is a steering-rate disturbance [rad/s]).

        Returns
        -------
        control.TransferFunction
        """
        from tricycle_workbench.design import linear  # deferred: see to_ss

        return linear.table_tf(
            self, speed, input=input, output=output, servo_lag=servo_lag,
            wheelbase_plant=wheelbase_plant,
        )  # fmt: skip

    def to_dict(self):
        """The table as a ``tricycle-gains/1`` JSON object."""
        entries = []
        for i, v in enumerate(np.asarray(self.speeds, dtype=float)):
            entries.append(
                {
                    "speed_mps": float(v),
                    "a": float(self.a[i]),
                    "b": float(self.b[i]),
                    "c": None if self.c is None else float(self.c[i]),
                    "poles": [{"re": float(p.real), "im": float(p.imag)} for p in self.poles[i]],
                }
            )
        return {
            "schema": GAINS_SCHEMA,
            "mode": self.mode,
            "law": self.law,
            "variant": self.variant,
            "guide_point": self.guide_point,
            "guide_offset_m": float(self.guide_offset),
            "wheelbase_m": float(self.wheelbase),
            "pole_domain": self.pole_domain,
            "design": self.design,
            "entries": entries,
            **({} if self.predicted is None else {"predicted": self.predicted}),
        }


def _resolve_variant(mode, law, variant, source):
    if mode not in MODES:
        raise input_error(source, "mode", mode, "'cruise' or 'manoeuvre'")
    if law is None:
        law = "general" if variant is None else law_of(variant)
    if law not in ("general", "simple"):
        raise input_error(source, "law", law, "'general' or 'simple'")
    if mode == "manoeuvre" and law == "simple":
        raise input_error(
            source,
            "law",
            law,
            "the general law in manoeuvre mode (reverse "
            "travel: the simple law's zero-dynamics pole −v/L is unstable for "
            "v < 0 whatever a, b)",
        )
    if variant is None:
        variant = DEFAULT_VARIANT[(mode, law)]
    variant = str(variant)
    if variant not in LAWS:
        raise input_error(source, "variant", variant, f"one of {', '.join(LAWS)}")
    if law_of(variant) != law:
        raise input_error(source, "variant", variant, f"a variant of the {law} law")
    if variant not in MODE_VARIANTS[mode]:
        raise input_error(
            source, "variant", variant, f"one of {', '.join(MODE_VARIANTS[mode])} in {mode} mode"
        )
    return law, variant


def _check_speeds(mode, law, domain, speeds, source, field_name="speeds"):
    v = np.asarray(speeds, dtype=float).reshape(-1)
    if v.size == 0:
        raise input_error(source, field_name, [], "at least one speed")
    if not np.all(np.isfinite(v)):
        raise input_error(source, field_name, float(v[~np.isfinite(v)][0]), "finite speeds [m/s]")
    if law == "simple" and np.any(v < 0):
        raise input_error(source, field_name, float(np.min(v)), _ZERO_DYNAMICS)
    if mode == "cruise" and np.any(v < 0):
        raise input_error(
            source,
            field_name,
            float(np.min(v)),
            "speeds v > 0 in cruise mode (drive wheel ahead; reverse travel is manoeuvre mode)",
        )
    if domain == "time" and np.any(v == 0):
        raise input_error(
            source,
            field_name,
            0.0,
            "no v = 0 in the time domain (a ∝ 1/v², b ∝ 1/v are undefined there): use "
            "--domain distance, or leave v = 0 out",
        )
    return v


def tune(
    mode,
    law,
    variant,
    poles,
    speeds,
    robot_or_wheelbase,
    domain="time",
    *,
    design=None,
    source=None,
):
    """Tune a gain table by pole placement at every speed.

    Parameters
    ----------
    mode : str
        ``"cruise"`` or ``"manoeuvre"``.
    law : str or None
        ``"general"`` or ``"simple"``; ``None`` = the variant's law, or general.
    variant : str or None
        ``None`` = the mode's default ((12) / (20) in cruise, (11) in manoeuvre).
    poles : sequence of complex
        Requested poles in the domain's unit (see :func:`design.placement.place`).
    speeds : array_like
        Speeds [m/s]; sorted into ascending order, duplicates refused.
    robot_or_wheelbase : tricycle_workbench.plant.robot.Robot or float
        The robot (its ``wheelbase`` is used) or the wheelbase L [m].
    domain : {"time", "distance"}
        Unit of the poles: 1/s or 1/m (s = |v| μ).
    design : dict, optional
        The specification as given, recorded in the table (``unit`` and the resolved
        ``poles`` are added).
    source : str, optional
        For error messages.

    Returns
    -------
    GainTable
    """
    law, variant = _resolve_variant(mode, law, variant, source)
    if domain not in DOMAINS:
        raise input_error(source, "domain", domain, "'time' or 'distance'")
    wheelbase = getattr(robot_or_wheelbase, "wheelbase", robot_or_wheelbase)
    wheelbase = require_number(wheelbase, source or "robot", "wheelbase", lo=0.0, lo_open=True)
    p = validate_poles(law, poles, source=source)
    v = _check_speeds(mode, law, domain, speeds, source)
    order = np.argsort(v, kind="stable")
    v = v[order]
    dup = np.nonzero(np.diff(v) == 0)[0]
    if dup.size:
        raise input_error(source, "speeds", float(v[dup[0]]), "distinct speeds (duplicate)")
    a, b, c = place(variant, p, v, wheelbase, domain, source=source)
    cl = poles_of_gains(variant, a, b, c, v, wheelbase)
    spec = dict(design or {})
    spec["unit"] = POLE_UNITS[domain]
    spec["poles"] = [{"re": float(x.real), "im": float(x.imag)} for x in p]
    guide = guide_point_of(variant)
    return GainTable(
        mode=mode,
        law=law,
        variant=variant,
        guide_point=guide,
        guide_offset=wheelbase if guide == "C" else 0.0,
        wheelbase=wheelbase,
        pole_domain=domain,
        design=spec,
        speeds=v,
        a=a,
        b=b,
        c=c,
        poles=cl,
    )


def _choice(obj, source, name, choices):
    value = obj[name]
    if value not in choices:
        raise input_error(source, name, value, " or ".join(repr(c) for c in choices))
    return value


def _check_design(design, source, domain, law):
    check_fields(design, source, optional=_DESIGN_KEYS, where="design")
    unit = design.get("unit")
    if unit is not None and unit != POLE_UNITS[domain]:
        raise input_error(
            source, "design.unit", unit, f"{POLE_UNITS[domain]!r} (pole_domain is {domain!r})"
        )
    for key in ("zeta", "wn", "real_ratio", "settling"):
        if key in design and design[key] is not None:
            require_number(design[key], source, f"design.{key}", lo=0.0, lo_open=True)
    if "poles" in design:
        p = _pole_list(design["poles"], source, "design.poles")
        validate_poles(law, p, source=source, field="design.poles")
    if "optimize" in design:
        check_optimize_record(design["optimize"], source)
    return design


def _pole_list(items, source, where):
    if not isinstance(items, list) or not items:
        raise input_error(source, where, items, 'a non-empty list of {"re": .., "im": ..}')
    out = []
    for k, item in enumerate(items):
        check_fields(item, source, required=("re", "im"), where=f"{where}[{k}]")
        re = require_number(item["re"], source, f"{where}[{k}].re")
        im = require_number(item["im"], source, f"{where}[{k}].im")
        out.append(complex(re, im))
    return out


def gain_table_from_dict(obj, source):
    """Build a :class:`GainTable` from a ``tricycle-gains/1`` object, validating everything.

    Checks: schema and fields (no missing or unknown key, also inside ``design`` and every
    entry); mode / law / variant / guide point / guide offset consistency; wheelbase > 0;
    entries non-empty, sorted by speed, no duplicate speed; every number finite; v = 0 only in
    the distance domain (where all gains must be 0); sign rules: general law a > 0, c > 0, b of
    the sign of v; simple law v ≥ 0, a > 0, b > 0, c null; cruise v ≥ 0; three poles per entry.

    Parameters
    ----------
    obj : dict
        Parsed JSON.
    source : str
        File name for messages.

    Returns
    -------
    GainTable

    Raises
    ------
    TricycleInputError
        Naming the file, the field and the value.
    """
    check_fields(obj, source, required=GAINS_REQUIRED, optional=("_comment", "predicted"))
    if obj["schema"] != GAINS_SCHEMA:
        raise input_error(source, "schema", obj["schema"], repr(GAINS_SCHEMA))
    mode = _choice(obj, source, "mode", MODES)
    law = _choice(obj, source, "law", ("general", "simple"))
    variant = _choice(obj, source, "variant", tuple(LAWS))
    if law_of(variant) != law:
        raise input_error(source, "variant", variant, f"a variant of the {law} law")
    if variant not in MODE_VARIANTS[mode]:
        raise input_error(
            source, "variant", variant, f"one of {', '.join(MODE_VARIANTS[mode])} in {mode} mode"
        )
    guide = _choice(obj, source, "guide_point", ("C", "O"))
    if guide != guide_point_of(variant):
        raise input_error(
            source, "guide_point", guide, f"{guide_point_of(variant)!r} for variant ({variant})"
        )
    lo_wb, hi_wb = ROBOT_RANGES["wheelbase_m"][:2]
    wheelbase = require_number(obj["wheelbase_m"], source, "wheelbase_m", lo=lo_wb, hi=hi_wb)
    offset = require_number(obj["guide_offset_m"], source, "guide_offset_m")
    want = wheelbase if guide == "C" else 0.0
    if abs(offset - want) > 1e-9 * wheelbase:
        raise input_error(
            source,
            "guide_offset_m",
            offset,
            f"{want:g} (guide point {guide}, wheelbase_m = {wheelbase:g})",
        )
    domain = _choice(obj, source, "pole_domain", DOMAINS)
    design = obj["design"]
    _check_design(design, source, domain, law)
    entries = obj["entries"]
    if not isinstance(entries, list) or not entries:
        raise input_error(source, "entries", entries, "a non-empty list of entries")
    n = len(entries)
    speeds, a, b = np.empty(n), np.empty(n), np.empty(n)
    c = np.empty(n) if law == "general" else None
    poles = np.empty((n, 3), dtype=complex)
    for i, e in enumerate(entries):
        where = f"entries[{i}]"
        check_fields(e, source, required=("speed_mps", "a", "b", "c", "poles"), where=where)
        v = require_range(
            e["speed_mps"], source, f"{where}.speed_mps", -MAX_SPEED, MAX_SPEED, unit="m/s"
        )
        if i and v <= speeds[i - 1]:
            what = (
                "a distinct speed (duplicate)"
                if v == speeds[i - 1]
                else (f"entries sorted by speed (previous speed_mps = {speeds[i - 1]:g})")
            )
            raise input_error(source, f"{where}.speed_mps", v, what)
        speeds[i] = v
        gain = dict(lo=-MAX_GAIN, hi=MAX_GAIN, why="design.placement.MAX_GAIN")
        a[i] = require_range(e["a"], source, f"{where}.a", **gain)
        b[i] = require_range(e["b"], source, f"{where}.b", **gain)
        if law == "simple":
            if e["c"] is not None:
                raise input_error(source, f"{where}.c", e["c"], "null for the simple law")
        else:
            c[i] = require_range(e["c"], source, f"{where}.c", **gain)
        p = _pole_list(e["poles"], source, f"{where}.poles")
        if len(p) != 3:
            raise input_error(source, f"{where}.poles", len(p), "3 closed-loop poles")
        poles[i] = p
        _sign_rules(source, where, mode, law, domain, v, a[i], b[i], None if c is None else c[i])
    _check_poles(source, variant, speeds, a, b, c, wheelbase, poles)
    return GainTable(
        mode=mode,
        law=law,
        variant=variant,
        guide_point=guide,
        guide_offset=offset,
        wheelbase=wheelbase,
        pole_domain=domain,
        design=design,
        speeds=speeds,
        a=a,
        b=b,
        c=c,
        poles=poles,
        predicted=(
            None if "predicted" not in obj else check_predicted(obj["predicted"], source, speeds)
        ),
    )


def _check_poles(source, variant, speeds, a, b, c, wheelbase, poles):
    """Refuse an entry whose recorded poles are not those of its a, b, c (relative 1e-6).

    The poles are matched in any order; an entry also passes when the characteristic
    polynomials of the recorded and recomputed poles agree to 1e-6 (a multiple root is
    ill-conditioned: its computed copies may differ by more than 1e-6 while being exact).
    """
    want = poles_of_gains(variant, a, b, c, speeds, wheelbase)
    scale = np.maximum(np.max(np.abs(want), axis=1), 1e-300)
    err = np.min(np.max(np.abs(poles[:, None, :] - want[:, _PERMS]), axis=2), axis=1)
    for i in np.flatnonzero(~(err <= POLES_RTOL * scale)):
        pw, ph = np.poly(want[i]).real, np.poly(poles[i])
        cscale = max(float(np.max(np.abs(pw))), 1e-300)
        if np.all(np.isfinite(ph)) and np.max(np.abs(ph - pw)) <= POLES_RTOL * cscale:
            continue
        shown = [f"{complex(p):.6g}" for p in poles[i]]
        exp = ", ".join(f"{complex(p):.6g}" for p in want[i])
        raise input_error(
            source, f"entries[{int(i)}].poles", shown,
            f"the closed-loop poles of its a, b, c at v = {speeds[i]:g} m/s: {exp} (to a "
            f"relative {POLES_RTOL:g}; a hand-edited entry needs its poles recomputed)",
        )


def _sign_rules(source, where, mode, law, domain, v, a, b, c):
    if v == 0:
        if domain == "time":
            raise input_error(
                source,
                f"{where}.speed_mps",
                v,
                "v ≠ 0 in the time domain (gains "
                "are undefined at v = 0; only distance-domain tables have v = 0)",
            )
        for name, g in (("a", a), ("b", b), ("c", c)):
            if g is not None and g != 0:
                raise input_error(
                    source,
                    f"{where}.{name}",
                    g,
                    "0 at v = 0 (distance-domain gains vanish at standstill)",
                )
        return
    if law == "simple" and v < 0:
        raise input_error(source, f"{where}.speed_mps", v, _ZERO_DYNAMICS)
    if mode == "cruise" and v < 0:
        raise input_error(source, f"{where}.speed_mps", v, "v > 0 in cruise mode")
    if a <= 0:
        raise input_error(source, f"{where}.a", a, "a > 0 (Routh–Hurwitz (18)/(19))")
    if law == "simple":
        if b <= 0:
            raise input_error(source, f"{where}.b", b, "b > 0 for the simple law")
        return
    if c <= 0:
        raise input_error(source, f"{where}.c", c, "c > 0 (Routh–Hurwitz (18)/(19))")
    if v > 0 and b <= 0:
        raise input_error(source, f"{where}.b", b, f"b > 0 at v = {v:g} > 0 ((18))")
    if v < 0 and b >= 0:
        raise input_error(source, f"{where}.b", b, f"b < 0 at v = {v:g} < 0 ((19))")


def load_gain_table(path):
    """Load and validate a ``tricycle-gains/1`` file (see :func:`gain_table_from_dict`).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    GainTable
    """
    src = str(path)
    if Path(path).suffix.lower() != ".json":
        raise input_error(src, None, Path(path).suffix, "a .json gain table (tricycle-gains/1)")
    return gain_table_from_dict(load_json(path, GAINS_SCHEMA), src)


def require_matching_wheelbase(table, robot, source, *, rel_tol=1e-9):
    """Refuse a table tuned for another wheelbase than the robot's (SPEC §10).

    Parameters
    ----------
    table : GainTable
    robot : tricycle_workbench.plant.robot.Robot or float
        The robot or its wheelbase [m].
    source : str
        The table's file name, for the message.
    rel_tol : float
        Relative tolerance.
    """
    wb = float(getattr(robot, "wheelbase", robot))
    if abs(table.wheelbase - wb) > rel_tol * max(abs(wb), abs(table.wheelbase)):
        raise input_error(
            source,
            "wheelbase_m",
            table.wheelbase,
            f"the robot's wheelbase {wb:g} m (the gains a, b and ε_C depend on L; "
            "re-tune for this robot)",
        )
