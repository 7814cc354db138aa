"""Figure display in the notebooks: interactive with ipympl, static PNG otherwise.

The packages' plot functions build object-oriented :class:`matplotlib.figure.Figure` objects
(no pyplot state). :func:`setup`, called once at the top of a notebook, selects the
``widget`` backend when ipympl is installed and registers an IPython display hook that shows
every such figure as an ipympl canvas (zoom, pan, save, in JupyterLab); without ipympl (e.g.
headless in CI with the ``test`` extra only) it selects ``inline`` and figures render as PNG.
"""

import importlib.util

from matplotlib.figure import Figure

__all__ = ["interactive_canvas", "setup"]


def interactive_canvas(fig, max_width=880):
    """Attach an ipympl canvas (with its toolbar) to ``fig`` and return it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure from one of the packages' plot functions.
    max_width : int
        Widest canvas [px]: a wider figure is shown at a lower dpi, as JupyterLab scales a
        static PNG down to the output area (the figure's proportions are unchanged).

    Returns
    -------
    ipympl.backend_nbagg.Canvas
        The widget to display; the figure's existing canvas if it already is one. Its first
        frame is drawn.
    """
    from ipympl.backend_nbagg import Canvas, FigureManager

    if not isinstance(fig.canvas, Canvas):
        if fig.get_figwidth() * fig.dpi > max_width:
            fig.set_dpi(max_width / fig.get_figwidth())
        FigureManager(Canvas(fig), 0)  # sets fig.canvas and gives it a toolbar
        fig.canvas.header_visible = False  # no "Figure 0" title: these figures carry their own
        # The first frame now, sent to the browser's model of the canvas, so that a view
        # created later (e.g. in an interact output) shows it. Not through ``_data_url``:
        # before the view has said "initialized" ipympl stores a frame there as a bare base64
        # string (no "data:image/png;base64," prefix), the browser loads that as an image URL
        # and logs "HTMLImageElement ... is in the 'broken' state". Displaying the canvas
        # fills ``_data_url`` itself, with a proper data URL.
        fig.canvas.syncing_data_url = False
        fig.canvas.draw()
        fig.canvas.syncing_data_url = True  # ipympl's default until the view is initialized
    return fig.canvas


def _display_interactive(fig):
    from IPython.display import display

    display(interactive_canvas(fig))


def setup(interactive=None):
    """Choose how the packages' figures are shown in this notebook.

    Parameters
    ----------
    interactive : bool, optional
        Force ipympl canvases (True) or static PNG (False); default: ipympl when installed.

    Returns
    -------
    bool
        Whether figures are shown as interactive ipympl canvases (False outside IPython).
    """
    from IPython import get_ipython

    shell = get_ipython()
    if shell is None:
        return False
    if interactive is None:
        interactive = importlib.util.find_spec("ipympl") is not None
    shell.run_line_magic("matplotlib", "widget" if interactive else "inline")
    hooks = shell.display_formatter.ipython_display_formatter
    if interactive:
        hooks.for_type(Figure, _display_interactive)
    else:
        hooks.pop(Figure, None)
    return interactive
