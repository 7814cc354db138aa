"""Deferred import of the heavy libraries a command may never use (sympy, parts of scipy).

Owns :func:`lazy_module`. sympy and ``scipy.optimize`` cost about 0.5 s to import, 7 % of a
1,000-run campaign's wall time; the simulation path (``tricycle validate``, ``simulate``,
``localize``) calls neither on its defaults, while the modules it imports (the gain table's
checks, the curvature references, the peers' tuning) also hold symbolic or optimising code.
Those modules bind the library with ``sp = lazy_module("sympy")`` instead of
``import sympy as sp``: a stand-in module whose first attribute lookup (``sp.Symbol``)
imports the real one through the normal import system (thread-safe, and the real module is
the one in ``sys.modules``) and which forwards every lookup to it, so nothing changes for the
code that uses it. ``scipy.linalg`` is not deferred: numba loads it with the first compiled
kernel.
"""

import importlib
import importlib.util
import sys
import types

__all__ = ["lazy_module"]


class _Deferred(types.ModuleType):
    """Stand-in for a module not imported yet: every attribute it lacks is the real module's."""

    def __getattr__(self, attr):
        module = self.__dict__.get("_module")
        if module is None:  # import_module waits for another thread's import to finish
            module = self.__dict__["_module"] = importlib.import_module(self.__name__)
        return getattr(module, attr)


def lazy_module(name):
    """The module ``name``, imported on the first attribute lookup.

    Parameters
    ----------
    name : str
        Absolute module name (``"sympy"``, ``"scipy.optimize"``).

    Returns
    -------
    module
        ``sys.modules[name]`` when it is already imported; otherwise a stand-in whose
        attribute lookups import ``name`` (once, by ``importlib.import_module``) and return the
        real module's attributes.

    Raises
    ------
    ModuleNotFoundError
        When ``name`` is not installed (at once, not on first use).
    """
    module = sys.modules.get(name)
    if module is not None:
        return module
    if importlib.util.find_spec(name) is None:
        raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    return _Deferred(name)
