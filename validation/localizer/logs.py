"""Localizer log files (SPEC §10): strict CSV readers and the pose writer.

Owns the three CSV formats of ``tricycle localize`` — detections ``t_s,bearing_rad[,
reflector_id]``, odometry ``t_s,v_mps,gamma_rad`` and output poses
``t_s,x_m,y_m,psi_rad,n_reflectors,status`` — and their validation. Every problem is a
:class:`TricycleInputError` naming the file, the line (1 = header), the column
(1-based, with its name) and the offending value: an empty file, a missing or unknown or
repeated column, a short or long row, a blank line inside the data, a non-numeric or
non-finite value, times that go backwards (detections: non-decreasing; odometry: strictly
increasing), a ``reflector_id`` that is not in the map (only checked when ids are used).
"""

from dataclasses import dataclass

import numpy as np

from tricycle_workbench.core.fileio import (
    atomic_write_text,
    check_csv_times,
    csv_error,
    csv_numbers,
    read_csv_table,
)

__all__ = [
    "DETECTION_COLUMNS",
    "ODOMETRY_COLUMNS",
    "POSE_COLUMNS",
    "DetectionLog",
    "OdometryLog",
    "PoseLog",
    "read_detections",
    "read_odometry",
    "read_poses",
    "write_poses",
]

DETECTION_COLUMNS = ("t_s", "bearing_rad")
DETECTION_OPTIONAL = ("reflector_id",)
ODOMETRY_COLUMNS = ("t_s", "v_mps", "gamma_rad")
POSE_COLUMNS = ("t_s", "x_m", "y_m", "psi_rad", "n_reflectors", "status")
POSE_STATUSES = ("fix", "dead-reckoning", "critical-circle", "rejected")


@dataclass(frozen=True)
class DetectionLog:
    """Detections read from a log.

    Parameters
    ----------
    t : ndarray (K,)
        Times [s], non-decreasing.
    bearing : ndarray (K,)
        Readings [rad] (``count · Δ``).
    reflector_id : tuple of str or None
        The ``reflector_id`` column ('' = spurious), or None when the file has none.
    source : str
        File name.
    """

    t: np.ndarray
    bearing: np.ndarray
    reflector_id: tuple | None
    source: str = ""


@dataclass(frozen=True)
class OdometryLog:
    """Odometry samples read from a log (times strictly increasing [s], v [m/s], γ [rad])."""

    t: np.ndarray
    v: np.ndarray
    gamma: np.ndarray
    source: str = ""


@dataclass(frozen=True)
class PoseLog:
    """Output poses of O: t [s], x, y [m], psi [rad], n_reflectors, status (tuple of str)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    n_reflectors: np.ndarray
    status: tuple
    source: str = ""


def read_detections(path, reflector_ids=None):
    """Read a detection log ``t_s,bearing_rad[,reflector_id]``.

    Parameters
    ----------
    path : str or Path
        CSV file.
    reflector_ids : sequence of str, optional
        Map ids; when given, every non-empty ``reflector_id`` must be one of them (used by
        ``--use-ids``).

    Returns
    -------
    DetectionLog

    Raises
    ------
    TricycleInputError
        See the module docstring.
    """
    src, header, body = read_csv_table(path, DETECTION_COLUMNS, DETECTION_OPTIONAL)
    vals, cols = csv_numbers(src, header, body, DETECTION_COLUMNS)
    check_csv_times(src, body, vals["t_s"], cols["t_s"], strict=False)
    ids = None
    if "reflector_id" in header:
        c = header.index("reflector_id")
        ids = tuple(row[c].strip() for _, row in body)
        if reflector_ids is not None:
            known = set(reflector_ids)
            for (ln, _), rid in zip(body, ids, strict=True):
                if rid and rid not in known:
                    raise csv_error(src, ln, c + 1, "reflector_id", rid, "an id of the map or ''")
    return DetectionLog(vals["t_s"], vals["bearing_rad"], ids, src)


def read_odometry(path):
    """Read an odometry log ``t_s,v_mps,gamma_rad`` (at least one sample).

    Parameters
    ----------
    path : str or Path
        CSV file.

    Returns
    -------
    OdometryLog

    Raises
    ------
    TricycleInputError
        See the module docstring.
    """
    src, header, body = read_csv_table(path, ODOMETRY_COLUMNS)
    if not body:
        raise csv_error(src, 2, None, None, "", "at least one odometry sample (no data rows)")
    vals, cols = csv_numbers(src, header, body, ODOMETRY_COLUMNS)
    check_csv_times(src, body, vals["t_s"], cols["t_s"], strict=True)
    return OdometryLog(vals["t_s"], vals["v_mps"], vals["gamma_rad"], src)


def write_poses(path, t, x, y, psi, n_reflectors, status):
    """Write the output poses atomically (shortest round-trip decimals).

    Parameters
    ----------
    path : str or Path
        Output CSV.
    t, x, y, psi : array_like (K,)
        Time [s] and pose of O [m, m, rad].
    n_reflectors : array_like of int (K,)
        Reflectors used.
    status : sequence of str (K,)
        One of ``fix``, ``dead-reckoning``, ``critical-circle``, ``rejected``.
    """
    lines = [",".join(POSE_COLUMNS)]
    for row in zip(
        np.asarray(t, float).tolist(),
        np.asarray(x, float).tolist(),
        np.asarray(y, float).tolist(),
        np.asarray(psi, float).tolist(),
        np.asarray(n_reflectors, int).tolist(),
        status,
        strict=True,
    ):
        lines.append(f"{row[0]!r},{row[1]!r},{row[2]!r},{row[3]!r},{row[4]},{row[5]}")
    atomic_write_text(path, "\n".join(lines) + "\n")


def read_poses(path):
    """Read an output pose log (strict, as the other readers).

    Returns
    -------
    PoseLog
    """
    src, header, body = read_csv_table(path, POSE_COLUMNS)
    names = ("t_s", "x_m", "y_m", "psi_rad", "n_reflectors")
    vals, _ = csv_numbers(src, header, body, names)
    c = header.index("status")
    status = tuple(row[c].strip() for _, row in body)
    for (ln, _), s in zip(body, status, strict=True):
        if s not in POSE_STATUSES:
            raise csv_error(src, ln, c + 1, "status", s, " | ".join(POSE_STATUSES))
    return PoseLog(
        vals["t_s"], vals["x_m"], vals["y_m"], vals["psi_rad"],
        vals["n_reflectors"].astype(int), status, src,
    )  # fmt: skip
