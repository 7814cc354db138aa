"""Test of the pre-commit hook ``tricycle-check`` (``.pre-commit-hooks.yaml``) the way a user
meets it: ``pre-commit try-repo`` of this repository, run in a scratch git repository holding a
passing gain table (the commit passes) and then a failing one (the commit fails, naming the
criterion).

``try-repo`` with ``language: python`` builds this repository and pip-installs it into a fresh
virtualenv, as on a user's first commit. To stay offline and bounded (about 10 s per run
instead of downloading casadi, sympy, scipy… for every run) the hook's environment borrows the
already-installed dependencies of the running interpreter through ``PYTHONPATH`` and pip is told
not to use an index nor an isolated build; this repository itself is still built from the
scratch copy and installed into the hook's environment (``.pth`` files on ``PYTHONPATH`` are not
read, so the editable install of the development environment is not importable there).
"""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from tricycle_workbench.design.gains import tune

ROOT = Path(__file__).resolve().parents[1]
SPEEDS = [0.5, 1.0, 1.5]
GIT_ID = {
    "GIT_AUTHOR_NAME": "test",
    "GIT_AUTHOR_EMAIL": "test@example.invalid",
    "GIT_COMMITTER_NAME": "test",
    "GIT_COMMITTER_EMAIL": "test@example.invalid",
}

pytest.importorskip("pre_commit", reason="pre-commit is not installed (the test extra has it)")
if shutil.which("git") is None:
    pytest.skip("git is not installed", allow_module_level=True)


def _git(cwd, *args):
    env = {**os.environ, **GIT_ID}
    return subprocess.run(["git", *args], cwd=cwd, env=env, check=True, capture_output=True)


def _hook_repository(dest):
    """A git repository holding this working tree as it is (tracked and new files)."""
    if not (ROOT / ".git").exists():
        pytest.skip(f"{ROOT} is not a git checkout: nothing for try-repo to clone")
    listed = _git(ROOT, "ls-files", "-z", "-co", "--exclude-standard").stdout.decode()
    for name in filter(None, listed.split("\0")):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    _git(dest, "init", "-q")
    _git(dest, "add", "-A")
    _git(dest, "commit", "-q", "-m", "hook repository")
    return _git(dest, "rev-parse", "HEAD").stdout.decode().strip()


def _table(path, poles):
    table = tune("cruise", "general", None, poles, SPEEDS, 1.0)
    path.write_text(json.dumps(table.to_dict()), encoding="utf-8")


def _try_repo(user, hook, rev, home):
    env = {
        **os.environ,
        **GIT_ID,
        "PRE_COMMIT_HOME": str(home),
        "PYTHONPATH": os.pathsep.join(
            dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
        ),
        "PIP_NO_INDEX": "1",
        # pip reads PIP_NO_BUILD_ISOLATION=0 as --no-build-isolation (its --no-* quirk)
        "PIP_NO_BUILD_ISOLATION": "0",
    }
    cmd = [sys.executable, "-m", "pre_commit", "try-repo", str(hook), "tricycle-check"]
    proc = subprocess.run(
        [*cmd, "--ref", rev], cwd=user, env=env, capture_output=True, text=True, timeout=100
    )
    return proc.returncode, proc.stdout + proc.stderr


def test_try_repo_passes_a_good_commit_and_fails_a_bad_one_naming_the_criterion(tmp_path):
    hook, user = tmp_path / "hook", tmp_path / "user"
    hook.mkdir()
    user.mkdir()
    rev = _hook_repository(hook)
    _git(user, "init", "-q")
    _table(user / "gains_cruise.json", [-1.0, -0.8 + 0.6j, -0.8 - 0.6j])  # ζ = 0.8
    (user / "notes.json").write_text('{"not": "a gain table"}', encoding="utf-8")
    _git(user, "add", "gains_cruise.json", "notes.json")
    code, out = _try_repo(user, hook, rev, tmp_path / "cache")
    assert code == 0, out
    assert "tricycle check" in out and "Passed" in out
    _git(user, "commit", "-q", "-m", "good table")
    # ζ = 0.3 / √(0.3² + 0.9²) ≈ 0.32 < 0.4, the default minimum damping
    _table(user / "gains_fast.json", [-1.0, -0.3 + 0.9j, -0.3 - 0.9j])
    _git(user, "add", "gains_fast.json")
    code, out = _try_repo(user, hook, rev, tmp_path / "cache")
    assert code == 1, out
    assert "Failed" in out and "gains_fast.json" in out
    assert "damping ratio ζ = 0.3" in out and "[damping]" in out
    assert "gains_cruise.json" not in out.split("Failed", 1)[1]  # only the staged table ran
