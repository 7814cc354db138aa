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
# # 5 · Closed-loop validation
#
# The gains of notebooks 2–3 are validated on a **nonlinear, localizer-in-the-loop**
# simulation (`validation.closed_loop.simulate`): the exact tricycle kinematics with the
# steering servo, rate and angle limits and the acceleration limit; the rotating laser
# goniometer (crossings found by root finding, encoder quantisation); odometry with the
# SPEC §9 error model; the dynamic localizer; and the guidance controller running at the
# 20 ms control period with zero-order hold. Ground truth is used only for the metrics.
#
# This notebook re-runs the paper's experiment (SPEC §8: simple law (20), cruise, C guided
# at 0.2 m/s on an arc of radius 1.24 m then 3 m straight, 110 mm initial lateral offset),
# reproduces the analogues of the paper's Fig. 7, 8, 10 and 11, compares our law with pure
# pursuit and Stanley (fairly tuned against our gain table) on the same plant, localizer
# and random numbers, and shows the error budget. The robot, lab and error model are the
# illustrative defaults of SPEC §9: the paper gives no wheelbase, gains or map.

# %%


from tricycle_workbench import notebook

notebook.setup()  # interactive ipympl figures in JupyterLab, static PNG without ipympl

import dataclasses

from tricycle_workbench.validation import budget, campaign, plots, report
from tricycle_workbench.validation.scenarios import SpeedProfile

spec = campaign.CampaignSpec(scenario="paper-track", controllers=("law", "pure-pursuit", "stanley"))
inputs = campaign.load_inputs(spec)
scenario, robot = inputs["scenario"], inputs["robot"]
print(scenario.description)
print("cruise gain table:", inputs["gains"]["cruise"], "poles", inputs["gains"]["cruise"].design)

# %% [markdown]
# ## The same loop in python-control, without the localizer
#
# `closed_loop_nlsys` is this experiment's loop (kinematics, law (20), servo lag, steering
# limits) with the exact pose and a continuous law, as a python-control system: the floor the
# localizer-in-the-loop runs above are measured against.

# %%
import control
import numpy as np
from matplotlib.figure import Figure

from tricycle_workbench.validation.nlsys import closed_loop_nlsys, path_state
from tricycle_workbench.validation.scenarios import build_paths

(path,) = build_paths(scenario, robot)
cruise = inputs["gains"]["cruise"]
loop = closed_loop_nlsys(cruise, path, 0.2, robot=robot)
T = np.linspace(0.0, 24.0, 1201)
start = path_state(cruise, path, eps=0.11, robot=robot)
ideal = control.input_output_response(loop, T, 0.0, start)
eps, u = ideal.outputs[0], ideal.outputs[3]
print(
    f"exact pose, continuous law: max |ε_C| after 10 s {1e3 * np.max(np.abs(eps[T > 10])):.2f}"
    f" mm, peak |γ̇ command| {np.degrees(np.max(np.abs(u))):.1f} deg/s"
)
fig = Figure(figsize=(7.0, 3.5), layout="constrained")
ax = fig.subplots()
ax.plot(T, 1e3 * eps)
ax.set_xlabel("time [s]")
ax.set_ylabel(r"$\varepsilon_C$ [mm]")
ax.set_title("paper track, ideal loop (input_output_response)")
fig

# %% [markdown]
# ## The paper's experiment, re-run
#
# One run per controller, with common random numbers (the same seed for the plant, the
# sensors and the initial condition of every controller).

# %%
results = report.single_runs(spec, inputs)
print(report.format_table(report.report_from_results(results, seed=spec.seed)))

# %% [markdown]
# The paper measured, after the transient, max |ε_C| = 16.5 mm and |ξ_r| < 3.8°, and a
# localizer lateral error below 23 mm (mean 9.7 mm, std 6.6 mm) on its real vehicle. Two
# remarks on reading the table:
#
# - "max |ε| after transient" cannot be much below 11 mm: the transient ends when |ε| first
#   falls below 10 % of the 110 mm initial offset (`validation.metrics`). For our law the
#   maximum is that threshold itself (the error never grows again); the peers' maxima come
#   from the arc–line junction. The RMS after the transient separates them better.
# - The simulated localizer is far more accurate than the paper's (the SPEC §9 error model
#   is illustrative, and the dynamic localizer propagates the bearings consistently), so the
#   guidance error here is the controller's, not the sensor's.
#
# ## Fig. 7 analogue — true versus localized path of the guided point C

# %%
plots.fig_localizer_path(results["law"])

# %% [markdown]
# ## Fig. 8 analogue — the localizer's lateral error

# %%
plots.fig_localizer_histogram(results["law"])

# %% [markdown]
# ## Fig. 10 analogue — planned versus real path in the lab

# %%
plots.fig_planned_vs_real(results["law"])

# %% [markdown]
# ## Fig. 11 analogue — lateral error ε_C and wheel-orientation error ξ_r versus time
#
# The 110 mm initial offset decays with the placed poles (the design's poles −0.8 and
# −1.6 1/s). The arc–line junction at t ≈ 10 s (1.95 m along the path) hardly disturbs our
# law: with its curvature feedforward the simple law's error dynamics do not depend on κ
# (SPEC §4.3). The peers below have no feedforward and deviate by 15–20 mm there.

# %%
plots.fig_errors_time(results["law"])

# %% [markdown]
# ## Our law against pure pursuit and Stanley
#
# Same plant, localizer, path and random numbers; the peers are tuned to the same
# closed-loop bandwidth as our table (`tricycle_workbench.validation.peers.fair_params`).

# %%
plots.fig_overlay(results)

# %% [markdown]
# ## The error budget
#
# Which error source costs how much lateral error after the transient? `validation.budget`
# runs the scenario with every source off (the floor), then one source at a time, then all
# of them, with common random numbers. To keep this notebook fast the budget uses the same
# track driven at 0.5 m/s and one run per row (the command line, `tricycle validate
# --budget --budget-runs N`, runs the scenario as given).

# %%
fast = dataclasses.replace(
    scenario,
    legs=(dataclasses.replace(scenario.legs[0], speed=SpeedProfile(s=(0.0,), v=(0.5,))),),
)
table = budget.budget(
    fast, robot, inputs["gains"], inputs["errors"], runs=1, reflector_map=inputs["map"]
)
print(budget.format_budget(table))
