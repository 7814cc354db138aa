import os
import subprocess
import sys

import pytest

from tricycle_workbench.core.lazy import lazy_module


def _python(code, path=None):
    """Run ``code`` in a fresh interpreter (nothing imported yet) and return its stdout words."""
    env = None if path is None else {**os.environ, "PYTHONPATH": str(path)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True,
        env=env,
    )
    return out.stdout.split()


def test_module_body_runs_on_first_attribute_and_is_the_imported_one(tmp_path):
    (tmp_path / "noisy_module.py").write_text("print('body')\nX = 41\n")
    code = (
        "import sys, types\n"
        "from tricycle_workbench.core.lazy import lazy_module\n"
        "m = lazy_module('noisy_module')\n"
        "print('created', type(m) is types.ModuleType)\n"
        "print(m.X + 1)\n"
        "import noisy_module\n"
        "print(noisy_module is m, type(m) is types.ModuleType)\n"
    )
    assert _python(code, tmp_path) == ["created", "False", "body", "42", "True", "True"]


def test_submodule_is_its_parents_attribute(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "__init__.py").write_text("")
    (tmp_path / "pkg" / "sub.py").write_text("print('sub body')\nY = 7\n")
    code = (
        "import pkg\n"
        "from tricycle_workbench.core.lazy import lazy_module\n"
        "m = lazy_module('pkg.sub')\n"
        "print('created')\n"
        "import pkg.sub\n"
        "print(pkg.sub is m, m.Y)\n"
    )
    assert _python(code, tmp_path) == ["created", "sub", "body", "True", "7"]


def test_imported_module_returned_as_is():
    assert lazy_module("math") is sys.modules["math"]


def test_missing_module_fails_at_once():
    with pytest.raises(ModuleNotFoundError, match="no_such_module_xyz"):
        lazy_module("no_such_module_xyz")


def test_simulation_path_does_not_execute_sympy_or_scipy_optimize():
    # the modules `tricycle validate` imports: sympy's and scipy.optimize's code must not run
    # (about 0.5 s of start-up; a module-level use of `sp.` would bring it back)
    code = (
        "import sys\n"
        "import tricycle_workbench.validation.campaign, tricycle_workbench.validation.peers\n"
        "import tricycle_workbench.validation.schemas, tricycle_workbench.validation.cli.validate\n"
        "import tricycle_workbench.design.gains, tricycle_workbench.design.curvature\n"
        "print('sympy.core' in sys.modules, 'scipy.optimize._optimize' in sys.modules)\n"
    )
    assert _python(code) == ["False", "False"]
