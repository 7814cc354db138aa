"""tricycle_workbench.validation.plots: the closed-loop figures (one run of the paper track)."""

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from tricycle_workbench.validation import campaign, plots, report


@pytest.fixture(scope="module")
def result():
    spec = campaign.CampaignSpec(scenario="paper-track", controllers=("law",))
    return report.single_runs(spec, campaign.load_inputs(spec))["law"]


def _inset(fig):
    (ax,) = [a for a in fig.axes if a.get_xlabel() == "x [m]"]
    (axin,) = ax.child_axes
    return ax, axin


def test_planned_vs_real_zooms_on_the_largest_lateral_error(result):
    fig = plots.fig_planned_vs_real(result)
    FigureCanvasAgg(fig).draw()
    ax, axin = _inset(fig)
    # independent: the guided point's true lateral error, largest where the run starts
    eps = np.concatenate([np.abs(result.truth(k).eps[0, result.truth(k).active[0]])
                          for k in range(len(result.scenario.legs))])  # fmt: skip
    worst = float(eps.max())
    assert worst > 0.1  # the 110 mm initial offset (plus heading): invisible at lab scale
    (x0, x1), (y0, y1) = axin.get_xlim(), axin.get_ylim()
    assert x1 - x0 == pytest.approx(6.0 * worst, rel=1e-9)
    assert y1 - y0 == pytest.approx(6.0 * worst, rel=1e-9)
    lab_span = np.ptp(ax.get_xlim())
    assert lab_span / (x1 - x0) > 10  # a real zoom
    # the window holds both curves: the marked worst point and the planned path near it
    marker = next(ln for ln in axin.lines if ln.get_marker() == "o")
    px, py = marker.get_xdata()[0], marker.get_ydata()[0]
    assert x0 < px < x1 and y0 < py < y1
    planned = np.concatenate(
        [np.column_stack(p.point(np.linspace(0.0, p.length, 20001))) for p in result.paths]
    )
    gap = np.min(np.hypot(planned[:, 0] - px, planned[:, 1] - py))
    assert worst * 0.99 <= gap < 0.5 * (x1 - x0)  # no closer than |ε|, and inside the window
    # the inset does not cover the path drawn at lab scale
    real = next(ln for ln in ax.lines if ln.get_label() == "real (true guided point)")
    xy = ax.transData.transform(np.column_stack([real.get_xdata(), real.get_ydata()]))
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    bb = axin.get_window_extent()
    inside = (xy[:, 0] > bb.x0) & (xy[:, 0] < bb.x1) & (xy[:, 1] > bb.y0) & (xy[:, 1] < bb.y1)
    assert len(xy) > 100 and not inside.any()


@pytest.mark.parametrize(
    "make",
    [plots.fig_localizer_path, plots.fig_localizer_histogram, plots.fig_errors_time,
     plots.fig_planned_vs_real],
)  # fmt: skip
def test_axis_labels_carry_units_and_no_literal_underscores(result, make):
    fig = make(result)
    for ax in fig.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label:
                assert "[" in label and label.endswith("]"), label
                outside_math = label.split("$")[::2]
                assert not any("_" in part for part in outside_math), label
