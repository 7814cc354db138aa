"""Per-run time series of a closed-loop simulation as CSV files (``validate --out``).

Owns the column set, its names (each carries its unit) and the file layout
``DIR/timeseries/<controller>/run_<i>.csv``: one file per run and controller, one row per
control sample (every sample of the simulation, standstill and waits included: ``leg`` is −1
there), first column ``t_s``. A file is formatted in memory and written atomically. Columns:

- truth: ``x_m, y_m, psi_rad`` (pose of O), ``gamma_rad``, ``v_mps``;
- estimate and encoders: ``x_hat_m, y_hat_m, psi_hat_rad``, ``gamma_meas_rad, v_meas_mps``;
- errors (ground truth, of the leg being driven; empty = NaN outside a leg): ``eps_m``,
  ``wheel_error_rad`` (ξ_r − ξ_r,ref), ``heading_error_rad`` (ξ − ξ_ref), ``s_m`` (arc length
  of the guided point's projection), ``loc_lateral_error_m`` (localizer lateral error);
- controller: ``ctrl_lateral_m, ctrl_xi_r_rad`` (its own view of the errors);
- commands: ``u_radps`` (steering-rate demand, held until the next sample), ``v_cmd_mps``;
- actuators: ``gamma_ref_rad`` (servo reference), ``wheel_rate_radps``, saturation flags
  ``rate_limited`` (``|u| >= steer_rate_max``) and ``angle_limited`` (``|γ_ref| >= steer_max``),
  0/1;
- localizer status: ``loc_status`` (``EST_*`` of the dynamic localizer: 0 fix, 1 critical,
  2 dead reckoning, 3 rejected, 4 re-acquired), ``dead_reckoning_m`` (odometric distance since
  the last fix);
- ``leg`` (index of the leg being driven, −1 none).
"""

import io
from pathlib import Path

import numpy as np

from tricycle_workbench.core.fileio import atomic_write_text

__all__ = ["COLUMNS", "columns", "run_file", "write_timeseries"]

#: Column names, in file order (``t_s`` first).
COLUMNS = (
    "t_s",
    "leg",
    "x_m",
    "y_m",
    "psi_rad",
    "gamma_rad",
    "v_mps",
    "x_hat_m",
    "y_hat_m",
    "psi_hat_rad",
    "gamma_meas_rad",
    "v_meas_mps",
    "eps_m",
    "wheel_error_rad",
    "heading_error_rad",
    "s_m",
    "loc_lateral_error_m",
    "ctrl_lateral_m",
    "ctrl_xi_r_rad",
    "u_radps",
    "v_cmd_mps",
    "gamma_ref_rad",
    "wheel_rate_radps",
    "rate_limited",
    "angle_limited",
    "loc_status",
    "dead_reckoning_m",
)
_INTEGER = ("leg", "rate_limited", "angle_limited", "loc_status")
_DIRECT = {
    "x_m": "x",
    "y_m": "y",
    "psi_rad": "psi",
    "gamma_rad": "gamma",
    "v_mps": "v",
    "x_hat_m": "x_hat",
    "y_hat_m": "y_hat",
    "psi_hat_rad": "psi_hat",
    "gamma_meas_rad": "gamma_meas",
    "v_meas_mps": "v_meas",
    "ctrl_lateral_m": "ctrl_lateral",
    "ctrl_xi_r_rad": "ctrl_xi_r",
    "u_radps": "u_cmd",
    "v_cmd_mps": "v_cmd",
    "gamma_ref_rad": "gamma_ref",
    "wheel_rate_radps": "wheel_rate",
    "rate_limited": "rate_limited",
    "angle_limited": "angle_limited",
    "loc_status": "loc_status",
    "dead_reckoning_m": "fix_age_distance",
    "leg": "leg",
}
_TRUTH = {
    "eps_m": "eps",
    "wheel_error_rad": "wheel_error",
    "heading_error_rad": "heading_error",
    "s_m": "s",
    "loc_lateral_error_m": "loc_lat",
}


def columns(result):
    """Every column of :data:`COLUMNS` as an array (N, T) (``t_s`` as (T,)).

    Parameters
    ----------
    result : tricycle_workbench.validation.closed_loop.ClosedLoopResult
        Recorded runs (``SimulationOptions(record=True)``).

    Returns
    -------
    dict of str to ndarray
        The ground-truth errors are those of the leg being driven at each sample (NaN where
        none is).
    """
    out = {"t_s": np.asarray(result.t, float)}
    for name, attr in _DIRECT.items():
        out[name] = np.asarray(getattr(result, attr))
    for name in _TRUTH:
        out[name] = np.full(result.x.shape, np.nan)
    for k in range(len(result.scenario.legs)):
        tr = result.truth(k)
        for name, attr in _TRUTH.items():
            out[name] = np.where(tr.active, getattr(tr, attr), out[name])
    return out


def run_file(out_dir, controller, i):
    """Path of run ``i``'s file for ``controller`` under ``out_dir`` (a ``pathlib.Path``)."""
    return Path(out_dir) / "timeseries" / controller / f"run_{i:06d}.csv"


def write_timeseries(result, out_dir, runs=None, first_index=0):
    """Write runs of ``result`` as CSV files (:func:`run_file`), each atomically.

    Parameters
    ----------
    result : tricycle_workbench.validation.closed_loop.ClosedLoopResult
    out_dir : str or pathlib.Path
        Output folder (``timeseries/<controller>/`` is created in it).
    runs : sequence of int, optional
        Rows of ``result`` to write (default: every run).
    first_index : int
        Campaign index of the result's row 0 (a batch's first run).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    cols = columns(result)
    n, t_len = result.x.shape
    table = np.empty((n, t_len, len(COLUMNS)))
    table[:, :, 0] = cols["t_s"][None, :]
    for j, name in enumerate(COLUMNS[1:], start=1):
        table[:, :, j] = cols[name]
    fmt = ["%.6f"] + ["%d" if c in _INTEGER else "%.9g" for c in COLUMNS[1:]]
    header = ",".join(COLUMNS)
    written = []
    for r in range(n) if runs is None else runs:
        buf = io.StringIO()
        np.savetxt(buf, table[r], fmt=fmt, delimiter=",", header=header, comments="")
        path = run_file(out_dir, result.controller, first_index + r)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, buf.getvalue())
        written.append(path)
    return written
