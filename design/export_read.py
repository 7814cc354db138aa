"""Readers of the exports of :mod:`design.export` (their round trips).

Owns :func:`read_csv_export`. A separate module so that :mod:`design.export`, which ``tricycle
tune`` imports when its parser is built, does not pull in :mod:`design.gains` (sympy).
"""

import json

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design.gains import gain_table_from_dict

__all__ = ["read_csv_export"]


def read_csv_export(text, source="CSV export"):
    """Read a CSV written by :func:`csv_text` back: ``(provenance dict, GainTable)``.

    The table is rebuilt through :func:`design.gains.gain_table_from_dict`, so it is validated
    like a JSON table.
    """
    meta, rows, law = {}, [], []
    lines = text.splitlines()
    body = [ln for ln in lines if not ln.startswith("# ")]
    for ln in lines:
        if ln.startswith("# "):
            key, _, value = ln[2:].partition(": ")
            if key == "equation":
                law.append(json.loads(value))
            else:
                meta[key] = json.loads(value)
    if not body:
        raise input_error(source, None, "no header line", "a CSV export of a gain table")
    head = body[0].split(",")
    for ln in body[1:]:
        rows.append(dict(zip(head, ln.split(","), strict=True)))
    k = (len(head) - 4) // 2
    entries = []
    for r in rows:
        entries.append(
            {
                "speed_mps": float(r["speed_mps"]),
                "a": float(r["a"]),
                "b": float(r["b"]),
                "c": None if r["c"] == "" else float(r["c"]),
                "poles": [
                    {"re": float(r[f"pole{i}_re"]), "im": float(r[f"pole{i}_im"])}
                    for i in range(1, k + 1)
                ],
            }
        )
    obj = {key: meta[key] for key in ("schema", "mode", "law", "variant", "guide_point")}
    obj.update(
        guide_offset_m=meta["guide_offset_m"],
        wheelbase_m=meta["wheelbase_m"],
        pole_domain=meta["pole_domain"],
        design=meta["design"],
        entries=entries,
    )
    meta["equation"] = law
    return meta, gain_table_from_dict(obj, source)
