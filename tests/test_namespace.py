"""The one import namespace: nothing of the workbench is loaded under a top-level name.

pytest runs from the repository root, where the folders ``design/``, ``plant/`` and
``validation/`` are importable as top-level packages by accident; the workbench must never use
them that way (an installed copy has no such names, and PyPI has unrelated packages called so).
"""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
_OLD_NAMES = ("design", "plant", "validation", "core", "notebook")
#: The namespace's packages: the root and the folders pyproject.toml maps into it.
_PACKAGES = (
    "tricycle_workbench",
    "tricycle_workbench.plant",
    "tricycle_workbench.design",
    "tricycle_workbench.validation",
)


def _every_module():
    """Import every module of the workbench (what the test session may not have imported)."""
    import importlib
    import pkgutil

    names = []
    for top in _PACKAGES:
        package = importlib.import_module(top)
        names.append(top)
        for info in pkgutil.walk_packages(package.__path__, top + "."):
            if not info.name.endswith("__main__"):
                importlib.import_module(info.name)
                names.append(info.name)
    return names


def test_every_module_imports_without_top_level_names():
    # In a fresh interpreter (this session's sys.modules is polluted by no one but us, but a
    # subprocess also proves it for an import of everything from scratch).
    code = (
        "import sys, importlib, pkgutil\n"
        f"for top in {_PACKAGES!r}:\n"
        "    pkg = importlib.import_module(top)\n"
        "    for info in pkgutil.walk_packages(pkg.__path__, top + '.'):\n"
        "        if not info.name.endswith('__main__'):\n"
        "            importlib.import_module(info.name)\n"
        f"bad = sorted(m for m in sys.modules if m.split('.')[0] in {_OLD_NAMES!r})\n"
        "print(len([m for m in sys.modules if m.split('.')[0] == 'tricycle_workbench']))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.split("\n")
    files = [
        f
        for folder in ("tricycle_workbench", "design", "plant", "validation")
        for f in (REPO / folder).rglob("*.py")
        if f.name != "__main__.py"
    ]
    assert int(out[0]) == len(files)  # every module of the four folders was imported
    assert out[1] == "", f"top-level modules loaded: {out[1]}"


def test_no_top_level_module_in_this_session():
    names = _every_module()
    assert "tricycle_workbench.design.gains" in names
    assert "tricycle_workbench.validation.localizer" in names
    loaded = sorted(m for m in sys.modules if m.split(".")[0] in _OLD_NAMES)
    assert loaded == []


@pytest.mark.parametrize(
    "name",
    [
        "tricycle_workbench.design.gains.load_gain_table",
        "tricycle_workbench.validation.localizer.triangulate",
        "tricycle_workbench.core.angles.wrap_angle",
    ],
)
def test_public_names(name):
    import importlib

    module, attr = name.rsplit(".", 1)
    assert callable(getattr(importlib.import_module(module), attr))
