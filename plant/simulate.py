"""Open-loop simulation of the plant and its sensors, and the log files it writes (SPEC §10).

Owns the command time series (:class:`CommandSeries`, read from a CSV ``t_s,v_mps,
gamma_rate_radps`` by :func:`read_inputs_csv`), the open-loop run of N vehicles with their
odometry and goniometers (:func:`simulate` -> :class:`SimulationLog`), and the writing of the
logs (:func:`write_logs`): ``truth.csv`` (``t_s,x_m,y_m,psi_rad,gamma_rad,v_mps``, pose of O
at the control rate), ``odometry.csv`` (``t_s,v_mps,gamma_rad``), ``detections.csv``
(``t_s,bearing_rad,reflector_id``; the id is ground truth, empty for a spurious reflection)
and, when an error model is given, ``errors_drawn.json`` (the model and each run's drawn
values). Files are written atomically after the whole run has succeeded.

Timing: the commands are sampled at the control instants k·T (zero-order hold: a row holds
until the next row's ``t_s``); the first row must be at ``t_s = 0`` and the run ends at the
last row's ``t_s``. The vehicle starts at rest (v = 0) at ``--initial``.
"""

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import (
    atomic_write_text,
    check_csv_times,
    csv_error,
    csv_numbers,
    dumps_json,
    read_csv_table,
)
from tricycle_workbench.plant.error_model import ideal_error_model
from tricycle_workbench.plant.goniometer import Detections, Goniometer
from tricycle_workbench.plant.odometry import sample_odometry
from tricycle_workbench.plant.vehicle import initial_state, step

__all__ = [
    "INPUT_COLUMNS",
    "CommandSeries",
    "SimulationLog",
    "read_inputs_csv",
    "simulate",
    "write_logs",
]

INPUT_COLUMNS = ("t_s", "v_mps", "gamma_rate_radps")
#: Longest open-loop run [s]: an hour of truck operation (3.6 million plant steps).
MAX_DURATION = 3600.0


@dataclass(frozen=True)
class CommandSeries:
    """Commands held between rows (zero-order hold).

    Parameters
    ----------
    t : ndarray (R,)
        Row times [s], strictly increasing, ``t[0] == 0``.
    v : ndarray (R,)
        Speed command of C [m/s].
    u : ndarray (R,)
        Steering-rate command [rad/s].
    """

    t: np.ndarray
    v: np.ndarray
    u: np.ndarray

    def at(self, t):
        """Commands ``(v, u)`` in force at time ``t`` [s] (the last row with ``t_s <= t``)."""
        i = max(0, int(np.searchsorted(self.t, t + 1e-12, side="right")) - 1)
        return float(self.v[i]), float(self.u[i])

    @property
    def end(self):
        """End of the run: the last row's time [s]."""
        return float(self.t[-1])


def read_inputs_csv(path):
    """Read a command CSV with the columns ``t_s,v_mps,gamma_rate_radps``.

    Raises
    ------
    TricycleInputError
        Unreadable file, missing or unknown column, a value that is not a finite number,
        times not strictly increasing or not starting at 0, fewer than two rows; the message
        names the file, the line and the column (``core.fileio.read_csv_table``).
    """
    src, header, body = read_csv_table(path, INPUT_COLUMNS)
    if len(body) < 2:
        raise input_error(src, None, f"{len(body)} data rows", "at least 2 (the last ends the run)")
    vals, cols = csv_numbers(src, header, body, INPUT_COLUMNS)
    t = vals["t_s"]
    if t[0] != 0.0:
        raise csv_error(src, body[0][0], cols["t_s"] + 1, "t_s", t[0], "0 in the first row")
    check_csv_times(src, body, t, cols["t_s"], strict=True)
    if t[-1] > MAX_DURATION:
        raise csv_error(
            src, body[-1][0], cols["t_s"] + 1, "t_s", body[-1][1][cols["t_s"]].strip(),
            f"a run of at most {MAX_DURATION:g} s (the plant steps at 1 kHz)",
        )
    return CommandSeries(t, vals["v_mps"], vals["gamma_rate_radps"])


@dataclass(frozen=True)
class SimulationLog:
    """The output of :func:`simulate` for N runs.

    Parameters
    ----------
    t : ndarray (K+1,)
        Control instants [s].
    x, y, psi, gamma, v : ndarray (K+1, N)
        True pose of O [m, m, rad], steering angle [rad] and speed of C [m/s].
    v_meas, gamma_meas : ndarray (K+1, N)
        Odometry samples [m/s, rad].
    detections : Detections
        Every reflection, sorted by (run, time).
    drawn : dict
        Per-run drawn error values (JSON-ready).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    gamma: np.ndarray
    v: np.ndarray
    v_meas: np.ndarray
    gamma_meas: np.ndarray
    detections: Detections
    drawn: dict


def simulate(robot, reflector_map, commands, initial, errors=None, seed=0, n=1, head_phase=0.0):
    """Run N vehicles open loop on a command series, with odometry and goniometers.

    Parameters
    ----------
    robot : Robot
    reflector_map : ReflectorMap
        The true world (plus the error model's survey error, if any).
    commands : CommandSeries
        Held at the control instants.
    initial : tuple of float
        ``(x, y, psi, gamma)`` of O at t = 0 [m, m, rad, rad]; the vehicle is at rest.
    errors : ErrorModel, optional
        Default: ideal apart from the head encoder quantisation.
    seed : int
        Seed of the random generator.
    n : int
        Number of runs N (same commands, independent error draws).
    head_phase : float or array_like (N,)
        Beam angle at t = 0 [rad].

    Returns
    -------
    SimulationLog
    """
    errors = ideal_error_model() if errors is None else errors
    rng_odo, rng_laser = np.random.default_rng(seed).spawn(2)
    x0, y0, psi0, g0 = initial
    state = initial_state(x0, y0, psi0, g0, v=0.0, n=n)
    per_run = errors.odometry.draw(rng_odo, n)
    gon = Goniometer(robot, reflector_map, n, errors.laser, rng_laser, head_phase=head_phase)
    period = robot.control_period
    k_end = math.floor(commands.end / period + 1e-9)
    rows = {key: np.empty((k_end + 1, n)) for key in ("x", "y", "psi", "gamma", "v", "vm", "gm")}
    parts = []
    for k in range(k_end + 1):
        rows["x"][k], rows["y"][k], rows["psi"][k] = state.x, state.y, state.psi
        rows["gamma"][k], rows["v"][k] = state.gamma, state.v
        rows["vm"][k], rows["gm"][k] = sample_odometry(
            robot, state, errors.odometry, rng_odo, per_run
        )
        if k == k_end:
            break
        v_cmd, u_cmd = commands.at(k * period)
        state, traj = step(robot, state, v_cmd, u_cmd, period, return_trajectory=True)
        parts.append(gon.detect(traj))
    drawn = {
        "schema": "tricycle-drawn/1",
        "seed": seed,
        "errors": errors.to_file_dict(),
        "runs": [
            {
                "run": j,
                "traction_scale": float(per_run.traction_scale[j]),
                "steer_bias_rad": float(per_run.steer_bias[j]),
                "reflectors_true": [
                    {"id": rid, "x": float(gon.true_xy[j, i, 0]), "y": float(gon.true_xy[j, i, 1])}
                    for i, rid in enumerate(reflector_map.ids)
                ],
            }
            for j in range(n)
        ],
    }
    return SimulationLog(
        t=np.arange(k_end + 1) * period,
        x=rows["x"],
        y=rows["y"],
        psi=rows["psi"],
        gamma=rows["gamma"],
        v=rows["v"],
        v_meas=rows["vm"],
        gamma_meas=rows["gm"],
        detections=Detections.concat(parts),
        drawn=drawn,
    )


def _csv(header, columns):
    buf = io.StringIO()
    buf.write(",".join(header) + "\n")
    # shortest round-trip decimal of every value (repr of Python floats)
    for row in np.column_stack(columns).tolist():
        buf.write(",".join(map(repr, row)) + "\n")
    return buf.getvalue()


def write_logs(log, out_dir, reflector_map, run=0, drawn=True):
    """Write one run's logs into ``out_dir`` (each file atomically).

    Parameters
    ----------
    log : SimulationLog
    out_dir : str or Path
        Created if needed.
    reflector_map : ReflectorMap
        For the reflector ids.
    run : int
        Which run to write.
    drawn : bool
        Also write ``errors_drawn.json`` (when False, a stale one left in ``out_dir`` by an
        earlier run is removed).

    Returns
    -------
    dict
        CSV file name -> number of data rows.
    """
    out = Path(out_dir)
    t = log.t
    truth = _csv(
        ("t_s", "x_m", "y_m", "psi_rad", "gamma_rad", "v_mps"),
        [t, log.x[:, run], log.y[:, run], log.psi[:, run], log.gamma[:, run], log.v[:, run]],
    )
    odo = _csv(("t_s", "v_mps", "gamma_rad"), [t, log.v_meas[:, run], log.gamma_meas[:, run]])
    det = log.detections.select(log.detections.run == run)
    lines = ["t_s,bearing_rad,reflector_id"]
    ids = reflector_map.ids
    for tk, bk, rk in zip(
        det.t.tolist(), det.bearing.tolist(), det.reflector.tolist(), strict=True
    ):
        lines.append(f"{tk!r},{bk!r},{ids[rk] if rk >= 0 else ''}")
    texts = {
        "truth.csv": truth,
        "odometry.csv": odo,
        "detections.csv": "\n".join(lines) + "\n",
    }
    if drawn:
        texts["errors_drawn.json"] = dumps_json(log.drawn)
    out.mkdir(parents=True, exist_ok=True)
    for name, text in texts.items():
        atomic_write_text(out / name, text)
    if not drawn:  # a stale file from an earlier run with errors would mislead
        (out / "errors_drawn.json").unlink(missing_ok=True)
    return {"truth.csv": len(t), "odometry.csv": len(t), "detections.csv": len(det)}
