"""Benchmark ``closed_loop``: the localizer-in-the-loop harness and the continuous-time loop.

Three measurements, side by side in this process:

1. one ``paper-track`` run (our law, default gains, SPEC §9 errors, dynamic localizer in the
   loop): seconds of simulated time per wall second;
2. the same path's continuous-time closed loop (law (20) evaluated continuously, exact pose
   feedback, no localizer, no sampling, in Frenet coordinates from ``design.curvature``)
   integrated by our code (:class:`tricycle_workbench.design.frenet_loop.ContinuousLoop`: RK4
   compiled as one CasADi ``mapaccum``, built once like python-control's ``nlsys``; its build
   time is reported too) and by python-control (``nlsys`` +
   ``input_output_response``, RK45) with the loosest tolerance of a ladder whose ε(t) agrees
   with ours within 1e-6 m; symmetrically, our RK4 step is the largest of a ladder whose
   ε(t) stays within 1e-7 m of a 1 ms RK4 solution. Both right-hand sides are lambdified
   from the same sympy expressions and built outside the timed region; ``ratio`` =
   python-control time / ours (``ratio_including_build`` adds our CasADi build time);
3. a ``paper-track`` Monte Carlo campaign on 2 local worker processes (1,000 runs; 60 in
   quick mode), the library call ``run_campaign`` with a batch of runs / 2: runs per second;
4. the user's path: ``tricycle validate --scenario paper-track --runs N --no-figures
   --no-progress --format json`` in a subprocess with the CLI's other defaults (workers =
   the CPUs available, 2 here, and its default batch size; interpreter start-up and imports
   included), our law alone
   (``--peers none``, 1,000 runs; 20 in quick mode), and with the two peers (200 runs; 20)
   next to our law alone on the same 200 runs: wall time, runs per second, and CPU seconds
   per controller-run (the subprocess and its workers, from ``getrusage``) — the peers'
   per-run cost next to our law's at the same run count (the same fixed costs per batch; the
   peers' fair-tuning fit, once per campaign, included);
5. one campaign batch of 200 paper-track runs (10 in quick mode) per controller kind in this
   process (``validation.campaign.run_batch``, the peers' fit done before timing): CPU ms per
   run of each kind, the same batch and random streams for all three.

The profile of a campaign batch, before and after issue 16, is in docs/simulation.md
("Campaign performance").
"""

import math
import resource
import subprocess
import sys
import time

import numpy as np

_STEPS = (0.08, 0.05, 0.04, 0.025, 0.02, 0.01)  # RK4 steps tried, largest first [s]
_LADDER = ((1e-6, 1e-9), (1e-7, 1e-10), (1e-8, 1e-11), (1e-9, 1e-12), (1e-10, 1e-12))


def _paper_inputs():
    from tricycle_workbench.validation import campaign as C
    from tricycle_workbench.validation.scenarios import build_paths

    inputs = C.load_inputs(C.CampaignSpec(scenario="paper-track"))
    (path,) = build_paths(inputs["scenario"], inputs["robot"])
    return inputs, path


def _one_run(inputs):
    from tricycle_workbench.validation.closed_loop import run_rng, simulate

    t0 = time.perf_counter()
    res = simulate(
        inputs["scenario"],
        inputs["robot"],
        inputs["gains"],
        "law",
        n=1,
        rng=run_rng(0, 0),
        reflector_map=inputs["map"],
        errors=inputs["errors"],
    )
    wall = time.perf_counter() - t0
    m = res.metrics()[0][0]
    return {
        "simulated_s": float(res.t[-1]),
        "wall_s": wall,
        "sim_s_per_wall_s": float(res.t[-1]) / wall,
        "max_lateral_error_after_transient_mm": 1e3 * m["max_lateral_error_after_transient_m"],
    }


def _continuous(inputs, path, repeats):
    import control as ct

    from tricycle_workbench.design.frenet_loop import ContinuousLoop, frenet_closed_loop

    table = inputs["gains"]["cruise"]
    speed = 0.2
    g = math.asin(inputs["robot"].wheelbase / 1.24)
    q0 = [0.11, -g, g, 0.0]  # 110 mm offset, on the arc's steady reference
    t_end = 24.0
    rhs_ca = frenet_closed_loop(table, path, speed, backend="casadi")
    rhs_py = frenet_closed_loop(table, path, speed, backend="math")
    ref_loop = ContinuousLoop(table, path, speed, t_end, dt=1e-3, rhs=rhs_ca)
    ref = ref_loop.run(q0)
    # our step: the largest of a ladder whose ε(t) is within 1e-7 m of a 1 ms RK4 solution
    for dt in _STEPS:
        t0 = time.perf_counter()
        loop = ContinuousLoop(table, path, speed, t_end, dt=dt, rhs=rhs_ca)
        build = time.perf_counter() - t0
        q = loop.run(q0)
        self_err = float(np.max(np.abs(q[:, 0] - ref[:: round(dt / 1e-3), 0])))
        if self_err <= 1e-7:
            break
    t = loop.t
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        q = loop.run(q0)
        best = min(best, time.perf_counter() - t0)

    sys = ct.nlsys(
        lambda _t, x, _u, _p: rhs_py(x[0], x[1], x[2], x[3]),
        None,
        states=4,
        inputs=0,
        outputs=4,
        name="frenet_closed_loop",
    )
    chosen = None
    for rtol, atol in _LADDER:
        t0 = time.perf_counter()
        resp = ct.input_output_response(
            sys,
            t,
            0.0,
            q0,
            solve_ivp_method="RK45",
            solve_ivp_kwargs={"rtol": rtol, "atol": atol},
        )
        pc = time.perf_counter() - t0
        diff = float(np.max(np.abs(resp.states[0] - q[:, 0])))
        if diff <= 1e-6:
            chosen = (rtol, atol, pc, diff)
            break
    if chosen is None:
        return {"ours_s": best, "agreement": "python-control never within 1e-6 m"}
    rtol, atol, pc, diff = chosen
    pcs = [pc]
    for _ in range(repeats - 1):
        t0 = time.perf_counter()
        ct.input_output_response(
            sys, t, 0.0, q0, solve_ivp_method="RK45",
            solve_ivp_kwargs={"rtol": rtol, "atol": atol},
        )  # fmt: skip
        pcs.append(time.perf_counter() - t0)
    return {
        "ours_s": best,
        "ours_build_s": build,
        "python_control_s": min(pcs),
        "python_control_rtol": rtol,
        "max_abs_eps_difference_m": diff,
        "ours_vs_1ms_rk4_m": self_err,
        "rk4_step_s": dt,
        "ratio": min(pcs) / best,
        "ratio_including_build": min(pcs) / (best + build),
    }


def _campaign(runs):
    import tempfile

    from tricycle_workbench.validation import campaign as C

    spec = C.CampaignSpec(scenario="paper-track", runs=runs, seed=1, batch_size=runs // 2)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = C.run_campaign(spec, tmp, workers=2, progress=False)
        wall = time.perf_counter() - t0
    per = res.per_run_metrics("law")
    mx = [r["max_lateral_error_after_transient_m"] for r in per]
    return {
        "runs": runs,
        "workers": 2,
        "wall_s": wall,
        "runs_per_s": runs / wall,
        "stable_runs": sum(1 for r in per if r["stable"]),
        "p95_max_lateral_error_mm": 1e3 * float(np.percentile(mx, 95)),
    }


def _cli(runs, peers):
    """``tricycle validate`` with its defaults in a subprocess (see the module docstring)."""
    import json

    from tricycle_workbench.validation import campaign as C

    cmd = [
        sys.executable, "-m", "tricycle_workbench.validation.cli", "validate",
        "--scenario", "paper-track", "--runs", str(runs), "--no-figures", "--no-progress",
        "--format", "json",
    ]  # fmt: skip
    if peers is not None:
        cmd += ["--peers", peers]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode not in (0, 1):
        return {"command": " ".join(cmd[1:]), "error": proc.stderr.strip()[-300:]}
    report = json.loads(proc.stdout)
    kinds = 1 + len(report.get("peers", {}))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {
        "command": "tricycle " + " ".join(cmd[3:]),
        "runs": runs,
        "workers": C.default_workers(),  # the CLI's default
        "controllers": kinds,
        "wall_s": wall,
        "runs_per_s": runs / wall,
        "controller_runs_per_s": kinds * runs / wall,
        "cpu_s_per_controller_run": cpu / (kinds * runs),
    }


def _batches(runs):
    """CPU ms per run of one ``run_batch`` of ``runs`` runs, per controller kind."""
    from tricycle_workbench.validation import campaign as C

    kinds = ("law", "pure-pursuit", "stanley")
    spec = C.CampaignSpec(scenario="paper-track", controllers=kinds, runs=runs, batch_size=runs)
    inputs = C.load_inputs(spec)
    C.tune_controllers(spec, inputs)  # the peers' fit, once, outside the timing
    out = {"runs": runs}
    for kind in kinds:
        t0 = time.process_time()
        C.run_batch(spec, kind, 0, list(range(runs)), inputs)
        out[f"{kind}_cpu_ms_per_run"] = 1e3 * (time.process_time() - t0) / runs
    return out


def run(quick=False):
    """Measure; see the module docstring."""
    inputs, path = _paper_inputs()
    one = _one_run(inputs)
    cont = _continuous(inputs, path, repeats=3 if quick else 5)
    camp = _campaign(60 if quick else 1000)
    cli_law = _cli(20 if quick else 1000, "none")
    cli_peers = _cli(20 if quick else 200, None)
    cli_law_same = _cli(20 if quick else 200, "none")
    batches = _batches(10 if quick else 200)
    return {
        "paper_track_run": one,
        "continuous_time": cont,
        "campaign": camp,
        "cli_validate_law": cli_law,
        "cli_validate_with_peers": cli_peers,
        "cli_validate_law_same_runs": cli_law_same,
        "batch_per_controller": batches,
        "baseline": (
            "python-control nlsys + input_output_response (RK45, loosest tolerance agreeing "
            "within 1e-6 m) on the same continuous-time closed loop"
        ),
        "ratio": cont.get("ratio"),
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(quick=True), indent=2))
