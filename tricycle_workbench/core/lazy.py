"""Deferred import of the heavy libraries a command may never use (sympy, parts of scipy).

Owns :func:`lazy_module`. sympy and ``scipy.optimize`` cost about 0.5 s to import, a tenth of
a 1,000-run campaign's wall time; the simulation path (``tricycle validate``, ``simulate``,
``localize``) calls neither on its defaults, while the modules it imports (the gain table's
checks, the curvature references, the peers' tuning) also hold symbolic or optimising code.
Those modules bind the library with ``sp = lazy_module("sympy")`` instead of
``import sympy as sp``: the module object is the real one, executed by the standard
library's :class:`importlib.util.LazyLoader` on its first attribute access (``sp.Symbol``),
so nothing changes for the code that uses it. ``scipy.linalg`` is not deferred: numba loads it
with the first compiled kernel.
"""

import importlib.util
import sys

__all__ = ["lazy_module"]


def lazy_module(name):
    """The module ``name``, executed on its first attribute access.

    Parameters
    ----------
    name : str
        Absolute module name (``"sympy"``, ``"scipy.linalg"``).

    Returns
    -------
    module
        ``sys.modules[name]`` when it is already imported; otherwise a module registered in
        ``sys.modules`` (and as its parent package's attribute) whose code runs on first use,
        so that a later ``import name`` anywhere gets the same object.

    Raises
    ------
    ModuleNotFoundError
        When ``name`` is not installed (at once, not on first use).
    """
    module = sys.modules.get(name)
    if module is not None:
        return module
    spec = importlib.util.find_spec(name)
    if spec is None:
        raise ModuleNotFoundError(f"No module named {name!r}", name=name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    parent, _, child = name.rpartition(".")
    if parent:
        setattr(sys.modules[parent], child, module)
    return module
