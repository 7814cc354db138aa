import os
import subprocess
import sys
import threading

import pytest

from tricycle_workbench.core.lazy import lazy_module


def _python(code, path=None):
    """Run ``code`` in a fresh interpreter (nothing imported yet) and return its stdout words."""
    env = None if path is None else {**os.environ, "PYTHONPATH": str(path)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True,
        env=env,
    )  # fmt: skip
    return out.stdout.split()


def test_module_body_runs_on_first_attribute_only(tmp_path):
    (tmp_path / "noisy_module.py").write_text("print('body')\nX = 41\ndef f():\n    return X\n")
    code = (
        "import sys\n"
        "from tricycle_workbench.core.lazy import lazy_module\n"
        "m = lazy_module('noisy_module')\n"
        "print('created', 'noisy_module' in sys.modules)\n"
        "print(m.X + 1)\n"
        "import noisy_module\n"
        "noisy_module.X = 5\n"  # the real module's attributes, not a copy
        "print(m.f is noisy_module.f, m.X, m.f())\n"
    )
    assert _python(code, tmp_path) == ["created", "False", "body", "42", "True", "5", "5"]


def test_submodule_of_a_package(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "__init__.py").write_text("")
    (tmp_path / "pkg" / "sub.py").write_text("print('sub body')\nY = 7\n")
    code = (
        "import pkg\n"
        "from tricycle_workbench.core.lazy import lazy_module\n"
        "m = lazy_module('pkg.sub')\n"
        "print('created', hasattr(pkg, 'sub'))\n"
        "print(m.Y)\n"
        "print(pkg.sub.Y)\n"
    )
    assert _python(code, tmp_path) == ["created", "False", "sub", "body", "7", "7"]


def test_first_use_from_many_threads_at_once(tmp_path):
    # the body sleeps while it runs: every thread must wait for it, and it runs once
    (tmp_path / "slow_module.py").write_text(
        "import time\nprint('body', flush=True)\ntime.sleep(0.3)\nZ = 3\n"
    )
    code = (
        "import threading\n"
        "from tricycle_workbench.core.lazy import lazy_module\n"
        "m = lazy_module('slow_module')\n"
        "out = []\n"
        "ts = [threading.Thread(target=lambda: out.append(m.Z)) for _ in range(8)]\n"
        "[t.start() for t in ts]; [t.join() for t in ts]\n"
        "print(out == [3] * 8)\n"
    )
    assert _python(code, tmp_path) == ["body", "True"]


def test_imported_module_returned_as_is():
    assert lazy_module("threading") is threading


def test_missing_module_fails_at_once():
    with pytest.raises(ModuleNotFoundError, match="no_such_module_xyz"):
        lazy_module("no_such_module_xyz")


def test_simulation_path_imports_neither_sympy_nor_scipy_optimize():
    # the modules `tricycle validate` imports must not import sympy or scipy.optimize
    # (about 0.5 s of start-up; a module-level use of `sp.` would bring it back)
    code = (
        "import sys\n"
        "import tricycle_workbench.validation.campaign, tricycle_workbench.validation.peers\n"
        "import tricycle_workbench.validation.schemas, tricycle_workbench.validation.cli.validate\n"
        "import tricycle_workbench.design.gains, tricycle_workbench.design.curvature\n"
        "print('sympy' in sys.modules, 'scipy.optimize' in sys.modules)\n"
    )
    assert _python(code) == ["False", "False"]
