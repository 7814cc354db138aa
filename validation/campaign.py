"""Monte Carlo campaigns of closed-loop runs: batching, local processes, Dask, resume.

This module owns how N randomised runs of a scenario are split into vectorised batches, run
in this process, in local worker processes (``workers``) or on a Dask distributed cluster
(``scheduler``, optional extra ``cluster``; imported only when asked for), written to disk one
file per run as soon as their batch finishes, and summarised.

Reproducibility and resume. Run ``i`` belongs to batch ``i // batch_size`` and the batch's
random generator is :func:`validation.closed_loop.run_rng` ``(seed, batch)``, the same for
every controller kind (common random numbers: our law and the peers see the same per-run
error draws and initial conditions). A run's result therefore depends only on the campaign
settings, never on the number of workers or on interruptions. With an output folder each
finished run is written atomically to ``runs/<controller>/run_<i>.json``; ``resume`` skips
every run already on disk (and refuses a folder written with different settings, recorded in
``campaign.json``), so an interrupted campaign loses no finished run. SIGINT or SIGTERM
stops the worker processes too, within a fraction of a second (:func:`_worker_pool`), and a
worker exits by itself when its parent dies (:func:`_watch_parent`).

Speed. A batch's cost is a fixed part (the Python work of every control period, about
3–4 ms × the scenario's control steps) plus a part per run (the vectorised numpy work);
:func:`default_batch_size` picks the batch size that minimises the campaign's makespan on the
given workers under that model. The batch size is part of the random stream, so a campaign is
reproduced by its settings *including* the batch size (recorded in ``campaign.json``, reused on
``resume``): pass it explicitly to reproduce a campaign on another number of workers. The
files of a finished batch are written together, by a pool of threads (each file still
atomic), since the time of one file is mostly its ``fsync``. A batch's numpy temporaries of a
few hundred kB each would be returned to the system when freed and page-faulted back at the
next control period (glibc's mmap and trim thresholds): :func:`run_batch` raises both once per
process (:func:`_keep_freed_memory`), so the heap keeps them (about 12 % of a 500-run batch's
CPU time: 1.2 million page faults and 1.3-1.9 s of system time fewer); a worker's memory then
stays at its largest batch's. It also turns numpy's huge-page advice off for the process
(:func:`_no_huge_pages`: another 0.8 s of system time per 500-run batch).
"""

import contextlib
import ctypes
import functools
import heapq
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from tricycle_workbench.core.errors import TricycleInputError, input_error
from tricycle_workbench.core.fileio import atomic_write_text, dumps_json, load_json
from tricycle_workbench.design.gains import load_gain_table, require_matching_wheelbase
from tricycle_workbench.plant.error_model import load_error_model
from tricycle_workbench.plant.maps import default_lab_map, load_map
from tricycle_workbench.plant.robot import load_robot
from tricycle_workbench.validation import peers, report
from tricycle_workbench.validation.closed_loop import SimulationOptions, run_rng, simulate
from tricycle_workbench.validation.controller_factory import make_controller
from tricycle_workbench.validation.progress import Progress
from tricycle_workbench.validation.scenarios import build_paths, resolve_scenario
from tricycle_workbench.validation.timeseries import write_timeseries

__all__ = [
    "MAX_BATCH_STEPS",
    "SCHEDULER_TIMEOUT_S",
    "WATCHDOG_PERIOD_S",
    "CampaignResult",
    "CampaignSpec",
    "default_batch_size",
    "default_workers",
    "load_inputs",
    "recorded_batch_size",
    "run_batch",
    "run_campaign",
    "run_steps",
    "single_runs",
    "tune_controllers",
]

_MANIFEST = "campaign.json"
_MANIFEST_SCHEMA = "tricycle-campaign/1"
#: Seconds to reach a Dask scheduler before ``--scheduler`` is reported unreachable.
SCHEDULER_TIMEOUT_S = 10.0
#: Most run-steps of one batch (runs × control steps of the time limit): the batch's state
#: histories are held in memory (about 0.2 kB per run-step), so 2e7 is a few GB.
MAX_BATCH_STEPS = 2e7
#: Seconds between two checks, in a worker process, that its parent is still alive.
WATCHDOG_PERIOD_S = 0.5
#: A batch's fixed cost in units of the cost of one run in it (measured on paper-track,
#: CPU time: 5.4 s fixed and 44 ms per run for our law, 6.9 s and 41 ms for pure pursuit).
_FIXED_COST_RUNS = 150
#: Up to this many runs :func:`default_batch_size` tries every batch size.
_EXACT_SEARCH_RUNS = 2000
#: Threads writing the per-run files of a finished batch (the time of a file is its fsync).
_WRITER_THREADS = 16
#: Whether the peers' fair tunings and the single traced runs go to forked processes side by
#: side (not on macOS, whose campaign workers are spawned, nor where there is no ``fork``).
_CAN_FORK = sys.platform != "darwin" and "fork" in mp.get_all_start_methods()
#: Whether signals can be held while a batch's files are written (POSIX).
_CAN_MASK = hasattr(signal, "pthread_sigmask")
#: glibc ``mallopt`` parameters and the values :func:`_keep_freed_memory` sets [bytes]
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_TRIM_BYTES, _MMAP_BYTES = 1 << 30, 64 << 20


@dataclass(frozen=True)
class CampaignSpec:
    """Everything that defines a campaign's results (picklable, plain values only).

    Parameters
    ----------
    scenario : str
        Embedded scenario name or scenario file.
    controllers : tuple of str
        Controller kinds, ``"law"`` first.
    runs : int
        Number of runs N.
    seed : int
        Campaign seed.
    batch_size : int
        Runs simulated together (vectorised) in one task.
    robot, map : str or None
        Robot / map files (None = the scenario's ``robot`` / ``map`` field, else the defaults).
    gains_cruise, gains_manoeuvre : str or None
        Gain-table files (None = the scenario's, i.e. the embedded defaults).
    errors : str or None
        Error model (None = the scenario's).
    randomise : bool
        Randomise the initial conditions per run (True for Monte Carlo).
    pose_feedback : str
        ``"localizer"`` (the product) or ``"exact"`` (see ``SimulationOptions``).
    """

    scenario: str
    controllers: tuple = ("law",)
    runs: int = 1
    seed: int = 0
    batch_size: int = 50
    robot: str | None = None
    map: str | None = None
    gains_cruise: str | None = None
    gains_manoeuvre: str | None = None
    errors: str | None = None
    randomise: bool = True
    pose_feedback: str = "localizer"

    def batches(self):
        """``[(batch index, [run indices]), ...]``."""
        out = []
        for b, lo in enumerate(range(0, self.runs, self.batch_size)):
            out.append((b, list(range(lo, min(lo + self.batch_size, self.runs)))))
        return out


def _default_gains_file(mode):
    return str(resources.files("tricycle_workbench.validation").joinpath(f"data/gains_{mode}.json"))


def load_inputs(spec):
    """Load the scenario, robot, map, error model and gain tables of ``spec``.

    ``spec.robot``, ``spec.map`` and ``spec.errors`` override the scenario's own ``robot``,
    ``map`` and ``errors`` fields; ``None`` takes the scenario's.

    Returns
    -------
    dict
        ``scenario, robot, map, errors, gains`` (``gains`` = ``{mode: GainTable}``).

    Raises
    ------
    TricycleInputError
        Any bad file, or a gain table whose wheelbase differs from the robot's (SPEC §10).
    """
    scenario = resolve_scenario(spec.scenario)
    robot_spec = spec.robot if spec.robot is not None else scenario.robot
    robot = load_robot(None if robot_spec == "default" else robot_spec)
    map_spec = spec.map if spec.map is not None else scenario.map
    reflector_map = default_lab_map() if map_spec == "default" else load_map(map_spec)
    err_spec = spec.errors if spec.errors is not None else scenario.errors
    errors = load_error_model("ideal" if err_spec == "none" else err_spec)
    gains = {}
    override = {"cruise": spec.gains_cruise, "manoeuvre": spec.gains_manoeuvre}
    for mode in scenario.modes():
        src = override[mode] or scenario.gains[mode]
        path = _default_gains_file(mode) if src == "default" else src
        table = load_gain_table(path)
        if table.mode != mode:
            raise TricycleInputError(
                f"{path}: field 'mode': got {table.mode!r}, expected {mode!r} for the "
                f"{mode} legs of scenario {scenario.name}"
            )
        require_matching_wheelbase(table, robot, str(path))
        gains[mode] = table
    paths = build_paths(scenario, robot)
    steps = scenario.default_time_limit([p.length for p in paths]) / robot.control_period
    batch = min(spec.batch_size, spec.runs)
    if batch * steps > MAX_BATCH_STEPS:
        raise input_error(
            "--batch-size",
            None,
            batch,
            f"at most {MAX_BATCH_STEPS:g} run-steps per batch (this scenario takes up to "
            f"{steps:.4g} control steps per run: lower --batch-size, or shorten the scenario or "
            "its time_limit_s)",
        )
    return {
        "scenario": scenario,
        "robot": robot,
        "map": reflector_map,
        "errors": errors,
        "gains": gains,
    }


def run_steps(inputs):
    """Most control steps of one run: the scenario's time limit over the control period.

    Parameters
    ----------
    inputs : dict
        As returned by :func:`load_inputs`.
    """
    paths = build_paths(inputs["scenario"], inputs["robot"])
    limit = inputs["scenario"].default_time_limit([p.length for p in paths])
    return limit / inputs["robot"].control_period


def _schedule_cost(runs, size, workers, controllers):
    """Makespan of the campaign's batches handed in order to the next free worker."""
    loads = [0.0] * min(workers, controllers * -(-runs // size))
    for _ in range(controllers):
        for lo in range(0, runs, size):
            heapq.heapreplace(loads, loads[0] + _FIXED_COST_RUNS + min(size, runs - lo))
    return max(loads)


def default_batch_size(runs, workers, controllers=1, steps=0.0):
    """The batch size of least makespan for ``runs`` runs of each controller on ``workers``.

    Model: a batch of b runs costs ``F + b`` (in units of one run, F = the batch's fixed
    cost, ``_FIXED_COST_RUNS``); the ``controllers × ceil(runs / b)`` batches (the last one of
    each controller possibly short) are handed in order to the next free worker, as the
    campaign does, and the makespan is the busiest worker's load. Every size up to
    ``_EXACT_SEARCH_RUNS`` runs is tried (the optimum of the model); beyond, the sizes that
    split the runs into 1 … ``4 · workers`` equal batches. Among equal makespans the largest
    size is taken (fewer random streams, less overhead), within the memory bound
    ``b · steps <= MAX_BATCH_STEPS``.

    Parameters
    ----------
    runs : int
        Runs per controller.
    workers : int
        Worker processes (1 = in this process).
    controllers : int
        Controller kinds simulated (our law and the peers).
    steps : float
        Control steps of one run (:func:`run_steps`); 0 = no memory bound.

    Returns
    -------
    int
        Batch size in [1, runs].
    """
    runs, workers, controllers = int(runs), max(int(workers), 1), max(int(controllers), 1)
    cap = runs if steps <= 0 else max(1, min(runs, int(MAX_BATCH_STEPS // steps)))
    if cap <= _EXACT_SEARCH_RUNS:
        sizes = range(cap, 0, -1)
    else:
        counts = range(-(-runs // cap), min(runs, 4 * workers + runs // cap) + 1)
        sizes = sorted({-(-runs // count) for count in counts}, reverse=True)
    best = None
    for size in sizes:
        cost = _schedule_cost(runs, size, workers, controllers)
        if best is None or cost < best[0]:
            best = (cost, size)
    return best[1]


def recorded_batch_size(out_dir):
    """The batch size of the campaign in ``out_dir`` (``None`` when there is none yet).

    Raises
    ------
    TricycleInputError
        A damaged ``campaign.json``.
    """
    path = Path(out_dir) / _MANIFEST
    if not path.exists():
        return None
    size = load_json(path, _MANIFEST_SCHEMA).get("batch_size")
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise input_error(str(path), "batch_size", size, "an integer >= 1")
    return size


def run_batch(spec, controller, batch, runs, inputs=None, timeseries=None):
    """Simulate one batch for one controller; returns ``[(run index, result dict), ...]``.

    The result dict of a run holds ``metrics`` (whole scenario) and ``legs`` (per leg).
    ``timeseries`` = ``(out_dir, k)``: the time series of the batch's runs with index < k are
    written (:func:`~tricycle_workbench.validation.timeseries.write_timeseries`) before it
    returns, from this very simulation.
    """
    _keep_freed_memory()
    _no_huge_pages()
    inp = load_inputs(spec) if inputs is None else inputs
    rng = run_rng(spec.seed, batch)
    res = simulate(
        inp["scenario"],
        inp["robot"],
        inp["gains"],
        controller,
        n=len(runs),
        rng=rng,
        reflector_map=inp["map"],
        errors=inp["errors"],
        options=SimulationOptions(randomise=spec.randomise, pose_feedback=spec.pose_feedback),
    )
    if timeseries is not None:
        keep = [j for j, i in enumerate(runs) if i < timeseries[1]]
        if keep:
            write_timeseries(res, timeseries[0], keep, first_index=runs[0])
    per_run, per_leg = res.metrics()
    out = []
    for j, i in enumerate(runs):
        legs = {name: vals[j] for name, vals in per_leg.items()}
        out.append((i, {"run": i, "controller": controller, "metrics": per_run[j], "legs": legs}))
    return out


def tune_controllers(spec, inputs, workers=1):
    """Build every controller of the campaign once, in this process, before the workers fork.

    A peer's fair tuning (:func:`~tricycle_workbench.validation.peers.fair_params`, a few
    seconds of fitting per peer) is kept per process: forked workers inherit it instead of each
    fitting every peer again. With ``workers`` > 1 and several peers (and ``fork``), the peers
    are fitted side by side in that many short-lived processes first, which hand their tunings
    back (the same computation, hence the same parameters).
    """
    kinds = [k for k in spec.controllers if k != "law"]
    if workers > 1 and len(kinds) > 1 and _CAN_FORK:
        with _worker_pool(min(int(workers), len(kinds)), mp.get_context("fork")) as pool:
            for entries in pool.map(_fit_peer, [(spec, kind) for kind in kinds]):
                peers.add_fitted_tunings(entries)
    for kind in spec.controllers:
        _make_controllers(inputs, kind)


def _make_controllers(inputs, kind):
    """Every leg's controller of one kind (fits and keeps a peer's fair tuning)."""
    scenario, robot = inputs["scenario"], inputs["robot"]
    for leg, path in zip(scenario.legs, build_paths(scenario, robot), strict=True):
        make_controller(
            kind, path, robot, gains=inputs["gains"][leg.mode], guide_point=leg.guide_point
        )


def _fit_peer(args):
    """In a pool process: fit one peer kind for every leg; returns the new fair tunings."""
    spec, kind = args
    before = set(peers.fitted_tunings())
    with _interruptible():
        _make_controllers(load_inputs(spec), kind)
    return {k: v for k, v in peers.fitted_tunings().items() if k not in before}


@functools.cache
def _keep_freed_memory():
    """Keep freed memory in this process's heap (glibc only; elsewhere nothing happens).

    Allocations up to ``_MMAP_BYTES`` come from the heap instead of their own mapping, and the
    heap is given back to the system only when ``_TRIM_BYTES`` of it are free at its top: a
    batch's (T, N) temporaries are then reused from one control period to the next instead of
    being unmapped and page-faulted back (the results are the same; only their addresses move).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None)
        ok = libc.mallopt(_M_TRIM_THRESHOLD, _TRIM_BYTES) == 1
        return ok and libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_BYTES) == 1
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False


def _no_huge_pages():
    """No transparent huge pages for numpy's large arrays from now on in this process.

    numpy advises the kernel (``madvise``) to back every array of 4 MB or more with huge
    pages; a 500-run batch allocates about a hundred such arrays (its (N, T) series and
    their metrics' temporaries, ~5 MB each) and faulting them in as huge pages took 0.8 s
    of system time per batch, 0.16 s without. This is numpy's own switch, the one its
    ``NUMPY_MADVISE_HUGEPAGE`` environment variable sets at import; where numpy has none
    (its name is private), nothing happens. Returns whether the advice was on before.
    """
    core = getattr(np, "_core", None) or np.core  # numpy 2 / numpy 1
    switch = getattr(getattr(core, "multiarray", None), "_set_madvise_hugepage", None)
    return bool(switch(False)) if switch is not None else False


def single_runs(spec, inputs, workers=1):
    """One traced run per controller of ``spec``, side by side on up to ``workers`` processes.

    :func:`tricycle_workbench.validation.report.single_runs` (the same results: each
    controller's run draws its own generator), with the controllers in forked processes that
    hand their results back when ``workers`` > 1 and there are several controllers.

    Parameters
    ----------
    spec : CampaignSpec
        Scenario, controllers, seed and options.
    inputs : dict
        :func:`load_inputs` of ``spec``.
    workers : int
        Processes to use at most (1 = in this process).

    Returns
    -------
    dict of str to tricycle_workbench.validation.closed_loop.ClosedLoopResult
        Keyed by controller kind.
    """
    kinds = tuple(spec.controllers)
    if int(workers) <= 1 or len(kinds) <= 1 or not _CAN_FORK:
        return report.single_runs(spec, inputs)
    with _worker_pool(min(int(workers), len(kinds)), mp.get_context("fork")) as pool:
        parts = pool.map(_single_task, [replace(spec, controllers=(k,)) for k in kinds])
        return {k: v for part in parts for k, v in part.items()}


def _single_task(spec):
    """In a pool process: :func:`validation.report.single_runs` of a one-controller spec."""
    with _interruptible():
        return report.single_runs(spec, load_inputs(spec))


def _task(args):
    spec, controller, batch, runs, timeseries = args
    with _interruptible():
        return controller, run_batch(spec, controller, batch, runs, timeseries=timeseries)


def _run_file(out_dir, controller, i):
    return Path(out_dir) / "runs" / controller / f"run_{i:06d}.json"


def _manifest_dict(spec):
    d = asdict(spec)
    d["controllers"] = list(d["controllers"])
    return {"schema": _MANIFEST_SCHEMA, **d}


def _check_manifest(out_dir, spec, resume):
    path = Path(out_dir) / _MANIFEST
    want = _manifest_dict(spec)
    if path.exists():
        if not resume:
            raise TricycleInputError(
                f"{path}: a campaign already exists in this folder; pass --resume to continue "
                "it or choose another --out"
            )
        have = load_json(path, _MANIFEST_SCHEMA)  # a damaged manifest: exit 2 naming it
        ctl = have.get("controllers", [])
        if not isinstance(ctl, list) or not all(isinstance(c, str) for c in ctl):
            raise input_error(str(path), "controllers", ctl, "a list of controller names")
        core = ("scenario", "runs", "seed", "batch_size", "robot", "map", "gains_cruise",
                "gains_manoeuvre", "errors", "randomise", "pose_feedback")  # fmt: skip
        for key in core:
            if have.get(key) != want.get(key):
                raise TricycleInputError(
                    f"{path}: field '{key}': got {want.get(key)!r}, expected {have.get(key)!r} "
                    "(the campaign being resumed was run with other settings)"
                )
        extra = [c for c in want["controllers"] if c not in have.get("controllers", [])]
        if extra:
            have["controllers"] = have.get("controllers", []) + extra
            atomic_write_text(path, dumps_json(have))
    else:
        atomic_write_text(path, dumps_json(want))


@dataclass
class CampaignResult:
    """Per-run results of a campaign: ``results[controller][i]`` = run i's result dict."""

    spec: CampaignSpec
    results: dict = field(default_factory=dict)
    wall_time: float = 0.0
    simulated: int = 0

    def per_run_metrics(self, controller):
        """List of run i's whole-scenario metrics, in run order."""
        return [self.results[controller][i]["metrics"] for i in sorted(self.results[controller])]

    def per_run_legs(self, controller):
        """``{leg: [per-run metrics]}`` in run order."""
        rows = [self.results[controller][i]["legs"] for i in sorted(self.results[controller])]
        return {name: [r[name] for r in rows] for name in rows[0]} if rows else {}


def run_campaign(
    spec,
    out_dir=None,
    *,
    workers=1,
    scheduler=None,
    resume=False,
    progress=True,
    timeseries_runs=0,
    _stop_after=None,
):
    """Run (or resume) a campaign.

    Parameters
    ----------
    spec : CampaignSpec
    out_dir : str or pathlib.Path, optional
        Folder for ``campaign.json`` and the per-run files (needed for ``resume``).
    workers : int
        Local worker processes (1 = in this process).
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:port``); needs the ``cluster``
        extra (``pip install tricycle-workbench[cluster]``).
    resume : bool
        Continue the campaign in ``out_dir``, skipping runs already written.
    timeseries_runs : int
        With ``out_dir``: the time series of runs 0 … k − 1 of every controller are written
        by the batches that simulate them (local workers; with a ``scheduler`` they are not).
    progress : bool
        Progress on stderr (:class:`~tricycle_workbench.validation.progress.Progress`),
        counting runs (a run of every controller counts one; a batch of one controller
        advances the count by its runs over the number of controllers) with an ETA.
    _stop_after : int, optional
        Testing hook: raise ``KeyboardInterrupt`` after this many batches were written.

    Returns
    -------
    CampaignResult
    """
    t0 = time.perf_counter()
    inputs = load_inputs(spec)  # validate every input before any work (exit 2 early)
    result = CampaignResult(spec, {c: {} for c in spec.controllers})
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        _check_manifest(out_dir, spec, resume)
    if scheduler is None:
        tune_controllers(spec, inputs, workers)
    tasks = []
    for controller in spec.controllers:
        for b, runs in spec.batches():
            missing = []
            for i in runs:
                f = None if out_dir is None else _run_file(out_dir, controller, i)
                done = _read_run(f, controller, i) if f is not None and resume else None
                if done is not None:
                    result.results[controller][i] = done
                else:
                    missing.append(i)
            if missing:
                # the whole batch is re-simulated (its random stream), only missing runs kept
                ts = None
                if out_dir is not None and scheduler is None and runs[0] < timeseries_runs:
                    ts = (str(out_dir), int(timeseries_runs))
                tasks.append((spec, controller, b, runs, ts, set(missing)))
    per_run = 1.0 / len(spec.controllers)
    bar = Progress(
        sum(len(t[5]) for t in tasks) * per_run, "tricycle validate: campaign", enabled=progress
    )
    written = 0
    writer = ThreadPoolExecutor(_WRITER_THREADS) if out_dir is not None else None

    def collect(controller, pairs, keep):
        nonlocal written
        kept = [(i, r) for i, r in pairs if i in keep]
        for i, r in kept:
            result.results[controller][i] = r
        if writer is not None:  # every file of the batch on disk before the batch counts
            files = [(_run_file(out_dir, controller, i), dumps_json(r)) for i, r in kept]
            _write_files(writer, files)
        result.simulated += len(kept)
        bar.add(len(keep) * per_run)
        written += 1
        if _stop_after is not None and written >= _stop_after:
            raise KeyboardInterrupt("stopped by _stop_after (test hook)")

    try:
        if scheduler is not None:
            _run_dask(scheduler, tasks, collect)
        elif workers > 1 and len(tasks) > 1:
            _run_processes(workers, tasks, collect)
        else:
            for spec_, controller, b, runs, ts, keep in tasks:
                collect(controller, run_batch(spec_, controller, b, runs, inputs, ts), keep)
    finally:
        if writer is not None:
            writer.shutdown()
    result.wall_time = time.perf_counter() - t0
    return result


def _write_files(writer, files):
    """Write ``(path, text)`` pairs on the thread pool ``writer``, signals held meanwhile.

    SIGINT and SIGTERM are blocked in this thread until the last file is on disk: an interrupt
    raised inside the pool's locks could leave it unable to shut down, and held back it arrives
    right after, with the batch complete (a few ms per file).
    """
    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held) if _CAN_MASK else None
    try:
        for f in [writer.submit(atomic_write_text, *a) for a in files]:
            f.result()
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _read_run(path, controller, i):
    """A finished run's result from its file, or ``None`` (missing or damaged: re-run it).

    A damaged file (unreadable, invalid JSON, not a result of run ``i`` of ``controller``) is
    reported by name on stderr and the run is simulated again.
    """
    if not path.exists():
        return None
    try:
        r = load_json(path)
        ok = (
            r.get("run") == i
            and r.get("controller") == controller
            and isinstance(r.get("metrics"), dict)
            and isinstance(r.get("legs"), dict)
        )
        if not ok:
            raise TricycleInputError(f"{path}: not the result of run {i} of {controller}")
    except TricycleInputError as exc:
        sys.stderr.write(f"tricycle validate: warning: {exc}; damaged, run {i} is re-run\n")
        return None
    return r


def _worker_init(parent):
    """Initializer of a worker process: :func:`_watch_parent`, and SIGINT or SIGTERM stops
    the task it runs (files being written are cleaned up) and every task still queued for it
    (:func:`_interruptible`), not only the running one; an idle worker just waits for the
    pool to close (no traceback)."""
    _watch_parent(parent)
    signal.signal(signal.SIGINT, _on_worker_signal)
    signal.signal(signal.SIGTERM, _on_worker_signal)


#: A worker process's state for SIGINT/SIGTERM: interrupted at all, inside a task now.
_WORKER = {"interrupted": False, "busy": False}


def _on_worker_signal(signum, frame):
    _WORKER["interrupted"] = True
    if _WORKER["busy"]:
        raise KeyboardInterrupt


@contextlib.contextmanager
def _interruptible():
    """A task of a worker process: not started after a SIGINT, stopped by one."""
    if _WORKER["interrupted"]:
        raise KeyboardInterrupt("interrupted before this task started")
    _WORKER["busy"] = True
    try:
        yield
    finally:
        _WORKER["busy"] = False


def _watch_parent(parent):
    """In a worker process: exit as soon as the parent process ``parent`` is gone.

    A worker blocked on its task queue would otherwise wait forever after a SIGKILL of the
    parent (nothing closes the queue); the parent's death re-parents the worker, which
    ``os.getppid()`` shows.
    """

    def watch():
        while os.getppid() == parent:
            time.sleep(WATCHDOG_PERIOD_S)
        os._exit(1)

    threading.Thread(target=watch, name="tricycle-parent-watchdog", daemon=True).start()


@contextlib.contextmanager
def _worker_pool(workers, ctx):
    """A process pool whose workers stop within a moment when the parent is interrupted.

    On any exception in the ``with`` body (SIGINT, SIGTERM, an error) the queued tasks are
    cancelled and every worker gets SIGINT (:func:`_worker_init`), then the pool is joined:
    a SIGTERM of the parent alone, or a batch already handed to a worker, does not keep the
    command alive until those batches end.
    """
    pool = ProcessPoolExecutor(
        max_workers=int(workers), mp_context=ctx, initializer=_worker_init,
        initargs=(os.getpid(),),
    )  # fmt: skip
    try:
        yield pool
    except BaseException:
        for proc in list((pool._processes or {}).values()):  # no public API before 3.14
            try:
                os.kill(proc.pid, signal.SIGINT)
            except (ProcessLookupError, PermissionError):
                pass
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _run_processes(workers, tasks, collect):
    ctx = mp.get_context("spawn" if sys.platform == "darwin" else "fork")
    keep = {}
    with _worker_pool(min(workers, len(tasks)), ctx) as pool:  # no idle forks
        futs = []
        for spec, controller, b, runs, ts, k in tasks:
            f = pool.submit(_task, (spec, controller, b, runs, ts))
            futs.append(f)
            keep[f] = k
        for f in as_completed(futs):
            controller, pairs = f.result()
            collect(controller, pairs, keep[f])


def _run_dask(address, tasks, collect):
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise TricycleInputError(
            "--scheduler needs Dask distributed: pip install 'tricycle-workbench[cluster]'"
        ) from None
    try:
        client = Client(address, timeout=SCHEDULER_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise input_error(
            "--scheduler",
            None,
            address,
            f"a reachable Dask scheduler (none answered within {SCHEDULER_TIMEOUT_S:g} s: "
            f"{type(exc).__name__})",
        ) from None
    with client:
        futs = []
        keep = {}
        for spec, controller, b, runs, ts, k in tasks:
            f = client.submit(_task, (spec, controller, b, runs, ts), pure=False)
            futs.append(f)
            keep[f.key] = k
        for f in as_completed(futs):
            controller, pairs = f.result()
            collect(controller, pairs, keep[f.key])


def default_workers():
    """A sensible default for ``--workers``: the number of CPUs available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
