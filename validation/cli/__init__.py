"""The ``tricycle`` command line: one entry point, one sub-command per job (SPEC §10).

This package owns all of the command line and nothing else: the root parser and the entry
point (:func:`build_parser`, :func:`main`; ``python -m tricycle_workbench.validation.cli`` is
the same), one module per sub-command, each with a ``register(subparsers)`` that builds the
sub-command's parser and sets ``func`` to its handler (:mod:`.init`, :mod:`.derive`, :mod:`.tune`,
:mod:`.check`, :mod:`.export`, :mod:`.simulate`, :mod:`.localize`, :mod:`.validate`), and
:mod:`._options`, what several sub-commands share (the help formatter, which
:func:`build_parser` sets on every sub-command so that each default is printed once, the
``--initial`` pose option and its one parser, ``--seed``, output-path checks). A handler
parses and cross-checks its options, calls the library (``design``, ``plant``,
``validation``) and prints; the library modules hold no argparse, and what is library logic
(reports, table text, logs) lives in the library.

Imports: the library modules import at the top; only the modules of this package defer heavy
imports (sympy, python-control, casadi, matplotlib, the simulation and everything that pulls
them in) into their handlers, so that building the parser, and so ``tricycle --help``, stays
fast. At module level they import only argparse, the standard library, the core
(``tricycle_workbench.core``) and light library modules.

Exit codes: 0 success, 1 check failed, 2 bad input or usage (a :class:`TricycleInputError`
raised at the boundary is printed as one line), 3 internal error (any other exception: one
line naming it, never a traceback unless ``TRICYCLE_DEBUG=1``), 130 interrupted by SIGINT and
143 terminated by SIGTERM (one line saying what was kept and how to resume).
"""

import argparse
import os
import signal
import sys

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.validation.cli import (
    check,
    derive,
    export,
    init,
    localize,
    simulate,
    tune,
    validate,
)
from tricycle_workbench.validation.cli._options import HelpFormatter

__all__ = ["build_parser", "main"]

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
EXIT_SIGINT, EXIT_SIGTERM = 130, 143

_KEPT = (
    "every output file is written atomically, so what exists is complete and nothing half "
    "written is left; a campaign run with --out DIR keeps its finished runs: resume it with "
    "the same command and --resume"
)


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that the command unwinds like on SIGINT."""


def _on_sigterm(signum, frame):
    raise _Terminated


def build_parser():
    """The complete ``tricycle`` argument parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="tricycle",
        description=(
            "Control-design and gain-tuning workbench for laser-guided tricycle AGVs: derive "
            "the error dynamics, tune gain tables, gate them on stability margins, and validate "
            "them in a closed-loop simulation with the laser localizer in the loop."
        ),
        epilog="Exit codes: 0 success, 1 check failed, 2 bad input or usage, 3 internal error, "
        "130 interrupted (SIGINT), 143 terminated (SIGTERM).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    init.register(sub)
    derive.register(sub)
    tune.register(sub)
    check.register(sub)
    export.register(sub)
    simulate.register(sub)
    localize.register(sub)
    validate.register(sub)
    for command in sub.choices.values():  # one rule for every --help: each default said once
        command.formatter_class = HelpFormatter
    return parser


def main(argv=None):
    """Run the command line; returns (and exits with) the exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``tricycle``; default ``sys.argv[1:]``, and then the process exits
        with the code instead of returning it.

    Returns
    -------
    int
        0 success, 1 check failed, 2 bad input (usage errors exit 2 from argparse), 3 internal
        error, 130 SIGINT, 143 SIGTERM.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: leave SIGTERM alone
        previous = None
    name = f"tricycle {args.command}"
    try:
        code = args.func(args)
    except TricycleInputError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `tricycle derive | head`
        code = EXIT_OK
    except KeyboardInterrupt:
        print(f"{name}: interrupted (SIGINT); {_KEPT}", file=sys.stderr)
        code = EXIT_SIGINT
    except _Terminated:
        print(f"{name}: terminated (SIGTERM); {_KEPT}", file=sys.stderr)
        code = EXIT_SIGTERM
    except Exception as exc:
        if os.environ.get("TRICYCLE_DEBUG") == "1":
            raise
        message = " ".join(str(exc).split())[:300]
        print(
            f"{name}: internal error: {type(exc).__name__}: {message} (a bug in the workbench: "
            "please report it with the command line; TRICYCLE_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        code = EXIT_INTERNAL
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if argv is None:
        sys.exit(code)
    return code


if __name__ == "__main__":
    main()
