"""Command line of `tricycle simulate` (placeholder until its issue lands)."""

__all__ = ["register"]


def register(subparsers):
    """Add the `simulate` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        "simulate",
        help="run the plant open loop (not implemented yet)",
    )
    p.set_defaults(func=_not_yet)


def _not_yet(args):
    print(f"tricycle {args.command}: not implemented yet")
    return 2
