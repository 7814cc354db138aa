"""The ``tricycle`` command line: one entry point, one sub-command per job (SPEC §10).

Each sub-command is defined next to the code it drives (``design.cli``, ``design.check``,
``plant.cli``, ``validation.localizer.cli``, ``validation.validate_cli``) by a
``register(subparsers)`` function that builds its parser and sets ``func``; the handlers import
their heavy modules lazily so that ``tricycle --help`` stays fast. Exit codes: 0 success,
1 check failed, 2 bad input or usage (a :class:`TricycleInputError`, i.e. any
``ValueError`` raised at the boundary, is printed as one line).
"""

import argparse
import sys

from tricycle_workbench.core.errors import TricycleInputError

__all__ = ["build_parser", "main"]

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def build_parser():
    """The complete ``tricycle`` argument parser.

    Returns
    -------
    argparse.ArgumentParser
    """
    from tricycle_workbench.design import cli as design_cli
    from tricycle_workbench.plant import cli as plant_cli
    from tricycle_workbench.validation import validate_cli
    from tricycle_workbench.validation.cli import check as check_cli
    from tricycle_workbench.validation.localizer import cli as localize_cli

    parser = argparse.ArgumentParser(
        prog="tricycle",
        description=(
            "Control-design and gain-tuning workbench for laser-guided tricycle AGVs: derive "
            "the error dynamics, tune gain tables, gate them on stability margins, and validate "
            "them in a closed-loop simulation with the laser localizer in the loop."
        ),
        epilog="Exit codes: 0 success, 1 check failed, 2 bad input or usage.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    design_cli.register(sub)
    check_cli.register(sub)
    plant_cli.register(sub)
    localize_cli.register(sub)
    validate_cli.register(sub)
    return parser


def main(argv=None):
    """Run the command line; returns (and exits with) the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = args.func(args)
    except TricycleInputError as exc:
        print(f"tricycle {args.command}: error: {exc}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except BrokenPipeError:  # e.g. `tricycle derive | head`
        code = EXIT_OK
    if argv is None:
        sys.exit(code)
    return code


if __name__ == "__main__":
    main()
