"""Calibrate the paper error profile ``plant/data/errors_paper.json`` (SPEC §8).

The profile's magnitudes are of two kinds. Those the paper's hardware class fixes are taken
from the committed file as they are (the encoder's quantisation, the topographic survey, the
pulse-edge jitter, the mean latch latency of an interrupt, the beam divergence, the encoder's
eccentricity, the head height of a stacker truck, the floor's correlation length, the
photometry's error). The few that it leaves free are fitted here: the reflector width (leading
edge detection), the latch jitter and the floor tilt. Each candidate runs the paper's experiment
as ``tricycle validate --scenario paper-track --runs 20 --batch-size 20 --peers none`` does
(simple law (20), 0.2 m/s, 110 mm offset, default gains, one vectorised batch of 20 randomised
runs, seed 0: the same random numbers for every candidate) and is scored on the medians over
the runs of the three ``paper_localizer_*`` figures against the paper's 9.7 / 6.6 / 23 mm:

    chi2 = sum over (mean, std, max) of ((median - paper) / (tolerance * paper))^2,

tolerances 15 %, 20 %, 25 %; a candidate *fits* when each statistic is within its tolerance.
The search is a grid over the physically plausible interval of each free magnitude (the
priors bound it); the fit is the grid point of least chi2. Then the same measurement on
alternative mixes of sources (one source dominant, others off) shows which other mixes give the
same three statistics: the identifiability statement of ``docs/error-model.md``.

Usage::

    python benchmarks/calibrate_paper_errors.py [--quick]

``--quick`` skips the grid: it measures the committed profile and the alternative mixes only.
Exit status 0 when the committed profile fits and equals the grid's fit (full run), 1 otherwise.
CPU times are printed; wall times depend on the machine's load.
"""

import argparse
import itertools
import math
import sys
import time
from dataclasses import replace

import numpy as np

from tricycle_workbench.plant.error_model import paper_error_model
from tricycle_workbench.validation.campaign import CampaignSpec, load_inputs, run_batch

__all__ = ["ALTERNATIVES", "GRID", "PAPER", "TOLERANCE", "evaluate", "main", "score"]

#: The paper's localizer figures [mm] (SPEC §8) and the tolerances of the calibration [-].
PAPER = {"mean": 9.7, "std": 6.6, "max": 23.0}
TOLERANCE = {"mean": 0.15, "std": 0.20, "max": 0.25}
_KEYS = {
    "mean": "paper_localizer_mean_abs_lateral_error_m",
    "std": "paper_localizer_std_abs_lateral_error_m",
    "max": "paper_localizer_max_abs_lateral_error_m",
}
RUNS = 20

#: The free magnitudes (LaserErrors field -> grid values in SI) and their plausible intervals:
#: catadioptric strips 40-60 mm wide; interrupt-latency jitter of RT-Linux on a 400 MHz
#: Pentium III 5-10 us; chassis roll/pitch of a stacker on an industrial floor 0.2-0.4 deg.
GRID = {
    "reflector_width": (0.04, 0.05, 0.06),
    "latch_jitter": (5e-6, 10e-6),
    "tilt_sigma": tuple(math.radians(v) for v in (0.2, 0.3, 0.4)),
}

#: Other mixes of sources (changes to the committed profile), each one source dominant.
ALTERNATIVES = {
    "width only (no tilt, no latch jitter)": {
        "tilt_sigma": 0.0,
        "latch_jitter": 0.0,
        "reflector_width": 0.07,
    },
    "head-height lever arm + latch jitter (centroid detection: no width bias)": {
        "detection": "centroid",
        "tilt_sigma": math.radians(0.35),
        "latch_jitter": 10e-6,
    },
    "white only (latch jitter 35 us, no width, no tilt)": {
        "reflector_width": 0.0,
        "tilt_sigma": 0.0,
        "latch_jitter": 35e-6,
    },
}


def evaluate(model, inputs):
    """Medians over the 20 runs of the three paper figures [mm] and the CPU time [s]."""
    inp = dict(inputs, errors=model)
    spec = CampaignSpec(scenario="paper-track", runs=RUNS, batch_size=RUNS)
    t0 = time.process_time()
    out = run_batch(spec, "law", 0, list(range(RUNS)), inputs=inp)
    cpu = time.process_time() - t0
    per_run = [r["metrics"] for _, r in out]
    med = {k: 1e3 * float(np.median([m[key] for m in per_run])) for k, key in _KEYS.items()}
    return med, cpu


def score(med):
    """``(chi2, fits)`` of the medians against the paper within the tolerances."""
    rel = {k: (med[k] - PAPER[k]) / (TOLERANCE[k] * PAPER[k]) for k in PAPER}
    return sum(r * r for r in rel.values()), all(abs(r) <= 1.0 for r in rel.values())


def _describe(laser):
    return (
        f"w {1e3 * laser.reflector_width:.0f} mm {laser.detection}, "
        f"latch jitter {1e6 * laser.latch_jitter:.0f} us, "
        f"tilt {math.degrees(laser.tilt_sigma):.2f} deg over {laser.tilt_correlation:g} m "
        f"at h {laser.head_height:g} m"
    )


def _line(label, med, cpu):
    chi2, fits = score(med)
    res = "  ".join(f"{k} {med[k]:5.2f} ({100 * (med[k] / PAPER[k] - 1):+5.1f} %)" for k in PAPER)
    print(f"{label}\n    {res}  chi2 {chi2:5.2f}  {'FITS' if fits else 'out'}  cpu {cpu:.1f} s")
    return chi2, fits


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="committed profile and alternatives")
    args = parser.parse_args(argv)
    model = paper_error_model()
    inputs = load_inputs(CampaignSpec(scenario="paper-track", runs=RUNS, batch_size=RUNS))
    print(f"paper: mean {PAPER['mean']} std {PAPER['std']} max {PAPER['max']} mm; "
          f"tolerance 15 / 20 / 25 %; medians over {RUNS} runs, seed 0")  # fmt: skip
    print("committed profile:", _describe(model.laser))
    committed = _line("  committed", *evaluate(model, inputs))
    status = 0 if committed[1] else 1
    if not args.quick:
        rows = []
        for values in itertools.product(*GRID.values()):
            laser = replace(model.laser, **dict(zip(GRID, values, strict=True)))
            med, cpu = evaluate(replace(model, laser=laser), inputs)
            chi2, fits = _line("  grid: " + _describe(laser), med, cpu)
            rows.append((chi2, fits, laser))
        best = min(rows, key=lambda r: r[0])
        n_fit = sum(r[1] for r in rows)
        print(f"fit (least chi2 of {len(rows)} grid points, {n_fit} within tolerance): "
              f"{_describe(best[2])}, chi2 {best[0]:.2f}")  # fmt: skip
        if best[2] != model.laser:
            print("the committed profile is not the grid's fit: update errors_paper.json")
            status = 1
    print("alternative mixes (changes to the committed profile):")
    for label, changes in ALTERNATIVES.items():
        laser = replace(model.laser, **changes)
        _line(f"  {label}: {_describe(laser)}", *evaluate(replace(model, laser=laser), inputs))
    return status


if __name__ == "__main__":
    sys.exit(main())
