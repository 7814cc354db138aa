"""Exceptions for bad input, shared by the whole workbench.

Every error raised at a boundary (a file, a command-line argument, a function argument) is a
:class:`TricycleInputError`, a ``ValueError`` whose message names where the bad value came
from, which field, the value, and what was expected. The command line maps it to exit code 2.
"""

__all__ = ["TricycleInputError", "input_error"]


class TricycleInputError(ValueError):
    """Bad input: a file, field or argument that does not meet its contract.

    Parameters
    ----------
    message : str
        The complete, human-readable message.
    source : str, optional
        File name or argument name the value came from.
    field : str, optional
        Field (JSON key, CSV column, option) that holds the bad value.
    value : object, optional
        The offending value.
    """

    def __init__(self, message, *, source=None, field=None, value=None):
        super().__init__(message)
        self.source = source
        self.field = field
        self.value = value


def input_error(source, field, value, expected):
    """Build a :class:`TricycleInputError` with the project's standard message.

    Parameters
    ----------
    source : str or None
        File or argument the value came from (``None`` when there is none).
    field : str or None
        Field or option holding the value.
    value : object
        The offending value.
    expected : str
        What was expected, in words (e.g. ``"a finite number > 0"``).

    Returns
    -------
    TricycleInputError
        The exception, ready to raise.
    """
    where = ": ".join(str(p) for p in (source, f"field '{field}'" if field else None) if p)
    prefix = f"{where}: " if where else ""
    return TricycleInputError(
        f"{prefix}got {value!r}, expected {expected}", source=source, field=field, value=value
    )
