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
# # 7 · Optimised tuning: the limits choose the poles
#
# Notebook 2 places poles the designer picks. `tricycle tune --optimize`
# (`design.optimize`, docs/tuning.md) turns the question around: given the truck's
# steering limits and a design offset, which poles of the general law (12) correct that
# offset fastest without asking the servo for more than it can give? Here the optimiser
# solves one entry, at one speed, for the 1.6 m truck of the README, with the settings of
# `tune --optimize`; every slider move re-solves it (0.1–0.4 s) and redraws the predicted
# response.
#
# ## What the optimiser minimises
#
# Started from the design initial condition (ε_G, ξ, γ) = (e0, 0, 0), the loop that
# `tricycle check` evaluates (the law's row and the steering servo's lag τ) is scored by
# the **error distance**
#
# J = (1/|e0|) ∫ |ε_G(t)| |v| dt  [m],
#
# the area between the guide point's path and the reference line, divided by the initial
# offset: the number of metres the truck would drive if it kept the whole offset e0 and then
# dropped it at once. A slow tail costs, and so does an overshoot (|ε_G| counts on both sides).
#
# Why not the 2 % settling distance, the number a customer asks for? Because it is a
# threshold: it is the last distance at which |ε_G| leaves the band, and a design that
# minimises it ends with a small undershoot lobe that just touches the band's edge. Shift a
# gain by a hair and that lobe pokes out, and the settling distance jumps to the next
# crossing, often twice as far. An optimiser cannot descend on such a function, and a truck
# whose gains are never exact cannot keep the result. J changes smoothly with every gain, so
# its optimum stays near-optimal when the gains are off a little. A bound on the settling
# distance is still available (`--max-settling-distance`, a constraint, not the objective).
#
# The constraints, each checked on the exact response after every solve: the peak
# commanded steering rate ≤ headroom × steering-rate limit, the peak steering angle ≤ its
# limit, the overshoot of ε_G ≤ max overshoot × |e0|, the damping of every closed-loop pole
# ≥ the minimum (also with the wheelbase off by ±2 % and in the sampled loop) and a pose-only
# delay margin ≥ 0.02 s. The constraints that bind at the optimum are reported **active**;
# their limit lines are drawn red in the figure.

# %%
import dataclasses
import math

from IPython.display import Markdown, display

from tricycle_workbench import notebook

notebook.setup()  # interactive ipympl figures in JupyterLab, static PNG without ipympl

import ipywidgets as widgets

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design import optimize, plots
from tricycle_workbench.plant.robot import Robot

truck = Robot(
    wheelbase=1.6,
    laser_offset=1.2,
    steer_max=math.radians(70.0),
    steer_rate_max=math.radians(45.0),
)
print(
    f"truck: L = {truck.wheelbase} m, steer_max = {math.degrees(truck.steer_max):g} deg, "
    f"steer_rate_max = {math.degrees(truck.steer_rate_max):g} deg/s, "
    f"servo lag {truck.steer_lag:g} s"
)

# %% [markdown]
# ## The dashboard
#
# The sliders set the truck's steering-rate and steering-angle limits, the rate headroom (the
# fraction of the rate limit the design may use: the rest is left for disturbances), the
# design offset e0, the overshoot bound, the minimum damping and the speed. Executed
# headless (CI) the dashboard renders once with its defaults: 45 °/s, 70°, headroom 0.8,
# e0 = 0.2 m, overshoot ≤ 5 %, ζ ≥ 0.4, v = 1 m/s. In JupyterLab it re-solves when a
# slider is released. An impossible combination (try max overshoot 0) shows the optimiser's
# **Infeasible** message: the constraint that cannot be met and the best value reachable.


# %%
def optimised(rate_limit, steer_limit, headroom, e0, max_overshoot, min_damping, speed):
    robot = dataclasses.replace(
        truck, steer_rate_max=math.radians(rate_limit), steer_max=math.radians(steer_limit)
    )
    try:
        spec = optimize.OptimizeSpec(
            initial_offset=e0,
            rate_headroom=headroom,
            max_overshoot=max_overshoot,
            min_damping=min_damping,
        )
        (result,) = optimize.optimize_entries("12", spec, robot, [speed])
    except optimize.Infeasible as err:
        best = "none" if err.best is None else f"{err.best:.3g}"
        display(Markdown(f"**Infeasible** ({err.constraint}; best reachable: {best}): {err}"))
        return None
    except TricycleInputError as err:
        display(Markdown(f"**Refused:** {err}"))
        return None
    poles = ", ".join(f"{p.real:.3f}{p.imag:+.3f}j" for p in result.poles)
    display(
        Markdown(
            f"poles [1/s]: {poles}  \n"
            f"gains: a = {result.a:.4g} 1/(m·s), b = {result.b:.4g} 1/s, c = {result.c:.4g} 1/s"
            f"  \nζ = {result.zeta:.3f}, J = {result.cost:.4g} m, settling distance "
            f"{result.metrics['settling']:.3g} m, overshoot {result.metrics['overshoot']:.3g}"
            f"  \nactive constraints: **{', '.join(result.active) or 'none'}**"
        )
    )
    return plots.fig_optimised_entry(result, robot, spec)


def slider(value, lo, hi, step, description):
    return widgets.FloatSlider(
        value=value,
        min=lo,
        max=hi,
        step=step,
        description=description,
        continuous_update=False,  # one solve when the slider is released, not one per pixel
        style={"description_width": "initial"},
    )


dashboard_widget = widgets.interact(
    optimised,
    rate_limit=slider(45.0, 10.0, 120.0, 5.0, "steering-rate limit [°/s]"),
    steer_limit=slider(70.0, 20.0, 85.0, 5.0, "steering-angle limit [°]"),
    headroom=slider(0.8, 0.3, 1.0, 0.05, "rate headroom [–]"),
    e0=slider(0.2, 0.05, 1.0, 0.05, "initial offset e0 [m]"),
    max_overshoot=slider(0.05, 0.0, 0.3, 0.01, "max overshoot [–]"),
    min_damping=slider(0.4, 0.1, 0.9, 0.05, "min damping ζ [–]"),
    speed=slider(1.0, 0.1, 2.0, 0.05, "speed v [m/s]"),
)

# %% [markdown]
# ## An infeasible specification
#
# No overshoot at all, at the defaults otherwise: the optimiser reports that the bound cannot
# be met and how small an overshoot it can reach (it bisects on the bound, so this takes a few
# seconds rather than a fraction of one).

# %%
optimised(45.0, 70.0, 0.8, 0.2, 0.0, 0.4, 1.0)
