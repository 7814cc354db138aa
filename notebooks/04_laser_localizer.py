# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 4 · The laser localizer
#
# The vehicle localises itself with a rotating laser goniometer (8 Hz, 65535 counts per
# revolution, SPEC §5) that reads the bearings of catadioptric reflectors of known position.
# This notebook shows, with the workbench's own implementations (`validation.localizer`):
#
# 1. the **error triangle** and the **triangle of centres** of the paper's absolute-angle
#    method (SPEC §7.1) for a chosen pose — the two are similar with ratio 2|sin δ| (1);
# 2. **accuracy maps** over the lab for the absolute-angle method, the relative-angle method
#    (intersection of arcs) and ToTal, next to the linearised floor σ_θ²(HᵀH)⁻¹ (SPEC §7.5);
# 3. the **critical circle**, where every relative-angle method is indeterminate while the
#    absolute-angle method still gives a position from the odometric heading — the paper's
#    claim;
# 4. **dynamic consistency** versus speed: the bearings of one revolution belong to three
#    different poses; propagating them with odometry (SPEC §7.3) removes the error that the
#    inconsistent baseline makes when it treats them as simultaneous.

# %%


from tricycle_workbench import notebook

notebook.setup()  # interactive ipympl figures in JupyterLab, static PNG without ipympl

import ipywidgets as widgets
import numpy as np

from tricycle_workbench.plant.error_model import default_error_model
from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation import localizer_plots as lp
from tricycle_workbench.validation import localizer_studies as ls

robot = default_robot()
lab = default_lab_map()
print("lab reflectors (illustrative, SPEC §9):", dict(zip(lab.ids, lab.xy.tolist(), strict=True)))

# %% [markdown]
# ## 1. Error triangle and triangle of centres (paper Fig. 2, SPEC §7.1)
#
# With the odometric heading ψ̂ = ψ + δ, each bearing θ_i gives a line ℓ_i through R_i with
# direction ψ̂ + θ_i. If δ = 0 the three lines meet at P; otherwise they meet pairwise in the
# **error triangle** T_ij (red). Each T_ij lies on the circle through R_i, R_j and P (dashed
# blue), whose centre C_ij is a vertex of the **triangle of centres** (blue). The error
# triangle is the triangle of centres scaled by 2|sin δ| and rotated by 90° − |δ|: measuring
# its size gives |δ|, and the corrected lines meet at P (black cross). Move the sliders in
# JupyterLab; executed headless the figure renders once with the defaults.

# %%
triple = [0, 2, 6]  # R1, R3, R7
lab_frame = (  # the scene panel shows the whole lab (with a 1 m margin) at every pose
    lab.xy[:, 0].min() - 1.0,
    lab.xy[:, 0].max() + 1.0,
    lab.xy[:, 1].min() - 1.0,
    lab.xy[:, 1].max() + 1.0,
)


def show_triangle(x=8.0, y=4.0, heading_deg=20.0, delta_deg=3.0):
    return lp.fig_error_triangle(
        lab.xy[triple],
        (x, y),
        np.radians(heading_deg),
        np.radians(delta_deg),
        names=[lab.ids[i] for i in triple],
        bounds=lab_frame,
    )


triangle_widget = widgets.interact(
    show_triangle,
    x=widgets.FloatSlider(value=8.0, min=1.0, max=19.0, step=0.25, description="x [m]"),
    y=widgets.FloatSlider(value=4.0, min=1.0, max=11.0, step=0.25, description="y [m]"),
    heading_deg=widgets.FloatSlider(
        value=20.0, min=-180.0, max=180.0, step=5.0, description="ψ [°]"
    ),
    delta_deg=widgets.FloatSlider(value=3.0, min=-10.0, max=10.0, step=0.5, description="δ [°]"),
)

# %% [markdown]
# ## 2. Accuracy maps over the lab
#
# Monte Carlo over a 0.5 m grid of head positions with the triple R1, R3, R7 (white stars;
# its critical circle dashed): the bearings are quantised by the encoder (floor count, plus
# the localizer's Δ/2), the heading is dithered so that the quantisation error is random,
# and the absolute-angle method gets an odometric heading with σ_ψ = 0.2°. Off the critical
# circle the three methods return **the same** pose (the resection is exactly determined;
# SPEC §7.1), and all follow the linearised floor. They differ only near the circle.

# %%
maps = ls.accuracy_maps(lab, triple=triple, robot=robot, spacing=0.5, samples=8)
lp.fig_accuracy_maps(maps)

# %% [markdown]
# With all eight reflectors and the triple of least predicted error chosen at every point
# (as the dynamic localizer does), the critical circles disappear from the map and the
# error stays near the floor everywhere in the hall (SPEC §7.5: ≈ 0.3 mm at 10 m):

# %%
best = ls.accuracy_maps(lab, triple=None, robot=robot, spacing=0.5, samples=8)
lp.fig_accuracy_maps(best, methods=("hybrid",), vmin=5e-5, vmax=5e-3)

# %% [markdown]
# ## 3. The critical circle
#
# Along a line crossing the critical circle of R1, R3, R7: the relative-angle methods
# (arcs, ToTal) and the floor of any exact fix diverge on the circle (the three circles
# coincide, HᵀH is singular). The absolute-angle method keeps the odometric heading inside
# the band where that is predicted to be better, so its error stays bounded by about
# σ_ψ × distance (grey dashed prediction); the hybrid (default) method does the same at
# ToTal's cost elsewhere.

# %%
profile = ls.critical_circle_profile(lab.xy[triple], robot=robot, samples=64)
for m in ("absolute", "relative", "total", "hybrid"):
    print(f"{m:9s}: worst RMS error on the line {np.nanmax(profile['rms'][m]) * 1e3:9.1f} mm")
lp.fig_critical_circle(profile)

# %% [markdown]
# ## 4. Dynamic consistency versus speed (SPEC §7.3)
#
# The vehicle drives straight for 6 s at each speed (open loop, `plant.simulate`, 4 runs with
# random head phases). The dynamic localizer propagates every reflector's last bearing and
# range with odometry to the moment of the new detection (consistent); the baseline
# triangulates the raw bearings of the last sweep as if they had been taken at one pose
# (inconsistent). The dotted line is the extended Kalman filter (`validation.localizer.ekf`,
# one bearing update per detection), the paper's future work (b).
#
# First with ideal sensors apart from the encoder quantisation, so that the difference is the
# motion itself: the consistent error stays at the quantisation floor (tenths of a
# millimetre), the inconsistent one is tens of millimetres and grows with speed.

# %%
ideal = ls.dynamic_consistency(robot, lab, [0.25, 0.5, 1.0, 1.5], duration=6.0, runs=4, ekf=True)
for key in ("hybrid/consistent", "hybrid/inconsistent", "ekf"):
    print(f"{key:20s} RMS [mm]:", np.round(ideal[key]["rms"] * 1e3, 2))
lp.fig_dynamic_consistency(ideal)

# %% [markdown]
# Then with the SPEC §9 error model (reflector survey error, bearing jitter, odometry scale
# error, noise and steering bias): every figure grows, and the comparison between the
# consistent triangulation and the EKF — which the paper doubted because these errors are
# not Gaussian — is measured rather than argued. With the seeds used here the two have a
# similar RMS error (about 1–2 mm) and the EKF the smaller maximum; the inconsistent baseline
# stays one to two orders of magnitude worse.

# %%
realistic = ls.dynamic_consistency(
    robot,
    lab,
    [0.25, 0.5, 1.0, 1.5],
    duration=6.0,
    runs=4,
    ekf=True,
    errors=default_error_model(),
)
for key in ("hybrid/consistent", "hybrid/inconsistent", "ekf"):
    print(
        f"{key:20s} RMS [mm]:",
        np.round(realistic[key]["rms"] * 1e3, 2),
        " max [mm]:",
        np.round(realistic[key]["max"] * 1e3, 2),
    )
lp.fig_dynamic_consistency(realistic)
