"""The distribution installs as one namespace, ``tricycle_workbench``, in all three ways.

Each test copies the tracked files (as a clean clone would have them), installs the project
into a fresh virtual environment (a wheel, a wheel built from the sdist, and an editable
install), then runs ``tricycle --help``, an import and an embedded-data load from a folder
outside the repository. The fresh environment reaches the third-party dependencies through a
``.pth`` line to this environment's site-packages (so nothing is downloaded); the project itself
comes only from what was built.
"""

import shutil
import site
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

_PROBE = (
    "import importlib.util, sys\n"
    "from tricycle_workbench.design.gains import load_gain_table\n"
    "from tricycle_workbench.validation.localizer import triangulate\n"
    "from tricycle_workbench.validation.scenarios import list_scenarios\n"
    "from tricycle_workbench.plant.robot import default_robot\n"
    "assert default_robot().wheelbase > 0\n"
    "assert 'paper-track' in [s[0] for s in list_scenarios()]\n"
    "for name in ('design', 'plant', 'validation'):\n"
    "    assert importlib.util.find_spec(name) is None, name\n"
    "import tricycle_workbench.validation as v\n"
    "print(v.__file__)\n"
)


def _run(*args, cwd=None):
    proc = subprocess.run([str(a) for a in args], cwd=cwd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(map(str, args))}:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _clean_copy(dest):
    files = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=REPO, capture_output=True, check=True,
    ).stdout.decode().split("\0")
    for name in filter(None, files):
        src = REPO / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def _fresh_venv(path):
    venv.EnvBuilder(with_pip=False).create(path)  # pip and setuptools: this environment's
    py = path / "bin" / "python"
    purelib = _run(py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])").strip()
    # third-party dependencies from this environment, after the fresh one's own packages
    (Path(purelib) / "deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    return py


def _pip(py, *args, cwd):
    _run(sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index",
         "--no-build-isolation", "-q", *args, cwd=cwd)


def _probe(py, outside):
    script = py.parent / "tricycle"
    help_ = subprocess.run([script, "--help"], cwd=outside, capture_output=True, text=True)
    assert help_.returncode == 0, help_.stderr
    for command in ("derive", "tune", "check", "simulate", "localize", "validate"):
        assert command in help_.stdout
    derive = subprocess.run(
        [script, "derive", "--law", "simple", "--guide", "C", "--format", "json"],
        cwd=outside, capture_output=True, text=True,
    )
    assert derive.returncode == 0, derive.stderr
    out = subprocess.run([py, "-c", _PROBE], cwd=outside, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return Path(out.stdout.strip())


@pytest.fixture()
def workspace(tmp_path):
    src = _clean_copy(tmp_path / "src")
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    return src, outside


def test_wheel_installs_one_namespace(workspace, tmp_path):
    src, outside = workspace
    dist = tmp_path / "dist"
    _run(sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", dist, src)
    wheel = next(dist.glob("*.whl"))
    py = _fresh_venv(tmp_path / "venv")
    _pip(py, wheel, cwd=outside)
    where = _probe(py, outside)
    assert "site-packages/tricycle_workbench/validation" in where.as_posix()
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"tricycle_workbench"}
    for data in (
        "tricycle_workbench/plant/data/robot_default.json",
        "tricycle_workbench/validation/data/gains_cruise.json",
        "tricycle_workbench/validation/data/scenarios/paper-track.json",
    ):
        assert data in names


def test_sdist_builds_a_working_wheel(workspace, tmp_path):
    src, outside = workspace
    dist = tmp_path / "dist"
    _run(sys.executable, "-m", "build", "--sdist", "--no-isolation", "--outdir", dist, src)
    sdist = next(dist.glob("*.tar.gz"))
    unpacked = tmp_path / "unpacked"
    shutil.unpack_archive(sdist, unpacked)
    (root,) = unpacked.iterdir()
    wheels = tmp_path / "wheels"
    _run(sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", wheels, root)
    py = _fresh_venv(tmp_path / "venv")
    _pip(py, next(wheels.glob("*.whl")), cwd=outside)
    assert "site-packages" in _probe(py, outside).as_posix()


def test_editable_install_maps_the_folders(workspace, tmp_path):
    src, outside = workspace
    py = _fresh_venv(tmp_path / "venv")
    _pip(py, "-e", src, cwd=outside)
    where = _probe(py, outside)
    assert where == src / "validation" / "__init__.py"
