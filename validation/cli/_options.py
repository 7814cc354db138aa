"""What several sub-commands of ``tricycle`` share: help formatting, options and their parsing.

Owns the help formatter of every sub-command (:class:`HelpFormatter`, set on each by
:func:`tricycle_workbench.validation.cli.build_parser`), the law variant names ``derive`` and
``tune`` offer (:data:`VARIANTS`), the ``--initial`` pose option of ``simulate`` and
``localize`` (:func:`add_initial`, parsed by the one :func:`parse_initial`), the ``--seed``
option of ``simulate`` and ``validate`` (:func:`add_seed`), and the checks of output paths
(:func:`require_suffix`, :func:`require_writable_file`, :func:`writable_output`). Light at
import time: the standard library and the core's errors only.
"""

import argparse
import math
import os
from contextlib import contextmanager
from pathlib import Path

from tricycle_workbench.core.errors import input_error

__all__ = [
    "VARIANTS",
    "HelpFormatter",
    "add_initial",
    "add_seed",
    "parse_initial",
    "require_suffix",
    "require_writable_file",
    "writable_output",
]

#: The law variants (SPEC §3): general law (11), (12), (13), simple law (20), (21), (22).
VARIANTS = ("11", "12", "13", "20", "21", "22")

_COUNT_WORDS = {1: "one", 2: "two", 3: "three", 4: "four", 5: "five"}


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Print every default once: not where the help text already says it (``(default``), nor
    for an option without a default (``None``), a required one, or a flag (no value)."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "(default" in text or action.default is None or action.required or action.nargs == 0:
            return text
        return super()._get_help_string(action)


# ---------------------------------------------------------------------------------------------
# --initial
# ---------------------------------------------------------------------------------------------
def add_initial(parser, names, what, units):
    """Add the required ``--initial`` pose option, ``names`` comma-separated.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    names : sequence of str
        The numbers in order, e.g. ``("X", "Y", "PSI")``; the first is X (the one that needs
        the ``--initial=`` form when negative).
    what : str
        What the numbers are, e.g. ``"pose of O at the first logged instant"``.
    units : str
        Their units, e.g. ``"m, m, rad"``.
    """
    example = ",".join(("-1", "2", *("0",) * (len(names) - 2)))
    parser.add_argument(
        "--initial",
        required=True,
        metavar=",".join(names),
        help=f"{what} [{units}]; write --initial={example} when {names[0]} is negative",
    )


def parse_initial(text, names, *, expected=None):
    """Parse an ``--initial`` value: exactly ``len(names)`` finite numbers, comma-separated.

    Each number is parsed with :func:`float` (surrounding spaces allowed); NaN and infinities
    are refused. The count is checked first, then every number in order.

    Parameters
    ----------
    text : str
        The option's value, e.g. ``"7,4,0"``.
    names : sequence of str
        The numbers' names in order, e.g. ``("X", "Y", "PSI", "GAMMA")``.
    expected : str, optional
        What the whole value must be, in words: then every refusal says the same (e.g.
        ``"X,Y,PSI: three finite numbers [m, m, rad]"``). Without it a wrong count says
        ``"four comma-separated numbers X,Y,PSI,GAMMA"`` and a bad number names its field.

    Returns
    -------
    tuple of float

    Raises
    ------
    TricycleInputError
        Source ``--initial``.
    """
    parts = text.split(",")
    if len(parts) != len(names):
        if expected is None:
            count = _COUNT_WORDS.get(len(names), str(len(names)))
            expected = f"{count} comma-separated numbers {','.join(names)}"
        raise input_error("--initial", None, text, expected)
    values = []
    for name, part in zip(names, parts, strict=True):
        try:
            value = float(part)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            if expected is not None:
                raise input_error("--initial", None, text, expected)
            raise input_error("--initial", name, part, "a finite number")
        values.append(value)
    return tuple(values)


# ---------------------------------------------------------------------------------------------
# --seed
# ---------------------------------------------------------------------------------------------
def add_seed(parser, help):
    """Add ``--seed``, an integer random seed, default 0.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    help : str
        The option's help text.
    """
    parser.add_argument("--seed", type=_seed, default=0, help=help)


def _seed(text):
    """An integer seed in [0, 2**63): numpy's generators take no negative or larger seed."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"got {text!r}, expected an integer") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"got {text}, expected an integer in [0, 2**63)")
    return value


# ---------------------------------------------------------------------------------------------
# output paths
# ---------------------------------------------------------------------------------------------
def require_suffix(option, path, suffixes, expected):
    """Refuse an output ``path`` whose suffix (case-insensitive) is not one of ``suffixes``.

    Parameters
    ----------
    option : str
        The option that gave ``path`` (e.g. ``"-o"``).
    path : str
        The output file name.
    suffixes : collection of str
        Accepted lower-case suffixes with their dot (e.g. ``{".json", ".csv", ".h"}``).
    expected : str
        What was expected, in words.

    Raises
    ------
    TricycleInputError
    """
    if Path(path).suffix.lower() not in suffixes:
        raise input_error(option, None, path, expected)


def require_writable_file(option, path):
    """Refuse an output file ``path`` that cannot be written, before any work is done.

    ``path`` must not be a folder, and its nearest existing ancestor folder must be writable
    (the missing folders are created when the file is written).

    Parameters
    ----------
    option : str
        The option that gave ``path`` (e.g. ``"--junit-xml"``).
    path : str
        The output file name.

    Raises
    ------
    TricycleInputError
    """
    target = Path(path)
    if target.is_dir():
        raise input_error(option, None, path, "a file name, not a folder")
    folder = target.absolute().parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        raise input_error(option, None, path, f"a file in a folder ({folder} is a file)")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise input_error(option, None, path, f"a file in a writable folder ({folder} is not)")


@contextmanager
def writable_output(option, path):
    """Turn an ``OSError`` raised while writing into ``path`` into bad input of ``option``.

    Parameters
    ----------
    option : str
        The option that gave the output folder (e.g. ``"--out"``).
    path : str
        The output folder.

    Raises
    ------
    TricycleInputError
        ``expected a writable folder (<the OSError>)``.
    """
    try:
        yield
    except OSError as exc:
        raise input_error(option, None, path, f"a writable folder ({exc})") from None
