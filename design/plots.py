"""Figures of the design notebooks: pole maps, root loci versus speed, responses, speed intervals.

Owns the plots of the linearised guidance loop (SPEC §4): the s-plane pole map of a design
(the simple law's zero-dynamics pole −v/L marked as such), the closed loop's initial-offset and
lane-change (step) responses computed by python-control, the stable speed interval of FIXED
gains (Routh–Hurwitz (18)/(19)), the root locus of fixed and scheduled gains versus speed, the
time-domain versus distance-domain designs side by side, the gains of a
:class:`~design.gains.GainTable` with the SPEC §10 schedule rule between the entries, and the
predicted response of an optimised entry against the limits it was optimised under.

Every ``fig_*`` function returns a :class:`matplotlib.figure.Figure` built with the
object-oriented API (no pyplot state, no ``show``). The numbers come from
:mod:`design.placement` (gains, their poles), :mod:`design.linear` (the python-control closed
loop, :func:`~tricycle_workbench.design.linear.lane_change_ss`), :mod:`design.robustness` (the
fixed gains' stable speed interval, the check's loop model), :mod:`design.response` (the
loop with the servo lag that ``check`` and the optimiser evaluate) and python-control; nothing
is re-derived here. :func:`responses` is the computation behind the response figures, public so
that notebooks and tests can use the same numbers.
"""

import math

import control
import numpy as np
import scipy.linalg
from matplotlib import colors
from matplotlib.figure import Figure

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design import derivation, placement
from tricycle_workbench.design.linear import lane_change_ss
from tricycle_workbench.design.response import SETTLING_BAND, closed_loop_matrices
from tricycle_workbench.design.robustness import LoopModel, fixed_gain_interval
from tricycle_workbench.design.thresholds import Thresholds
from tricycle_workbench.plant.robot import default_robot

__all__ = [
    "fig_gain_table",
    "fig_optimised_entry",
    "fig_placement",
    "fig_pole_map",
    "fig_responses",
    "fig_root_locus_speed",
    "fig_schedule_check",
    "fig_stable_speed_interval",
    "fig_time_vs_distance",
    "responses",
]

#: The three states of a response, one axes each: label with unit, factor from SI (m, rad).
_STATES = (
    (r"$\varepsilon_G$ [mm]", 1e3),
    (r"$\xi$ [deg]", 180.0 / np.pi),
    (r"$\gamma$ [deg]", 180.0 / np.pi),
)

#: Units of the gains: a turns ε [m] into γ̇ [rad/s], b and c turn ξ, γ [rad] into γ̇.
_GAIN_UNITS = {"a": "1/(m·s)", "b": "1/s", "c": "1/s"}


def _figure(w=8.0, h=4.5):
    return Figure(figsize=(w, h), dpi=100, layout="constrained")


def _distance_axis(ax, speed):
    """A secondary top axis giving the distance travelled |v| t [m]."""
    k = abs(float(speed))
    return ax.secondary_xaxis("top", functions=(lambda t: t * k, lambda d: d / k))


def _state_rows(axes, res, key, title, speed):
    """Draw one response (``res[key]``) as three rows ε_G, ξ, γ versus time into ``axes``."""
    for ax, (label, scale), y in zip(axes, _STATES, res[key], strict=True):
        ax.plot(res["t"], scale * np.asarray(y), color="C0", lw=1.2)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title(title, fontsize=10)
    axes[-1].set_xlabel("t [s]")
    if abs(speed) > 0:
        _distance_axis(axes[0], speed).set_xlabel("distance |v| t [m]", fontsize=8)


def _horizon(variant, a, b, c, v, wheelbase):
    poles = placement.poles_of_gains(variant, a, b, c, v, wheelbase)
    decay = float(np.min(-poles.real))
    if not np.isfinite(decay) or decay <= 0.05:
        return 60.0
    return float(min(60.0, 8.0 / decay))


def responses(variant, a, b, c, v, wheelbase, *, offset=0.11, horizon=None, n=400, **kw):
    """Initial-offset and step (lane-change) responses of the linearised loop (python-control).

    Parameters
    ----------
    variant, a, b, c, v, wheelbase
        As :func:`tricycle_workbench.design.linear.lane_change_ss` (``wheelbase_plant`` may be
        passed by keyword).
    offset : float
        Initial lateral offset of the guide point, and size of the lane change [m].
    horizon : float, optional
        Duration [s]; default 8 / (slowest decay rate), at most 60 s.
    n : int
        Number of samples.

    Returns
    -------
    dict
        ``t`` (n,) [s], ``distance`` (n,) = |v| t [m], ``initial`` and ``step`` (3, n): ε_G [m],
        ξ [rad], γ [rad] after an initial offset ε_G(0) = ``offset`` (ξ = γ = 0), and after a
        step of the reference line by ``offset`` from rest on the old line.
    """
    sys = lane_change_ss(variant, a, b, c, v, wheelbase, **kw)
    if horizon is None:
        horizon = _horizon(variant, a, b, c, v, wheelbase)
    t = np.linspace(0.0, float(horizon), int(n))
    init = control.initial_response(sys, T=t, X0=[offset, 0.0, 0.0])
    step = control.step_response(sys, T=t)
    return {
        "t": t,
        "distance": abs(float(v)) * t,
        "initial": np.asarray(init.outputs).reshape(3, -1),
        "step": offset * np.asarray(step.outputs).reshape(3, -1),
    }


def _damping_rays(ax, zetas, radius):
    for z in zetas:
        ang = np.arccos(z)
        for sgn in (1, -1):
            ax.plot(
                [0, -radius * np.cos(ang)],
                [0, sgn * radius * np.sin(ang)],
                color="0.8",
                lw=0.8,
                zorder=0,
            )
        ax.annotate(
            f"ζ={z:g}",
            (-radius * np.cos(ang), radius * np.sin(ang)),
            color="0.5",
            fontsize=7,
        )


def fig_pole_map(
    pole_sets,
    *,
    labels=None,
    zero_dynamics=None,
    zetas=(0.4, 0.7),
    ax=None,
    title="Closed-loop poles",
    unit="1/s",
):
    """The s-plane with one or more pole sets.

    Parameters
    ----------
    pole_sets : array_like of complex, shape (k,) or sequence of such arrays
        Poles [``unit``].
    labels : sequence of str, optional
        Legend label of each set.
    zero_dynamics : complex, optional
        A pole to mark as the simple law's zero dynamics −v/L.
    zetas : sequence of float
        Constant-damping rays to draw.
    ax : matplotlib Axes, optional
        Draw into this axes (then its figure is returned).
    title, unit : str
        Axes title and the unit of the poles.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if isinstance(pole_sets, (list, tuple)) and len(pole_sets) and np.ndim(pole_sets[0]) > 0:
        sets = [np.atleast_1d(np.asarray(p, dtype=complex)).ravel() for p in pole_sets]
    else:
        sets = [np.atleast_1d(np.asarray(pole_sets, dtype=complex)).ravel()]
    labels = list(labels) if labels is not None else [None] * len(sets)
    if ax is None:
        fig = _figure(5.0, 4.2)
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    allp = np.concatenate(
        sets + ([np.atleast_1d(zero_dynamics)] if zero_dynamics is not None else [])
    )
    radius = 1.15 * max(float(np.max(np.abs(allp[np.isfinite(allp)]), initial=0.0)), 0.1)
    _damping_rays(ax, zetas, radius)
    markers = ("x", "o", "+", "s", "^")
    for k, (p, lab) in enumerate(zip(sets, labels, strict=True)):
        ax.scatter(
            p.real,
            p.imag,
            marker=markers[k % len(markers)],
            s=60,
            facecolors="none" if markers[k % len(markers)] in "os^" else None,
            edgecolors=f"C{k}" if markers[k % len(markers)] in "os^" else None,
            color=None if markers[k % len(markers)] in "os^" else f"C{k}",
            label=lab,
            zorder=3,
        )
    if zero_dynamics is not None:
        zd = complex(zero_dynamics)
        ax.scatter(
            [zd.real],
            [zd.imag],
            marker="D",
            s=50,
            color="C3",
            zorder=4,
            label=f"zero dynamics −v/L = {zd.real:.3g}",
        )
    ax.axvline(0.0, color="k", lw=0.8)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlim(-radius, max(0.25 * radius, 1.1 * float(np.max(allp.real, initial=0.0))))
    ax.set_ylim(-radius, radius)
    ax.set_xlabel(f"Re s [{unit}]")
    ax.set_ylabel(f"Im s [{unit}]")
    ax.set_title(title)
    if any(lab is not None for lab in labels) or zero_dynamics is not None:
        # below the axes: inside, it would hide the constant-damping rays and their labels
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), frameon=False)
    ax.grid(True, alpha=0.3)
    return fig


def _plot_responses(axes, res, against, label=None, color=None, states=(0,)):
    x = res["t"] if against == "time" else res["distance"]
    for ax, key in zip(axes, ("initial", "step"), strict=True):
        for i in states:
            ax.plot(
                x,
                res[key][i],
                color=color,
                label=label,
                ls="-" if i == 0 else ("--" if i == 1 else ":"),
            )


def fig_responses(
    variant, a, b, c, v, wheelbase, *, offset=0.11, horizon=None, wheelbase_plant=None
):
    """Initial-offset and lane-change responses of one design (python-control).

    Parameters
    ----------
    variant, a, b, c, v, wheelbase, offset, horizon, wheelbase_plant
        As :func:`responses`.

    Returns
    -------
    matplotlib.figure.Figure
        Two columns (after the initial offset, after the step), three rows: ε_G [mm],
        ξ [deg] and γ [deg] versus time; the top axis gives the distance travelled |v| t [m].
    """
    res = responses(
        variant,
        a,
        b,
        c,
        v,
        wheelbase,
        offset=offset,
        horizon=horizon,
        wheelbase_plant=wheelbase_plant,
    )
    fig = _figure(9.0, 6.0)
    axes = fig.subplots(3, 2, sharex=True, sharey="row")
    for col, (key, title) in enumerate(
        (
            ("initial", f"initial offset {offset * 1e3:.0f} mm"),
            ("step", f"lane change {offset * 1e3:.0f} mm"),
        )
    ):
        _state_rows(axes[:, col], res, key, f"({variant}) at v = {v:g} m/s: {title}", v)
    return fig


def fig_stable_speed_interval(variant, a, b, c, wheelbase, speeds, *, design_speed=None, ax=None):
    """Slowest pole of FIXED gains versus speed, with their Routh–Hurwitz speed interval.

    Parameters
    ----------
    variant : str
    a, b : float
        Fixed gains.
    c : float or None
    wheelbase : float
        L [m].
    speeds : array_like
        Speeds to scan [m/s].
    design_speed : float, optional
        The speed the gains were placed at (marked; the shaded interval is the one around it,
        by default the one around the scanned speed with the most stable slowest pole).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
        max Re(s) of the closed loop versus v; the interval of
        :func:`tricycle_workbench.design.robustness.fixed_gain_interval` (ideal loop: no servo
        lag, plant wheelbase L) shaded.
    """
    v = np.asarray(speeds, dtype=float)
    v = v[v != 0.0]
    poles = placement.poles_of_gains(variant, a, b, c, v, wheelbase)
    slowest = np.max(poles.real, axis=-1)
    ref = float(v[np.argmin(slowest)]) if design_speed is None else float(design_speed)
    lo, hi = fixed_gain_interval(LoopModel(str(variant), float(wheelbase)), a, b, c, ref)
    if ax is None:
        fig = _figure(6.0, 3.6)
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    for sign in (v > 0, v < 0):
        if np.any(sign):
            ax.plot(v[sign], slowest[sign], color="C0")
    ax.axhline(0.0, color="k", lw=0.8)
    vmin, vmax = float(v.min()), float(v.max())
    if hi > lo:
        ax.axvspan(
            max(lo, vmin),
            min(hi, vmax),
            color="C2",
            alpha=0.15,
            label=(
                f"stable for {lo:.3g} < v < {hi:.3g} m/s"
                if np.isfinite(hi)
                else f"stable for every v > {lo:.3g} m/s"
            ),
        )
    else:
        ax.plot([], [], " ", label="unstable at every speed")
    if design_speed is not None:
        ax.axvline(design_speed, color="C1", ls="--", label=f"placed at v = {design_speed:g} m/s")
    ax.set_xlim(vmin, vmax)
    ax.set_xlabel("v [m/s]")
    ax.set_ylabel("max Re s [1/s]")
    ax.set_title("Fixed gains: stable speed interval (18)/(19)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return fig


def fig_root_locus_speed(variant, poles, speeds, wheelbase, *, domain="time", design_speed=None):
    """Closed-loop poles versus speed: scheduled gains (left) and fixed gains (right).

    Parameters
    ----------
    variant : str
    poles : sequence of complex
        Requested poles [1/s or 1/m] (see :func:`tricycle_workbench.design.placement.place`).
    speeds : array_like
        Speeds [m/s] (same sign for the simple law: v > 0).
    wheelbase : float
        L [m].
    domain : {"time", "distance"}
    design_speed : float, optional
        Speed at which the fixed gains are placed (default: the median of ``speeds``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    v = np.asarray(speeds, dtype=float)
    v = v[v != 0.0] if domain == "time" else v
    if design_speed is None:
        design_speed = float(np.median(v[v != 0.0]))
    a, b, c = placement.place(variant, poles, v, wheelbase, domain)
    sched = placement.poles_of_gains(variant, a, b, c, v, wheelbase)
    a0, b0, c0 = placement.place(variant, poles, design_speed, wheelbase, domain)
    fixed = placement.poles_of_gains(variant, a0, b0, c0, v, wheelbase)
    fig = _figure(10.0, 4.2)
    axes = fig.subplots(1, 2)
    norm = colors.Normalize(float(v.min()), float(v.max()))
    for ax, p, title in zip(
        axes,
        (sched, fixed),
        (
            f"gains scheduled on v ({domain}-domain poles)",
            f"fixed gains placed at v = {design_speed:g} m/s",
        ),
        strict=True,
    ):
        vv = np.broadcast_to(v[:, None], p.shape)
        sc = ax.scatter(
            p.real.ravel(), p.imag.ravel(), c=vv.ravel(), cmap="viridis", norm=norm, s=14
        )
        ax.axvline(0.0, color="k", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("Im s [1/s]")
        ax.set_title(title, fontsize=10)
        ax.grid(True, alpha=0.3)
    fig.colorbar(sc, ax=axes, label="v [m/s]")
    return fig


def fig_time_vs_distance(variant, poles_time, poles_distance, speeds, wheelbase, *, offset=0.11):
    """Time-domain versus distance-domain design: initial-offset responses at several speeds.

    Parameters
    ----------
    variant : str
    poles_time : sequence of complex
        Poles of the time-domain design [1/s].
    poles_distance : sequence of complex
        Poles of the distance-domain design [1/m] (s = |v| μ).
    speeds : array_like
        A few speeds [m/s], non-zero.
    wheelbase : float
        L [m].
    offset : float
        Initial lateral offset of the guide point [m].

    Returns
    -------
    matplotlib.figure.Figure
        2 × 2 panels: rows = design domain, columns = ε_G versus time and versus distance.
        The time-domain design's curves coincide against time, the distance-domain design's
        against distance.
    """
    v = np.asarray(speeds, dtype=float)
    fig = _figure(10.0, 6.0)
    axes = fig.subplots(2, 2)
    for row, (domain, poles) in enumerate((("time", poles_time), ("distance", poles_distance))):
        a, b, c = placement.place(variant, poles, v, wheelbase, domain)
        runs = []
        for k, vk in enumerate(v):
            ck = None if c is None else float(c[k])
            runs.append(
                responses(
                    variant,
                    float(a[k]),
                    float(b[k]),
                    ck,
                    float(vk),
                    wheelbase,
                    offset=offset,
                    horizon=None,
                )
            )
        t_end = min(r["t"][-1] for r in runs)
        d_end = min(r["distance"][-1] for r in runs)
        for k, (vk, r) in enumerate(zip(v, runs, strict=True)):
            axes[row, 0].plot(r["t"], r["initial"][0] * 1e3, color=f"C{k}", label=f"{vk:g}")
            axes[row, 1].plot(r["distance"], r["initial"][0] * 1e3, color=f"C{k}")
        axes[row, 0].set_xlim(0, t_end)
        axes[row, 1].set_xlim(0, d_end)
        unit = "1/s" if domain == "time" else "1/m"
        for col, xl in enumerate(("t [s]", "distance travelled [m]")):
            ax = axes[row, col]
            ax.set_xlabel(xl)
            ax.set_ylabel(_STATES[0][0])
            ax.grid(True, alpha=0.3)
            ax.set_title(f"{domain}-domain poles [{unit}] — versus {xl.split()[0]}", fontsize=10)
    axes[0, 0].legend(fontsize=8, title="v [m/s]")
    return fig


def fig_placement(
    variant, poles, speed, wheelbase, *, domain="time", offset=0.11, speed_range=None
):
    """The pole-placement dashboard: pole map, responses and the fixed gains' speed interval.

    Parameters
    ----------
    variant : str
    poles : sequence of complex
        Requested poles [1/s or 1/m].
    speed : float
        Design speed v [m/s] (non-zero).
    wheelbase : float
        L [m].
    domain : {"time", "distance"}
    offset : float
        Initial offset and lane change [m].
    speed_range : (float, float), optional
        Speeds scanned for the interval panel (default ±3 |v| for the general law, (0, 3 v]
        for the simple law).

    Returns
    -------
    matplotlib.figure.Figure
    """
    speed = float(speed)
    if speed == 0.0:
        raise input_error(None, "speed", speed, "a non-zero speed [m/s]")
    a, b, c = placement.place(variant, poles, speed, wheelbase, domain)
    a, b = float(a), float(b)
    c = None if c is None else float(c)
    achieved = placement.poles_of_gains(variant, a, b, c, speed, wheelbase)
    requested = np.asarray(
        placement.validate_poles(derivation.law_of(variant), poles), dtype=complex
    )
    if domain == "distance":
        requested = requested * abs(speed)
    simple = derivation.law_of(variant) == "simple"
    zd = -speed / wheelbase if simple else None
    fig = _figure(12.0, 8.0)
    left, right = fig.subfigures(1, 2, width_ratios=(1.0, 1.25))
    pole_ax, interval_ax = left.subplots(2, 1, height_ratios=(1.4, 1.0))
    fig_pole_map(
        [requested, achieved],
        labels=["requested (in 1/s)", "closed loop"],
        zero_dynamics=zd,
        ax=pole_ax,
        title=f"({variant}) a={a:.3g}, b={b:.3g}" + ("" if c is None else f", c={c:.3g}"),
    )
    res = responses(variant, a, b, c, speed, wheelbase, offset=offset)
    grid = right.subplots(3, 2, sharex=True, sharey="row")
    for col, (key, title) in enumerate((("initial", "initial offset"), ("step", "lane change"))):
        _state_rows(grid[:, col], res, key, f"{title} {offset * 1e3:.0f} mm", speed)
    if speed_range is None:
        speed_range = (0.0, 3.0 * speed) if simple else (-3.0 * abs(speed), 3.0 * abs(speed))
    scan = np.linspace(speed_range[0], speed_range[1], 241)
    fig_stable_speed_interval(variant, a, b, c, wheelbase, scan, design_speed=speed, ax=interval_ax)
    return fig


def fig_gain_table(table, *, query=None):
    """Gains of a table versus speed: entries and the SPEC §10 schedule between them.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
    query : array_like, optional
        Speeds at which to draw the schedule [m/s] (default: a fine grid over the table's
        range, extended by 20 % and through zero).

    Returns
    -------
    matplotlib.figure.Figure
        One panel per gain (a, b, c) plus the slowest closed-loop decay −max Re s [1/s] of
        the entries.
    """
    v = np.asarray(table.speeds, dtype=float)
    if query is None:
        span = max(float(v.max() - v.min()), 0.1)
        lo = min(float(v.min()) - 0.2 * span, 0.0 if v.min() >= 0 else float(v.min()))
        hi = max(float(v.max()) + 0.2 * span, 0.0)
        query = np.linspace(lo if v.min() < 0 else 0.0, hi, 801)
    q = np.asarray(query, dtype=float)
    ga, gb, gc = table.schedule(q)
    names = [("a", table.a, ga), ("b", table.b, gb)]
    if table.c is not None:
        names.append(("c", table.c, gc))
    fig = _figure(3.2 * (len(names) + 1), 3.4)
    axes = fig.subplots(1, len(names) + 1)
    for ax, (name, entries, sched) in zip(axes, names, strict=False):
        for k, side in enumerate((q < 0, q > 0)):  # never drawn across v = 0
            if np.any(side):
                ax.plot(
                    q[side],
                    np.asarray(sched)[side],
                    color="C0",
                    lw=1,
                    label="schedule (SPEC §10)" if k == int(np.any(q > 0)) else None,
                )
        ax.plot(v, entries, "o", color="C1", ms=4, label="entries")
        ax.set_xlabel("v [m/s]")
        ax.set_ylabel(f"{name} [{_GAIN_UNITS[name]}]")
        ax.set_title(f"gain {name}")
        ax.grid(True, alpha=0.3)
        ax.axvline(0.0, color="k", lw=0.5)
    axes[0].legend(fontsize=7)
    decay = -np.max(np.asarray(table.poles).real, axis=-1)
    axes[-1].plot(v, decay, "o", ms=4)
    axes[-1].set_xlabel("v [m/s]")
    axes[-1].set_ylabel("−max Re s [1/s]")
    axes[-1].set_title("slowest decay of the entries")
    axes[-1].grid(True, alpha=0.3)
    fig.suptitle(
        f"{table.mode} table, law ({table.variant}), guide {table.guide_point}, "
        f"{table.pole_domain}-domain poles",
        fontsize=10,
    )
    return fig


def fig_schedule_check(table, *, robot=None, thresholds=None, report=None, query=None):
    """What ``tricycle check`` sees along the schedule: damping, decay and pose delay margin.

    The scheduled gains (SPEC §10 rule) are evaluated on a fine speed grid with the robot's
    steering-servo lag in the loop (:class:`design.robustness.LoopModel`, the check's own
    loop model); the table's entries are marked, the gate's thresholds drawn, and the worst
    points of the failed schedule criteria of a :class:`design.check_report.CheckReport` marked.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
    robot : tricycle_workbench.plant.robot.Robot, optional
        Servo lag and control period (default: the embedded default robot).
    thresholds : tricycle_workbench.design.thresholds.Thresholds, optional
        Default thresholds of the gate.
    report : tricycle_workbench.design.check_report.CheckReport, optional
        Its failed criteria are marked.
    query : array_like, optional
        Speeds [m/s] (default: the table's range, each direction widened by 10 %).

    Returns
    -------
    matplotlib.figure.Figure
    """
    robot = default_robot() if robot is None else robot
    thresholds = Thresholds() if thresholds is None else thresholds
    v = np.asarray(table.speeds, dtype=float)
    if query is None:
        parts = []
        if np.any(v > 0):
            parts.append(np.linspace(v[v > 0].min(), 1.1 * v.max(), 400))
        if np.any(v < 0):
            parts.append(np.linspace(1.1 * v.min(), v[v < 0].max(), 400))
        if np.any(v == 0):
            parts.append(np.array([0.0]))
        query = np.sort(np.concatenate(parts))
    q = np.asarray(query, dtype=float)
    q = q[q != 0.0] if table.pole_domain == "time" else q
    model = LoopModel(
        table.variant, table.wheelbase, robot.steer_lag, robot.control_period, table.pole_domain
    )
    a, b, c = table.schedule(q)
    m = model.metrics(a, b, np.zeros_like(a) if c is None else c, q, which={"poles", "margins"})
    ea, eb, ec = table.schedule(v)
    me = model.metrics(
        ea, eb, np.zeros_like(ea) if ec is None else ec, v, which={"poles", "margins"}
    )
    unit = "1/s" if table.pole_domain == "time" else "1/m"
    panels = (
        ("zeta", "min damping ratio", r"$\zeta$ [–]", thresholds.min_damping, "damping"),
        ("decay", "min decay rate", f"decay [{unit}]", thresholds.min_decay, "decay"),
        ("delay_margin_pose", "pose-only delay margin", "delay margin [s]", thresholds.delay,
         "delay_margin_pose"),
    )  # fmt: skip
    fig = _figure(12.0, 3.6)
    axes = fig.subplots(1, 3)
    failed = [] if report is None else [r for r in report.results if not r.passed]
    for ax, (key, title, ylabel, thr, crit) in zip(axes, panels, strict=True):
        for sign in (q < 0, q > 0, q == 0):
            if np.any(sign):
                ax.plot(q[sign], np.asarray(m[key])[sign], color="C0", lw=1.2)
        ax.plot(v, me[key], "o", color="C1", ms=4, label="entries")
        ax.axhline(thr, color="C3", ls="--", lw=1, label=f"gate {thr:g}")
        for r in failed:
            if r.criterion == crit and r.speed is not None and r.where.startswith("schedule"):
                ax.plot(
                    [r.speed],
                    [r.value],
                    "x",
                    color="C3",
                    ms=10,
                    mew=2,
                    label=f"worst point {r.speed:.3g} m/s",
                )
        ax.set_xlabel("v [m/s]")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.grid(True, alpha=0.3)
        if key == "delay_margin_pose":
            finite = np.asarray(m[key])[np.isfinite(m[key])]
            if finite.size:
                ax.set_ylim(min(0.0, float(finite.min())), 1.2 * max(float(finite.max()), thr))
        ax.legend(fontsize=7)
    fig.suptitle(
        f"{table.mode} table ({table.variant}) along its schedule, servo lag {robot.steer_lag:g} s",
        fontsize=10,
    )
    return fig


def _optimised_response(result, robot, spec, variant, n):
    """Distance [m] and ε_G [m], u [rad/s], γ̇ [rad/s], γ [rad] of an entry, (n,) each."""
    v, L, tau = float(result.speed), float(robot.wheelbase), float(robot.steer_lag)
    c = None if derivation.law_of(variant) == "simple" else result.c
    Acl, _, _, K = closed_loop_matrices(variant, result.a, result.b, c, v, L, tau)
    Acl, K = Acl[0], K[0]
    settle = float(result.metrics["settling"])
    longest = float(result.metrics["pred"]["horizon"])
    horizon = 2.0 * settle / abs(v) if 0.0 < settle < math.inf else longest
    horizon = min(max(horizon, 10.0 * tau, 1.0), longest)
    ell = L if derivation.guide_point_of(variant) == "C" else 0.0
    x = np.zeros(Acl.shape[0])
    x[0] = spec.initial_offset - ell * spec.initial_heading
    x[1] = spec.initial_heading
    step = scipy.linalg.expm(Acl * (horizon / (n - 1)))
    X = np.empty((n, x.size))
    for k in range(n):
        X[k] = x
        x = step @ x
    u = -X @ K
    return {
        "distance": abs(v) * np.linspace(0.0, horizon, n),
        "eps": X[:, 0] + ell * X[:, 1],
        "rate_cmd": u,
        "rate_wheel": X[:, 3] if X.shape[1] == 4 else u,
        "steer": X[:, 2],
    }


def _limit_lines(ax, values, key, active, label, peak=None):
    """Horizontal limit lines (red when ``key`` is an active constraint); when ``peak`` is
    given and the limit is beyond 3 × peak, the axis is zoomed on the curve instead."""
    on = key in active
    state = "active" if on else "inactive"
    values = np.atleast_1d(values)
    off_scale = peak is not None and np.min(np.abs(values)) > 3.0 * peak > 0.0
    if off_scale:
        ax.set_ylim(-1.3 * peak, 1.3 * peak)
        state += ", off scale"
    for k, y in enumerate(values):
        ax.axhline(
            y,
            color="C3" if on else "0.55",
            ls="--",
            lw=1.4 if on else 1.0,
            gid="limit",
            label=f"{label} ({state})" if k == 0 else None,
        )


def fig_optimised_entry(result, robot, spec, *, variant="12", n=600):
    """The predicted response of an optimised entry against the limits it was optimised under.

    The entry's loop is the one ``tricycle tune --optimize`` and ``tricycle check`` evaluate
    (:func:`~tricycle_workbench.design.response.closed_loop_matrices`: the law's row and the
    steering-servo lag of ``robot``), started from the design initial condition
    (ε_G, ξ, γ) = (e0, ξ0, 0) of ``spec`` and propagated exactly (matrix exponential of the
    sample step) over about twice the settling distance. Limit lines of the constraints the
    optimiser reports active are drawn red, the others grey; a steering-angle limit beyond
    three times the peak |γ| is left off scale (named in the legend) so that γ stays legible.

    Parameters
    ----------
    result : tricycle_workbench.design.optimize.EntryResult
        One optimised entry (its speed, gains, metrics and active constraints).
    robot : tricycle_workbench.plant.robot.Robot
        Wheelbase, steering limits and servo lag the entry was optimised for.
    spec : tricycle_workbench.design.optimize.OptimizeSpec
        Initial offset and heading, rate headroom and overshoot bound of the optimisation.
    variant : str
        Law variant of the entry (``"12"``: the general law at C, as ``tune --optimize``).
    n : int
        Samples of the response.

    Returns
    -------
    matplotlib.figure.Figure
        Three rows against the distance travelled |v| t [m]: ε_G [mm] with the 2 % band, the
        overshoot bound and the settling distance; the commanded steering rate u [deg/s]
        (and the wheel's rate γ̇ behind the servo lag) with ± headroom × steer_rate_max (and
        the robot's ± steer_rate_max dotted); γ [deg] with ± steer_max. Artists carry a
        ``gid``: ``"eps"``, ``"rate_cmd"``, ``"rate_wheel"``, ``"steer"``, ``"limit"``,
        ``"robot_limit"``, ``"band"``, ``"settling"``.
    """
    res = _optimised_response(result, robot, spec, variant, int(n))
    e0, deg = float(spec.initial_offset), 180.0 / np.pi
    active = set(result.active)
    fig = _figure(8.0, 6.5)
    ax_e, ax_u, ax_g = fig.subplots(3, 1, sharex=True)
    d = res["distance"]

    ax_e.plot(d, 1e3 * res["eps"], color="C0", lw=1.4, gid="eps", label=r"$\varepsilon_G$")
    band = 1e3 * SETTLING_BAND * abs(e0)
    ax_e.axhspan(-band, band, color="C2", alpha=0.15, gid="band", label="2 % band")
    if spec.max_overshoot is not None:
        _limit_lines(
            ax_e,
            -math.copysign(1e3 * spec.max_overshoot * abs(e0), e0),
            "overshoot",
            active,
            f"overshoot {spec.max_overshoot:g} |e0|",
        )
    settle = float(result.metrics["settling"])
    if 0.0 < settle <= d[-1]:
        ax_e.axvline(
            settle, color="C2", ls=":", lw=1.0, gid="settling", label=f"settles {settle:.2f} m"
        )
    ax_e.set_ylabel(r"$\varepsilon_G$ [mm]")
    u_max = spec.rate_headroom * robot.steer_rate_max
    ax_u.plot(d, deg * res["rate_cmd"], color="C0", lw=1.4, gid="rate_cmd", label="commanded u")
    if robot.steer_lag > 0:
        ax_u.plot(
            d,
            deg * res["rate_wheel"],
            color="C1",
            lw=1.0,
            ls="-.",
            gid="rate_wheel",
            label=r"wheel $\dot\gamma$ (servo lag)",
        )
    _limit_lines(
        ax_u,
        [deg * u_max, -deg * u_max],
        "rate",
        active,
        f"{spec.rate_headroom:g} × {deg * robot.steer_rate_max:.4g} deg/s",
    )
    for k, sgn in enumerate((1.0, -1.0)):
        ax_u.axhline(
            sgn * deg * robot.steer_rate_max,
            color="0.55",
            ls=":",
            lw=0.8,
            gid="robot_limit",
            label="robot's limit" if k == 0 else None,
        )
    ax_u.set_ylabel("steering rate [deg/s]")
    ax_g.plot(d, deg * res["steer"], color="C0", lw=1.4, gid="steer", label=r"$\gamma$")
    _limit_lines(
        ax_g,
        [deg * robot.steer_max, -deg * robot.steer_max],
        "steer",
        active,
        f"steer_max {deg * robot.steer_max:.4g} deg",
        peak=float(np.max(np.abs(deg * res["steer"]))),
    )
    ax_g.set_ylabel(r"$\gamma$ [deg]")
    ax_g.set_xlabel("distance travelled |v| t [m]")
    for ax in (ax_e, ax_u, ax_g):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    ax_g.set_xlim(0.0, d[-1])
    fig.suptitle(
        f"({variant}) at v = {result.speed:g} m/s from e0 = {e0 * 1e3:.0f} mm: "
        f"J = {result.cost:.3g} m, ζ = {result.zeta:.3f}, "
        f"active: {', '.join(result.active) or 'none'}",
        fontsize=10,
    )
    return fig
