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
# # 1 · Deriving the error dynamics
#
# This notebook shows, step by step, how the workbench obtains the linearised closed-loop
# error dynamics of the tricycle AGV (SPEC §2–§4, the paper's equations (8)–(24)).
# Nothing is typed in by hand: every expression below is produced by `design.derivation`,
# which builds the error model from the **same** kinematics functions the simulator uses
# (`plant.kinematics`, evaluated with `xp=sympy`), and by `design.routh` for the
# Routh–Hurwitz conditions. The notebook only displays the results.
#
# Notation: O is the midpoint of the fork-wheel axle, C the centre of the drive-and-steer
# wheel at distance L ahead of O, ψ the heading, γ the steering angle, v the speed of C and
# u = γ̇ the guidance command.

# %%
from IPython.display import Markdown, Math, display

from tricycle_workbench import notebook

notebook.setup()  # interactive ipympl figures in JupyterLab, static PNG without ipympl

import sympy as sp

from tricycle_workbench.design import derivation, routh
from tricycle_workbench.plant import kinematics

# %% [markdown]
# ## Step 1 — the tricycle kinematics (8)
#
# `plant.kinematics.pose_rates` is the one implementation of the kinematics in the project.
# Called with sympy symbols it returns the rates of the pose of O:

# %%
model = derivation.derive("12")
S = model.symbols
psi = sp.Symbol("psi", real=True)
xdot, ydot, psidot = kinematics.pose_rates(psi, S["gamma"], S["v"], S["L"], xp=sp)
display(
    Math(
        r"\dot x_O = "
        + sp.latex(xdot)
        + r",\quad \dot y_O = "
        + sp.latex(ydot)
        + r",\quad \dot\psi = "
        + sp.latex(psidot)
    )
)

# %% [markdown]
# ## Step 2 — error coordinates of a straight reference line (SPEC §3)
#
# The derivation projects the pose on a reference line of arbitrary direction θ_p; the
# lateral offset ε_O of O (left positive) and the orientation error ξ = ψ − θ_p evolve as
# (15) and (16) — sympy simplifies θ_p away. These are the first two rows of the closed-loop
# right-hand side `model.f`; the third row is the guidance law itself.

# %%
eps_o, xi, gamma = model.states
display(Math(r"\dot\varepsilon_O = " + sp.latex(model.f[0]) + r"\qquad (15)"))
display(Math(r"\dot\xi = " + sp.latex(model.f[1]) + r"\qquad (16)"))

# %% [markdown]
# ## Step 3 — the guidance laws, written in (ε_O, ξ, γ)
#
# Each variant is the paper's equation; for guide point C the law uses ε_C = ε_O + L sin ξ
# (10) and ξ_r = ξ + γ (9). `derive(variant).u` is the law as the controller computes it
# (exact geometry), `K` its linearisation u ≈ −K x at the equilibrium x = 0.

# %%
for variant, text in derivation.LAWS.items():
    m = derivation.derive(variant)
    display(Markdown(f"**({variant})** {text} — guide point {derivation.guide_point_of(variant)}"))
    display(Math(r"\dot\gamma = " + sp.latex(m.u) + r",\qquad K = " + sp.latex(m.K)))

# %% [markdown]
# ## Step 4 — Jacobian and characteristic polynomial
#
# Linearising the closed loop at x = 0 gives A (3 × 3) and det(sI − A). For the general law
# all three variants (11), (12), (13) give the **same** cubic (17),
# s³ + c s² + (b v/L) s + a v²/L; the simple law factors into the second-order error
# dynamics (23) times the zero-dynamics pole s = −v/L (24).

# %%
display(Math(r"A_{(12)} = " + sp.latex(model.A)))
for variant in derivation.LAWS:
    m = derivation.derive(variant)
    display(
        Math(
            rf"({variant}):\quad \det(sI - A) = "
            + sp.latex(
                sp.Add(
                    *(cf * S["s"] ** (3 - k) for k, cf in enumerate(m.coefficients)), evaluate=False
                ),
                order="none",
            )
            + (r" = " + sp.latex(m.factored()) if m.law == "simple" else "")
        )
    )

# %% [markdown]
# ### Both guide points, one law
#
# With a symbolic guide offset ℓ (the guide point G at distance ℓ ahead of O; ℓ = 0 is O,
# ℓ = L is C) the polynomial does not depend on ℓ: guiding O or C changes the error signal
# and the meaning of the gains, not the closed-loop poles.

# %%
for variant in ("12", "20"):
    m = derivation.derive(variant, guide_offset="symbolic")
    display(Math(rf"({variant}),\ \ell\ \text{{symbolic}}:\quad u = " + sp.latex(m.u)))
    display(Math(r"\det(sI - A) = " + sp.latex(m.factored())))

# %% [markdown]
# ### Wheelbase mismatch (SPEC §4.4)
#
# When the vehicle's true wheelbase L_p differs from the L the controller uses, the
# derivation keeps both; this is what `tricycle check` evaluates for its wheelbase tolerance.

# %%
for variant in ("12", "20"):
    m = derivation.derive(variant, mismatch=True)
    display(Math(rf"({variant}),\ L_p \ne L:\quad " + sp.latex(m.char_poly.as_expr())))

# %% [markdown]
# ## Step 5 — Routh–Hurwitz (18) and (19)
#
# `design.routh.routh_array` builds the Routh array of the symbolic cubic (sympy has no
# Routh tool); `hurwitz_conditions` turns its first column into simplified relations. With v
# replaced by a positive symbol we obtain (18); with v = −|v| we obtain (19). A fixed set of
# gains is therefore stable only on a speed interval, 0 < v < b c / a forward.

# %%
display(Math(r"\text{Routh array of (17)}: " + sp.latex(routh.routh_array(model.coefficients))))
v_abs = sp.Symbol("|v|", positive=True)
forward = routh.hurwitz_conditions(model.coefficients, {S["v"]: v_abs})
reverse = routh.hurwitz_conditions(model.coefficients, {S["v"]: -v_abs})
display(Math(r"v > 0:\quad " + r",\ ".join(sp.latex(r) for r in forward) + r"\qquad (18)"))
display(Math(r"v < 0:\quad " + r",\ ".join(sp.latex(r) for r in reverse) + r"\qquad (19)"))

# %% [markdown]
# ### The simple law forward and in reverse
#
# For (20) the same machinery gives a > 0, b > 0 (plus conditions implied by them) for
# v > 0. For v < 0 the conditions contradict each other (a > 0 and L a + b < 0 force b < 0,
# while L b > |v| forces b > 0): the zero-dynamics pole −v/L is in the right half-plane
# whatever a and b. That is why the workbench refuses the simple law in reverse
# (notebook 6).

# %%
simple = derivation.derive("20")
display(Math(r"(20):\ " + sp.latex(simple.factored())))
fwd = routh.hurwitz_conditions(simple.coefficients, {S["v"]: v_abs})
rev = routh.hurwitz_conditions(simple.coefficients, {S["v"]: -v_abs})
display(Math(r"v > 0:\quad " + r",\ ".join(sp.latex(r) for r in fwd)))
display(Math(r"v < 0:\quad " + r",\ ".join(sp.latex(r) for r in rev)))
display(Math(r"\text{closed-loop poles (root: multiplicity): } " + sp.latex(simple.poles())))

# %% [markdown]
# The exact variant of (20), with the compensation (v/L) sin γ, has the same linearisation:

# %%
exact = derivation.derive("20", exact=True)
display(Math(r"(20)\ \text{exact}:\ u = " + sp.latex(exact.u)))
display(Math(r"\det(sI - A) = " + sp.latex(exact.factored())))
