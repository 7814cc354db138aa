"""The notebooks (issue 7) execute top to bottom on a fresh kernel, without errors or warnings.

Every ``notebooks/*.py`` (jupytext ``py:percent``, the source of truth) is executed with
nbclient on a fresh ``python3`` kernel. A first cell is injected (in this harness only) that
turns every warning raised from our packages (``design``, ``plant``, ``validation``) into an
error, so a warning of our code fails the run like an exception. The guard tests fail when a
notebook exists that is not in :data:`NOTEBOOKS`, or when a ``.py`` and its paired
``.ipynb`` hold different cells. The round-trip tests check that ``notebooks/jupytext.toml``
keeps each ``.py`` byte-identical when JupyterLab saves the notebook (kernel metadata, cell
metadata such as ``scrolled``, jupytext's version stamp: none reaches the ``.py``).
"""

import shutil
import time
from pathlib import Path

import jupytext
import nbformat
import pytest
from jupytext.config import load_jupytext_configuration_file
from nbclient import NotebookClient

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"

NOTEBOOKS = (
    "01_error_dynamics",
    "02_placing_the_poles",
    "03_gain_tables_and_ci_gate",
    "04_laser_localizer",
    "05_closed_loop_validation",
    "06_manoeuvre_mode",
    "07_optimised_tuning",
)

#: Injected first cell: our packages' warnings become errors.
WARNINGS_CELL = (
    "import warnings\n"
    'warnings.filterwarnings("error", module=r"(design|plant|validation)(\\..*)?$")'
)

#: Per-cell time limit [s]; each notebook is designed to run in well under a minute.
CELL_TIMEOUT = 60

#: Time limit of a cell that builds ipywidgets [s]. nbclient sometimes misses the execute
#: reply of such a cell and only sees it when the wait times out (jupyter/nbclient#312), then
#: carries on normally; a short limit bounds that stall (each widget cell here takes < 3 s).
WIDGET_CELL_TIMEOUT = 15


def _cell_timeout(cell):
    return WIDGET_CELL_TIMEOUT if "widgets.interact" in cell.source else CELL_TIMEOUT


def _cells(nb):
    return [(c.cell_type, c.source.strip()) for c in nb.cells]


def test_every_notebook_is_executed():
    found = {p.stem for p in NOTEBOOK_DIR.glob("*.py")}
    assert found == set(NOTEBOOKS), f"not executed by this test: {sorted(found - set(NOTEBOOKS))}"


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_pair_in_sync(name):
    py = NOTEBOOK_DIR / f"{name}.py"
    ipynb = NOTEBOOK_DIR / f"{name}.ipynb"
    assert py.is_file(), f"{py} is missing"
    assert ipynb.is_file(), f"{ipynb} is missing: run .venv/bin/jupytext --to ipynb {py}"
    assert _cells(jupytext.read(py)) == _cells(nbformat.read(ipynb, as_version=4)), (
        f"{ipynb.name} is out of sync with {py.name}: run .venv/bin/jupytext --to ipynb {py}"
    )
    formats = jupytext.read(py).metadata.get("jupytext", {}).get("formats", "")
    assert "py:percent" in formats and "ipynb" in formats, f"{py.name}: no jupytext pairing"


def _jupytext_config():
    return load_jupytext_configuration_file(str(NOTEBOOK_DIR / "jupytext.toml"))


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_py_ipynb_py_round_trip_is_byte_identical(name):
    """.py → ipynb (as JupyterLab holds it, with kernel metadata) → .py with our config."""
    config = _jupytext_config()
    py = NOTEBOOK_DIR / f"{name}.py"
    nb = jupytext.reads(py.read_text(encoding="utf-8"), fmt="py:percent", config=config)
    nb = jupytext.reads(jupytext.writes(nb, fmt="ipynb", config=config), fmt="ipynb")
    nb.metadata["language_info"] = {"name": "python", "version": "3.11.2"}  # a kernel's
    nb.cells[0].metadata["scrolled"] = True  # what JupyterLab adds to cells
    text = jupytext.writes(nb, fmt="py:percent", config=config)
    assert text == py.read_text(encoding="utf-8"), f"{py.name} changes on a round trip"


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_saving_from_jupyterlab_keeps_the_py_byte_identical(name, tmp_path):
    """Save the paired notebook through jupytext's contents manager, as JupyterLab does."""
    contents = pytest.importorskip("jupytext").TextFileContentsManager
    pytest.importorskip("jupyter_server", reason="jupyter_server needed (the notebooks extra)")
    for suffix in (".py", ".ipynb"):
        shutil.copy(NOTEBOOK_DIR / f"{name}{suffix}", tmp_path)
    shutil.copy(NOTEBOOK_DIR / "jupytext.toml", tmp_path)
    manager = contents(root_dir=str(tmp_path))
    model = manager.get(f"{name}.ipynb")
    nb = model["content"]
    nb["metadata"]["language_info"] = {"name": "python", "version": "3.11.2"}
    nb["metadata"]["widgets"] = {"application/vnd.jupyter.widget-state+json": {"state": {}}}
    nb["cells"][1]["metadata"]["scrolled"] = True
    nb["cells"][1]["metadata"]["execution"] = {"iopub.execute_input": "2026-01-01T00:00:00Z"}
    manager.save({"type": "notebook", "content": nb}, f"{name}.ipynb")
    saved = (tmp_path / f"{name}.py").read_text(encoding="utf-8")
    assert saved == (NOTEBOOK_DIR / f"{name}.py").read_text(encoding="utf-8")


def _errors(nb):
    """Error outputs and stderr tracebacks of an executed notebook, in its cells and in its
    widgets' output areas (an exception inside an ``interact`` function lands there, not in
    the cell's outputs)."""
    bad = []

    def scan(where, outputs):
        for out in outputs:
            if out.get("output_type") == "error":
                bad.append(f"{where}: {out.get('ename')}: {out.get('evalue')}")
            elif out.get("output_type") == "stream" and "Traceback" in out.get("text", ""):
                bad.append(f"{where}: traceback on {out.get('name')}")

    for i, cell in enumerate(nb.cells):
        scan(f"cell {i}", cell.get("outputs", []))
    state = nb.metadata.get("widgets", {}).get(_WIDGET_STATE, {}).get("state", {})
    for model_id, model in state.items():
        scan(f"widget {model_id}", model.get("state", {}).get("outputs", []))
    return bad


_WIDGET_STATE = "application/vnd.jupyter.widget-state+json"


def test_an_exception_inside_a_dashboard_fails_the_notebook_check():
    # the check itself: a notebook whose interact function raises is reported
    nb = nbformat.v4.new_notebook()
    nb.cells.append(
        nbformat.v4.new_code_cell(
            "import ipywidgets as widgets\n"
            "def f(x):\n"
            "    raise RuntimeError('dashboard failed')\n"
            "widgets.interact(f, x=widgets.FloatSlider(value=1.0));"
        )
    )
    NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3").execute()
    assert nb.cells[0].get("outputs", []) == [] or not any(
        o.get("output_type") == "error" for o in nb.cells[0].outputs
    )  # the cell itself shows no error: only the widget state holds it
    assert any("dashboard failed" in e for e in _errors(nb))


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_executes(name, tmp_path):
    nb = jupytext.read(NOTEBOOK_DIR / f"{name}.py")
    nb.cells.insert(0, nbformat.v4.new_code_cell(WARNINGS_CELL))
    client = NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        timeout_func=_cell_timeout,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK_DIR)}},
    )
    start = time.perf_counter()
    client.execute()  # raises CellExecutionError on the first error
    elapsed = time.perf_counter() - start
    assert _errors(nb) == []
    n_outputs = sum(len(c.get("outputs", [])) for c in nb.cells if c.cell_type == "code")
    assert n_outputs > 0
    print(f"{name}: executed in {elapsed:.1f} s")
