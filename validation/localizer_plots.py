"""Figures of the laser localizer (SPEC §7): error triangle, accuracy maps, critical circle,
dynamic consistency versus speed.

Owns the figure functions of the localizer notebook; the studies they draw (computations)
are in :mod:`tricycle_workbench.validation.localizer_studies`:

- :func:`fig_error_triangle` (from the geometry of
  :func:`~tricycle_workbench.validation.localizer_studies.error_triangle`);
- :func:`fig_accuracy_maps` (of
  :func:`~tricycle_workbench.validation.localizer_studies.accuracy_maps`);
- :func:`fig_critical_circle` (of
  :func:`~tricycle_workbench.validation.localizer_studies.critical_circle_profile`);
- :func:`fig_dynamic_consistency` (of
  :func:`~tricycle_workbench.validation.localizer_studies.dynamic_consistency`).

Every ``fig_*`` function returns a :class:`matplotlib.figure.Figure` built with the
object-oriented API (no pyplot state, no ``show``).
"""

import numpy as np
from matplotlib import colors
from matplotlib.figure import Figure

from tricycle_workbench.validation.localizer_studies import critical_circle, error_triangle

__all__ = [
    "fig_accuracy_maps",
    "fig_critical_circle",
    "fig_dynamic_consistency",
    "fig_error_triangle",
]

_METHOD_LABELS = {
    "absolute": "absolute angles (paper)",
    "relative": "relative angles (arcs)",
    "total": "ToTal",
    "hybrid": "hybrid (default)",
}


def _figure(w=8.0, h=4.5):
    return Figure(figsize=(w, h), dpi=100, layout="constrained")


def _circle(ax, centre, radius, **kw):
    t = np.linspace(0.0, 2.0 * np.pi, 361)
    ax.plot(centre.real + radius * np.cos(t), centre.imag + radius * np.sin(t), **kw)


def _draw_triangle(ax, z, **kw):
    zz = np.append(z, z[0])
    ax.fill(zz.real, zz.imag, alpha=0.25, **kw)
    ax.plot(zz.real, zz.imag, color=kw.get("color"), lw=1.2)


def fig_error_triangle(reflectors, p, psi, heading_error, *, names=None, bounds=None):
    """The error triangle and the triangle of centres for one pose (SPEC §7.1, paper Fig. 2).

    Parameters
    ----------
    reflectors : array_like, shape (3, 2)
        Reflector positions [m].
    p : array_like, shape (2,)
        True head centre P [m].
    psi : float
        True heading [rad].
    heading_error : float
        δ [rad].
    names : sequence of str, optional
        Reflector labels.
    bounds : (float, float, float, float), optional
        Extent of the scene panel, (x_min, x_max, y_min, y_max) [m], e.g. the lab's; the
        scene stays in frame whatever the circles do (their centres run off to infinity as P
        nears the critical circle). Default: the reflectors and P with a 2 m margin.

    Returns
    -------
    matplotlib.figure.Figure
        Left: the scene (reflectors, bearing lines from ψ̂, circles through R_i, R_j and P,
        both triangles, the critical circle). Right: zoom on P.
    """
    g = error_triangle(reflectors, p, psi, heading_error)
    r = np.asarray(reflectors, dtype=float)
    names = [f"R{i + 1}" for i in range(3)] if names is None else list(names)
    fig = _figure(11.0, 5.0)
    axes = fig.subplots(1, 2)
    pz = g["p"]
    for k, ax in enumerate(axes):
        rz = r[:, 0] + 1j * r[:, 1]
        for i in range(3):
            far = rz[i] - 2.0 * abs(rz[i] - pz) * np.exp(1j * g["directions"][i])
            ax.plot(
                [rz[i].real, far.real],
                [rz[i].imag, far.imag],
                color="0.5",
                lw=0.8,
                label=r"bearing lines $\ell_i$ from $\hat\psi$" if i == 0 else None,
            )
            ax.plot([pz.real, rz[i].real], [pz.imag, rz[i].imag], color="C2", lw=0.6, ls=":")
        for n, (i, _j) in enumerate(((0, 1), (0, 2), (1, 2))):
            c = g["centres"][n]
            _circle(
                ax,
                c,
                abs(c - rz[i]),
                color="C0",
                lw=0.6,
                ls="--",
                label=r"circles $R_i R_j P$" if n == 0 else None,
            )
        cc, rad = g["critical"]
        if np.isfinite(rad):
            _circle(
                ax, complex(cc[0], cc[1]), rad, color="k", lw=1.0, ls=":", label="critical circle"
            )
        _draw_triangle(ax, g["centres"], color="C0")
        _draw_triangle(ax, g["triangle"], color="C3")
        ax.plot(r[:, 0], r[:, 1], "k*", ms=12)
        for i, name in enumerate(names):
            ax.annotate(name, (r[i, 0], r[i, 1]), textcoords="offset points", xytext=(5, 5))
        ax.plot([pz.real], [pz.imag], "o", color="C2", ms=6, label="true P")
        fx = g["fix"]
        ax.plot([fx.x], [fx.y], "+", color="k", ms=12, mew=2, label="corrected fix")
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        if k == 1:
            pts = np.concatenate([g["triangle"], [pz]])
            pts = pts[np.isfinite(pts)]
            span = 1.3 * max(float(np.ptp(pts.real)), float(np.ptp(pts.imag)), 0.05)
            mid = 0.5 * (pts.real.max() + pts.real.min()) + 0.5j * (pts.imag.max() + pts.imag.min())
            ax.set_xlim(mid.real - span / 2, mid.real + span / 2)
            ax.set_ylim(mid.imag - span / 2, mid.imag + span / 2)
            ax.set_title(
                rf"zoom: error triangle (red), ratio $\sqrt{{A_e/A_c}}$ = {g['ratio']:.4f}, "
                f"2|sin δ| = {g['expected_ratio']:.4f}",
                fontsize=9,
            )
        else:
            if bounds is None:
                allp = np.append(rz, pz)
                bounds = (allp.real.min() - 2, allp.real.max() + 2,
                          allp.imag.min() - 2, allp.imag.max() + 2)  # fmt: skip
            ax.set_xlim(bounds[0], bounds[1])
            ax.set_ylim(bounds[2], bounds[3])
            err = np.hypot(fx.x - pz.real, fx.y - pz.imag)
            ax.set_title(
                f"δ = {np.degrees(heading_error):.2f}°: triangle of centres (blue), "
                f"error triangle (red)\ncorrected fix: position error {err * 1e3:.2g} mm, "
                f"heading error {np.degrees(fx.psi - psi):.2g}°",
                fontsize=9,
            )
            ax.legend(fontsize=7, loc="best")
    return fig


def fig_accuracy_maps(maps, *, methods=("absolute", "relative", "total"), vmin=1e-4, vmax=1e-1):
    """Maps of the RMS position error of each method and of the linearised floor.

    Parameters
    ----------
    maps : dict
        From :func:`accuracy_maps`.
    methods : sequence of str
        Methods to show (each must be in ``maps["rms"]``).
    vmin, vmax : float
        Colour range [m] (logarithmic); the colour bar is labelled in mm, as the titles.

    Returns
    -------
    matplotlib.figure.Figure
    """
    panels = [(m, _METHOD_LABELS.get(m, m), maps["rms"][m]) for m in methods]
    panels.append(
        ("floor", r"linearised floor $\sigma_\theta^2 (H^\top H)^{-1}$ (SPEC §7.5)", maps["floor"])
    )
    ncol = 2
    nrow = (len(panels) + 1) // 2
    fig = _figure(11.0, 3.6 * nrow)
    axes = np.atleast_2d(fig.subplots(nrow, ncol)).ravel()
    norm = colors.LogNorm(1e3 * vmin, 1e3 * vmax)  # [mm]
    xy = maps["reflectors"]
    im = None
    for ax, (_, title, z) in zip(axes, panels, strict=False):
        zz = np.clip(np.where(np.isfinite(z), z, vmax), vmin, vmax)
        im = ax.pcolormesh(
            maps["x"], maps["y"], 1e3 * zz, norm=norm, cmap="viridis", shading="nearest"
        )
        ax.plot(xy[:, 0], xy[:, 1], "r*", ms=9)
        if maps["triple"] is not None:
            tri = xy[list(maps["triple"])]
            ax.plot(tri[:, 0], tri[:, 1], "w*", ms=12, mec="k")
            cc, rad = critical_circle(tri)
            if np.isfinite(rad):
                _circle(ax, complex(cc[0], cc[1]), rad, color="w", lw=1.0, ls="--")
        med = np.nanmedian(z[np.isfinite(z)]) if np.any(np.isfinite(z)) else np.nan
        ax.set_title(f"{title}: median {med * 1e3:.2f} mm", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(maps["x"][0] - 0.5, maps["x"][-1] + 0.5)
        ax.set_ylim(maps["y"][0] - 0.5, maps["y"][-1] + 0.5)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    fig.colorbar(im, ax=axes.tolist(), label="RMS position error of P [mm]")
    return fig


def fig_critical_circle(profile, *, methods=("absolute", "relative", "total", "hybrid")):
    """RMS position error versus distance from the critical circle, with the predictions.

    Parameters
    ----------
    profile : dict
        From :func:`critical_circle_profile`.
    methods : sequence of str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure(8.0, 4.2)
    ax = fig.add_subplot()
    off = profile["offset"]
    styles = {"absolute": "-", "relative": "--", "total": ":", "hybrid": "-."}
    for k, m in enumerate(methods):
        ax.semilogy(
            off,
            profile["rms"][m] * 1e3,
            styles.get(m, "-"),
            color=f"C{k}",
            lw={"absolute": 4.0, "relative": 2.5}.get(m, 1.6),
            alpha=0.6 if m in ("absolute", "relative") else 1.0,
            label=_METHOD_LABELS.get(m, m),
        )
    ax.semilogy(
        off, profile["floor"] * 1e3, color="k", lw=1.0, label="linearised floor of an exact fix"
    )
    ax.semilogy(
        off,
        profile["fallback"] * 1e3,
        color="0.5",
        lw=1.0,
        ls="--",
        label="predicted: heading from odometry",
    )
    ax.axvline(0.0, color="k", lw=0.6)
    ax.set_xlabel("signed distance of P from the critical circle (inside > 0) [m]")
    ax.set_ylabel("RMS position error [mm]")
    ax.set_title("Across the critical circle", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def fig_dynamic_consistency(study):
    """RMS and maximum position error versus speed, consistent and inconsistent.

    Parameters
    ----------
    study : dict
        From :func:`dynamic_consistency`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure(10.0, 4.0)
    axes = fig.subplots(1, 2)
    v = study["speeds"]
    keys = [k for k in study if k != "speeds"]
    for n, key in enumerate(keys):
        ls = "-" if key.endswith("/consistent") else (":" if key == "ekf" else "--")
        axes[0].semilogy(v, study[key]["rms"] * 1e3, ls, marker="o", color=f"C{n}", label=key)
        axes[1].semilogy(
            v, np.degrees(study[key]["heading_rms"]), ls, marker="o", color=f"C{n}", label=key
        )
    axes[0].set_ylabel("RMS position error of O [mm]")
    axes[1].set_ylabel("RMS heading error [deg]")
    for ax in axes:
        ax.set_xlabel("speed [m/s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Dynamic (consistent) versus inconsistent triangulation (SPEC §7.3)", fontsize=10)
    return fig
