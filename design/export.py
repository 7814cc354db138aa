"""Export of gain tables: JSON (``tricycle-gains/1``), CSV, a C header for the controller, and
the human-readable text that ``tricycle tune`` prints without ``-o`` (:func:`table_text`).

Every exported file carries its provenance (:func:`provenance`: the source table's SHA-256,
schema, mode, law, variant, guide point and offset, wheelbase, pole domain, speed range, the
robot limits, the law options and the tool version) and the law's equation with units
(:func:`law_comment_lines`): in the C files as a comment, in the CSV as leading
``# key: value`` lines (values in JSON; :func:`design.export_read.read_csv_export` reads them
back), in the JSON in the ``_comment`` field the format reserves for humans (the file still
loads as a gain table). Numbers are written
with the shortest representation that round-trips (Python's ``repr``). The complete law as C
(``.c`` + ``.h``) is :mod:`design.codegen`.

Owns the writers and the C implementation of the SPEC §10 schedule rule. The header defines
``<prefix>_N`` (an enum constant), ``<prefix>_speed_mps[]``, ``<prefix>_a[]``, ``<prefix>_b[]``,
``<prefix>_c[]`` (zeros for the simple law, whose ``<prefix>_HAS_C`` is 0) and
``static inline void <prefix>_gains(double speed_mps, double *a, double *b, double *c)``, the
same arithmetic as :func:`design.gains.schedule_arrays`. Default prefix: ``tricycle_<mode>``.
Every write is atomic.
"""

import hashlib
import json
import math
import re
from importlib import metadata
from pathlib import Path

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import atomic_write_text, dumps_json
from tricycle_workbench.design.guidance_law import GAIN_UNITS, LAW_EQUATIONS

__all__ = [
    "FORMATS",
    "LAW_OPTIONS",
    "c_header",
    "csv_text",
    "json_text",
    "law_comment_lines",
    "num",
    "provenance",
    "schedule_c",
    "table_text",
    "tool_version",
    "write_gain_table",
]

#: The law options the exported C is generated with: the controller's defaults
#: (``validation.controllers.LawParams``; a test checks that they agree).
LAW_OPTIONS = {
    "exact": True,
    "feedforward": True,
    "references": "path",
    "curvature_compensation": False,
    "reverse_speed_tolerance_mps": 0.01,
}

FORMATS = {".json": "json", ".csv": "csv", ".h": "h"}
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def num(x):
    """A finite float as its shortest round-trip text (``repr``), usable as a C literal."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite number {x!r} in an export")
    return repr(x)


def tool_version():
    """``tricycle-workbench <version>`` (the installed distribution's)."""
    try:
        return f"tricycle-workbench {metadata.version('tricycle-workbench')}"
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "tricycle-workbench (version unknown)"


def provenance(table, *, source=None, source_bytes=None, robot=None):
    """Where an export comes from: a JSON-ready dict (the same fields in every format).

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
    source : str, optional
        The table's file name (``None`` when the table was tuned in memory).
    source_bytes : bytes, optional
        The file's bytes, hashed with SHA-256.
    robot : tricycle_workbench.plant.robot.Robot, optional
        The robot whose limits the export saturates to (``None``: not recorded).
    """
    speeds = np.asarray(table.speeds, dtype=float)
    out = {
        "source": source,
        "source_sha256": None if source_bytes is None else hashlib.sha256(source_bytes).hexdigest(),
        "schema": table.to_dict()["schema"],
        "mode": table.mode,
        "law": table.law,
        "variant": table.variant,
        "guide_point": table.guide_point,
        "guide_offset_m": float(table.guide_offset),
        "wheelbase_m": float(table.wheelbase),
        "pole_domain": table.pole_domain,
        "entries": len(table),
        "speed_range_mps": [float(speeds.min()), float(speeds.max())],
        "robot": None,
        "law_options": dict(LAW_OPTIONS),
        "gate": None,
        "tool": tool_version(),
    }
    if robot is not None:
        out["robot"] = {
            "wheelbase_m": float(robot.wheelbase),
            "steer_max_rad": float(robot.steer_max),
            "steer_rate_max_radps": float(robot.steer_rate_max),
            "control_period_s": float(robot.control_period),
        }
    return out


def law_comment_lines(table):
    """The law the table's gains are for, its feedforward, the signals and the units."""
    eq, ff = LAW_EQUATIONS[table.variant]
    units = ", ".join(f"{k} [{v}]" for k, v in GAIN_UNITS.items())
    return [
        eq,
        ff,
        "u = commanded steering rate [rad/s]; eps = lateral error of the guide point [m], left of "
        "the chassis-forward direction positive; xi = psi - theta_p [rad]; gamma [rad]; "
        "v [m/s] signed; kappa [1/m]; l = guide offset, L = wheelbase [m]",
        f"gains: {units}; scheduled on the measured speed (rule below)",
        "saturation: u clipped to +-steer_rate_max and to [(-steer_max - gamma)/T, "
        "(steer_max - gamma)/T] (the rate limit wins)",
    ]


def _prov_lines(table, prov):
    prov = provenance(table) if prov is None else prov
    lines = [f"{k}: {json.dumps(v, ensure_ascii=False)}" for k, v in prov.items()]
    lines += [f"equation: {json.dumps(x, ensure_ascii=False)}" for x in law_comment_lines(table)]
    return lines


def json_text(table, prov=None):
    """The table as ``tricycle-gains/1`` JSON text; with ``prov``, in ``_comment``."""
    d = table.to_dict()
    if prov is not None:
        d["_comment"] = {
            "provenance": prov,
            "law": law_comment_lines(table),
            "gain_units": dict(GAIN_UNITS),
        }
    return dumps_json(d)


_CSV_KEYS = ("provenance", "design")


def csv_text(table, prov=None):
    """The table as CSV: ``#`` provenance lines, then one header line and one row per entry.

    The leading lines are ``# key: value`` with the value in JSON: the :func:`provenance`
    fields (``provenance`` when ``prov`` is None: the table's own fields), the law lines and
    the ``design`` object, so that :func:`design.export_read.read_csv_export` rebuilds the
    table exactly.
    Columns: ``speed_mps,a,b,c,pole1_re,pole1_im,pole2_re,pole2_im,pole3_re,pole3_im`` (poles
    in 1/s; ``c`` empty for the simple law). Numbers are written with ``repr`` (round trip).
    """
    k = table.poles.shape[1]
    head = ["speed_mps", "a", "b", "c"]
    for i in range(1, k + 1):
        head += [f"pole{i}_re", f"pole{i}_im"]
    lines = [f"# {x}" for x in _prov_lines(table, prov)]
    lines.append(f"# design: {json.dumps(table.design, ensure_ascii=False)}")
    lines.append(",".join(head))
    for i, v in enumerate(table.speeds):
        row = [repr(float(v)), repr(float(table.a[i])), repr(float(table.b[i]))]
        row.append("" if table.c is None else repr(float(table.c[i])))
        for p in table.poles[i]:
            row += [repr(float(p.real)), repr(float(p.imag))]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def _fmt_pole(p):
    if p.imag == 0:
        return f"{p.real:.6g}"
    return f"{p.real:.6g}{p.imag:+.6g}j"


def table_text(table):
    """Human-readable text of a gain table (what ``tricycle tune`` prints without ``-o``).

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable

    Returns
    -------
    str
        Three ``#`` header lines (mode, law, variant, guide point, wheelbase; the design poles;
        the column names), then one line per entry: speed, a, b, c (``-`` for the simple law)
        and the closed-loop poles [1/s].
    """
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


def _array(name, values):
    body = ",\n".join(f"    {num(x)}" for x in values)
    return f"static const double {name}[{len(values)}] = {{\n{body}\n}};\n"


def _check_prefix(prefix):
    if not isinstance(prefix, str) or not _IDENT.match(prefix):
        raise input_error("--prefix", None, prefix, "a C identifier ([A-Za-z_][A-Za-z0-9_]*)")
    return prefix


SCHEDULE_RULE = (
    "Schedule rule (SPEC 10): linear in v between neighbouring entries of the same direction,",
    "never across v = 0; beyond the last entry of a direction and between zero and the entry",
    "nearest zero the nearest entry is held; v = 0 uses the forward side; a direction without",
    "entries holds the entry nearest zero; a NaN speed gives NaN gains.",
)


def c_comment(table, prov, title):
    """The ``/* ... */`` block at the top of every exported C file."""
    lines = [title, "", *_prov_lines(table, prov), "", *SCHEDULE_RULE]
    body = "\n".join(f" * {x}".rstrip() for x in lines)
    return f"/*\n{body.replace('*/', '* /')}\n */\n"


def schedule_c(table, p, storage="static inline"):
    """C99 of the table's arrays and ``P_gains`` (the schedule rule), prefix ``p``."""
    n = len(table)
    c_vals = [0.0] * n if table.c is None else list(table.c)
    return f"""enum {{ {p}_N = {n}, {p}_HAS_C = {0 if table.c is None else 1} }};
static const double {p}_wheelbase_m = {num(table.wheelbase)};

{_array(f"{p}_speed_mps", table.speeds)}
{_array(f"{p}_a", table.a)}
{_array(f"{p}_b", table.b)}
{_array(f"{p}_c", c_vals)}
{storage} void {p}_gains(double speed_mps, double *a, double *b, double *c)
{{
    int lo = 0, hi = {p}_N - 1, j;
    double t;
    if (speed_mps != speed_mps) {{ /* NaN */
        *a = speed_mps; *b = speed_mps; *c = speed_mps;
        return;
    }}
    if (speed_mps >= 0.0) {{ /* forward side: entries with speed >= 0 */
        while (lo < {p}_N && {p}_speed_mps[lo] < 0.0) lo++;
        if (lo == {p}_N) lo = 0;
    }} else {{ /* reverse side: entries with speed <= 0 */
        while (hi >= 0 && {p}_speed_mps[hi] > 0.0) hi--;
        if (hi < 0) hi = {p}_N - 1;
    }}
    if (speed_mps <= {p}_speed_mps[lo]) {{
        *a = {p}_a[lo]; *b = {p}_b[lo]; *c = {p}_c[lo];
        return;
    }}
    if (speed_mps >= {p}_speed_mps[hi]) {{
        *a = {p}_a[hi]; *b = {p}_b[hi]; *c = {p}_c[hi];
        return;
    }}
    j = lo;
    while ({p}_speed_mps[j + 1] <= speed_mps) j++;
    t = (speed_mps - {p}_speed_mps[j]) / ({p}_speed_mps[j + 1] - {p}_speed_mps[j]);
    *a = {p}_a[j] + t * ({p}_a[j + 1] - {p}_a[j]);
    *b = {p}_b[j] + t * ({p}_b[j + 1] - {p}_b[j]);
    *c = {p}_c[j] + t * ({p}_c[j + 1] - {p}_c[j]);
}}
"""


def c_header(table, prefix=None, prov=None):
    """A self-contained C99 header with the table and its schedule function.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
    prefix : str, optional
        C identifier prefix; default ``tricycle_<mode>``.
    prov : dict, optional
        :func:`provenance` (default: the table's own fields, no source file).

    Returns
    -------
    str
    """
    prefix = f"tricycle_{table.mode}" if prefix is None else prefix
    p = _check_prefix(prefix)
    guard = f"{prefix.upper()}_GAINS_H"
    law_note = (
        "simple law: c is unused (the law's gamma term is -(b + v/L) gamma); c[] holds 0"
        if table.c is None
        else "general law: gains a, b, c"
    )
    title = (
        "Generated by tricycle-workbench (tricycle export / tune): do not edit by hand. Gain "
        f"table and schedule; {law_note}."
    )
    return f"""{c_comment(table, prov, title)}#ifndef {guard}
#define {guard}

{schedule_c(table, p)}
#endif /* {guard} */
"""


def write_gain_table(table, path, fmt=None, prefix=None, prov=None):
    """Write a gain table atomically, in the format given by ``fmt`` or the file suffix.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
    path : str or Path
        Destination (``.json``, ``.csv`` or ``.h``).
    fmt : {"json", "csv", "h"}, optional
        Overrides the suffix.
    prefix : str, optional
        C prefix (``.h`` only); default ``tricycle_<mode>``.
    prov : dict, optional
        :func:`provenance` to embed (JSON: in ``_comment``; CSV and C: always, default the
        table's own fields).

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    if fmt is None:
        fmt = FORMATS.get(path.suffix.lower())
        if fmt is None:
            raise input_error("-o", None, str(path), "a file name ending in .json, .csv or .h")
    if fmt not in FORMATS.values():
        raise input_error("--format", None, fmt, "json, csv or h")
    if fmt == "json":
        text = json_text(table, prov)
    elif fmt == "csv":
        text = csv_text(table, prov)
    else:
        text = c_header(table, prefix, prov)
    atomic_write_text(path, text)
    return path
