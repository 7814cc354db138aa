"""Command line of ``tricycle derive`` and ``tricycle tune`` (placeholder)."""

__all__ = ["register"]


def register(subparsers):
    """Add the ``derive`` and ``tune`` sub-commands to ``subparsers``."""
    for name in ("derive", "tune"):
        p = subparsers.add_parser(name, help=f"{name} (not implemented yet)")
        p.set_defaults(func=_not_yet)


def _not_yet(args):
    print(f"tricycle {args.command}: not implemented yet")
    return 2
