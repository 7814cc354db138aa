"""Command line of `tricycle localize` (placeholder until its issue lands)."""

__all__ = ["register"]


def register(subparsers):
    """Add the `localize` sub-command to ``subparsers``."""
    p = subparsers.add_parser(
        "localize",
        help="run the laser localizer on logged detections and odometry (not implemented yet)",
    )
    p.set_defaults(func=_not_yet)


def _not_yet(args):
    print(f"tricycle {args.command}: not implemented yet")
    return 2
