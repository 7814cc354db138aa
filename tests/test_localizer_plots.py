"""Tests of validation.localizer_plots: every figure function returns a drawn Figure."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
from matplotlib.figure import Figure

from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.validation import localizer_plots as lp
from tricycle_workbench.validation import localizer_studies as ls

TRIPLE = np.array([[0.0, 2.0], [5.0, 12.0], [12.0, 0.0]])


def test_figures_are_figures():
    lab = default_lab_map()
    maps = ls.accuracy_maps(lab, triple=(0, 2, 6), spacing=2.0, samples=2)
    prof = ls.critical_circle_profile(TRIPLE, offsets=np.linspace(-0.5, 0.5, 5), samples=4)
    figs = [
        lp.fig_error_triangle(TRIPLE, (8.0, 4.0), 0.3, 0.05),
        lp.fig_accuracy_maps(maps),
        lp.fig_critical_circle(prof),
        lp.fig_dynamic_consistency(
            {
                "speeds": np.array([0.5, 1.0]),
                "hybrid/consistent": {
                    "rms": np.array([1e-4, 2e-4]),
                    "max": np.array([2e-4, 3e-4]),
                    "heading_rms": np.array([1e-5, 1e-5]),
                },
            }
        ),
    ]
    for fig in figs:
        assert isinstance(fig, Figure)
        assert fig.axes and all(ax.has_data() for ax in fig.axes if ax.get_visible())
    assert maps["rms"]["absolute"].shape == (maps["y"].size, maps["x"].size)


def test_plots_module_holds_only_figures():
    # the studies live in localizer_studies: what localizer_plots exports is a figure each
    assert lp.__all__ and all(name.startswith("fig_") for name in lp.__all__)
    assert not set(lp.__all__) & set(ls.__all__)
