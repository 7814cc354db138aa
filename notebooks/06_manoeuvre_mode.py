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
# # 6 · Manoeuvre mode: reverse docking with O guidance
#
# A pallet stacker picks a pallet by **reversing** into the bay, forks first. In manoeuvre
# mode the workbench guides the fork-axle midpoint O (the point that must end up aligned
# with the bay) with the general law (11), γ̇ = −a ε_O − b ξ − c γ, forward and in reverse
# (SPEC §1, §4.1). Its closed loop is the same cubic (17) for any sign of v; pole placement
# gives b the sign of v, and Routh–Hurwitz (19) holds in reverse. The simple law cannot do
# this: its zero-dynamics pole −v/L (24) moves into the right half-plane when v < 0,
# whatever the gains. This notebook shows both.

# %%
from IPython.display import Markdown, Math, display

from tricycle_workbench import notebook

notebook.setup()  # interactive ipympl figures in JupyterLab, static PNG without ipympl

import numpy as np
import sympy as sp

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design import check, derivation, gains, placement, plots, robustness
from tricycle_workbench.validation import campaign, report
from tricycle_workbench.validation import plots as vplots

spec = campaign.CampaignSpec(
    scenario="reverse-docking", controllers=("law", "pure-pursuit", "stanley")
)
inputs = campaign.load_inputs(spec)
scenario, robot = inputs["scenario"], inputs["robot"]
table = inputs["gains"]["manoeuvre"]
L = robot.wheelbase
print(scenario.description)

# %% [markdown]
# ## The manoeuvre gain table
#
# The embedded default manoeuvre table: law (11), guide point O, distance-domain poles, over
# −0.5 … 0.5 m/s. In reverse b < 0 (and a, c > 0), as (19) requires; the margin gate
# checks both directions and the schedule between the entries.

# %%
print(table, table.design)
plots.fig_gain_table(table)

# %%
print(check.check_table(table, robot, source="default manoeuvre table").to_text(verbose=False))

# %% [markdown]
# ## Reverse docking in closed loop
#
# The vehicle reverses at 0.3 m/s, 4.5 m straight south into a pallet bay at (14, 1.5),
# from 100 mm lateral offset and 3° heading error (localizer, odometry and actuator limits
# in the loop, SPEC §9 error model). Pure pursuit (on O, reverse variant) and the rear-axle
# feedback law (Stanley's reverse counterpart) run on the same plant and random numbers.
# The figures of merit are the errors at the bay (final |ε_O|, final |ξ|).

# %%
results = report.single_runs(spec, inputs)
print(report.format_table(report.report_from_results(results, seed=spec.seed)))

# %%
vplots.fig_planned_vs_real(results["law"])

# %%
vplots.fig_errors_time(results["law"])

# %%
vplots.fig_overlay(results)

# %% [markdown]
# ## Why the simple law cannot reverse
#
# ### 1. The derivation
#
# Written for O, the simple law is (22), γ̇ = −a ε_O − (b + aL) ξ − (b + v/L) γ. Its closed
# loop factors into the placed pair s² + b s + a v and the zero dynamics s + v/L (24); the
# latter is not affected by a or b at all:

# %%
m22 = derivation.derive("22")
display(Math(r"(22):\quad \det(sI - A) = " + sp.latex(m22.factored())))
display(Math(r"\text{roots: } " + sp.latex(m22.poles())))

# %% [markdown]
# ### 2. The workbench refuses it, with the reason

# %%
pair = placement.poles_from_spec("simple", 0.8, 1.0)
attempts = {
    "tune a manoeuvre table with the simple law": lambda: gains.tune(
        "manoeuvre", "simple", None, pair, [-0.3, 0.3], robot
    ),
    "tune a simple-law table with reverse speeds": lambda: gains.tune(
        "cruise", "simple", None, pair, [-0.3, -0.1], robot
    ),
    "place the simple law's poles at v = −0.3 m/s": lambda: placement.place("22", pair, [-0.3], L),
}
for what, attempt in attempts.items():
    try:
        attempt()
        display(Markdown(f"- {what}: accepted (unexpected)"))
    except TricycleInputError as err:
        display(Markdown(f"- **{what}** → refused: `{err}`"))

# %% [markdown]
# ### 3. What would happen: the unstable −v/L pole
#
# Take the simple-law gains placed at +0.3 m/s (pair ζ = 0.8, ω_n = 1) and use them at
# −0.3 m/s. Two things go wrong: a v < 0 puts one root of the pair s² + b s + a v in the
# right half-plane, and the zero-dynamics pole −v/L = +0.3 1/s is there too. The first
# could be repaired by flipping the sign of a; the second cannot — no gain appears in it.
# `robustness.fixed_gain_interval` gives 0 < v < ∞ for any a, b > 0: no reverse speed is
# stable.

# %%
a_s, b_s, _ = placement.place("22", pair, 0.3, L)
print(f"simple-law gains at +0.3 m/s: a = {float(a_s):.3f}, b = {float(b_s):.3f}")
print(
    "closed-loop poles at +0.3 m/s:",
    np.round(placement.poles_of_gains("22", a_s, b_s, None, 0.3, L), 3),
)
print(
    "closed-loop poles at −0.3 m/s:",
    np.round(placement.poles_of_gains("22", a_s, b_s, None, -0.3, L), 3),
)
lo, hi = robustness.fixed_gain_interval(robustness.LoopModel("22", L), a_s, b_s, None, 0.3)
print(f"stable speed interval of these gains: {float(lo)} < v < {float(hi)} m/s")
plots.fig_pole_map(
    [placement.poles_of_gains("22", a_s, b_s, None, -0.3, L)],
    labels=["simple law (22) at v = −0.3 m/s"],
    zero_dynamics=0.3 / L,
    title="Simple law in reverse",
)

# %%
plots.fig_stable_speed_interval(
    "22", a_s, b_s, None, L, np.linspace(-1.0, 1.0, 201), design_speed=0.3
)

# %% [markdown]
# The linearised responses from python-control, at −0.3 m/s after a 100 mm offset of O:
# the simple law with those gains diverges (the e^{0.3 t} mode of the zero dynamics), while
# the general law (11) placed for −0.3 m/s (poles −1, −0.8 ± 0.6j 1/s) converges. (The
# model is linear: beyond a few degrees its magnitudes mean nothing; the point is the
# exponential growth.)

# %%
plots.fig_responses("22", a_s, b_s, None, -0.3, L, offset=0.1, horizon=15.0)

# %%
a_g, b_g, c_g = placement.place("11", placement.poles_from_spec("general", 0.8, 1.0), -0.3, L)
print(
    f"general law (11) at −0.3 m/s: a = {float(a_g):.3f}, b = {float(b_g):.3f} (< 0), "
    f"c = {float(c_g):.3f}"
)
plots.fig_responses("11", float(a_g), float(b_g), float(c_g), -0.3, L, offset=0.1, horizon=15.0)

# %% [markdown]
# ### 4. The general law's fixed gains in reverse
#
# Routh–Hurwitz (19): with a > 0, b < 0, c > 0 the fixed gains are stable for
# b c / a < v < 0 — a reverse interval, mirror image of the forward one (18). Scheduling on
# the measured speed keeps every speed of the manoeuvre range inside it.

# %%
plots.fig_stable_speed_interval(
    "11", float(a_g), float(b_g), float(c_g), L, np.linspace(-3.0, 1.0, 201), design_speed=-0.3
)
