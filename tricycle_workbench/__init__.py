"""tricycle-workbench: control design and gain tuning for laser-guided tricycle AGVs.

One import namespace over the repository's top-level folders (``pyproject.toml`` maps them):

``tricycle_workbench.core``
    What every package uses and no physics: input errors, strict bounded file I/O, angles
    (this folder, ``tricycle_workbench/core/``).
``tricycle_workbench.plant``
    The physical truth: vehicle and sensor physics (folder ``plant/``). Imports ``core`` only.
``tricycle_workbench.design``
    Symbolic derivation, Routh–Hurwitz, pole placement, gain tables, export, margins (folder
    ``design/``). Imports ``core`` and ``plant``.
``tricycle_workbench.validation``
    The robot's software (localizer, controllers) and the closed-loop harness, scenarios,
    metrics, plots, Monte Carlo and the ``tricycle`` command line (folder ``validation/``).
    Imports all of the above.
``tricycle_workbench.notebook``
    The Jupyter display hook used by the notebooks (interactive figures).
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
