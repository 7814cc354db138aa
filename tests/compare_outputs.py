"""Record every README example and the four scenarios, and diff two recordings.

A refactoring must not change behaviour. This script runs a fixed list of command lines (the
README's worked examples, every sub-command's ``--help``, the gate on every committed table,
the four embedded scenarios in JSON, a small Monte Carlo campaign and an error budget) with a
given ``tricycle`` command, and records each one's exit code, standard output, standard error
and every file it wrote. ``--diff`` compares two recordings and lists every difference.

To compare a revision before a change with the working tree::

    git worktree add /tmp/before REV
    python tests/compare_outputs.py record /tmp/rec-before \\
        --tricycle "env PYTHONPATH=/tmp/before .venv/bin/python -m validation.cli" \\
        --repo /tmp/before
    python tests/compare_outputs.py record /tmp/rec-after --tricycle .venv/bin/tricycle
    python tests/compare_outputs.py diff /tmp/rec-before /tmp/rec-after

(the ``--tricycle`` command is whatever runs the command line of that revision). The
recordings are made in a scratch folder, so paths in the outputs are the same in both.
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

_INPUTS_CSV = "t_s,v_mps,gamma_rate_radps\n0,0.2,0\n1,0.2,0.5\n2.5,0.2,0\n12,0.2,0\n"

#: (name, arguments) in order; later cases may read the files earlier ones wrote.
CASES: list[tuple[str, list[str]]] = [
    ("help", ["--help"]),
    *[
        (f"help-{cmd}", [cmd, "--help"])
        for cmd in ("derive", "tune", "check", "simulate", "localize", "validate")
    ],
    ("derive-general-O", ["derive", "--law", "general", "--guide", "O"]),
    ("derive-general-C", ["derive", "--law", "general", "--guide", "C"]),
    ("derive-simple-C", ["derive", "--law", "simple", "--guide", "C"]),
    ("derive-simple-exact", ["derive", "--law", "simple", "--guide", "C", "--exact"]),
    ("derive-offset", ["derive", "--law", "general", "--guide-offset", "0.4"]),
    ("derive-mismatch", ["derive", "--law", "general", "--guide", "O", "--mismatch"]),
    ("derive-latex", ["derive", "--law", "general", "--guide", "O", "--format", "latex"]),
    ("derive-json", ["derive", "--law", "simple", "--guide", "C", "--format", "json"]),
    (
        "tune-simple",
        ["tune", "--mode", "cruise", "--law", "simple", "--zeta", "0.8", "--wn", "1.0",
         "--speeds", "0.1:1.5:0.1"],
    ),
    (
        "tune-manoeuvre-distance",
        ["tune", "--mode", "manoeuvre", "--poles=-1,-0.8+0.6j,-0.8-0.6j",
         "--speeds=-0.5:0.5:0.25", "--domain", "distance"],
    ),
    (
        "tune-gains-json",
        ["tune", "--mode", "cruise", "--poles=-1,-0.8+0.6j,-0.8-0.6j", "--speeds",
         "0.1:1.5:0.1", "-o", "gains.json"],
    ),
    (
        "tune-gains-csv",
        ["tune", "--mode", "cruise", "--poles=-1,-0.8+0.6j,-0.8-0.6j", "--speeds",
         "0.1:1.5:0.1", "-o", "gains.csv"],
    ),
    (
        "tune-gains-h",
        ["tune", "--mode", "cruise", "--poles=-1,-0.8+0.6j,-0.8-0.6j", "--speeds",
         "0.1:1.5:0.1", "-o", "gains.h"],
    ),
    ("check-gains", ["check", "gains.json"]),
    (
        "tune-coarse",
        ["tune", "--mode", "cruise", "--poles=-0.3,-0.5,-0.5", "--speeds", "0.1,1.5",
         "-o", "coarse.json"],
    ),
    ("check-coarse", ["check", "coarse.json", "--failures-only"]),
    *[
        (f"check-{name}", ["check", f"{{repo}}/validation/data/{name}.json"])
        for name in ("gains_cruise", "gains_cruise_general", "gains_manoeuvre")
    ],
    ("check-bad", ["check", "inputs.csv"]),
    (
        "simulate-ideal",
        ["simulate", "--inputs", "inputs.csv", "--initial", "7,4,0,0", "--out", "logs"],
    ),
    (
        "simulate-errors",
        ["simulate", "--inputs", "inputs.csv", "--initial", "7,4,0,0", "--errors", "default",
         "--seed", "1", "--out", "logs_err"],
    ),
    (
        "localize",
        ["localize", "--detections", "logs_err/detections.csv", "--odometry",
         "logs_err/odometry.csv", "--map", "{repo}/plant/data/lab_map.json", "--initial",
         "7,4,0", "-o", "poses.csv"],
    ),
    *[
        (
            f"localize-{method}",
            ["localize", "--detections", "logs_err/detections.csv", "--odometry",
             "logs_err/odometry.csv", "--map", "{repo}/plant/data/lab_map.json", "--initial",
             "7,4,0", "--method", method, "-o", f"poses_{method}.csv"],
        )
        for method in ("absolute", "relative", "total", "ekf")
    ],
    ("validate-list", ["validate", "--list"]),
    ("validate-paper-track", ["validate", "--scenario", "paper-track", "--out", "paper-track"]),
    *[
        (
            f"validate-{scenario}-json",
            ["validate", "--scenario", scenario, "--format", "json", "--no-figures"],
        )
        for scenario in ("paper-track", "reverse-docking", "lab-tour", "pallet-pick")
    ],
    (
        "validate-campaign",
        ["validate", "--scenario", "paper-track", "--runs", "20", "--seed", "1", "--workers",
         "2", "--format", "json", "--no-figures", "--no-progress", "--out", "campaign"],
    ),
    (
        "validate-budget",
        ["validate", "--scenario", "paper-track", "--budget", "--budget-runs", "2",
         "--peers", "none", "--format", "json", "--no-figures", "--no-progress"],
    ),
]


def record(folder: Path, tricycle: str, root: Path = REPO) -> None:
    """Run every case with ``tricycle`` in a scratch folder and record it in ``folder``.

    ``root`` is the source tree of the revision run (its data files are read, and its path is
    replaced by ``{repo}`` in what is recorded)."""
    folder.mkdir(parents=True, exist_ok=False)
    work = Path(tempfile.gettempdir()) / "tricycle-compare-work"  # the same path in both
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    try:
        (work / "inputs.csv").write_text(_INPUTS_CSV)
        env = dict(os.environ, MPLBACKEND="Agg", COLUMNS="100")
        for name, args in CASES:
            argv = shlex.split(tricycle) + [a.replace("{repo}", str(root)) for a in args]
            before = _snapshot(work, root)
            proc = subprocess.run(argv, cwd=work, env=env, capture_output=True, text=True)
            files = {
                str(path.relative_to(work)): _digest(path, root)
                for path in sorted(work.rglob("*"))
                if path.is_file()
                and _digest(path, root) != before.get(str(path.relative_to(work)))
            }
            (folder / f"{name}.json").write_text(
                json.dumps(
                    {
                        "argv": args,
                        "returncode": proc.returncode,
                        "stdout": proc.stdout.replace(str(root), "{repo}"),
                        "stderr": proc.stderr.replace(str(root), "{repo}"),
                        "files": files,
                    },
                    indent=1,
                )
            )
            print(f"{name}: exit {proc.returncode}, {len(files)} file(s)", flush=True)
    finally:
        shutil.rmtree(work)


def _snapshot(work: Path, root: Path) -> dict[str, str]:
    return {str(p.relative_to(work)): _digest(p, root) for p in work.rglob("*") if p.is_file()}


def _digest(path: Path, root: Path) -> str:
    data = path.read_bytes()
    if path.suffix in {".json", ".csv", ".h", ".c", ".txt"}:
        return data.decode("utf-8", "replace").replace(str(root), "{repo}")
    return "sha256:" + hashlib.sha256(data).hexdigest()


def diff(before: Path, after: Path) -> int:
    """Print every difference between two recordings; return the number of differing cases."""
    names = sorted({p.stem for p in before.glob("*.json")} | {p.stem for p in after.glob("*.json")})
    differing = 0
    for name in names:
        a_path, b_path = before / f"{name}.json", after / f"{name}.json"
        if not (a_path.exists() and b_path.exists()):
            print(f"{name}: only in {'after' if b_path.exists() else 'before'}")
            differing += 1
            continue
        a, b = json.loads(a_path.read_text()), json.loads(b_path.read_text())
        problems = []
        for key in ("returncode", "stdout", "stderr"):
            if a[key] != b[key]:
                problems.append(key)
                if isinstance(a[key], str):
                    sys.stdout.writelines(
                        difflib.unified_diff(
                            a[key].splitlines(True), b[key].splitlines(True),
                            f"before/{name}/{key}", f"after/{name}/{key}", n=1,
                        )
                    )
        for fname in sorted(set(a["files"]) | set(b["files"])):
            fa, fb = a["files"].get(fname), b["files"].get(fname)
            if fa != fb:
                problems.append(fname)
                if fa and fb and not fa.startswith("sha256:"):
                    sys.stdout.writelines(
                        difflib.unified_diff(
                            fa.splitlines(True)[:2000], fb.splitlines(True)[:2000],
                            f"before/{name}/{fname}", f"after/{name}/{fname}", n=1,
                        )
                    )
        if problems:
            differing += 1
            print(f"{name}: DIFFERS in {', '.join(problems)}")
        else:
            print(f"{name}: identical")
    print(f"{len(names) - differing} of {len(names)} cases identical")
    return differing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="run every case and record it")
    rec.add_argument("folder", type=Path)
    rec.add_argument("--tricycle", default=str(REPO / ".venv" / "bin" / "tricycle"))
    rec.add_argument("--repo", type=Path, default=REPO, help="source tree of the revision run")
    dif = sub.add_parser("diff", help="compare two recordings")
    dif.add_argument("before", type=Path)
    dif.add_argument("after", type=Path)
    args = parser.parse_args(argv)
    if args.command == "record":
        record(args.folder, args.tricycle, args.repo.resolve())
        return 0
    return 1 if diff(args.before, args.after) else 0


if __name__ == "__main__":
    sys.exit(main())
