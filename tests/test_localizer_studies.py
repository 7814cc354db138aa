"""Tests of validation.localizer_studies: geometry and studies, against independent results."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation import localizer_studies as ls

TRIPLE = np.array([[0.0, 2.0], [5.0, 12.0], [12.0, 0.0]])


@settings(max_examples=80, deadline=None)
@given(
    x=st.floats(1.0, 11.0),
    y=st.floats(1.0, 11.0),
    psi=st.floats(-3.0, 3.0),
    delta=st.floats(0.005, 0.2) | st.floats(-0.2, -0.005),
)
def test_error_triangle_is_the_scaled_triangle_of_centres(x, y, psi, delta):
    centre, radius = ls.critical_circle(TRIPLE)
    assume(abs(np.hypot(x - centre[0], y - centre[1]) - radius) > 0.5)
    assume(np.min(np.linalg.norm(TRIPLE - [x, y], axis=1)) > 0.5)
    # P on the line through two reflectors: the circle through them and P is a line (the
    # triangle of centres is undefined there)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        d = TRIPLE[j] - TRIPLE[i]
        off = abs(d[0] * (y - TRIPLE[i][1]) - d[1] * (x - TRIPLE[i][0])) / np.hypot(*d)
        assume(off > 0.2)
    g = ls.error_triangle(TRIPLE, (x, y), psi, delta)
    # SPEC §7.1 (1): similar triangles with ratio 2|sin δ|, and T_a − T_b = (1 − e^{2iδ})(C_a − C_b)
    assert g["ratio"] == pytest.approx(2 * abs(np.sin(delta)), rel=1e-6)
    t, c = g["triangle"], g["centres"]
    k = 1 - np.exp(2j * delta)
    assert abs((t[0] - t[1]) - k * (c[0] - c[1])) < 1e-6 * (1 + abs(c[0] - c[1]))
    # each T_ij lies on the circle through R_i, R_j and P (centre C_ij)
    p = complex(x, y)
    for n, (i, _j) in enumerate(((0, 1), (0, 2), (1, 2))):
        r_i = complex(*TRIPLE[i])
        assert abs(abs(t[n] - c[n]) - abs(r_i - c[n])) < 1e-6 * (1 + abs(r_i - c[n]))
        assert abs(abs(p - c[n]) - abs(r_i - c[n])) < 1e-6 * (1 + abs(r_i - c[n]))
    # and the absolute-angle method recovers P from the wrong heading
    assert np.hypot(g["fix"].x - x, g["fix"].y - y) < 1e-6


def test_critical_circle_passes_through_the_three_reflectors():
    centre, radius = ls.critical_circle(TRIPLE)
    assert np.allclose(np.linalg.norm(TRIPLE - centre, axis=1), radius)
    _, r_inf = ls.critical_circle([[0, 0], [1, 1], [2, 2]])
    assert np.isinf(r_inf)


def test_accuracy_study_follows_the_linearised_floor_off_the_circle():
    p = np.array([[4.5, 5.0], [6.0, 4.0]])
    out = ls.accuracy_study(TRIPLE, p, samples=400, methods=("total", "relative"), seed=3)
    for m in ("total", "relative"):
        assert np.allclose(out["rms"][m], out["floor"], rtol=0.25)


def test_absolute_method_stays_bounded_on_the_critical_circle():
    prof = ls.critical_circle_profile(TRIPLE, offsets=np.array([-0.002, 0.0, 0.002]), samples=64)
    assert np.all(prof["rms"]["absolute"] < 0.2)  # ~ σ_ψ × distance (0.0035 rad × ~10 m)
    assert np.nanmax(prof["rms"]["total"]) > 5 * np.nanmax(prof["rms"]["absolute"])


def test_consistent_beats_inconsistent_triangulation():
    study = ls.dynamic_consistency(
        default_robot(), default_lab_map(), [1.0], duration=2.5, runs=2, ekf=True
    )
    assert study["hybrid/consistent"]["rms"][0] < 0.2 * study["hybrid/inconsistent"]["rms"][0]
    assert study["ekf"]["rms"][0] < 0.2 * study["hybrid/inconsistent"]["rms"][0]


def test_error_triangle_checks_its_input():
    with pytest.raises(TricycleInputError):
        ls.error_triangle(np.zeros((4, 2)), (1.0, 1.0), 0.0, 0.1)


def test_studies_return_numbers_not_figures():
    out = ls.accuracy_study(TRIPLE, [[4.5, 5.0]], samples=4, methods=("total",))
    assert set(out) == {"rms", "fix_rate", "floor", "fallback", "sigma_bearing"}
    assert all(isinstance(v, np.ndarray) for v in (out["rms"]["total"], out["floor"]))
