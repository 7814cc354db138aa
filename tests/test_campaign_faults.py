"""Faults of a Monte Carlo campaign: a SIGKILLed parent's workers exit, a SIGKILLed campaign
resumes to the same per-run results, a damaged run file is reported by name and re-run.

Reproductions 14 and 15 (the SIGKILL part) of the reliability issue.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tricycle_workbench.validation import campaign

CLI = [sys.executable, "-m", "tricycle_workbench.validation.cli"]
VAL = ["validate", "--no-figures", "--no-progress", "--peers", "none", "--batch-size", "1"]

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


def _stat(pid):
    """(state, ppid) of a process from /proc, or None when it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text[text.rindex(")") + 2 :].split()
    return fields[0], int(fields[1])


def _children(pid):
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            st = _stat(int(d.name))
            if st is not None and st[1] == pid and st[0] != "Z":
                out.append(int(d.name))
    return out


def _alive(pid):
    st = _stat(pid)
    return st is not None and st[0] != "Z"


def _wait(pred, timeout, step=0.05):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(step)
    return False


def test_workers_exit_when_their_parent_is_sigkilled(tmp_path):
    proc = subprocess.Popen(
        [*CLI, *VAL, "--runs", "8", "--workers", "2", "--out", "o"],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        assert _wait(lambda: len(_children(proc.pid)) >= 2, 60), "no worker started"
        workers = _children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        t0 = time.monotonic()
        gone = _wait(lambda: not any(_alive(w) for w in workers), 10)
        elapsed = time.monotonic() - t0
        print(f"{len(workers)} workers exited {elapsed:.2f} s after SIGKILL of their parent")
        assert gone, f"workers {[w for w in workers if _alive(w)]} still alive after 10 s"
    finally:
        if proc.poll() is None:
            proc.kill()
        for w in _children(proc.pid):
            os.kill(w, signal.SIGKILL)


def test_sigkill_and_resume_gives_the_same_runs(tmp_path):
    args = [*VAL, "--runs", "3", "--format", "json"]
    subprocess.run([*CLI, *args, "--out", "ref"], cwd=tmp_path, check=True,
                   capture_output=True, timeout=300)  # fmt: skip
    proc = subprocess.Popen([*CLI, *args, "--out", "cut"], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    runs = tmp_path / "cut" / "runs" / "law"
    try:
        assert _wait(lambda: runs.is_dir() and any(runs.glob("run_*.json")), 120)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    kept = sorted(p.name for p in runs.glob("run_*.json"))
    assert 1 <= len(kept) < 3, kept  # killed mid-campaign
    res = subprocess.run([*CLI, *args, "--out", "cut", "--resume"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert res.returncode in (0, 1), res.stderr
    ref = tmp_path / "ref" / "runs" / "law"
    names = sorted(p.name for p in ref.glob("run_*.json"))
    assert names == sorted(p.name for p in runs.glob("run_*.json")) and len(names) == 3
    for n in names:
        assert (ref / n).read_bytes() == (runs / n).read_bytes(), n


def test_damaged_run_file_is_reported_by_name_and_rerun(tmp_path, capsys):
    spec = campaign.CampaignSpec("paper-track", runs=2, batch_size=1, randomise=True)
    first = campaign.run_campaign(spec, tmp_path, progress=False)
    bad = tmp_path / "runs" / "law" / "run_000001.json"
    good = bad.read_bytes()
    for damage in (b'{"run": 1, "metr', b"[]", b'{"run": 0, "controller": "law"}'):
        bad.write_bytes(damage)
        again = campaign.run_campaign(spec, tmp_path, resume=True, progress=False)
        err = capsys.readouterr().err
        assert str(bad) in err and "re-run" in err, err
        assert again.simulated == 1
        assert again.results == first.results
        assert bad.read_bytes() == good


def test_damaged_manifest_is_exit_2_naming_it(tmp_path):
    spec = campaign.CampaignSpec("paper-track", runs=1, batch_size=1)
    (tmp_path / "campaign.json").write_text('{"schema": "tricycle-campaign/1", "controllers": 3}')
    with pytest.raises(campaign.TricycleInputError, match=r"campaign\.json.*controllers"):
        campaign.run_campaign(spec, tmp_path, resume=True, progress=False)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_to_the_parent_stops_its_busy_workers_at_once(tmp_path, sig, code):
    # the signal reaches the parent alone (kill PID, not the terminal's process group): its
    # workers, each inside a batch with more queued, are stopped too; before, the command
    # let the running and queued batches finish (6-10 s here) before exiting
    proc = subprocess.Popen(
        [*CLI, *VAL, "--runs", "40", "--batch-size", "10", "--workers", "2", "--out", "o"],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert _wait(lambda: len(_children(proc.pid)) >= 2, 60), "no worker started"
        workers = _children(proc.pid)
        time.sleep(1.0)  # inside their first batch (a 10-run batch takes several seconds)
        t0 = time.monotonic()
        os.kill(proc.pid, sig)
        err = proc.communicate(timeout=30)[1]
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    print(f"exit {proc.returncode} {elapsed:.2f} s after {sig.name}")
    assert proc.returncode == code
    # the batch running at the signal (runs 0-9, whose time series its worker writes when it
    # ends) was stopped, not finished
    assert not list((tmp_path / "o").rglob("*.csv"))
    assert len(err.strip().splitlines()) == 1 and "--resume" in err
    assert _wait(lambda: not any(_alive(w) for w in workers), 5)
    assert not list((tmp_path / "o").rglob("*.tmp"))  # nothing half written left
