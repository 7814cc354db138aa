"""Tests of validation.campaign: batching, reproducibility, workers, resume after interruption,
Dask (when installed)."""

import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.export import write_gain_table
from tricycle_workbench.design.gains import tune
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation import campaign as C
from tricycle_workbench.validation import progress as P
from tricycle_workbench.validation import report

SPEEDS = np.round(np.arange(0.1, 1.51, 0.1), 10)


@pytest.fixture(scope="module")
def gains_file(tmp_path_factory):
    table = tune(
        "cruise", "simple", "20", [complex(-0.8, 0.6), complex(-0.8, -0.6)], SPEEDS, default_robot()
    )
    path = tmp_path_factory.mktemp("g") / "cruise.json"
    write_gain_table(table, path)
    return str(path)


SHORT = {
    "schema": "tricycle-scenario/1",
    "name": "short",
    "initial": {"lateral_offset_m": 0.05, "steer": 0.0},
    "randomise": {"lateral_offset_sigma_m": 0.01, "heading_error_sigma_deg": 0.5},
    "legs": [
        {
            "name": "l",
            "mode": "cruise",
            "path": {
                "start_m": [6.0, 6.0],
                "heading_deg": 0.0,
                "segments": [{"type": "line", "length_m": 1.5}],
            },
            "speed": {"speed_mps": 0.5},
        }
    ],
}


@pytest.fixture(scope="module")
def short_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("s") / "short.json"
    path.write_text(json.dumps(SHORT))
    return str(path)


@pytest.fixture
def spec_of(gains_file, short_file):
    def make(runs=6, batch=2, controllers=("law",)):
        # a short scenario and exact pose feedback keep these tests fast
        return _spec(gains_file, short_file, runs, batch, controllers)

    return make


def _spec(gains_file, scenario, runs=6, batch=2, controllers=("law",)):
    return C.CampaignSpec(
        scenario=scenario,
        controllers=controllers,
        runs=runs,
        seed=3,
        batch_size=batch,
        gains_cruise=gains_file,
        pose_feedback="exact",
    )


def test_batches_cover_every_run_once():
    spec = C.CampaignSpec(scenario="paper-track", runs=7, batch_size=3)
    got = [i for _, runs in spec.batches() for i in runs]
    assert got == list(range(7)) and [b for b, _ in spec.batches()] == [0, 1, 2]


def test_resume_after_interruption_loses_no_run_and_matches_uninterrupted(tmp_path, spec_of):
    spec = spec_of()
    ref = C.run_campaign(spec, tmp_path / "ref", progress=False)
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        C.run_campaign(spec, out, progress=False, _stop_after=1)
    on_disk = sorted((out / "runs" / "law").glob("run_*.json"))
    assert len(on_disk) == 2  # the first batch was written before the interruption
    # resuming without --resume is refused (would mix campaigns)
    with pytest.raises(TricycleInputError):
        C.run_campaign(spec, out, progress=False)
    res = C.run_campaign(spec, out, resume=True, progress=False)
    assert res.simulated == 4  # only the missing runs were simulated
    assert sorted(res.results["law"]) == list(range(6))
    for i in range(6):
        assert res.results["law"][i] == ref.results["law"][i]
        f = out / "runs" / "law" / f"run_{i:06d}.json"
        assert json.loads(f.read_text()) == ref.results["law"][i]
    # a third resume has nothing to do
    again = C.run_campaign(spec, out, resume=True, progress=False)
    assert again.simulated == 0 and len(again.results["law"]) == 6


def test_resume_refuses_other_settings(tmp_path, spec_of):
    spec = spec_of(runs=2, batch=2)
    C.run_campaign(spec, tmp_path, progress=False)
    other = C.CampaignSpec(**{**spec.__dict__, "seed": 4})
    with pytest.raises(TricycleInputError) as err:
        C.run_campaign(other, tmp_path, resume=True, progress=False)
    assert "seed" in str(err.value)


def test_workers_give_the_same_results_as_one_process(spec_of):
    spec = spec_of(runs=4, batch=2)
    one = C.run_campaign(spec, None, workers=1, progress=False)
    two = C.run_campaign(spec, None, workers=2, progress=False)
    assert one.results == two.results
    runs = one.per_run_metrics("law")
    assert len(runs) == 4 and all(r["stable"] for r in runs)
    # randomised initial conditions: the runs differ
    assert len({r["transient_end_distance_m"] for r in runs}) == 4


@pytest.mark.parametrize("workers", [1, 2])
def test_the_batches_write_the_time_series_of_the_first_k_runs(tmp_path, spec_of, workers):
    from tricycle_workbench.validation import timeseries as TS
    from tricycle_workbench.validation.closed_loop import SimulationOptions, run_rng, simulate

    spec = spec_of(runs=6, batch=2)
    out = tmp_path / "out"
    C.run_campaign(spec, out, workers=workers, progress=False, timeseries_runs=3)
    files = sorted(p.name for p in (out / "timeseries" / "law").glob("*.csv"))
    assert files == [f"run_{i:06d}.csv" for i in range(3)]
    # independent: simulate batch 1 (runs 2, 3) on its own random stream, write run 2
    inp = C.load_inputs(spec)
    res = simulate(
        inp["scenario"], inp["robot"], inp["gains"], "law", n=2, rng=run_rng(spec.seed, 1),
        reflector_map=inp["map"], errors=inp["errors"],
        options=SimulationOptions(randomise=spec.randomise, pose_feedback=spec.pose_feedback),
    )  # fmt: skip
    TS.write_timeseries(res, tmp_path / "ref", [0], first_index=2)
    got = (out / "timeseries" / "law" / "run_000002.csv").read_bytes()
    assert got == (tmp_path / "ref" / "timeseries" / "law" / "run_000002.csv").read_bytes()


def test_dask_local_cluster_on_loopback(spec_of):
    distributed = pytest.importorskip("dask.distributed")
    spec = spec_of(runs=4, batch=2)
    ref = C.run_campaign(spec, None, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True,
        dashboard_address=":0", worker_dashboard_address=":0",
    ) as cluster:  # fmt: skip
        res = C.run_campaign(spec, None, scheduler=cluster.scheduler_address, progress=False)
    assert res.results == ref.results


def test_scheduler_without_dask_is_a_clear_input_error(spec_of, monkeypatch):
    import builtins

    real = builtins.__import__

    def fake(name, *a, **k):
        if name.startswith("dask"):
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(TricycleInputError) as err:
        C.run_campaign(spec_of(runs=2), None, scheduler="tcp://127.0.0.1:1", progress=False)
    assert "cluster" in str(err.value)


class _Stream:
    """A stderr stand-in that says whether it is a terminal."""

    def __init__(self, tty):
        self.tty, self.parts = tty, []

    def isatty(self):
        return self.tty

    def write(self, text):
        self.parts.append(text)

    def flush(self):
        pass

    @property
    def text(self):
        return "".join(self.parts)


def test_progress_counts_runs_not_runs_times_controllers(spec_of, capsys):
    # stderr captured by pytest is not a terminal: plain lines, the last one at the end
    C.run_campaign(spec_of(runs=4, controllers=("law", "stanley")), progress=True)
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = [x for x in err.splitlines() if "campaign" in x]
    assert lines and lines[-1].startswith("tricycle validate: campaign: 4/4 runs (100 %)")
    assert "ETA" in lines[-1]
    C.run_campaign(spec_of(runs=2), progress=False)
    assert capsys.readouterr().err == ""


def test_progress_is_a_tqdm_bar_on_a_terminal_and_occasional_lines_in_a_log(monkeypatch):
    tty = _Stream(True)
    bar = P.Progress(10, "job", stream=tty)
    for _ in range(10):
        bar.add(1)
    assert "job:" in tty.text and "10/10 runs" in tty.text and "\r" in tty.text  # redrawn
    monkeypatch.setattr(P, "LINE_INTERVAL", 3600.0)
    log = _Stream(False)
    bar = P.Progress(6, "job", stream=log)
    for _ in range(12):
        bar.add(0.5)  # fractional counts (one controller of two) add up to the total
    assert log.text.splitlines() == [log.text.splitlines()[-1]]  # one line: at the end
    assert log.text.startswith("job: 6/6 runs (100 %)")
    off = _Stream(True)
    P.Progress(5, "job", stream=off, enabled=False).add(5)
    assert off.text == ""


_FAULTS = """
import resource, sys
import numpy as np
from tricycle_workbench.validation import campaign as C
if sys.argv[1] == "keep":
    assert C._keep_freed_memory()
rng = np.random.default_rng(0)
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(300):  # a period's temporaries of varying sizes, written, then freed
    keep = [np.empty(int(n)) for n in rng.integers(2_000, 600_000, 12)]
    for k in keep:
        k.fill(1.0)
    del keep
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_batches_keep_their_freed_temporaries_instead_of_page_faulting_them_back():
    def faults(mode):
        out = subprocess.run(
            [sys.executable, "-c", _FAULTS, mode], capture_output=True, text=True, check=True
        )
        return int(out.stdout.split()[-1])

    default, kept = faults("default"), faults("keep")
    # 3,600 arrays of 16 kB to 4.8 MB (about 300 pages each on average): with
    # glibc's defaults most are mapped afresh or trimmed and faulted back
    assert default > 50_000
    assert kept < default / 10


_HUGE = """
import numpy as np
from tricycle_workbench.validation import campaign as C
get = np._core.multiarray._get_madvise_hugepage
before = get()
spec = C.CampaignSpec(scenario="paper-track", runs=1)
C.run_batch(spec, "law", 0, [0])
print(before, get())
"""


def test_a_batch_turns_numpy_huge_page_advice_off():
    environ = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    environ["NUMPY_MADVISE_HUGEPAGE"] = "1"  # on at import, whatever the kernel
    out = subprocess.run(
        [sys.executable, "-c", _HUGE], capture_output=True, text=True, check=True, env=environ
    )
    assert out.stdout.split() == ["True", "False"]


def test_peers_are_tuned_once_side_by_side_not_in_every_worker(tmp_path, spec_of, monkeypatch):
    from tricycle_workbench.validation import peers

    fits, batches = tmp_path / "fits.txt", tmp_path / "batches.txt"
    fit, run_batch = peers._fit, C.run_batch

    def logged_fit(*args):
        with open(fits, "a") as fh:
            fh.write(f"{os.getpid()} {args[0]}\n")
        return fit(*args)

    def logged_batch(*args, **kwargs):
        with open(batches, "a") as fh:
            fh.write(f"{os.getpid()}\n")
        return run_batch(*args, **kwargs)

    monkeypatch.setattr(peers, "_FITS", {})
    monkeypatch.setattr(peers, "_fit", logged_fit)
    spec = spec_of(runs=4, batch=2, controllers=("law", "pure-pursuit", "stanley"))
    res = C.run_campaign(spec, None, workers=1, progress=False)  # the reference, serial
    serial = dict(peers._FITS)
    n_serial = len(fits.read_text().split("\n")) - 1
    fits.unlink()
    monkeypatch.setattr(peers, "_FITS", {})
    monkeypatch.setattr(C, "run_batch", logged_batch)
    res2 = C.run_campaign(spec, None, workers=2, progress=False)
    assert sorted(res2.results["stanley"]) == [0, 1, 2, 3]
    assert res2.results == res.results
    rows = [line.split() for line in fits.read_text().splitlines()]
    assert len(rows) == n_serial > 0  # every speed fitted once, not once per worker
    by_law = {}
    for pid, law in rows:
        by_law.setdefault(law, set()).add(pid)
    assert len(by_law) == 2 and all(len(p) == 1 for p in by_law.values())
    fit_pids = set().union(*by_law.values())
    assert len(fit_pids) == 2 and str(os.getpid()) not in fit_pids  # side by side
    assert not fit_pids & set(batches.read_text().split())  # no worker fitted again
    assert peers._FITS == serial  # handed back to this process: the same tunings


def test_single_runs_side_by_side_equal_the_sequential_ones(short_file, gains_file):
    # campaign.single_runs on 2 processes against report.single_runs in this process: every
    # array of every controller's traced run bit-identical (each draws its own generator)
    spec = replace(
        _spec(gains_file, short_file, 1, 1, ("law", "pure-pursuit", "stanley")),
        pose_feedback="localizer",
    )
    inputs = C.load_inputs(spec)
    C.tune_controllers(spec, inputs)
    seq = report.single_runs(spec, inputs)
    par = C.single_runs(spec, inputs, workers=2)
    assert list(par) == list(seq) == ["law", "pure-pursuit", "stanley"]
    for kind, a in seq.items():
        b = par[kind]
        arrays = [k for k, v in vars(a).items() if isinstance(v, np.ndarray)]
        assert len(arrays) > 10
        for k in arrays:
            assert np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True), (kind, k)
        assert a.metrics() == b.metrics()
