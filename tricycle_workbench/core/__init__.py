"""The workbench's core: what every package uses and that is not physics.

``errors`` (the input-error exception and its message helper), ``fileio`` (atomic writes,
strict JSON and CSV readers), ``angles`` (the project's single ``wrap_angle``), ``jit`` (the
compiled-kernel decorator), ``lazy`` (deferred import of sympy and scipy's optimisers for
the commands that never call them). The core imports
nothing of ``plant``, ``design`` or ``validation``.
"""

__all__ = []
