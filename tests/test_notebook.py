"""tricycle_workbench.notebook: the display hook that makes the packages' figures interactive."""

import base64
import io

import matplotlib.image
import numpy as np
import pytest
from matplotlib.figure import Figure

from tricycle_workbench import notebook


def _figure():
    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    return fig


def test_setup_outside_ipython_changes_nothing():
    assert notebook.setup() is False


def test_setup_registers_and_removes_the_figure_hook(monkeypatch):
    pytest.importorskip("ipympl")
    from IPython.core.interactiveshell import InteractiveShell

    shell = InteractiveShell.instance()
    monkeypatch.setattr(shell, "enable_gui", lambda gui=None: None)  # no GUI loop in a test
    try:
        hooks = shell.display_formatter.ipython_display_formatter
        assert notebook.setup(interactive=True) is True
        assert hooks.lookup(_figure()) is not None  # figures now display as canvases
        assert notebook.setup(interactive=False) is False
        with pytest.raises(KeyError):
            hooks.lookup(_figure())  # back to the static PNG formatter
    finally:
        InteractiveShell.clear_instance()


def test_interactive_canvas_is_an_ipympl_widget_with_a_toolbar():
    pytest.importorskip("ipympl")
    from ipympl.backend_nbagg import Canvas

    fig = _figure()
    canvas = notebook.interactive_canvas(fig)
    assert isinstance(canvas, Canvas) and fig.canvas is canvas
    assert canvas.toolbar is not None
    assert notebook.interactive_canvas(fig) is canvas  # idempotent
    # the first frame is drawn at creation (a view created later, e.g. inside interact, has it)
    rgba = np.asarray(canvas.buffer_rgba())
    assert rgba.shape[:2] == (int(fig.bbox.height), int(fig.bbox.width))
    assert (rgba[..., :3] < 250).any(axis=-1).mean() > 0.01  # the line and axes are painted


def test_canvas_state_never_holds_a_broken_image_url():
    """The browser loads ``_data_url`` as an image: it must be absent or a ``data:`` PNG URL.

    A frame drawn before the view is initialized left a bare base64 string there, which
    JupyterLab logged as "HTMLImageElement provided is in the 'broken' state".
    """
    pytest.importorskip("ipympl")
    fig = _figure()
    canvas = notebook.interactive_canvas(fig)
    assert canvas._data_url is None  # the first frame did not go through _data_url
    bundle = canvas._repr_mimebundle_()  # what display() sends
    assert canvas._data_url.startswith("data:image/png;base64,")
    png = base64.b64decode(canvas._data_url.split(",", 1)[1])
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert bundle["image/png"] == canvas._data_url.split(",", 1)[1]
    # the first frame is the figure: painted, at the figure's size in pixels
    image = matplotlib.image.imread(io.BytesIO(png))
    assert image.shape[:2] == (int(fig.bbox.height), int(fig.bbox.width))
    assert (image[..., :3] < 0.98).any(axis=-1).mean() > 0.01  # the line and axes are painted


def test_wide_figures_are_shown_at_most_max_width_pixels():
    pytest.importorskip("ipympl")
    fig = Figure(figsize=(12.0, 3.0), dpi=100)
    notebook.interactive_canvas(fig, max_width=900)
    assert fig.get_figwidth() * fig.dpi == pytest.approx(900)
    assert fig.get_figwidth() == 12.0  # same figure, lower dpi
    small = Figure(figsize=(4.0, 3.0), dpi=100)
    notebook.interactive_canvas(small, max_width=900)
    assert small.dpi == 100
