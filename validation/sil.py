"""Software in the loop: the exported C law (``tricycle export -o F.c``) in the closed loop.

Owns :func:`compile_law` (compile ``F.c`` with the system ``cc`` into a shared library and
load it with ctypes), :class:`CLaw` (the loaded library: one call per state, its mode,
variant and provenance) and :class:`CLawController` (our :class:`LawController` whose
``steer`` stage, schedule + law + saturation, is the C function; the error measurement and
the path references stay the controller's). ``tricycle validate --law-c F.c`` uses it through
``SimulationOptions.law_backends``; :func:`max_trajectory_difference` compares two runs.
"""

import ctypes
import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from tricycle_workbench.core.errors import TricycleInputError, input_error
from tricycle_workbench.design.codegen import COMPILE_FLAGS, STATUS
from tricycle_workbench.validation.closed_loop import SimulationOptions, run_rng, simulate
from tricycle_workbench.validation.controllers import LawController

__all__ = [
    "CLaw",
    "CLawController",
    "compile_law",
    "format_sil",
    "max_trajectory_difference",
    "run_sil",
]

_IN_FIELDS = (
    "eps_m",
    "xi_rad",
    "gamma_rad",
    "v_mps",
    "kappa_per_m",
    "gamma_ref_rad",
    "xi_ref_rad",
    "dgamma_ref_ds_per_m",
)


class _In(ctypes.Structure):
    _fields_ = [*((f, ctypes.c_double) for f in _IN_FIELDS), ("direction", ctypes.c_int)]


class _Out(ctypes.Structure):
    _fields_ = [
        ("u_cmd_radps", ctypes.c_double),
        ("u_law_radps", ctypes.c_double),
        ("a", ctypes.c_double),
        ("b", ctypes.c_double),
        ("c", ctypes.c_double),
        ("saturated", ctypes.c_int),
        ("status", ctypes.c_int),
    ]


def _provenance(text, source):
    """The ``key: value`` provenance lines of an exported file's leading comment."""
    meta = {}
    for m in re.finditer(r"^ \* (\w+): (.*)$", text.split("*/", 1)[0], flags=re.M):
        if m.group(1) == "equation":
            continue
        try:
            meta[m.group(1)] = json.loads(m.group(2))
        except json.JSONDecodeError:
            continue
    for key in ("mode", "variant", "law", "wheelbase_m"):
        if key not in meta:
            raise input_error(
                source, key, None, "a C file written by `tricycle export -o F.c` (provenance)"
            )
    return meta


class CLaw:
    """A compiled exported law.

    Attributes
    ----------
    source : str
    prefix : str
        The C prefix (``P`` of ``P_law``).
    provenance : dict
        The provenance fields of the file's comment (mode, variant, law, wheelbase_m, ...).
    """

    def __init__(self, lib, prefix, provenance, source):
        self.lib = lib
        self.prefix = prefix
        self.provenance = provenance
        self.source = source
        self.mode = provenance["mode"]
        self.variant = provenance["variant"]
        self._fn = getattr(lib, f"{prefix}_law")
        self._fn.argtypes = [ctypes.POINTER(_In), ctypes.POINTER(_Out)]
        self._fn.restype = ctypes.c_int
        self._in, self._out = _In(), _Out()
        self.calls = 0

    def call(self, direction=1, **inputs):
        """One call: keyword inputs (``_IN_FIELDS``, missing = 0) -> dict of the outputs."""
        x = self._in
        for f in _IN_FIELDS:
            setattr(x, f, float(inputs.get(f, 0.0)))
        x.direction = int(direction)
        status = self._fn(ctypes.byref(x), ctypes.byref(self._out))
        self.calls += 1
        o = self._out
        return {
            "status": status,
            "u_cmd": o.u_cmd_radps,
            "u_law": o.u_law_radps,
            "a": o.a,
            "b": o.b,
            "c": o.c,
            "saturated": bool(o.saturated),
        }

    def __call__(self, ctrl):
        """The ``SimulationOptions.law_backends`` hook: ``ctrl`` with this law in the loop."""
        return CLawController(ctrl, self)

    def check_table(self, table, source):
        """Refuse a C law exported from a table other than ``table`` (mode, law, variant, L)."""
        p = self.provenance
        for key, have in (
            ("mode", table.mode),
            ("law", table.law),
            ("variant", table.variant),
            ("wheelbase_m", float(table.wheelbase)),
        ):
            if p[key] != have:
                raise input_error(
                    source, key, p[key], f"{have!r}, the {table.mode} table's (export it again)"
                )


def compile_law(path, *, cc="cc"):
    """Compile an exported ``F.c`` (with its ``F.h`` beside it) and load it.

    Raises
    ------
    TricycleInputError
        No ``cc`` on the PATH, an unreadable file, a file that is not an export, or a
        compilation error (its first line).
    """
    src = str(path)
    path = Path(path)
    if path.suffix != ".c":
        raise input_error("--law-c", None, src, "a .c file written by `tricycle export -o F.c`")
    if not path.is_file():
        raise TricycleInputError(f"{src}: file not found", source=src)
    text = path.read_text(encoding="utf-8", errors="replace")
    prov = _provenance(text, src)
    m = re.search(r"^int (\w+)_law\(const \w+_law_input \*in", text, flags=re.M)
    if m is None:
        raise input_error(src, None, "no P_law function", "a file written by `tricycle export`")
    exe = shutil.which(cc)
    if exe is None:
        raise input_error(
            "--law-c", None, src, f"a system C compiler `{cc}` on the PATH to compile it (none)"
        )
    with tempfile.TemporaryDirectory(prefix="tricycle-sil-") as tmp:
        lib_path = Path(tmp) / "law.so"
        cmd = [exe, *COMPILE_FLAGS, "-fPIC", "-shared", "-o", str(lib_path), str(path), "-lm"]
        run = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if run.returncode != 0:
            first = (run.stderr.strip().splitlines() or ["(no message)"])[0]
            raise input_error(src, None, first, f"C that compiles with {' '.join(COMPILE_FLAGS)}")
        lib = ctypes.CDLL(str(lib_path))
    return CLaw(lib, m.group(1), prov, src)


class CLawController(LawController):
    """A :class:`LawController` whose schedule, law and saturation run in the exported C."""

    def __init__(self, ctrl, claw):
        if ctrl.params.curvature_compensation:
            raise input_error(
                claw.source, "curvature_compensation", True, "False (not exported to C)"
            )
        self.__dict__.update(ctrl.__dict__)
        self.claw = claw
        self.name = f"{ctrl.name}-c"
        self.c_status = {}

    def steer(self, sig):
        """The C law per run -> ``(u_sat, saturated)``; an error status raises."""
        n = np.broadcast(*(np.asarray(sig[k]) for k in ("eps", "xi", "gamma", "v"))).shape
        arr = {k: np.broadcast_to(np.asarray(sig[k], dtype=float), n) for k in sig}
        u = np.empty(n)
        sat = np.zeros(n, bool)
        direction = int(np.asarray(sig["direction"]).reshape(-1)[0])
        keys = ("eps", "xi", "gamma", "v", "kappa", "gamma_ref", "xi_ref", "dgamma_ref_ds")
        for i in np.ndindex(n):
            out = self.claw.call(
                direction, **{f: arr[k][i] for f, k in zip(_IN_FIELDS, keys, strict=True)}
            )
            st = out["status"]
            self.c_status[st] = self.c_status.get(st, 0) + 1
            if st >= STATUS["NON_FINITE_INPUT"]:
                raise input_error(self.claw.source, "status", st, "0 or 1 from the C law")
            u[i], sat[i] = out["u_cmd"], out["saturated"]
        return u, sat


def max_trajectory_difference(a, b):
    """Largest |difference| of the true x, y [m] (and ψ, γ [rad]) of two runs' time series."""
    out = {}
    for key in ("x", "y", "psi", "gamma"):
        xa, xb = np.asarray(getattr(a, key)), np.asarray(getattr(b, key))
        if xa.shape != xb.shape:
            out[key] = float("inf")
        else:
            out[key] = float(np.max(np.abs(xa - xb))) if xa.size else 0.0
    return out


def _metric_difference(a, b):
    """Largest |difference| of the numeric metrics of two runs (run and per-leg)."""
    ra, la = a.metrics()
    rb, lb = b.metrics()
    pairs = [(ra[0], rb[0])] + [(la[k][0], lb[k][0]) for k in la]
    worst = 0.0
    for x, y in pairs:
        for key, vx in x.items():
            vy = y.get(key)
            if isinstance(vx, bool) or not isinstance(vx, (int, float)):
                if vx != vy:
                    return float("inf")
                continue
            if vx is None or vy is None or not isinstance(vy, (int, float)):
                continue
            if np.isfinite(vx) or np.isfinite(vy):
                worst = max(worst, abs(float(vx) - float(vy)))
    return worst


def run_sil(spec, inputs, files):
    """``validate --law-c``: the single runs with the C law, and the comparison with Python.

    Parameters
    ----------
    spec : tricycle_workbench.validation.campaign.CampaignSpec
    inputs : dict
        ``campaign.load_inputs(spec)``.
    files : list of str
        Exported ``.c`` files, at most one per mode, each a mode the scenario uses.

    Returns
    -------
    (dict, dict)
        The single runs (``"law"`` = the C law's run, the peers as usual) and the SIL report:
        the files per mode, the modes left to Python, the C status counts, the largest
        trajectory difference [m] (x, y; ψ, γ in rad) and the largest metric difference.
    """
    modes = inputs["scenario"].modes()
    backends = {}
    for f in files:
        claw = compile_law(f)
        if claw.mode not in modes:
            raise input_error(
                f, "mode", claw.mode, f"a mode of scenario {inputs['scenario'].name}: "
                f"{', '.join(modes)}",
            )  # fmt: skip
        if claw.mode in backends:
            raise input_error("--law-c", None, f, f"one file per mode ({claw.mode} given twice)")
        claw.check_table(inputs["gains"][claw.mode], f)
        backends[claw.mode] = claw
    runs = {}
    for k in spec.controllers:
        runs[k] = simulate(
            inputs["scenario"], inputs["robot"], inputs["gains"], k, n=1,
            rng=run_rng(spec.seed, 0), reflector_map=inputs["map"], errors=inputs["errors"],
            options=SimulationOptions(randomise=spec.randomise, pose_feedback=spec.pose_feedback),
        )  # fmt: skip
    c_run = simulate(
        inputs["scenario"], inputs["robot"], inputs["gains"], "law", n=1,
        rng=run_rng(spec.seed, 0), reflector_map=inputs["map"], errors=inputs["errors"],
        options=SimulationOptions(
            randomise=spec.randomise, pose_feedback=spec.pose_feedback, law_backends=backends
        ),
    )  # fmt: skip
    traj = max_trajectory_difference(runs["law"], c_run)
    report = {
        "law_c": {m: b.source for m, b in backends.items()},
        "python_modes": [m for m in modes if m not in backends],
        "max_position_difference_m": max(traj["x"], traj["y"]),
        "max_heading_difference_rad": traj["psi"],
        "max_steer_difference_rad": traj["gamma"],
        "max_metric_difference": _metric_difference(runs["law"], c_run),
        "c_calls": {m: b.calls for m, b in backends.items()},
    }
    runs["law"] = c_run
    return runs, report


def format_sil(report):
    """The SIL lines of ``validate --law-c``'s text output."""
    files = ", ".join(f"{m}: {f}" for m, f in report["law_c"].items())
    py = ", ".join(report["python_modes"]) or "none"
    return (
        f"software in the loop: C law for {files}; Python law for: {py}\n"
        f"largest difference to the Python law: trajectory "
        f"{report['max_position_difference_m']:.3g} m (heading "
        f"{report['max_heading_difference_rad']:.3g} rad, steering "
        f"{report['max_steer_difference_rad']:.3g} rad), metrics "
        f"{report['max_metric_difference']:.3g}"
    )
