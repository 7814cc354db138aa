"""``tricycle export``: a gated gain table for the vehicle controller (issue 14).

Reads a ``tricycle-gains/1`` table (the JSON that ``tricycle check`` passed; never re-tunes) and
writes, by the suffix of ``-o``: ``.h`` the gain arrays and the schedule rule, ``.c`` the
complete law as C99 (``F.c`` and ``F.h`` side by side, generated with CasADi by
:mod:`tricycle_workbench.design.codegen`), ``.csv`` the entries, ``.json`` the table. Every
output carries the provenance (:func:`tricycle_workbench.design.export.provenance`) and the
law's equation. CasADi and the design modules are imported in the handler.
"""

from pathlib import Path

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import check_output
from tricycle_workbench.validation.cli._options import HelpFormatter

__all__ = ["register"]

_SUFFIXES = (".h", ".c", ".csv", ".json")


def register(subparsers):
    """Add the ``export`` sub-command to ``subparsers``; returns its parser."""
    p = subparsers.add_parser(
        "export",
        help="export a gain table for the vehicle controller (C law, C header, CSV, JSON)",
        description=(
            "Export a tricycle-gains/1 table (the file `tricycle check` gated, never re-tuned) "
            "for the vehicle controller. -o F.c writes the complete guidance law as C99 "
            "(F.c and F.h: schedule, law, feedforward, saturation; generated with CasADi from "
            "the law the Python controller runs); F.h the gain arrays and schedule; F.csv and "
            "F.json the entries. Every output carries the provenance (the table's SHA-256, "
            "mode, law, variant, guide point, wheelbase, domain, robot limits, tool version) "
            "and the law's equation."
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument("table", help="gain table (tricycle-gains/1 JSON)")
    p.add_argument("-o", "--out", required=True, help="output file: .h, .c (+ .h), .csv, .json")
    p.add_argument("--robot", default=None, help="robot file (default: the embedded robot)")
    p.add_argument("--prefix", default=None, help="C identifier prefix (tricycle_<mode>)")
    p.add_argument(
        "--gate",
        action="store_true",
        help="first run the stability gate of `tricycle check` (default thresholds, this "
        "robot); exit 1 and write nothing when it fails; recorded in the provenance "
        "(default: off)",
    )
    p.set_defaults(func=_handler)
    return p


def _handler(args):
    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix not in _SUFFIXES:
        raise input_error("-o", None, args.out, "a file name ending in .h, .c, .csv or .json")
    check_output(args.out, "-o")
    if suffix == ".c":
        check_output(str(out.with_suffix(".h")), "-o")
    from tricycle_workbench.core.fileio import atomic_write_text
    from tricycle_workbench.design import codegen, export
    from tricycle_workbench.design.gains import load_gain_table, require_matching_wheelbase
    from tricycle_workbench.plant.robot import load_robot

    table = load_gain_table(args.table)
    robot = load_robot(args.robot)
    require_matching_wheelbase(table, robot, args.table)
    prov = export.provenance(
        table, source=Path(args.table).name, source_bytes=Path(args.table).read_bytes(),
        robot=robot,
    )  # fmt: skip
    if args.gate:
        from tricycle_workbench.design.check import check_table

        report = check_table(table, robot, source=args.table)
        if not report.passed:
            print(report.to_text(verbose=False))
            print(f"\nnot exported: {args.table} fails the stability gate (exit 1)")
            return 1
        prov["gate"] = "passed (tricycle check, default thresholds, this robot)"
    if suffix == ".c":
        c_text, h_text = codegen.law_c(table, robot, out.stem, args.prefix, prov)
        atomic_write_text(out.with_suffix(".h"), h_text)
        atomic_write_text(out, c_text)
        written = [str(out), str(out.with_suffix(".h"))]
    else:
        fmt = {".h": "h", ".csv": "csv", ".json": "json"}[suffix]
        export.write_gain_table(table, out, fmt, args.prefix, prov)
        written = [str(out)]
    print(
        f"exported {args.table} (sha256 {prov['source_sha256'][:12]}…, {table.mode}, "
        f"variant ({table.variant})) to {', '.join(written)}"
    )
    return 0
