"""Safe file input and output shared by every package.

Owns atomic writes (temporary file in the destination folder, then ``os.replace``) and the
strict JSON loader (no NaN or infinity literals, a top-level object, a matching ``schema``
field). Nothing here uses pickle, eval or unsafe YAML.
"""

import json
import math
import os
import tempfile
from pathlib import Path

from plant.errors import TricycleInputError, input_error

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "check_fields",
    "dumps_json",
    "load_json",
    "require_number",
]


def atomic_write_bytes(path, data):
    """Write ``data`` to ``path`` atomically: readers see the old file or the new one.

    Parameters
    ----------
    path : str or Path
        Destination file; its folder is created if needed.
    data : bytes
        Content.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path, text):
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def dumps_json(obj):
    """Serialise ``obj`` as indented JSON, refusing NaN and infinity."""
    return json.dumps(obj, indent=2, allow_nan=False) + "\n"


def _reject_constant(name):
    raise ValueError(f"non-finite number {name} is not allowed")


def load_json(path, schema=None, *, text=None):
    """Load a JSON object from a file, strictly.

    Parameters
    ----------
    path : str or Path
        File to read (also used in messages when ``text`` is given).
    schema : str or sequence of str, optional
        Accepted value(s) of the top-level ``schema`` field.
    text : str, optional
        Content to parse instead of reading ``path``.

    Returns
    -------
    dict
        The parsed object.

    Raises
    ------
    TricycleInputError
        Unreadable file, invalid JSON (with line and column), NaN/Infinity literals, a
        top-level value that is not an object, or a wrong ``schema``.
    """
    src = str(path)
    if text is None:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except FileNotFoundError:
            raise TricycleInputError(f"{src}: file not found", source=src) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise TricycleInputError(f"{src}: cannot read: {exc}", source=src) from None
    try:
        obj = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise TricycleInputError(
            f"{src}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}",
            source=src,
        ) from None
    except ValueError as exc:
        raise TricycleInputError(f"{src}: {exc}", source=src) from None
    if not isinstance(obj, dict):
        raise input_error(src, None, type(obj).__name__, "a JSON object at the top level")
    if schema is not None:
        accepted = (schema,) if isinstance(schema, str) else tuple(schema)
        if obj.get("schema") not in accepted:
            raise input_error(src, "schema", obj.get("schema"), " or ".join(map(repr, accepted)))
    return obj


def check_fields(obj, source, required=(), optional=(), where=None):
    """Refuse missing and unknown keys of a JSON object.

    Parameters
    ----------
    obj : dict
        The object.
    source : str
        File name, for messages.
    required, optional : iterable of str
        Keys that must / may appear.
    where : str, optional
        Path of ``obj`` inside the file (e.g. ``"entries[3]"``), for messages.
    """
    if not isinstance(obj, dict):
        raise input_error(source, where, obj, "a JSON object")
    prefix = f"{where}." if where else ""
    for key in required:
        if key not in obj:
            raise TricycleInputError(
                f"{source}: missing field '{prefix}{key}'", source=source, field=prefix + key
            )
    known = set(required) | set(optional)
    for key in obj:
        if key not in known:
            raise TricycleInputError(
                f"{source}: unknown field '{prefix}{key}' (expected one of "
                f"{', '.join(sorted(known))}; a typo?)",
                source=source,
                field=prefix + key,
                value=key,
            )


def require_number(value, source, field, *, lo=None, hi=None, lo_open=False, allow_none=False):
    """Return ``value`` as a finite float, or raise a precise error.

    Parameters
    ----------
    value : object
        Candidate (booleans are refused).
    source, field : str
        For messages.
    lo, hi : float, optional
        Bounds; ``lo`` is exclusive when ``lo_open``.
    allow_none : bool
        Accept ``None`` (returned unchanged).
    """
    if value is None and allow_none:
        return None
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value <= hi
    if not ok:
        parts = ["a finite number"]
        if lo is not None:
            parts.append(f"{'>' if lo_open else '>='} {lo}")
        if hi is not None:
            parts.append(f"<= {hi}")
        raise input_error(
            source, field, value, " ".join(parts) + (" or null" if allow_none else "")
        )
    return float(value)
