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
# # 2 · Placing the poles
#
# The closed loop of the general law is the cubic (17), s³ + c s² + (b v/L) s + a v²/L, so
# one real pole −λ and a complex pair −σ ± jω are placed by (SPEC §4.1)
#
# c = λ + 2σ,  b = L (2σλ + σ² + ω²) / v,  a = L λ (σ² + ω²) / v².
#
# The simple law (20) places only the pair of (23), b = 2ζω_n, a = ω_n²/v; its third pole
# is the zero dynamics −v/L (24), which the designer does not choose.
#
# Use the sliders below: the real pole λ, the pair's damping ζ and natural frequency ω_n,
# the speed v and the pole domain (time: poles in 1/s; distance: poles in 1/m travelled,
# s = |v| μ). The dashboard shows the requested and achieved poles, the initial-offset and
# lane-change responses of the linearised loop computed by python-control, and the speed
# interval on which the **fixed** gains of this design stay stable (Routh–Hurwitz (18)/(19)).
# Every number comes from `design.placement`; the figures from `design.plots`.

# %%
from IPython.display import Markdown, display

from tricycle_workbench import notebook

notebook.setup()  # interactive ipympl figures in JupyterLab, static PNG without ipympl

import ipywidgets as widgets
import numpy as np

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design import derivation, gains, placement, plots, robustness
from tricycle_workbench.plant.robot import default_robot

robot = default_robot()
L = robot.wheelbase
print(f"default robot (illustrative, SPEC §9): L = {L} m")

# %% [markdown]
# ## The dashboard
#
# Executed headless (CI) the dashboard renders once with its defaults: law (12), λ = 1,
# ζ = 0.8, ω_n = 1 (poles −1, −0.8 ± 0.6j), v = 0.5 m/s. In JupyterLab every slider redraws
# it. Try the simple law (20) at a negative speed: the workbench refuses it (notebook 6).


# %%
def dashboard(variant="12", real_pole=1.0, zeta=0.8, wn=1.0, speed=0.5, domain="time"):
    law = derivation.law_of(variant)
    ratio = real_pole / wn if law == "general" else None
    poles = placement.poles_from_spec(law, zeta, wn, real_ratio=ratio)
    try:
        return plots.fig_placement(variant, poles, speed, L, domain=domain)
    except TricycleInputError as err:
        display(Markdown(f"**Refused:** {err}"))
        return None


wide = {"description_width": "initial"}
domain_buttons = widgets.ToggleButtons(options=["time", "distance"], value="time")
real_pole_slider = widgets.FloatSlider(value=1.0, min=0.1, max=4.0, step=0.1, style=wide)
wn_slider = widgets.FloatSlider(value=1.0, min=0.1, max=4.0, step=0.1, style=wide)


def label_pole_sliders(change=None):
    """The pole sliders' unit follows the domain: 1/s (time) or 1/m (distance)."""
    unit = gains.POLE_UNITS[domain_buttons.value]
    real_pole_slider.description = f"λ [{unit}]"
    wn_slider.description = f"ωₙ [{unit}]"


label_pole_sliders()
domain_buttons.observe(label_pole_sliders, names="value")
dashboard_widget = widgets.interact(
    dashboard,
    variant=widgets.Dropdown(options=["12", "13", "11", "20", "21", "22"], value="12"),
    real_pole=real_pole_slider,
    zeta=widgets.FloatSlider(value=0.8, min=0.1, max=1.5, step=0.05, description="ζ [–]"),
    wn=wn_slider,
    speed=widgets.FloatSlider(
        value=0.5, min=-1.5, max=1.5, step=0.05, description="v [m/s]", style=wide
    ),
    domain=domain_buttons,
)
# %% [markdown]
# ## The gains of one design over speed
#
# `placement.place` is vectorised over speeds. With time-domain poles b ∝ 1/v and
# a ∝ 1/v² (b takes the sign of v, so reverse needs no special case); with distance-domain
# poles c ∝ |v|, b ∝ v, a ∝ |v| and every gain vanishes at standstill.

# %%
poles = placement.poles_from_spec("general", 0.8, 1.0)
speeds = np.array([-1.0, -0.5, -0.2, 0.2, 0.5, 1.0])
for domain in placement.DOMAINS:
    a, b, c = placement.place("12", poles, speeds, L, domain)
    display(Markdown(f"**{domain} domain** (poles {np.round(poles, 3).tolist()})"))
    display(
        Markdown(
            "| v [m/s] | a | b | c |\n|---|---|---|---|\n"
            + "\n".join(
                f"| {v:+.2f} | {ai:.3f} | {bi:.3f} | {ci:.3f} |"
                for v, ai, bi, ci in zip(speeds, a, b, c, strict=True)
            )
        )
    )

# %% [markdown]
# ## Fixed gains are stable only on a speed interval
#
# Placed at v = 0.5 m/s, the gains a = 4, b = 5.2, c = 2.6 satisfy (18) only for
# 0 < v < b c / a = 3.38 m/s. `robustness.fixed_gain_interval` gives the interval from
# the Routh conditions (here of the ideal loop: no servo lag, plant wheelbase L); the curve is
# the slowest closed-loop pole computed independently from the roots.

# %%
a0, b0, c0 = placement.place("12", poles, 0.5, L)
lo, hi = robustness.fixed_gain_interval(robustness.LoopModel("12", L), a0, b0, c0, 0.5)
print(
    f"a = {float(a0):.3f}, b = {float(b0):.3f}, c = {float(c0):.3f}: stable for "
    f"{float(lo):.3f} < v < {float(hi):.3f} m/s"
)
plots.fig_stable_speed_interval("12", a0, b0, c0, L, np.linspace(-2, 5, 281), design_speed=0.5)

# %% [markdown]
# ## Root loci versus speed
#
# Left: gains scheduled on v (each speed has its own placement) — the time-domain poles do
# not move. Right: the fixed gains of v = 0.5 m/s — as v grows the pair crosses into the
# right half-plane at v = b c / a; as v → 0 the poles crowd the origin.

# %%
plots.fig_root_locus_speed("12", poles, np.linspace(0.1, 4.0, 40), L, design_speed=0.5)

# %% [markdown]
# The same for the simple law (20) with ζ = 0.8, ω_n = 1: the designed pair stays put when
# scheduled, but the zero-dynamics pole −v/L slides along the real axis with speed
# (towards the origin at low speed — it is not placed by the gains).

# %%
pair = placement.poles_from_spec("simple", 0.8, 1.0)
plots.fig_root_locus_speed("20", pair, np.linspace(0.1, 1.5, 29), L, design_speed=0.5)

# %% [markdown]
# ## Time domain versus distance domain, side by side
#
# Top: time-domain poles −1, −0.8 ± 0.6j [1/s] at 0.25, 0.5 and 1 m/s; bottom:
# distance-domain poles −2, −1.6 ± 1.2j [1/m]. Right column: against distance travelled, the
# distance-domain design gives **one** curve at every speed (the path the vehicle draws does
# not depend on its speed). Left column: the time-domain design has the same poles at every
# speed, yet its ε_C(t) still differs, because the initial condition in the canonical
# coordinates does: ε̈_C(0) = −a v ε₀ = −Lλ(σ²+ω²) ε₀ / v.

# %%
plots.fig_time_vs_distance(
    "12", poles, placement.poles_from_spec("general", 0.8, 2.0), [0.25, 0.5, 1.0], L
)

# %% [markdown]
# ## The committed table in python-control
#
# A gain table is also a python-control system (docs/python-control.md): `table.to_ss(v)` is
# the linearised closed loop at speed v with the scheduled gains and, by default, the servo lag
# `tricycle check` assumes; `table.to_tf(v)` its transfer function from the lateral-error
# reference to ε. The committed general-law table at 0.5 m/s: a 100 mm lane change with and
# without the lag, then the Bode plot of ε/ε_ref.

# %%
from importlib import resources

import control
from matplotlib.figure import Figure

table = gains.load_gain_table(
    resources.files("tricycle_workbench.validation").joinpath("data/gains_cruise_general.json")
)
T = np.linspace(0.0, 12.0, 601)
lagged, ideal = table.to_ss(0.5), table.to_ss(0.5, servo_lag=False)
print("poles with the servo lag [1/s]:", np.sort_complex(lagged.poles()).round(3))
fig = Figure(figsize=(7.0, 3.5), layout="constrained")
ax = fig.subplots()
for sys, label in (
    (ideal, "no servo lag: the table's poles"),
    (lagged, "servo lag 0.05 s: check's loop"),
):
    ax.plot(T, 100.0 * control.step_response(sys["eps", "eps_ref"], T).outputs, label=label)
ax.set_xlabel("time [s]")
ax.set_ylabel(r"$\varepsilon_C$ [mm]")
ax.set_title("100 mm lane change at 0.5 m/s (linearised loop)")
ax.legend()
fig

# %%
fig = Figure(figsize=(7.0, 4.5), layout="constrained")
control.bode_plot(table.to_tf(0.5), omega_limits=(0.05, 50.0), ax=fig.subplots(2, 1, squeeze=False))
fig
