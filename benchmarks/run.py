"""Run every benchmark in ``benchmarks/`` side by side in one process.

Each ``benchmarks/bench_<name>.py`` defines ``run(quick: bool) -> dict`` returning its measured
figures plus ``baseline`` (what it is compared with, in words) and ``ratio`` (how many times
faster than that baseline, measured in this same process). Benchmarks are measurements, not
tests: nothing here fails on a slow machine. Before each benchmark its name (and its place in
the list) is written to stderr, and after it its wall time, so that a long run shows what it is
doing; stdout keeps the results (and only the JSON object with ``--json``).

Usage::

    python benchmarks/run.py [--quick] [--json] [--only NAME ...]
"""

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def discover():
    """Benchmark names, sorted: the ``<name>`` of every ``bench_<name>.py`` here."""
    return sorted(p.stem[len("bench_") :] for p in HERE.glob("bench_*.py"))


def _load(name):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", HERE / f"bench_{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _fmt(value):
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) + "}"
    return str(value)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes: whole run < 2 min")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="run only these benchmarks")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE.parent))
    names = discover()
    if args.only:
        unknown = sorted(set(args.only) - set(names))
        if unknown:
            parser.error(f"unknown benchmark(s) {', '.join(unknown)}; known: {', '.join(names)}")
        names = [n for n in names if n in args.only]
    results = {}
    for k, name in enumerate(names, start=1):
        print(f"[{k}/{len(names)}] running {name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        res = _load(name).run(quick=args.quick)
        res["wall_s"] = time.perf_counter() - t0
        print(f"[{k}/{len(names)}] {name}: {res['wall_s']:.1f} s wall", file=sys.stderr, flush=True)
        results[name] = res
        if not args.json:
            print(f"== {name}  (ratio {_fmt(res.get('ratio'))} vs {res.get('baseline')})")
            for key, value in res.items():
                if key not in ("ratio", "baseline"):
                    print(f"   {key}: {_fmt(value)}")
    if args.json:
        print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
