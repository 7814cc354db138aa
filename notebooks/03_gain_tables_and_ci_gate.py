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
# # 3 · Gain tables and the CI gate
#
# Because b ∝ 1/v and a ∝ 1/v² (SPEC §4.1), the vehicle controller does not use one set
# of gains but a **table over speed**, interpolated by the SPEC §10 schedule rule (linear
# in v between neighbouring entries of the same direction, never across v = 0, the nearest
# entry held beyond the ends and towards zero). This notebook
#
# 1. tunes a cruise table (guide point C, v > 0) and a manoeuvre table (guide point O,
#    forward **and reverse**) with `tricycle_workbench.design.gains.tune`;
# 2. runs the stability-margin gate `design.check.check_table` on them (the same code as
#    `tricycle check`, SPEC §4.4);
# 3. shows a table that fails — every entry is fine, the schedule between them is not —
#    and its report;
# 4. exports the tables as JSON (`tricycle-gains/1`), CSV and a C header.

# %%
from IPython.display import Markdown, display

from tricycle_workbench import notebook

notebook.setup()  # interactive ipympl figures in JupyterLab, static PNG without ipympl

import tempfile
from pathlib import Path

import numpy as np

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design import check, export, gains, placement, plots
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation.cli import build_parser

robot = default_robot()
print(robot)

# %% [markdown]
# ## A cruise table: general law (12), guide point C
#
# Poles −1, −0.8 ± 0.6j [1/s] (ζ = 0.8, ω_n = 1, real pole at ω_n) at every speed of the
# SPEC §9 cruise range 0.1 … 1.5 m/s. The dots are the entries, the lines the schedule the
# controller (and the generated C header) will apply between them.

# %%
poles = placement.poles_from_spec("general", 0.8, 1.0)
cruise = gains.tune("cruise", "general", None, poles, np.arange(0.1, 1.55, 0.1), robot)
plots.fig_gain_table(cruise)

# %% [markdown]
# The gate checks every entry (Routh–Hurwitz at v, the fixed gains' speed interval, damping
# and decay of every pole, the ±2 % wheelbase mismatch, the sampled loop at T = 20 ms, loop
# margins with the 0.05 s steering servo in the loop) **and** the schedule between the
# entries (exact unstable ranges from the Hurwitz polynomials, worst points by search).

# %%
report = check.check_table(cruise, robot, source="cruise.json")
print(report.to_text(verbose=False))
print("exit code:", report.exit_code)

# %% [markdown]
# ## A manoeuvre table: general law (11), guide point O, reverse included
#
# In manoeuvre mode the vehicle guides O, forward and backwards (−0.5 … 0.5 m/s). The
# pole placement gives b the sign of v, so reverse is just the other half of the table
# (Routh–Hurwitz (19)). Here with **distance-domain** poles (per metre travelled): the
# gains scale with |v| (b with v), so the vehicle draws the same path at every speed, and an
# entry at v = 0 is allowed, where every gain vanishes (the law holds the steering at
# standstill). The schedule never interpolates across v = 0.

# %%
manoeuvre = gains.tune(
    "manoeuvre",
    "general",
    None,
    placement.poles_from_spec("general", 0.8, 2.0),
    np.linspace(-0.5, 0.5, 11),
    robot,
    domain="distance",
)
plots.fig_gain_table(manoeuvre)

# %%
report_m = check.check_table(manoeuvre, robot, source="manoeuvre.json")
print(report_m.to_text(verbose=False))

# %% [markdown]
# The simple law cannot be used in manoeuvre mode: the tuner refuses it with the reason
# (its zero-dynamics pole −v/L is unstable in reverse; notebook 6 shows why).

# %%
try:
    gains.tune(
        "manoeuvre",
        "simple",
        None,
        placement.poles_from_spec("simple", 0.8, 1.0),
        [-0.3, 0.3],
        robot,
    )
except TricycleInputError as err:
    display(Markdown(f"**Refused:** {err}"))

# %% [markdown]
# ## A table that fails the gate
#
# The same poles as the cruise table, but only **two entries**, 0.2 and 1.5 m/s. Each entry
# on its own is perfect (its poles are the requested ones), yet between them the linearly
# interpolated gains are far from any placement: the damping of the scheduled loop drops
# to ζ ≈ 0.09 near 1.1 m/s. A check of the grid alone would pass it; the gate searches the
# schedule and fails it, naming where and why.

# %%
sparse = gains.tune("cruise", "general", None, poles, [0.2, 1.5], robot)
bad_report = check.check_table(sparse, robot, source="sparse.json")
print(bad_report.to_text(verbose=False))
print("exit code:", bad_report.exit_code)

# %%
plots.fig_schedule_check(sparse, robot=robot, report=bad_report)

# %% [markdown]
# Along the full cruise table the same curves stay above the gate everywhere:

# %%
plots.fig_schedule_check(cruise, robot=robot, report=report)

# %% [markdown]
# ## Export: JSON, CSV and a C header
#
# `design.export.write_gain_table` writes atomically in the format given by the suffix. The
# C header implements the same schedule rule as `GainTable.schedule` (the tests compile it
# and compare). Files go to a temporary folder here.

# %%
out = Path(tempfile.mkdtemp(prefix="tricycle-gains-"))
for table, name in ((cruise, "cruise"), (manoeuvre, "manoeuvre")):
    for suffix in (".json", ".csv", ".h"):
        export.write_gain_table(table, out / f"{name}{suffix}")
print(sorted(p.name for p in out.iterdir()))
print((out / "cruise.csv").read_text().splitlines()[:4])

# %%
header = (out / "manoeuvre.h").read_text()
print("\n".join(header.splitlines()[:40]))

# %% [markdown]
# The JSON file loads back strictly (`load_gain_table` validates every field) and gives
# the same schedule:

# %%
loaded = gains.load_gain_table(out / "cruise.json")
query = np.array([0.05, 0.37, 1.0, 2.0])
print("schedule a(v) from the file: ", loaded.schedule(query)[0])
print("schedule a(v) in memory:     ", cruise.schedule(query)[0])

# %% [markdown]
# ## The same gate from the command line
#
# In CI the gate is `tricycle check GAINS.json`, exit code 1 when a gated check fails. The
# cell runs the command-line handler in-process on the failing table written to disk.

# %%
export.write_gain_table(sparse, out / "sparse.json")
args = build_parser().parse_args(["check", str(out / "sparse.json")])
print("exit code:", args.func(args))
