"""Benchmark ``gain_synthesis``: a 10,000-speed gain table, ours vs python-control ``place``.

Ours: :func:`design.gains.tune` (validation, the lambdified coefficient-matching solution over
all speeds at once, and the closed-loop poles of every entry). Baseline, in the same process:
for every speed, the linearised state-space error model (A_p, B_p) and ``control.place``
(Kautsky–Nichols pole assignment), then the closed-loop eigenvalues of A_p − B_p K. In quick
mode the baseline runs on an evenly spaced subset of the speeds and its per-speed time is
extrapolated to the full table (said so in the output); ours always tunes the full table.
"""

import time

import numpy as np

N_SPEEDS = 10_000
POLES = [-1.0, -0.8 + 0.6j, -0.8 - 0.6j]
WHEELBASE = 1.0


def _best_of(fn, repeat):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def run(quick=False):
    """Measure; returns the figures, ``baseline`` and ``ratio``."""
    import control

    from tricycle_workbench.design.derivation import feedback_row, plant_matrices
    from tricycle_workbench.design.gains import tune

    speeds = np.linspace(-2.0, 2.0, N_SPEEDS + 1)
    speeds = speeds[speeds != 0][:N_SPEEDS]  # manoeuvre table, both directions, no v = 0
    tune("manoeuvre", None, None, POLES, speeds[:10], WHEELBASE)  # warm the symbolic caches
    t_ours, table = _best_of(
        lambda: tune("manoeuvre", None, None, POLES, speeds, WHEELBASE), 3 if quick else 5
    )

    n_base = 500 if quick else N_SPEEDS
    idx = np.linspace(0, N_SPEEDS - 1, n_base).round().astype(int)
    A_all, B_all = plant_matrices(speeds[idx], WHEELBASE)

    def baseline():
        gains, poles = [], []
        for A, B in zip(A_all, B_all, strict=True):
            K = control.place(A, B, POLES)
            gains.append(K[0])
            poles.append(np.linalg.eigvals(A - B @ K))
        return np.array(gains), np.array(poles)

    t_base_sub, (K_pc, poles_pc) = _best_of(baseline, 1)
    t_base = t_base_sub * N_SPEEDS / n_base

    K_ours = feedback_row(
        table.variant, table.a[idx], table.b[idx], table.c[idx], speeds[idx], WHEELBASE
    )
    ours = np.sort_complex(table.poles[idx])
    theirs = np.sort_complex(poles_pc)
    target = np.sort_complex(np.asarray(POLES))
    return {
        "speeds": N_SPEEDS,
        "ours_s": t_ours,
        "python_control_s": t_base,
        "python_control_speeds_run": n_base,
        "python_control_note": (
            f"place() run on {n_base} of {N_SPEEDS} speeds, per-speed time extrapolated"
            if n_base < N_SPEEDS
            else "place() run on every speed"
        ),
        "max_pole_discrepancy": float(np.max(np.abs(ours - theirs))),
        "max_pole_error_ours": float(np.max(np.abs(np.sort_complex(table.poles) - target))),
        "max_pole_error_python_control": float(np.max(np.abs(theirs - target))),
        "max_gain_rel_discrepancy": float(
            np.max(np.abs(K_ours - K_pc) / np.maximum(np.abs(K_pc), 1e-300))
        ),
        "baseline": "python-control place() on the state-space error model, speed by speed",
        "ratio": t_base / t_ours,
    }


if __name__ == "__main__":  # pragma: no cover
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    for k, val in run(quick="--quick" in sys.argv).items():
        print(f"{k}: {val}")
