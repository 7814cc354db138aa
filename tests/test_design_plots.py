"""Tests of design.plots and of design.linear.lane_change_ss (the loop behind the response
figures): the numbers behind the figures, against independent computations (the optimised
entry's figure against the limits of its spec and the metrics of design.response.predict)."""

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib import colors
from matplotlib.figure import Figure

from tricycle_workbench.design import gains, placement, plots
from tricycle_workbench.design.linear import lane_change_ss
from tricycle_workbench.design.optimize import OptimizeSpec, optimize_entries
from tricycle_workbench.design.response import predict
from tricycle_workbench.plant.robot import Robot

POLES = [-1.0, -0.8 + 0.6j, -0.8 - 0.6j]
PAIR = [-0.8 + 0.6j, -0.8 - 0.6j]


@settings(max_examples=60, deadline=None)
@given(
    variant=st.sampled_from(["11", "12", "13"]),
    v=st.floats(0.1, 2.0) | st.floats(-2.0, -0.1),
    lam=st.floats(0.3, 3.0),
    sigma=st.floats(0.3, 2.0),
    omega=st.floats(0.0, 2.0),
)
def test_lane_change_ss_has_the_requested_poles(variant, v, lam, sigma, omega):
    poles = [-lam, complex(-sigma, omega), complex(-sigma, -omega)]
    a, b, c = placement.place(variant, poles, v, 1.0)
    sys = lane_change_ss(variant, float(a), float(b), float(c), v, 1.0)
    # det(sI − A) of python-control's matrix against the polynomial of the requested poles
    # (compared as coefficients: repeated poles make eigenvalues ill-conditioned)
    got = np.poly(np.asarray(sys.A))
    want = np.real(np.poly(np.array(poles, dtype=complex)))
    assert np.allclose(got, want, rtol=1e-9, atol=1e-9)


def test_simple_law_system_keeps_the_zero_dynamics_pole():
    v, L = 0.4, 1.2
    a, b, _ = placement.place("20", PAIR, v, L)
    sys = lane_change_ss("20", float(a), float(b), None, v, L)
    got = np.sort_complex(np.linalg.eigvals(sys.A))
    want = np.sort_complex(np.array([*PAIR, -v / L]))
    assert np.allclose(got, want, atol=1e-9)


@pytest.mark.parametrize("variant", ["11", "12", "20", "22"])
def test_lane_change_dc_gain_is_one_for_the_guide_point(variant):
    import control

    poles = PAIR if variant in ("20", "22") else POLES
    a, b, c = placement.place(variant, poles, 0.5, 1.0)
    sys = lane_change_ss(variant, float(a), float(b), None if c is None else float(c), 0.5, 1.0)
    dc = np.asarray(control.dcgain(sys)).ravel()
    assert dc[0] == pytest.approx(1.0, abs=1e-9)  # ε_G follows the shifted line
    assert dc[1] == pytest.approx(0.0, abs=1e-9)  # ξ → 0
    assert dc[2] == pytest.approx(0.0, abs=1e-9)  # γ → 0


def test_initial_response_matches_the_matrix_exponential():
    a, b, c = placement.place("12", POLES, 0.7, 1.0)
    res = plots.responses("12", float(a), float(b), float(c), 0.7, 1.0, offset=0.11, n=201)
    sys = lane_change_ss("12", float(a), float(b), float(c), 0.7, 1.0)
    x0 = np.array([0.11, 0.0, 0.0])
    for k in (0, 50, 120, 200):
        x = scipy.linalg.expm(np.asarray(sys.A) * res["t"][k]) @ x0
        y = np.asarray(sys.C) @ x
        assert np.allclose(res["initial"][:, k], y, atol=1e-7)
    assert np.allclose(res["distance"], 0.7 * res["t"])
    assert res["step"][0, -1] == pytest.approx(0.11, rel=1e-3)


def test_distance_domain_responses_coincide_against_distance():
    mu = [-2.0, -1.6 + 1.2j, -1.6 - 1.2j]
    curves = []
    grid = np.linspace(0.0, 3.0, 31)
    for v in (0.25, 1.0):
        a, b, c = placement.place("12", mu, v, 1.0, "distance")
        r = plots.responses("12", float(a), float(b), float(c), v, 1.0, horizon=3.0 / v, n=601)
        curves.append(np.interp(grid, r["distance"], r["initial"][0]))
    assert np.allclose(curves[0], curves[1], atol=2e-4)


def test_stable_speed_interval_figure_shades_spec_18():
    # Fixed gains a = 4, b = 5.2, c = 2.6 (general law): stable for 0 < v < b c / a = 3.38 m/s
    fig = plots.fig_stable_speed_interval("12", 4.0, 5.2, 2.6, 1.0, np.linspace(-1, 4, 51))
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert f"stable for 0 < v < {5.2 * 2.6 / 4.0:.3g} m/s" in labels


def test_figures_are_figures():
    table = gains.tune("manoeuvre", "general", None, POLES, [-0.5, -0.2, 0.2, 0.5], 1.0)
    figs = [
        plots.fig_pole_map([np.array(POLES)], labels=["x"], zero_dynamics=-0.3),
        plots.fig_responses("12", 4.0, 5.2, 2.6, 0.5, 1.0),
        plots.fig_stable_speed_interval("12", 4.0, 5.2, 2.6, 1.0, np.linspace(-1, 4, 51)),
        plots.fig_root_locus_speed("12", POLES, np.linspace(0.1, 2.0, 10), 1.0),
        plots.fig_time_vs_distance("12", POLES, [-2, -1.6 + 1.2j, -1.6 - 1.2j], [0.5, 1.0], 1.0),
        plots.fig_placement("20", PAIR, 0.5, 1.0),
        plots.fig_gain_table(table),
        plots.fig_schedule_check(table),
    ]
    for fig in figs:
        assert isinstance(fig, Figure)
        assert len(fig.axes) >= 1


def test_placement_dashboard_refuses_zero_speed():
    from tricycle_workbench.core.errors import TricycleInputError

    with pytest.raises(TricycleInputError):
        plots.fig_placement("12", POLES, 0.0, 1.0)


TRUCK = Robot(
    wheelbase=1.6,
    laser_offset=1.2,
    steer_max=np.radians(70.0),
    steer_rate_max=np.radians(45.0),
)


def _lines(ax, gid):
    return [line for line in ax.get_lines() if line.get_gid() == gid]


@pytest.mark.parametrize("e0", [0.2, -0.3])
def test_optimised_entry_figure_draws_the_spec_limits_and_predicts_response(e0):
    spec = OptimizeSpec(initial_offset=e0, rate_headroom=0.8, max_overshoot=0.05, nodes=60)
    (res,) = optimize_entries("12", spec, TRUCK, [1.0])
    fig = plots.fig_optimised_entry(res, TRUCK, spec)
    ax_e, ax_u, ax_g = fig.axes[:3]
    deg = 180.0 / np.pi
    # the limit lines are the spec's and the robot's limits (overshoot on the far side of e0)
    limits = {
        ax: sorted(float(line.get_ydata()[0]) for line in _lines(ax, "limit"))
        for ax in (ax_e, ax_u, ax_g)
    }
    u_max = deg * 0.8 * np.radians(45.0)
    assert limits[ax_u] == pytest.approx([-u_max, u_max], rel=1e-12)
    assert limits[ax_g] == pytest.approx([-70.0, 70.0], rel=1e-12)
    assert limits[ax_e] == pytest.approx([-np.sign(e0) * 1e3 * 0.05 * abs(e0)], rel=1e-12)
    # an active constraint's lines are red, an inactive one's grey
    for ax, key in ((ax_e, "overshoot"), (ax_u, "rate"), (ax_g, "steer")):
        red = colors.to_hex(_lines(ax, "limit")[0].get_color()) == colors.to_hex("C3")
        assert red == (key in res.active)
    # the curves are the response predict() evaluates: its peaks, overshoot and J
    pred = predict(
        "12", res.a, res.b, res.c, 1.0, TRUCK.wheelbase, steer_lag=TRUCK.steer_lag,
        initial_offset=e0, period=TRUCK.control_period,
    )  # fmt: skip
    (eps,) = _lines(ax_e, "eps")
    (rate,) = _lines(ax_u, "rate_cmd")
    (steer,) = _lines(ax_g, "steer")
    d, eps_mm = eps.get_xdata(), eps.get_ydata()
    assert eps_mm[0] == pytest.approx(1e3 * e0, rel=1e-12)
    assert np.max(np.abs(rate.get_ydata())) / deg == pytest.approx(pred["peak_rate_cmd"][0], 1e-3)
    assert np.max(np.abs(steer.get_ydata())) / deg == pytest.approx(pred["peak_steer"][0], 1e-3)
    overshoot = max(0.0, -np.min(eps_mm * np.sign(e0))) / (1e3 * abs(e0))
    assert overshoot == pytest.approx(pred["overshoot"][0], rel=1e-3, abs=1e-6)
    J = np.trapezoid(np.abs(eps_mm), d) / (1e3 * abs(e0))
    assert J == pytest.approx(pred["error_distance"][0], rel=1e-2)
    assert d[-1] > pred["settling_distance"][0]
