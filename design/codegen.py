"""The complete guidance law as C99 for the vehicle controller, generated with CasADi (issue 14).

Owns :func:`law_function` (the ``casadi.Function`` of one table's law) and :func:`law_c` (the
``.c`` and ``.h`` texts that ``tricycle export TABLE.json -o F.c`` writes side by side).

One source: the law's arithmetic is :func:`design.guidance_law.steering_rate` and
:func:`design.guidance_law.saturate`, evaluated here with ``xp=casadi`` on ``SX`` symbols; the
Python controller evaluates the same functions with numpy. CasADi's code generator
(``casadi.CodeGenerator``, options ``casadi_real="double"``, ``casadi_int="int"``,
``with_header=False``) writes the kernel; this module keeps only the kernel function, makes it
``static``, maps ``casadi_fmin/fmax`` to C99 ``fmin/fmax`` and marks its unused work arguments
``(void)`` (CasADi's raw output warns about them under ``-Wextra``). The wheelbase, guide
offset and robot limits enter the kernel as arguments, passed from named constants printed
with the shortest round-trip representation.

Around the kernel the ``.c`` holds the table's arrays and the schedule rule
(:func:`design.export.schedule_c`, the same C as the gain header), and the API::

    int P_law(const P_law_input *in, P_law_output *out);

A struct in (the guide-point errors, γ, v, κ, the path references, the direction), a struct
out (the commanded steering rate after schedule, feedforward and saturation, the rate before
saturation, the scheduled gains, a saturation flag, the status). No allocation, no mutable
global, re-entrant. Status (``P_STATUS_*``): ``OK`` 0; ``SPEED_OUTSIDE_TABLE`` 1 (a warning:
|v| beyond the table's speeds on its side, the nearest entry is held, the output is valid);
the errors below set the output rates to 0 (hold the steering): ``NON_FINITE_INPUT`` 2,
``REVERSE_NOT_ALLOWED`` 3 (simple law below −tolerance, or a direction the table has no entry
for), ``BAD_DIRECTION`` 4 (direction not ±1), ``NON_FINITE_OUTPUT`` 5, ``NULL_POINTER`` 6.
"""

import re

import casadi as ca

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design import guidance_law
from tricycle_workbench.design.export import (
    LAW_OPTIONS,
    _check_prefix,
    c_comment,
    num,
    provenance,
    schedule_c,
)

__all__ = ["COMPILE_FLAGS", "PARAMS", "STATUS", "law_c", "law_function"]

#: The parameters the kernel takes after :data:`design.guidance_law.LAW_INPUTS`.
PARAMS = ("wheelbase", "offset", "steer_rate_max", "steer_max", "period")
#: Status codes of the C API (suffixes of ``P_STATUS_``).
STATUS = {
    "OK": 0,
    "SPEED_OUTSIDE_TABLE": 1,
    "NON_FINITE_INPUT": 2,
    "REVERSE_NOT_ALLOWED": 3,
    "BAD_DIRECTION": 4,
    "NON_FINITE_OUTPUT": 5,
    "NULL_POINTER": 6,
}
#: The flags the exported C compiles warning-free with (tests and ``validate --law-c``).
COMPILE_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2")

_INPUT_FIELDS = (
    ("eps_m", "eps", "lateral error of the guide point [m], left of chassis-forward positive"),
    ("xi_rad", "xi", "orientation error xi = psi - theta_p [rad]"),
    ("gamma_rad", "gamma", "measured steering angle [rad]"),
    ("v_mps", "v", "measured speed [m/s], signed (negative in reverse)"),
    ("kappa_per_m", "kappa", "path curvature at the projection, chassis-forward sign [1/m]"),
    ("gamma_ref_rad", "gamma_ref", "steering reference of the guide point [rad] (general, 22)"),
    ("xi_ref_rad", "xi_ref", "orientation reference [rad] (general law, 22)"),
    ("dgamma_ref_ds_per_m", "dgamma_ref_ds", "slope of gamma_ref along the path [rad/m]"),
)


def law_function(table, name="law", *, exact=None, feedforward=None):
    """The ``casadi.Function`` of a table's law: (LAW_INPUTS, PARAMS) -> (u_law, u_sat).

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
        Its variant selects the law (the gains, L, ℓ and the limits are arguments).
    name : str
    exact, feedforward : bool, optional
        Default :data:`design.export.LAW_OPTIONS`.
    """
    exact = LAW_OPTIONS["exact"] if exact is None else exact
    feedforward = LAW_OPTIONS["feedforward"] if feedforward is None else feedforward
    sym = {k: ca.SX.sym(k) for k in guidance_law.LAW_INPUTS}
    par = {k: ca.SX.sym(k) for k in PARAMS}
    u = guidance_law.steering_rate(
        table.variant, sym, wheelbase=par["wheelbase"], offset=par["offset"], exact=exact,
        feedforward=feedforward, xp=ca,
    )  # fmt: skip
    u_sat = guidance_law.saturate(
        u, sym["gamma"], steer_rate_max=par["steer_rate_max"], steer_max=par["steer_max"],
        period=par["period"], xp=ca,
    )  # fmt: skip
    names = [*guidance_law.LAW_INPUTS, *PARAMS]
    return ca.Function(name, [*sym.values(), *par.values()], [u, u_sat], names, ["u_law", "u_sat"])


def _kernel(fun, kernel_name):
    """CasADi's generated C of ``fun``, reduced to one warning-free ``static`` function."""
    cg = ca.CodeGenerator(
        "kernel.c", {"with_header": False, "casadi_real": "double", "casadi_int": "int"}
    )
    cg.add(fun)
    text = cg.dump()
    m = re.search(r"^static int casadi_f0\(.*?\n\}\n", text, flags=re.S | re.M)
    if m is None:  # pragma: no cover - CasADi changed its output layout
        raise RuntimeError("CasADi's generated code has no casadi_f0 kernel")
    body = m.group(0)
    body = body.replace("casadi_fmin(", "fmin(").replace("casadi_fmax(", "fmax(")
    body = body.replace("casadi_sq(", "CASADI_SQ(")
    body = body.replace("casadi_real", "double").replace("casadi_int", "int")
    body = body.replace("static int casadi_f0(", f"static int {kernel_name}(", 1)
    body = body.replace(") {\n", ") {\n  (void)iw; (void)w; (void)mem;\n", 1)
    left = set(re.findall(r"\bcasadi_\w+", body))
    if left:  # pragma: no cover - a helper this module does not map
        raise RuntimeError(f"unmapped CasADi helpers in the kernel: {sorted(left)}")
    return body


def _header(table, p, prov, guard):
    fields = "\n".join(f"    double {f}; /* {doc} */" for f, _, doc in _INPUT_FIELDS)
    status = "\n".join(f"    {p.upper()}_STATUS_{k} = {v}," for k, v in STATUS.items())
    title = (
        "Generated by tricycle-workbench (tricycle export): do not edit by hand. The complete "
        f"guidance law of this {table.mode} table as C99: schedule, law, feedforward and "
        "saturation. The arithmetic is generated with CasADi from design.guidance_law, the "
        "source the Python controller evaluates."
    )
    return f"""{c_comment(table, prov, title)}#ifndef {guard}
#define {guard}

/* Status of {p}_law. 0 and 1: the output is valid (1: |v| outside the table's speeds on its
 * side; the nearest entry is held). >= 2: an error; u_cmd_radps = u_law_radps = 0. */
enum {p}_status {{
{status}
    {p.upper()}_STATUS_LAST_ = 7
}};

/* Inputs. The errors are those of the table's guide point ({table.guide_point}, offset
 * {num(table.guide_offset)} m ahead of O) w.r.t. its projection on the path. Unused fields
 * (the references for the simple law (20)/(21)) must still be finite; set them to 0. */
typedef struct {{
{fields}
    int direction; /* +1 on a forward path, -1 on a reversed path */
}} {p}_law_input;

typedef struct {{
    double u_cmd_radps; /* commanded steering rate after schedule, feedforward, saturation */
    double u_law_radps; /* the law's demand before the saturation [rad/s] */
    double a, b, c;     /* scheduled gains (c = 0 for the simple law) */
    int saturated;      /* 1 when a rate or angle limit clipped the demand */
    int status;         /* enum {p}_status, also returned */
}} {p}_law_output;

/* One control period. Pure function: no allocation, no global state, re-entrant. */
int {p}_law(const {p}_law_input *in, {p}_law_output *out);

#endif /* {guard} */
"""


def law_c(table, robot, stem, prefix=None, prov=None):
    """The ``.c`` and ``.h`` texts of a table's complete law.

    Parameters
    ----------
    table : tricycle_workbench.design.gains.GainTable
    robot : tricycle_workbench.plant.robot.Robot
        Its steering limits and control period are embedded (the saturation).
    stem : str
        File stem: the ``.c`` includes ``"<stem>.h"``.
    prefix : str, optional
        C identifier prefix; default ``tricycle_<mode>``.
    prov : dict, optional
        :func:`design.export.provenance`; default: the table's fields and ``robot``.

    Returns
    -------
    tuple of str
        ``(c_text, h_text)``.
    """
    p = _check_prefix(f"tricycle_{table.mode}" if prefix is None else prefix)
    if not re.match(r"^[A-Za-z0-9_.-]+$", stem):
        raise input_error("-o", None, stem, "a file name of letters, digits, '_', '.', '-'")
    prov = provenance(table, robot=robot) if prov is None else prov
    guard = f"{p.upper()}_LAW_H"
    fun = law_function(table, f"{p}_kernel")
    kernel = _kernel(fun, f"{p}_kernel")
    n_arg = len(guidance_law.LAW_INPUTS) + len(PARAMS)
    speeds = [float(x) for x in table.speeds]
    fwd = any(v > 0 for v in speeds) or any(v == 0 for v in speeds)
    rev = any(v < 0 for v in speeds) or any(v == 0 for v in speeds)
    if table.law == "simple":
        rev = False
    fwd_lo = min((v for v in speeds if v >= 0), default=speeds[0])
    fwd_hi = max((v for v in speeds if v >= 0), default=speeds[0])
    rev_lo = min((v for v in speeds if v <= 0), default=speeds[-1])
    rev_hi = max((v for v in speeds if v <= 0), default=speeds[-1])
    P = p.upper()
    simple = table.law == "simple"
    clamp = (
        f"""    if (v < -{p}_reverse_speed_tolerance_mps) {{
        return {p}_fail(out, {P}_STATUS_REVERSE_NOT_ALLOWED);
    }}
    if (v < 0.0) v = 0.0; /* speeds in [-tol, 0] count as 0 */
"""
        if simple
        else ""
    )  # fmt: skip
    tol = (
        f"static const double {p}_reverse_speed_tolerance_mps = "
        f"{num(LAW_OPTIONS['reverse_speed_tolerance_mps'])};\n"
        if simple
        else ""
    )
    checks = " ||\n        ".join(f"!isfinite(in->{f})" for f, _, _ in _INPUT_FIELDS)
    args = "\n".join(
        f"    x[{i}] = {expr};"
        for i, expr in enumerate(
            [
                "in->eps_m", "in->xi_rad", "in->gamma_rad", "v", "in->kappa_per_m",
                "in->gamma_ref_rad", "in->xi_ref_rad", "in->dgamma_ref_ds_per_m", "dir",
                "a", "b", "c", f"{p}_wheelbase_m", f"{p}_guide_offset_m",
                f"{p}_steer_rate_max_radps", f"{p}_steer_max_rad", f"{p}_control_period_s",
            ]
        )
    )  # fmt: skip
    title = (
        "Generated by tricycle-workbench (tricycle export): do not edit by hand. The complete "
        f"guidance law; API in {stem}.h."
    )
    c_text = f"""{c_comment(table, prov, title)}#include <math.h>
#include "{stem}.h"

/* ---- the gain table and its schedule rule (as in the gain header) ---------------------- */
{schedule_c(table, p, storage="static")}
/* ---- constants: the table's geometry, the robot's limits, the law's options ------------- */
static const double {p}_guide_offset_m = {num(table.guide_offset)};
static const double {p}_steer_rate_max_radps = {num(robot.steer_rate_max)};
static const double {p}_steer_max_rad = {num(robot.steer_max)};
static const double {p}_control_period_s = {num(robot.control_period)};
{tol}static const double {p}_fwd_speed_lo_mps = {num(fwd_lo)};
static const double {p}_fwd_speed_hi_mps = {num(fwd_hi)};
static const double {p}_rev_speed_lo_mps = {num(rev_lo)};
static const double {p}_rev_speed_hi_mps = {num(rev_hi)};
enum {{ {p}_HAS_FWD = {int(fwd)}, {p}_HAS_REV = {int(rev)}, {p}_SIMPLE = {int(simple)} }};

/* ---- the law, schedule-free: generated by CasADi {ca.__version__} from design.guidance_law ----
 * arg: {", ".join([*guidance_law.LAW_INPUTS, *PARAMS])}
 * res: u_law, u_sat */
{kernel}
static int {p}_fail({p}_law_output *out, int status)
{{
    out->u_cmd_radps = 0.0;
    out->u_law_radps = 0.0;
    out->saturated = 0;
    out->status = status;
    return status;
}}

int {p}_law(const {p}_law_input *in, {p}_law_output *out)
{{
    double x[{n_arg}];
    const double *arg[{n_arg}];
    double u_law = 0.0, u_sat = 0.0;
    double *res[2];
    double v, speed, v_sched, dir, a, b, c;
    int i, status = {P}_STATUS_OK;
    if (out == 0) return {P}_STATUS_NULL_POINTER;
    out->a = 0.0; out->b = 0.0; out->c = 0.0;
    if (in == 0) return {p}_fail(out, {P}_STATUS_NULL_POINTER);
    if ({checks}) {{
        return {p}_fail(out, {P}_STATUS_NON_FINITE_INPUT);
    }}
    if (in->direction != 1 && in->direction != -1) return {p}_fail(out, {P}_STATUS_BAD_DIRECTION);
    if ((in->direction > 0 && !{p}_HAS_FWD) || (in->direction < 0 && !{p}_HAS_REV)) {{
        return {p}_fail(out, {P}_STATUS_REVERSE_NOT_ALLOWED);
    }}
    dir = (double)in->direction;
    v = in->v_mps;
{clamp}    speed = fabs(v);
    /* at a stop, a tiny speed of the path's direction selects that direction's entries */
    v_sched = dir * (speed > 0.0 ? speed : 1e-12);
    {p}_gains(v_sched, &a, &b, &c);
    if (v_sched >= 0.0 ? (v_sched < {p}_fwd_speed_lo_mps || v_sched > {p}_fwd_speed_hi_mps)
                       : (v_sched < {p}_rev_speed_lo_mps || v_sched > {p}_rev_speed_hi_mps)) {{
        status = {P}_STATUS_SPEED_OUTSIDE_TABLE;
    }}
{args}
    for (i = 0; i < {n_arg}; i++) arg[i] = &x[i];
    res[0] = &u_law;
    res[1] = &u_sat;
    {p}_kernel(arg, res, 0, 0, 0);
    out->a = a; out->b = b; out->c = {p}_HAS_C ? c : 0.0;
    if (!isfinite(u_law) || !isfinite(u_sat)) return {p}_fail(out, {P}_STATUS_NON_FINITE_OUTPUT);
    out->u_cmd_radps = u_sat;
    out->u_law_radps = u_law;
    out->saturated = u_sat != u_law;
    out->status = status;
    return status;
}}
"""
    return c_text, _header(table, p, prov, guard)
