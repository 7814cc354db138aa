"""Command line of `tricycle validate` (placeholder until its issue lands)."""

__all__ = ["register"]


def register(subparsers):
    """Add the `validate` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        "validate",
        help="closed-loop validation of gain tables on named scenarios (not implemented yet)",
    )
    p.set_defaults(func=_not_yet)


def _not_yet(args):
    print(f"tricycle {args.command}: not implemented yet")
    return 2
