"""``python -m tricycle_workbench.validation.cli``: the same as the ``tricycle`` command."""

from tricycle_workbench.validation.cli import main

main()
