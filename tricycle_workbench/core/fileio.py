"""Safe file input and output shared by every package.

Owns atomic writes (temporary file in the destination folder, then ``os.replace``), the
strict, bounded JSON loader (no NaN or infinity literals, a top-level object, a matching
``schema`` field, at most :data:`MAX_JSON_DEPTH` levels of nesting and
:data:`MAX_INT_DIGITS` digits per integer literal) and the strict CSV reader used by every log
and command file (header with known columns, rows of the header's width, fields of at most
:data:`MAX_CSV_FIELD` characters, finite numbers, sorted times; every error names the file,
the line, the column and the value). Only regular files of at most :data:`MAX_FILE_BYTES`
bytes are read. Nothing here uses pickle, eval or unsafe YAML.
"""

import csv
import io
import json
import math
import os
import stat
import tempfile
from pathlib import Path

import numpy as np

from tricycle_workbench.core.errors import TricycleInputError, input_error

__all__ = [
    "MAX_CSV_FIELD",
    "MAX_FILE_BYTES",
    "MAX_INT_DIGITS",
    "MAX_JSON_DEPTH",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_csv_times",
    "check_fields",
    "check_output",
    "csv_error",
    "csv_numbers",
    "dumps_json",
    "load_json",
    "read_csv_table",
    "require_number",
    "require_range",
]

#: Largest input file read [bytes] (a day of 1 kHz logs is well below it).
MAX_FILE_BYTES = 256 * 1024 * 1024
#: Deepest nesting of JSON arrays and objects accepted (our formats use at most 5).
MAX_JSON_DEPTH = 64
#: Most digits in a JSON integer literal (keeps every integer representable as a float).
MAX_INT_DIGITS = 300
#: Longest CSV field [characters].
MAX_CSV_FIELD = 4096


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path, data):
    """Write ``data`` to ``path`` atomically: readers see the old file or the new one.

    The file gets the permissions of any new file (0666 less the umask), not the private
    mode of the temporary file it is written through.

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
        os.fchmod(fd, 0o666 & ~_umask())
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


def check_output(path, source, *, folder=False):
    """Refuse, before any work, an output location that cannot be written.

    Parameters
    ----------
    path : str or Path
        The output file (or folder, with ``folder``).
    source : str
        The option or argument that gave it, for messages (e.g. ``"-o"``).
    folder : bool
        ``path`` is a folder to create or fill (else a file to create or replace).

    Raises
    ------
    TricycleInputError
        An empty name; a file where a folder is wanted or the other way round; a path through
        an existing file; a location that is not writable.
    """
    kind = "folder" if folder else "file"
    if str(path) == "":
        raise input_error(source, None, "", f"a {kind} name")
    p = Path(path)
    if folder and p.exists() and not p.is_dir():
        raise input_error(source, None, str(path), "a folder (it is an existing file)")
    if not folder and p.is_dir():
        raise input_error(source, None, str(path), "a file name (it is an existing folder)")
    anc = p if folder else p.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise input_error(source, None, str(path), f"a path through folders ({anc} is a file)")
    target = p if p.exists() else anc
    if not os.access(target, os.W_OK) or not os.access(anc, os.W_OK | os.X_OK):
        raise input_error(source, None, str(path), f"a writable location ({target} is not)")


def atomic_write_text(path, text):
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def dumps_json(obj):
    """Serialise ``obj`` as indented JSON, refusing NaN and infinity."""
    return json.dumps(obj, indent=2, allow_nan=False) + "\n"


def _reject_constant(name):
    raise ValueError(f"non-finite number {name} is not allowed")


def _read_text(path, encoding="utf-8"):
    src = str(path)
    try:
        with open(path, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise TricycleInputError(
                    f"{src}: not a regular file (a folder, device or pipe), expected a file",
                    source=src,
                )
            data = fh.read(MAX_FILE_BYTES + 1)
        if len(data) > MAX_FILE_BYTES:
            raise TricycleInputError(
                f"{src}: larger than {MAX_FILE_BYTES} bytes, expected a smaller file",
                source=src,
            )
        return data.decode(encoding)
    except FileNotFoundError:
        raise TricycleInputError(f"{src}: file not found", source=src) from None
    except IsADirectoryError:
        raise TricycleInputError(
            f"{src}: not a regular file (a folder, device or pipe), expected a file", source=src
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TricycleInputError(f"{src}: cannot read: {exc}", source=src) from None


class _LongInt(str):
    """An integer literal of more than :data:`MAX_INT_DIGITS` digits (reported with its field)."""


def _parse_int(literal):
    if len(literal.lstrip("-")) > MAX_INT_DIGITS:
        return _LongInt(literal)
    return int(literal)


def _check_tree(obj, src):
    """Refuse nesting deeper than :data:`MAX_JSON_DEPTH` and over-long integers, by field."""
    stack = [(obj, "", 1)]
    while stack:
        node, where, depth = stack.pop()
        if isinstance(node, _LongInt):
            raise input_error(
                src, where or None, f"<integer of {len(node.lstrip('-'))} digits>",
                f"a number of at most {MAX_INT_DIGITS} digits",
            )
        if isinstance(node, (dict, list)):
            if depth > MAX_JSON_DEPTH:
                raise input_error(
                    src, where or None, f"<{type(node).__name__} nested {depth} deep>",
                    f"at most {MAX_JSON_DEPTH} levels of nesting",
                )
            items = node.items() if isinstance(node, dict) else enumerate(node)
            for key, value in items:
                sub = f"{where}[{key}]" if isinstance(node, list) else (
                    f"{where}.{key}" if where else str(key)
                )
                stack.append((value, sub, depth + 1))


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
        text = _read_text(path)
    try:
        obj = json.loads(text, parse_constant=_reject_constant, parse_int=_parse_int)
    except RecursionError:
        raise TricycleInputError(
            f"{src}: nested too deep, expected at most {MAX_JSON_DEPTH} levels of nesting",
            source=src,
        ) from None
    except json.JSONDecodeError as exc:
        raise TricycleInputError(
            f"{src}: invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}",
            source=src,
        ) from None
    except ValueError as exc:
        raise TricycleInputError(f"{src}: {exc}", source=src) from None
    _check_tree(obj, src)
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
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and _finite(value)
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
            source, field, _shown(value), " ".join(parts) + (" or null" if allow_none else "")
        )
    return float(value)


def require_range(value, source, field, lo, hi, *, unit="", lo_open=False, hi_open=False,
                  allow_none=False, why=None):
    """Return ``value`` as a finite float in a plausibility range, or raise naming the range.

    Parameters
    ----------
    value : object
        Candidate (booleans and strings are refused).
    source, field : str
        File (or argument) and field, for messages.
    lo, hi : float
        The range; each end inclusive unless ``lo_open`` / ``hi_open``.
    unit : str
        Unit shown after the range in messages (e.g. ``"m"``).
    allow_none : bool
        Accept ``None`` (returned unchanged).
    why : str, optional
        Short physical justification appended to the message.

    Returns
    -------
    float or None

    Raises
    ------
    TricycleInputError
        ``got VALUE, expected a number in [lo, hi] UNIT`` with the file and field.
    """
    if value is None and allow_none:
        return None
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and _finite(value)
    if ok:
        ok = (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        text = f"a number in {rng}" + (f" {unit}" if unit else "")
        if allow_none:
            text += " or null"
        if why:
            text += f" ({why})"
        raise input_error(source, field, _shown(value), text)
    return float(value)


def _finite(value):
    try:
        return math.isfinite(value)
    except OverflowError:  # an int beyond the float range
        return False


def _shown(value):
    """``value`` for a message: long integers by their digit count, long strings cut."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return f"<integer of {len(str(abs(value)))} digits>"
    if isinstance(value, str) and len(value) > 80:
        return value[:60] + f"... ({len(value)} characters)"
    return value


def csv_error(src, line, col, name, value, expected):
    """A :class:`TricycleInputError` for a CSV cell: file, line (1 = header), column, value.

    Parameters
    ----------
    src : str
        File name.
    line : int
        1-based line number.
    col : int or None
        1-based column number (``None`` for a whole-row problem).
    name : str or None
        Column name.
    value : object
        The offending value.
    expected : str
        What was expected, in words.
    """
    where = f"{src}: line {line}"
    if col is not None:
        where += f", column {col} ('{name}')"
    return TricycleInputError(
        f"{where}: got {value!r}, expected {expected}", source=src, field=name, value=value
    )


def read_csv_table(path, required, optional=()):
    """Header and rows of a strict CSV file.

    Parameters
    ----------
    path : str or Path
        CSV file (UTF-8, an optional BOM is accepted).
    required, optional : sequence of str
        Columns that must / may appear, in any order, each once.

    Returns
    -------
    src : str
        The file name, for messages.
    header : list of str
        Column names as in the file.
    body : list of (int, list of str)
        Data rows with their 1-based line numbers (trailing blank lines dropped).

    Raises
    ------
    TricycleInputError
        Unreadable or empty file, unknown, repeated or missing column, a blank line inside
        the data, a row whose width differs from the header's.
    """
    src = str(path)
    reader = csv.reader(io.StringIO(_read_text(path, "utf-8-sig")))
    rows = []
    try:
        for row in reader:
            if any(len(f) > MAX_CSV_FIELD for f in row):
                c = next(k for k, f in enumerate(row, 1) if len(f) > MAX_CSV_FIELD)
                name = rows[0][c - 1].strip() if rows and c <= len(rows[0]) else "?"
                raise csv_error(
                    src, reader.line_num, c, name, _shown(row[c - 1]),
                    f"a field of at most {MAX_CSV_FIELD} characters",
                )
            rows.append(row)
    except csv.Error as exc:  # e.g. a field over the csv module's own limit, a NUL byte
        raise TricycleInputError(
            f"{src}: line {reader.line_num}: malformed CSV ({exc})", source=src
        ) from None
    while rows and not rows[-1]:
        rows.pop()
    if not rows:
        raise TricycleInputError(
            f"{src}: line 1: empty file, expected a header {','.join(required)}", source=src
        )
    header = [h.strip() for h in rows[0]]
    known = set(required) | set(optional)
    for c, name in enumerate(header, 1):
        if name not in known:
            raise csv_error(src, 1, c, name, name, f"one of the columns {', '.join(sorted(known))}")
        if header.index(name) != c - 1:
            raise csv_error(src, 1, c, name, name, "each column once")
    for name in required:
        if name not in header:
            raise csv_error(src, 1, None, name, ",".join(header), f"a column '{name}' (missing)")
    body = []
    for ln, row in enumerate(rows[1:], 2):
        if not row:
            raise csv_error(src, ln, None, None, "", "a data row (blank line)")
        if len(row) != len(header):
            raise csv_error(src, ln, None, None, ",".join(row), f"{len(header)} fields")
        body.append((ln, row))
    return src, header, body


def csv_numbers(src, header, body, names):
    """Parse columns of :func:`read_csv_table` rows as finite floats.

    Returns
    -------
    values : dict of str to ndarray
        One float array per name.
    cols : dict of str to int
        0-based column index of each name.
    """
    out = {n: np.empty(len(body)) for n in names}
    cols = {n: header.index(n) for n in names}
    for k, (ln, row) in enumerate(body):
        for n in names:
            c = cols[n]
            raw = row[c].strip()
            try:
                val = float(raw)
            except ValueError:
                raise csv_error(src, ln, c + 1, n, raw, "a number") from None
            if not math.isfinite(val):
                raise csv_error(src, ln, c + 1, n, raw, "a finite number")
            out[n][k] = val
    return out, cols


def check_csv_times(src, body, t, col, strict):
    """Refuse times that go backwards (``strict``: also repeated) in CSV rows.

    Parameters
    ----------
    src : str
        File name.
    body : list of (int, list of str)
        Rows from :func:`read_csv_table`.
    t : ndarray
        Parsed times [s].
    col : int
        0-based column of the times.
    strict : bool
        Require strictly increasing times (else non-decreasing).
    """
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0 if strict else d < 0)
    if bad.size:
        k = int(bad[0]) + 1
        expected = "times strictly increasing" if strict else "times in non-decreasing order"
        raise csv_error(
            src, body[k][0], col + 1, "t_s", body[k][1][col].strip(), f"{expected} (unsorted)"
        )
