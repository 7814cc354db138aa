"""Figures of a closed-loop validation: the analogues of the paper's Fig. 7–8 and 10–11, and
the overlay of our law against the peers.

Every function returns a :class:`matplotlib.figure.Figure` built with the object-oriented API
(no pyplot state, no ``show``); :func:`write_figures` saves them as PNG with the Agg canvas.
All figures show run 0 of the results they are given.
"""

import io
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from tricycle_workbench.core.fileio import atomic_write_bytes

__all__ = [
    "FIGURE_FILES",
    "fig_errors_time",
    "fig_localizer_histogram",
    "fig_localizer_path",
    "fig_overlay",
    "fig_planned_vs_real",
    "write_figures",
]

#: File name of every figure written by :func:`write_figures`.
FIGURE_FILES = {
    "localizer_path": "fig07_localized_vs_true_path.png",
    "localizer_histogram": "fig08_localizer_lateral_error.png",
    "planned_vs_real": "fig10_planned_vs_real_path.png",
    "errors_time": "fig11_lateral_and_wheel_errors.png",
    "overlay": "overlay_law_vs_peers.png",
}

#: Axis label of the localizer's lateral error of the guided point.
_LATERAL = r"$e_\mathrm{lat}$ [mm]"

#: Side of the zoomed inset of :func:`fig_planned_vs_real`, per metre of largest |ε| [m/m].
_ZOOM_PER_DEVIATION = 6.0

_LABELS = {"law": "our law", "pure-pursuit": "pure pursuit", "stanley": "Stanley"}


def _label(kind):
    return _LABELS.get(kind, kind)


def _figure(w=8.0, h=4.5):
    return Figure(figsize=(w, h), dpi=110, layout="constrained")


def _guided(result, run=0):
    """True and estimated guided point of every sample of run ``run`` (NaN where not driving)."""
    L = result.robot.wheelbase
    gp = np.array([result.scenario.legs[k].guide_point for k in range(len(result.scenario.legs))])
    leg = result.leg[run]
    off = np.where(leg >= 0, np.where(gp[np.maximum(leg, 0)] == "C", L, 0.0), np.nan)
    x = result.x[run] + off * np.cos(result.psi[run])
    y = result.y[run] + off * np.sin(result.psi[run])
    xh = result.x_hat[run] + off * np.cos(result.psi_hat[run])
    yh = result.y_hat[run] + off * np.sin(result.psi_hat[run])
    return x, y, xh, yh


def _planned(ax, result, **kw):
    for k, path in enumerate(result.paths):
        s = np.linspace(0.0, path.length, 400)
        px, py = path.point(s)
        ax.plot(
            px, py, **({"color": "0.6", "lw": 2.5, "label": "planned" if k == 0 else None} | kw)
        )


def fig_localizer_path(result, run=0):
    """Fig. 7 analogue: true versus localized path of the guided point (whole and a detail)."""
    fig = _figure(10.0, 4.5)
    ax, axd = fig.subplots(1, 2)
    x, y, xh, yh = _guided(result, run)
    for a, adj in ((ax, "datalim"), (axd, "box")):
        a.plot(x, y, color="k", lw=1.2, label="true (simulation)")
        a.plot(xh, yh, color="tab:red", lw=0.8, ls="--", marker="." if a is axd else None,
               ms=3, label="localized (laser + odometry)")  # fmt: skip
        a.set_aspect("equal", adjustable=adj)
        a.set_xlabel("x [m]")
        a.set_ylabel("y [m]")
        a.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{result.scenario.name}: true vs localized path")
    finite = np.flatnonzero(np.isfinite(x))
    if finite.size:
        i = finite[finite.size // 2]
        axd.set_xlim(x[i] - 0.02, x[i] + 0.02)
        axd.set_ylim(y[i] - 0.02, y[i] + 0.02)
    axd.set_title("detail (40 mm window, mid-run)")
    return fig


def fig_localizer_histogram(result, run=0):
    """Fig. 8 analogue: the localizer's lateral error versus time and its histogram."""
    fig = _figure(10.0, 4.0)
    ax, axh = fig.subplots(1, 2, width_ratios=(2, 1))
    lat = np.full(result.x.shape[1], np.nan)
    for k in range(len(result.scenario.legs)):
        tr = result.truth(k)
        sel = tr.active[run]
        lat[sel] = tr.loc_lat[run, sel]
    mm = 1e3 * lat
    ax.plot(result.t, mm, lw=0.8)
    ax.axhline(23.0, color="tab:red", ls=":", lw=1, label="paper: always < 23 mm")
    ax.axhline(-23.0, color="tab:red", ls=":", lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(_LATERAL)
    ax.set_title("localizer lateral error of the guided point")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    good = mm[np.isfinite(mm)]
    if good.size:
        axh.hist(good, bins=40, orientation="horizontal", color="tab:blue", alpha=0.8)
        axh.set_title(
            f"mean |e| {np.mean(np.abs(good)):.2f} mm, max {np.max(np.abs(good)):.2f} mm",
            fontsize=9,
        )
    axh.set_xlabel("samples [count]")
    axh.set_ylabel(_LATERAL)
    return fig


def _inset_corner(ax, xy):
    """Axes-fraction bounds of the corner inset of ``ax`` that covers fewest of the points."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    u = (xy[:, 0] - x0) / (x1 - x0)
    w = (xy[:, 1] - y0) / (y1 - y0)
    size = 0.38
    corners = [(0.03, 0.59), (0.59, 0.59), (0.03, 0.03), (0.59, 0.03)]
    covered = [
        np.count_nonzero((u > cu - 0.02) & (u < cu + size + 0.02) & (w > cw - 0.02)
                         & (w < cw + size + 0.02))
        for cu, cw in corners
    ]  # fmt: skip
    cu, cw = corners[int(np.argmin(covered))]
    return [cu, cw, size, size]


def fig_planned_vs_real(result, run=0):
    """Fig. 10 analogue: planned versus real path of the guided point, in the lab.

    At lab scale a deviation of 0.1 m is a line width, so an inset zooms on the sample of
    largest true lateral error |ε| (window side ``_ZOOM_PER_DEVIATION`` × that error, at
    least 0.1 m), marked on the lab view.
    """
    fig = _figure(7.0, 5.0)
    ax = fig.subplots()
    _planned(ax, result)
    x, y, _, _ = _guided(result, run)
    ax.plot(x, y, color="k", lw=1.0, label="real (true guided point)")
    refl = result.reflector_xy
    if refl is not None:
        ax.plot(refl[:, 0], refl[:, 1], "^", color="tab:orange", label="reflectors")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.set_title(f"{result.scenario.name}: planned vs real path ({_label(result.controller)})")
    eps = np.abs(_leg_series(result, run, "eps"))
    if np.any(np.isfinite(eps)):
        ax.apply_aspect()  # final limits, to place the inset away from the path
        i = int(np.nanargmax(eps))
        half = 0.5 * max(_ZOOM_PER_DEVIATION * float(eps[i]), 0.1)
        pts = [np.column_stack([x, y])[np.isfinite(x)]]
        pts += [np.column_stack(p.point(np.linspace(0.0, p.length, 200))) for p in result.paths]
        if refl is not None:
            pts.append(refl[:, :2])
        axin = ax.inset_axes(_inset_corner(ax, np.concatenate(pts)))
        _planned(axin, result)
        axin.plot(x, y, color="k", lw=1.0)
        axin.plot([x[i]], [y[i]], "o", color="tab:red", ms=4)
        axin.set_xlim(x[i] - half, x[i] + half)
        axin.set_ylim(y[i] - half, y[i] + half)
        axin.set_aspect("equal")
        axin.tick_params(labelsize=6)
        axin.grid(alpha=0.3)
        axin.text(
            0.03, 0.97, rf"zoom: max $|\varepsilon|$ = {1e3 * eps[i]:.0f} mm", fontsize=7,
            ha="left", va="top", transform=axin.transAxes, bbox={"fc": "w", "ec": "none"},
        )  # fmt: skip
        ax.indicate_inset_zoom(axin, edgecolor="0.3")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncols=3, frameon=False)
    return fig


def _leg_series(result, run, attr):
    out = np.full(result.x.shape[1], np.nan)
    for k in range(len(result.scenario.legs)):
        tr = result.truth(k)
        sel = tr.active[run]
        out[sel] = getattr(tr, attr)[run, sel]
    return out


def fig_errors_time(result, run=0):
    """Fig. 11 analogue: ε (true lateral error) and ξ_r (wheel orientation error) versus time."""
    fig = _figure(8.0, 5.5)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    eps = _leg_series(result, run, "eps")
    wheel = _leg_series(result, run, "wheel_error")
    ax1.plot(result.t, 1e3 * eps, lw=1.0)
    ax1.set_ylabel(r"$\varepsilon$ [mm]")
    ax1.grid(alpha=0.3)
    ax2.plot(result.t, np.degrees(wheel), lw=1.0, color="tab:green")
    ax2.set_ylabel(r"$\xi_r - \xi_{r,\mathrm{ref}}$ [deg]")
    ax2.set_xlabel("t [s]")
    ax2.grid(alpha=0.3)
    if result.scenario.compare_paper:
        for s in (1, -1):
            ax1.axhline(s * 16.5, color="tab:red", ls=":", lw=1)
            ax2.axhline(s * 3.8, color="tab:red", ls=":", lw=1)
        ax1.text(
            0.99,
            0.95,
            "paper: 16.5 mm after transient",
            ha="right",
            va="top",
            transform=ax1.transAxes,
            fontsize=8,
        )
        ax2.text(
            0.99, 0.95, "paper: < 3.8°", ha="right", va="top", transform=ax2.transAxes, fontsize=8
        )
    ax1.set_title(f"{result.scenario.name}: guidance errors ({_label(result.controller)})")
    return fig


def fig_overlay(results, run=0):
    """Our law against the peers: real paths and true lateral error versus distance."""
    fig = _figure(11.0, 4.5)
    ax, ax2 = fig.subplots(1, 2)
    first = next(iter(results.values()))
    _planned(ax, first)
    for kind, res in results.items():
        x, y, _, _ = _guided(res, run)
        ax.plot(x, y, lw=1.0, label=_LABELS.get(kind, kind))
        eps = _leg_series(res, run, "eps")
        s = _leg_series(res, run, "s")
        legno = res.leg[run]
        offset = np.zeros_like(s)
        acc = 0.0
        for k, p in enumerate(res.paths):
            offset[legno == k] = acc
            acc += p.length
        ax2.plot(s + offset, 1e3 * eps, lw=1.0, label=_LABELS.get(kind, kind))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{first.scenario.name}: real paths")
    ax2.set_xlabel("distance along the path(s) [m]")
    ax2.set_ylabel(r"$\varepsilon$ [mm]")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    ax2.set_title("true lateral error of the guided point")
    return fig


def write_figures(results, out_dir, run=0):
    """Write every figure as PNG (Agg) into ``out_dir``; returns the list of files written.

    Parameters
    ----------
    results : dict
        ``controller kind -> ClosedLoopResult`` (``"law"`` first; peers optional).
    out_dir : str or pathlib.Path
    run : int
        Run shown.
    """
    out = Path(out_dir)
    ours = results.get("law", next(iter(results.values())))
    figs = {
        "localizer_path": fig_localizer_path(ours, run),
        "localizer_histogram": fig_localizer_histogram(ours, run),
        "planned_vs_real": fig_planned_vs_real(ours, run),
        "errors_time": fig_errors_time(ours, run),
    }
    if len(results) > 1:
        figs["overlay"] = fig_overlay(results, run)
    written = []
    for key, fig in figs.items():
        FigureCanvasAgg(fig)
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        path = out / FIGURE_FILES[key]
        atomic_write_bytes(path, buf.getvalue())
        written.append(str(path))
    return written
