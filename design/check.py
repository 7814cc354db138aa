"""Command line of `tricycle check` (placeholder until its issue lands)."""

__all__ = ["register"]


def register(subparsers):
    """Add the `check` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        "check", help="gate a gain table on stability margins (not implemented yet)"
    )
    p.set_defaults(func=_not_yet)


def _not_yet(args):
    print(f"tricycle {args.command}: not implemented yet")
    return 2
