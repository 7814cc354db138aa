"""Tests of design.codegen and design.guidance_law: the exported C law against the Python
controller at 10⁵ random states per committed table, the C API's statuses, warning-free
compilation, and the shared law against the derivation's symbolic laws."""

import shutil
import subprocess
from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp

from tricycle_workbench.design import codegen, curvature, derivation, export, guidance_law
from tricycle_workbench.design.gains import load_gain_table, tune
from tricycle_workbench.plant.robot import load_robot
from tricycle_workbench.validation.controllers import LawController, LawParams

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler (cc)")
DATA = "validation/data"
POLES3 = [-1, -0.8 + 0.6j, -0.8 - 0.6j]
POLES2 = [-0.8 + 0.6j, -0.8 - 0.6j]


def _tables():
    out = {n: load_gain_table(f"{DATA}/gains_{n}.json") for n in
           ("cruise", "cruise_general", "manoeuvre")}  # fmt: skip
    out["v13"] = tune("cruise", None, "13", POLES3, [0.2, 0.6, 1.0], 1.0)
    out["v21"] = tune("cruise", "simple", "21", POLES2, [0.2, 0.6, 1.0], 1.0)
    out["v22"] = tune("cruise", "simple", "22", POLES2, [0.2, 0.6, 1.0], 1.0)
    return out


def _path(reverse):
    return SimpleNamespace(reverse=reverse, length=5.0, curvature=lambda s: np.zeros_like(s))


def _compile(tmp_path, table, robot, name):
    from tricycle_workbench.validation.sil import compile_law

    c_text, h_text = codegen.law_c(table, robot, name)
    (tmp_path / f"{name}.c").write_text(c_text)
    (tmp_path / f"{name}.h").write_text(h_text)
    return compile_law(tmp_path / f"{name}.c")


def test_law_options_are_the_controllers_defaults():
    p = LawParams()
    o = export.LAW_OPTIONS
    assert (o["exact"], o["feedforward"], o["references"]) == (p.exact, p.feedforward, p.references)
    assert o["curvature_compensation"] == p.curvature_compensation
    assert o["reverse_speed_tolerance_mps"] == p.reverse_speed_tolerance


@pytest.mark.parametrize("variant", list(derivation.LAWS))
def test_shared_law_is_the_derivations_law(variant):
    """κ = 0 and no references: the derivation's u; on a steady arc: curvature.arc_law."""
    S = derivation._symbols()
    m = derivation.derive(variant, exact=True)
    L = S["L"]
    ell = m.guide_offset
    eps = sp.Symbol("eps_g")
    z = sp.Integer(0)
    sig = {"eps": eps, "xi": S["xi"], "gamma": S["gamma"], "v": S["v"], "kappa": z,
           "gamma_ref": z, "xi_ref": z, "dgamma_ref_ds": z, "direction": 1,
           "a": S["a"], "b": S["b"], "c": S["c"]}  # fmt: skip
    u = guidance_law.steering_rate(variant, sig, wheelbase=L, offset=ell, xp=sp)
    # the derivation writes ε_G from ε_O: substitute it back
    eps_g = derivation._error_kinematics()[2].subs(S["l"], ell)
    assert sp.simplify(u.subs(eps, eps_g) - m.u) == 0
    # steady arc: arc_law's references, no reference slope
    sy = curvature.symbols()
    law = curvature.arc_law(variant, exact=True)
    sig = {"eps": sy["eps"], "xi": sy["xi"], "gamma": sy["gamma"], "v": sy["v"],
           "kappa": sy["kappa"], "dgamma_ref_ds": z, "direction": 1,
           "a": sy["a"], "b": sy["b"], "c": sy["c"]}  # fmt: skip
    g_ref, x_ref = curvature.arc_reference_symbolic(derivation.guide_point_of(variant))
    sig.update(gamma_ref=g_ref, xi_ref=x_ref)
    off = sy["L"] if derivation.guide_point_of(variant) == "C" else z
    u = guidance_law.steering_rate(variant, sig, wheelbase=sy["L"], offset=off, xp=sp)
    assert sp.simplify(u - law) == 0


def _random_states(table, rng, n):
    s = np.asarray(table.speeds)
    span = max(abs(s).max(), 0.5)
    v = np.concatenate([
        rng.uniform(-1.5 * span, 1.5 * span, n - n // 4 - 40),  # inside and outside the table
        rng.uniform(-0.02, 0.02, n // 8),  # around v = 0
        rng.choice(np.concatenate([s, -s]), n // 8) * (1 + rng.normal(0, 1e-9, n // 8)),
        np.array([0.0, -0.0, 1e-300, -1e-300, *([1e-12] * 36)]),
    ])  # fmt: skip
    rng.shuffle(v)
    return {
        "eps": rng.uniform(-1.0, 1.0, n),
        "xi": rng.uniform(-0.6, 0.6, n),
        "gamma": rng.uniform(-1.5, 1.5, n),
        "v": v,
        "kappa": rng.uniform(-0.8, 0.8, n),
        "gamma_ref": rng.uniform(-1.0, 1.0, n),
        "xi_ref": rng.uniform(-0.5, 0.5, n),
        "dgamma_ref_ds": rng.uniform(-2.0, 2.0, n),
    }


_FIELDS = dict(eps="eps_m", xi="xi_rad", gamma="gamma_rad", v="v_mps", kappa="kappa_per_m",
               gamma_ref="gamma_ref_rad", xi_ref="xi_ref_rad",
               dgamma_ref_ds="dgamma_ref_ds_per_m")  # fmt: skip


@needs_cc
@pytest.mark.parametrize("name", list(_tables()))
def test_c_law_equals_python_controller_at_random_states(tmp_path, name):
    table = _tables()[name]
    robot = load_robot(None)
    claw = _compile(tmp_path, table, robot, f"law_{name}")
    rng = np.random.default_rng(14)
    n = 100_000 if name in ("cruise", "cruise_general", "manoeuvre") else 20_000
    worst = 0.0
    checked = 0
    dirs = [1.0, -1.0] if np.any(table.speeds <= 0) and table.law == "general" else [1.0]
    for direction in dirs:
        x = _random_states(table, rng, n // len(dirs))
        ctrl = LawController(_path(direction < 0), robot, table)
        tol = ctrl.params.reverse_speed_tolerance
        v = x["v"]
        ok = np.ones(v.size, bool) if table.law == "general" else v >= -tol
        v_law = v if table.law == "general" else np.maximum(v, 0.0)
        sig = {**x, "v": v_law, "direction": direction}
        u_py, sat_py = ctrl.steer(sig)
        a_py, _, _ = ctrl.gains(v_law)
        for i in range(v.size):
            out = claw.call(int(direction), **{_FIELDS[k]: x[k][i] for k in _FIELDS})
            if not ok[i]:
                assert out["status"] == codegen.STATUS["REVERSE_NOT_ALLOWED"], v[i]
                assert out["u_cmd"] == 0.0
                continue
            assert out["status"] in (0, 1), (i, out)
            err = abs(out["u_cmd"] - u_py[i]) / max(1.0, abs(u_py[i]))
            worst = max(worst, err)
            assert out["saturated"] == bool(sat_py[i])
            assert out["a"] == a_py[i]
            checked += 1
    print(f"{name}: {checked} random states, largest relative difference {worst:.3g}")
    assert worst <= 1e-12
    assert checked > 0.9 * n * (0.5 if table.law == "simple" else 1.0)


@needs_cc
def test_c_law_statuses(tmp_path):
    robot = load_robot(None)
    cruise = _compile(tmp_path, _tables()["cruise"], robot, "cr")
    man = _compile(tmp_path, _tables()["manoeuvre"], robot, "ma")
    S = codegen.STATUS
    assert cruise.call(1, v_mps=0.5)["status"] == S["OK"]
    assert cruise.call(1, v_mps=3.0)["status"] == S["SPEED_OUTSIDE_TABLE"]
    assert cruise.call(1, v_mps=float("nan"))["status"] == S["NON_FINITE_INPUT"]
    assert cruise.call(1, eps_m=float("inf"), v_mps=0.5)["status"] == S["NON_FINITE_INPUT"]
    assert cruise.call(1, v_mps=-0.5)["status"] == S["REVERSE_NOT_ALLOWED"]
    assert cruise.call(-1, v_mps=0.5)["status"] == S["REVERSE_NOT_ALLOWED"]
    assert cruise.call(0, v_mps=0.5)["status"] == S["BAD_DIRECTION"]
    assert man.call(-1, v_mps=-0.3)["status"] == S["OK"]
    assert man.call(-1, v_mps=-0.9)["status"] == S["SPEED_OUTSIDE_TABLE"]
    bad = cruise.call(1, eps_m=1.0, kappa_per_m=1.0, v_mps=0.5)  # 1 − κ ε = 0
    assert bad["status"] == S["NON_FINITE_OUTPUT"] and bad["u_cmd"] == 0.0


@needs_cc
def test_generated_c_has_no_globals_that_change_and_no_allocation(tmp_path):
    c_text, h_text = codegen.law_c(_tables()["manoeuvre"], load_robot(None), "m")
    for bad in ("malloc", "calloc", "free(", "static double", "static int casadi", "casadi_"):
        assert bad not in c_text.split("*/", 1)[1].replace("static double x", ""), bad
    assert '#include "m.h"' in c_text
    assert "int tricycle_manoeuvre_law(const tricycle_manoeuvre_law_input *in" in h_text
    (tmp_path / "m.c").write_text(c_text)
    (tmp_path / "m.h").write_text(h_text)
    run = subprocess.run(["cc", *codegen.COMPILE_FLAGS, "-c", "m.c"], cwd=tmp_path,
                         capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0 and run.stderr == "", run.stderr
