"""Reference paths: lines, arcs and clothoids chained with tangent continuity (SPEC §4.1, §4.3).

Owns the :class:`Path` (arc-length parametrised, vectorised evaluation and projection: a
search, :meth:`Path.project`, or Newton near a known arc length, :meth:`Path.project_near`), the
segment builders (:func:`line`, :func:`arc`, :func:`clothoid`, :func:`chain`), the paper's
validation track (:func:`paper_track`), the feasibility check against a robot
(:func:`check_feasible`) and the ``tricycle-path/1`` file format (:func:`load_path`,
:func:`path_to_file_dict`).

Conventions (SPEC §4.1). A path is stored in its direction of *travel*: ``heading(s)`` is the
direction of travel and ``curvature(s)`` = dθ/ds along it (> 0 turning left). ``reverse`` says
that the vehicle travels it backwards, so the chassis-forward direction along the path is
θ_p = heading + π, and "left" (lateral > 0) and the curvature κ of the guidance laws are
taken relative to θ_p: :class:`Projection` gives both (``heading``/``curvature`` of travel,
``theta_p``/``kappa`` and ``lateral`` in the chassis convention). Every segment has a
curvature linear in arc length (0 for a line, ±1/R for an arc, from k0 to k1 for a
clothoid); lines and arcs are evaluated in closed form, clothoids by composite
Gauss–Legendre quadrature of the heading (pieces of ≤ 0.25 rad, error < 1e-13 m). Outside
[0, length] the first and last segments are extended.

File format::

    {"schema": "tricycle-path/1", "guide_point": "C" | "O" (optional),
     "start": {"x_m": 8.0, "y_m": 4.0, "heading_rad": 0.0}, "reverse": false,
     "segments": [{"type": "arc", "radius_m": 1.24, "angle_rad": 1.5707963},
                  {"type": "line", "length_m": 3.0},
                  {"type": "clothoid", "length_m": 1.0, "k0_per_m": 0.0, "k1_per_m": 0.5}]}

``angle_rad`` > 0 turns left (CCW) in the direction of travel.
"""

import math
from dataclasses import dataclass

import numpy as np

from tricycle_workbench.core.angles import wrap_angle, wrap_scalar
from tricycle_workbench.core.errors import TricycleInputError, input_error
from tricycle_workbench.core.fileio import (
    check_fields,
    load_json,
    require_number,
    require_range,
)
from tricycle_workbench.core.jit import kernel, nan_max, nan_min

__all__ = [
    "MAX_CURVATURE_PER_M",
    "MAX_PATH_LENGTH_M",
    "MAX_PATH_SEGMENTS",
    "MAX_TURN_RAD",
    "MIN_RADIUS_M",
    "PATH_SCHEMA",
    "CurvatureJump",
    "Feasibility",
    "Path",
    "Projection",
    "Segment",
    "arc",
    "chain",
    "check_feasible",
    "clothoid",
    "line",
    "load_path",
    "paper_track",
    "path_from_file_dict",
    "path_to_file_dict",
]

PATH_SCHEMA = "tricycle-path/1"
_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)
_EPS = np.finfo(float).eps
#: Candidates evaluated at once by the windowed search of :meth:`Path.project`: blocks of rows
#: whose temporaries stay in the CPU cache (the result does not depend on it).
_SEARCH_BLOCK = 8192


def _sinc(x):
    """``np.sinc`` of a float array: the same operations without its dispatch overhead."""
    y = np.pi * x
    y = np.where(y, y, _EPS)
    return np.sin(y) / y


def _arc_points(u, k0, x0, y0, th0):
    """Points ``u`` into arcs of curvature ``k0`` (0: lines) from ``(x0, y0, th0)`` [m].

    1-d arrays of one length; ``x0 + chord cos(ang), y0 + chord sin(ang)`` with ``chord = u
    sinc(k0 u / 2π)`` and ``ang = th0 + 0.5 k0 u`` (:func:`_arc_point`, element by element).
    """
    x, y = np.empty(u.shape), np.empty(u.shape)
    _arc_points_kernel(
        *(np.ascontiguousarray(v, dtype=float) for v in (u, k0, x0, y0, th0)),
        2.0 * np.pi, _EPS, x, y,
    )  # fmt: skip
    return x, y


@kernel
def _arc_point(u, k0, x0, y0, th0, two_pi, eps):
    """One point of :func:`_arc_points`: the operations of :func:`_sinc` in its order (an
    argument of 0 replaced by ``eps``), then the chord along the mean direction."""
    t = k0 * u
    t = t / two_pi
    t = math.pi * t
    if t == 0.0:
        t = eps
    chord = math.sin(t)
    chord = chord / t
    chord = u * chord
    ang = 0.5 * k0
    ang = ang * u
    ang = th0 + ang
    return x0 + chord * math.cos(ang), y0 + chord * math.sin(ang)


@kernel
def _arc_points_kernel(u, k0, x0, y0, th0, two_pi, eps, x, y):
    """:func:`_arc_points` element by element."""
    for i in range(u.shape[0]):
        x[i], y[i] = _arc_point(u[i], k0[i], x0[i], y0[i], th0[i], two_pi, eps)


@kernel
def _newton_flat(s, px, py, iterations, s0, k0, dk, x0, y0, th0, length, two_pi, eps, out):
    """:meth:`Path._newton` on a path of lines and arcs, point by point: the segment of
    ``s`` (:meth:`Path._locate`'s count of the interior starts above it), the frame of
    :meth:`Path._frame` and the clamped Newton step, ``iterations`` times."""
    last = k0.shape[0] - 1
    for i in range(s.shape[0]):
        si = s[i]
        for _ in range(iterations):
            idx = last
            for j in range(1, last + 1):
                if si < s0[j]:
                    idx -= 1
            u = si - s0[idx]
            qx, qy = _arc_point(u, k0[idx], x0[idx], y0[idx], th0[idx], two_pi, eps)
            th = wrap_scalar(th0[idx] + k0[idx] * u)
            k = k0[idx] + dk[idx] * u
            c, sn = math.cos(th), math.sin(th)
            dx, dy = qx - px[i], qy - py[i]
            f = dx * c + dy * sn
            fp = 1.0 + k * (-dx * sn + dy * c)
            fp = fp if fp > 0.2 else 0.2
            si = nan_min(length, nan_max(0.0, si - f / fp))
        out[i] = si


@kernel
def _frame_flat(s, s0, k0, dk, x0, y0, th0, two_pi, eps, x, y, th, k):
    """:meth:`Path._frame` on a path of lines and arcs, point by point: the segment counted
    as in :func:`_newton_flat`, the point (:func:`_arc_point`), the direction wrapped and the
    curvature."""
    last = k0.shape[0] - 1
    for i in range(s.shape[0]):
        idx = last
        for j in range(1, last + 1):
            if s[i] < s0[j]:
                idx -= 1
        u = s[i] - s0[idx]
        x[i], y[i] = _arc_point(u, k0[idx], x0[idx], y0[idx], th0[idx], two_pi, eps)
        th[i] = wrap_scalar(th0[idx] + k0[idx] * u)
        k[i] = k0[idx] + dk[idx] * u


@kernel
def _central_candidates(hint, px, py, offs, length, kmax, window, s0, k0, x0, y0, th0, two_pi,
                        eps, s, redo):  # fmt: skip
    """The first part of :meth:`Path._windowed_candidate` on lines and arcs, point by point:
    the 7 central candidates ``clip(hint + offs, 0, length)``, their squared distances
    ``(x − px)² + (y − py)²`` (points by :func:`_arc_point`, the segment counted as in
    :func:`_newton_flat`), the nearest (``argmin``'s first smallest, a NaN first) into ``s``,
    and ``redo`` where the whole window must be searched (the minimum on an edge of the 7, or
    the distance not provably convex: not κ_max (|P(s_c) − X| + window) < 0.9)."""
    last = k0.shape[0] - 1
    d2 = np.empty(offs.shape[0])
    for i in range(hint.shape[0]):
        m, best = 0, math.inf
        for q in range(offs.shape[0]):
            c = nan_min(length, nan_max(0.0, hint[i] + offs[q]))
            idx = last
            for j in range(1, last + 1):
                if c < s0[j]:
                    idx -= 1
            x, y = _arc_point(c - s0[idx], k0[idx], x0[idx], y0[idx], th0[idx], two_pi, eps)
            dx, dy = x - px[i], y - py[i]
            d2[q] = dx * dx + dy * dy
            if q == 0 or d2[q] < best or (d2[q] != d2[q] and best == best):
                m, best = q, d2[q]
        s[i] = nan_min(length, nan_max(0.0, hint[i] + offs[m]))
        edge = m == 0 or m == offs.shape[0] - 1
        redo[i] = edge or not (kmax * (math.sqrt(d2[offs.shape[0] // 2]) + window) < 0.9)


def _clip(x, lo, hi):
    """``np.clip(x, lo, hi)`` for float scalar bounds: the same values (NaN, signed zeros)."""
    return np.minimum(hi, np.maximum(lo, x))


@dataclass(frozen=True)
class Segment:
    """One piece of a path with curvature linear in arc length.

    Parameters
    ----------
    kind : str
        ``"line"``, ``"arc"`` or ``"clothoid"``.
    length : float
        Arc length [m], > 0.
    k0, k1 : float
        Curvature at the start and at the end [1/m] (> 0 turning left).
    """

    kind: str
    length: float
    k0: float
    k1: float

    def __post_init__(self):
        require_number(self.length, self.kind, "length", lo=0.0, lo_open=True)
        require_number(self.k0, self.kind, "k0")
        require_number(self.k1, self.kind, "k1")


def line(length):
    """Straight segment of ``length`` [m]."""
    return Segment("line", require_number(length, "line", "length", lo=0.0, lo_open=True), 0.0, 0.0)


def arc(radius, angle):
    """Circular arc of ``radius`` [m] turning by ``angle`` [rad] (> 0 left, CCW)."""
    require_number(radius, "arc", "radius", lo=0.0, lo_open=True)
    require_number(angle, "arc", "angle")
    if angle == 0.0:
        raise input_error("arc", "angle", angle, "a non-zero turning angle")
    k = math.copysign(1.0 / radius, angle)
    return Segment("arc", radius * abs(angle), k, k)


def clothoid(length, k0, k1):
    """Clothoid of ``length`` [m] whose curvature goes linearly from ``k0`` to ``k1`` [1/m]."""
    src = "clothoid"
    return Segment(
        src,
        require_number(length, src, "length", lo=0.0, lo_open=True),
        require_number(k0, src, "k0"),
        require_number(k1, src, "k1"),
    )


@dataclass(frozen=True)
class Projection:
    """Projection of points on a path (arrays (K,)).

    Parameters
    ----------
    s : ndarray
        Arc length of the projection, clamped to [0, length] [m].
    x, y : ndarray
        Projected point [m].
    heading, curvature : ndarray
        Direction of travel [rad] and dθ/ds along it [1/m] at the projection.
    theta_p, kappa : ndarray
        Chassis-forward direction along the path and the curvature relative to it (SPEC
        §4.1); equal to ``heading``/``curvature`` unless the path is reversed.
    lateral : ndarray
        Signed distance of the point from the path, > 0 to the left of θ_p [m] (beyond the
        ends: from the tangent line at the end).
    xi : ndarray or None
        Heading error ξ = ψ − θ_p wrapped [rad], when ``psi`` was given.
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    theta_p: np.ndarray
    kappa: np.ndarray
    lateral: np.ndarray
    xi: np.ndarray | None = None


class Path:
    """A chain of segments from a start pose, with tangent continuity.

    Parameters
    ----------
    start_xy : tuple of float
        Start point [m].
    start_heading : float
        Direction of travel at the start [rad].
    segments : sequence of Segment
        The pieces, in the order travelled.
    reverse : bool
        The vehicle travels the path backwards (SPEC §4.1).
    guide_point : str or None
        ``"C"`` or ``"O"``: the point the path is meant for (documentation and checks).
    """

    def __init__(self, start_xy, start_heading, segments, reverse=False, guide_point=None):
        segments = tuple(segments)
        if not segments:
            raise input_error("Path", "segments", [], "at least one segment")
        if guide_point not in (None, "C", "O"):
            raise input_error("Path", "guide_point", guide_point, "'C' or 'O'")
        x0 = require_number(float(start_xy[0]), "Path", "start x")
        y0 = require_number(float(start_xy[1]), "Path", "start y")
        th0 = require_number(float(start_heading), "Path", "start heading")
        self.segments = segments
        self.reverse = bool(reverse)
        self.guide_point = guide_point
        self.start_xy = (x0, y0)
        self.start_heading = th0
        n = len(segments)
        self._len = np.array([s.length for s in segments])
        self._s0 = np.concatenate([[0.0], np.cumsum(self._len)])
        self._k0 = np.array([s.k0 for s in segments])
        self._dk = np.array([(s.k1 - s.k0) / s.length for s in segments])
        self._flat = bool(np.all(self._dk == 0.0))  # lines and arcs only: closed form
        #: largest |curvature| (linear in s on every segment: at a segment's ends) [1/m]
        self._kmax = float(np.max(np.abs([(g.k0, g.k1) for g in segments])))
        self._last = n - 1
        # interior segment starts, for _locate's comparisons (a few segments: no binary search)
        self._inner = [float(v) for v in self._s0[1:-1]] if n <= 8 else None
        self._x0, self._y0, self._th0 = np.empty(n), np.empty(n), np.empty(n)
        x, y, th = x0, y0, th0
        for i in range(n):
            self._x0[i], self._y0[i], self._th0[i] = x, y, th
            u, k0, dk = self._len[i : i + 1], self._k0[i : i + 1], self._dk[i : i + 1]
            t0 = np.array([th])
            xe, ye = self._xy(u, k0, dk, np.array([x]), np.array([y]), t0)
            x, y, th = float(xe[0]), float(ye[0]), float((t0 + k0 * u + 0.5 * dk * u * u)[0])
        self._end = (x, y, th)
        self.length = float(self._s0[-1])
        step = min(0.02, self.length / 50.0)
        self._grid_s = np.linspace(0.0, self.length, max(51, math.ceil(self.length / step) + 1))
        self._grid_x, self._grid_y = self.point(self._grid_s)
        self._offsets = {}  # search window half-width -> candidate offsets (project)

    def __repr__(self):
        kinds = ", ".join(f"{s.kind} {s.length:.3g} m" for s in self.segments)
        return f"Path(length={self.length:.4g} m, reverse={self.reverse}, [{kinds}])"

    # -- evaluation -----------------------------------------------------------------------
    def _xy(self, u, k0, dk, x0, y0, th0):
        """Points ``u`` into segments of curvature ``k0 + dk u`` from ``(x0, y0, th0)`` [m]."""
        if self._flat:  # every segment a line or an arc: closed form, no masks
            return _arc_points(u, k0, x0, y0, th0)
        x = np.empty_like(u)
        y = np.empty_like(u)
        flat = dk == 0.0
        if np.any(flat):
            uf, kf, tf = u[flat], k0[flat], th0[flat]
            chord = uf * _sinc(kf * uf / (2.0 * np.pi))
            x[flat] = x0[flat] + chord * np.cos(tf + 0.5 * kf * uf)
            y[flat] = y0[flat] + chord * np.sin(tf + 0.5 * kf * uf)
        cl = ~flat
        if np.any(cl):
            uc, kc, dc, tc = u[cl], k0[cl], dk[cl], th0[cl]
            turn = np.abs(kc * uc) + 0.5 * np.abs(dc) * uc * uc
            pieces = max(1, math.ceil(float(np.max(turn)) / 0.25))
            # nodes: (K, pieces, 10) over [0, u]
            a = np.arange(pieces)[None, :, None] / pieces
            b = 0.5 * (_GL_X[None, None, :] + 1.0) / pieces
            w = (0.5 * _GL_W / pieces)[None, None, :]
            sn = (a + b) * uc[:, None, None]
            thn = tc[:, None, None] + kc[:, None, None] * sn + 0.5 * dc[:, None, None] * sn**2
            x[cl] = x0[cl] + uc * np.sum(w * np.cos(thn), axis=(1, 2))
            y[cl] = y0[cl] + uc * np.sum(w * np.sin(thn), axis=(1, 2))
        return x, y

    def _locate(self, s):
        """Segment index of each ``s`` (the first/last segment beyond the ends) and ``s`` in it.

        The index is ``clip(searchsorted(s0, s, "right") − 1, 0, last)`` (NaN: the last
        segment); with a few segments it is counted by comparisons with the interior segment
        starts instead of a binary search (the same integers, several times faster).
        """
        s = np.asarray(s, dtype=float)
        if self._inner is None or not s.ndim:
            idx = np.searchsorted(self._s0, s, side="right") - 1
            idx = np.minimum(np.maximum(idx, 0), self._last)  # integers: np.clip without overhead
            return s, idx, s - self._s0[idx]
        if not self._inner:
            idx = np.zeros(s.shape, dtype=np.intp)
        else:
            idx = (s < self._inner[0]).astype(np.intp)  # segments past s (False for NaN)
            for start in self._inner[1:]:
                idx += s < start
            np.subtract(self._last, idx, out=idx)
        u = self._s0.take(idx)
        return s, idx, np.subtract(s, u, out=u)

    def _frame(self, s):
        """Point, direction of travel (wrapped) and curvature at ``s`` (K,), one segment lookup.

        The same values as :meth:`point`, :meth:`heading` and :meth:`curvature` for finite
        ``s`` (on lines and arcs the heading's ``0.5 dk u²`` term, a zero, is not added).
        """
        if self._flat:
            s = np.ascontiguousarray(s, dtype=float)
            x, y, th, k = (np.empty(s.shape) for _ in range(4))
            _frame_flat(
                s.reshape(-1), self._s0, self._k0, self._dk, self._x0, self._y0, self._th0,
                2.0 * np.pi, _EPS, x.reshape(-1), y.reshape(-1), th.reshape(-1), k.reshape(-1),
            )  # fmt: skip
            return x, y, th, k
        _, idx, u = self._locate(s)
        k0, dk, th0 = self._k0.take(idx), self._dk.take(idx), self._th0.take(idx)
        x, y = self._xy(u, k0, dk, self._x0.take(idx), self._y0.take(idx), th0)
        return x, y, wrap_angle(th0 + k0 * u + 0.5 * dk * u * u), k0 + dk * u

    def point(self, s):
        """Point at arc length ``s`` [m] -> ``(x, y)`` [m] (vectorised)."""
        s, idx, u = self._locate(s)
        shape = s.shape
        idx, u = idx.reshape(-1), u.reshape(-1)
        k0 = self._k0.take(idx)
        dk = None if self._flat else self._dk.take(idx)  # unused by lines and arcs
        x, y = self._xy(u, k0, dk, self._x0.take(idx), self._y0.take(idx), self._th0.take(idx))
        return x.reshape(shape), y.reshape(shape)

    def heading(self, s):
        """Direction of travel at ``s`` [rad], wrapped to [−π, π)."""
        _, idx, u = self._locate(s)
        return wrap_angle(self._th0[idx] + self._k0[idx] * u + 0.5 * self._dk[idx] * u * u)

    def curvature(self, s):
        """Curvature dθ/ds in the direction of travel at ``s`` [1/m] (> 0 turning left)."""
        _, idx, u = self._locate(s)
        return self._k0[idx] + self._dk[idx] * u

    @property
    def end_pose(self):
        """End point and direction of travel ``(x [m], y [m], heading [rad])``."""
        return self._end[0], self._end[1], float(wrap_angle(self._end[2]))

    def curvature_jumps(self):
        """Curvature discontinuities at the junctions: list of ``(s, k_before, k_after)``."""
        out = []
        for i in range(1, len(self.segments)):
            kb, ka = self.segments[i - 1].k1, self.segments[i].k0
            if not math.isclose(kb, ka, rel_tol=1e-9, abs_tol=1e-12):
                out.append((float(self._s0[i]), kb, ka))
        return out

    # -- projection -----------------------------------------------------------------------
    def project(self, x, y, s_hint=None, psi=None, window=0.5):
        """Project points on the path (vectorised).

        Parameters
        ----------
        x, y : array_like (K,)
            Points, normally the guide point [m].
        s_hint : array_like (K,), optional
            Previous projection: search only within ±``window`` of it (a tracking
            controller passes its last ``s``; avoids jumping between nearby branches).
        psi : array_like (K,), optional
            Chassis headings [rad], to get the heading error ``xi``.
        window : float
            Half-width of the search around ``s_hint`` [m].

        Returns
        -------
        Projection
        """
        px = np.atleast_1d(np.asarray(x, dtype=float))
        py = np.atleast_1d(np.asarray(y, dtype=float))
        if px.shape != py.shape:
            px, py = np.broadcast_arrays(px, py)
        if s_hint is None:
            d2 = (self._grid_x[None, :] - px[:, None]) ** 2 + (
                self._grid_y[None, :] - py[:, None]
            ) ** 2
            s = self._grid_s[np.argmin(d2, axis=1)]
        else:
            hint = np.broadcast_to(np.asarray(s_hint, dtype=float), px.shape)
            offs = self._offsets.get(window)
            if offs is None:
                offs = self._offsets[window] = np.linspace(-window, window, 51)
                offs.flags.writeable = False
            s = self._windowed_candidate(hint, px, py, offs, window)
        return self._projection(self._newton(s, px, py, 6), px, py, psi)

    def _windowed_candidate(self, hint, px, py, offs, window):
        """:meth:`_nearest_candidate` (the nearest of the window's candidates to each point).

        On lines and arcs, first among the 7 central candidates only: when the squared
        distance is convex over the window — its second derivative along the path is at least
        ``1 − κ_max |P(s) − X|``, and ``|P(s) − X| <= |P(s_c) − X| + window`` (``s_c`` the
        central candidate), so ``κ_max (|P(s_c) − X| + window) < 0.9`` is enough — the
        candidates' distances decrease then increase along the window, and a minimum strictly
        inside the 7 is the window's, ties included (the first in order). Elsewhere (the
        minimum on the edge of the 7, a point too far from the path, clothoids, whose points
        depend on the batch) the whole window is searched. The same candidate either way.
        """
        s = None
        c = offs.size // 2
        if self._flat and c >= 4:
            s, far = np.empty(px.shape), np.empty(px.shape, dtype=bool)
            _central_candidates(
                *(np.ascontiguousarray(v, dtype=float) for v in (hint, px, py)),
                np.ascontiguousarray(offs[c - 3 : c + 4]), float(self.length), self._kmax,
                float(window), self._s0, self._k0, self._x0, self._y0, self._th0, 2.0 * np.pi,
                _EPS, s, far,
            )  # fmt: skip
            redo = np.flatnonzero(far)
            if not redo.size:
                return s
            hint, px, py = hint[redo], px[redo], py[redo]
        rows = max(1, _SEARCH_BLOCK // offs.size)
        if px.shape[0] <= rows:
            full = self._nearest_candidate(hint, px, py, offs)
        else:
            full = np.empty(px.shape)
            for i in range(0, px.shape[0], rows):
                b = slice(i, i + rows)
                full[b] = self._nearest_candidate(hint[b], px[b], py[b], offs)
        if s is None:
            return full
        s[redo] = full
        return s

    def _nearest_candidate(self, hint, px, py, offs):
        """The candidate ``clip(hint + offs, 0, length)`` nearest to each point (K,) [m].

        Ties go to the first candidate (``argmin``); the squared distances are computed in
        place, ``(cx − px)² + (cy − py)²``.
        """
        cand = hint[:, None] + offs[None, :]
        np.minimum(self.length, np.maximum(0.0, cand, out=cand), out=cand)  # np.clip
        cx, cy = self.point(cand)
        np.square(np.subtract(cx, px[:, None], out=cx), out=cx)
        np.square(np.subtract(cy, py[:, None], out=cy), out=cy)
        best = np.add(cx, cy, out=cx).argmin(axis=1)
        return cand.reshape(-1).take(best + offs.size * np.arange(px.shape[0]))

    def project_near(self, x, y, s0, psi=None, iterations=4, tol=1e-9):
        """Project points known to lie near arc length ``s0`` (vectorised, no search).

        Newton iterations on (P(s) − X)·T(s) = 0 started at ``s0`` (clamped to the path);
        wherever they do not converge (an interior projection with a tangential residual of
        ``tol`` or more) the point is re-projected by :meth:`project` with ``s_hint=s0``
        (windowed search). Same result as :meth:`project` for points near ``s0`` (e.g. the
        truth near a controller's projection of its estimate), without its 51-candidate
        search on every point.

        Parameters
        ----------
        x, y : array_like (K,)
            Points [m].
        s0 : array_like (K,)
            Arc lengths the projections are known to be near [m] (finite).
        psi : array_like (K,), optional
            Chassis headings [rad], to get the heading error ``xi``.
        iterations : int
            Newton iterations before the convergence test.
        tol : float
            Largest tangential residual |(X − P(s))·T(s)| of a converged projection [m].

        Returns
        -------
        Projection
        """
        px = np.atleast_1d(np.asarray(x, dtype=float))
        py = np.atleast_1d(np.asarray(y, dtype=float))
        if px.shape != py.shape:
            px, py = np.broadcast_arrays(px, py)
        hint = np.broadcast_to(np.asarray(s0, dtype=float), px.shape)
        s = self._newton(_clip(hint, 0.0, self.length), px, py, iterations)
        out = self._projection(s, px, py, psi)
        resid = (px - out.x) * np.cos(out.heading) + (py - out.y) * np.sin(out.heading)
        bad = (s > 0.0) & (s < self.length) & ~(np.abs(resid) < tol)
        if np.any(bad):
            sub = None if psi is None else np.broadcast_to(np.asarray(psi, float), px.shape)[bad]
            fb = self.project(px[bad], py[bad], s_hint=hint[bad], psi=sub)
            names = ["s", "x", "y", "heading", "curvature", "theta_p", "kappa", "lateral"]
            for name in names + ([] if psi is None else ["xi"]):
                getattr(out, name)[bad] = getattr(fb, name)
        return out

    def _newton(self, s, px, py, iterations):
        """``iterations`` Newton steps on (P(s) − X)·T(s) = 0 from ``s``, clamped to the path
        (lines and arcs: :func:`_newton_flat`, the same operations compiled)."""
        if self._flat:
            s, px, py = (np.ascontiguousarray(v, dtype=float).reshape(-1) for v in (s, px, py))
            out = np.empty(s.shape)
            _newton_flat(
                s, px, py, int(iterations), self._s0, self._k0, self._dk, self._x0, self._y0,
                self._th0, float(self.length), 2.0 * np.pi, _EPS, out,
            )  # fmt: skip
            return out
        for _ in range(iterations):
            qx, qy, th, k = self._frame(s)
            c, sn = np.cos(th), np.sin(th)
            dx, dy = qx - px, qy - py
            f = dx * c + dy * sn
            fp = 1.0 + k * (-dx * sn + dy * c)
            fp = np.where(fp > 0.2, fp, 0.2)
            s = _clip(s - f / fp, 0.0, self.length)
        return s

    def _projection(self, s, px, py, psi):
        """The :class:`Projection` of points ``(px, py)`` at arc lengths ``s``."""
        qx, qy, th, k = self._frame(s)
        lat = np.cos(th) * (py - qy) - np.sin(th) * (px - qx)
        if self.reverse:
            theta_p, kappa, lat = wrap_angle(th + math.pi), -k, -lat
        else:
            theta_p, kappa = th, k
        xi = None if psi is None else wrap_angle(np.asarray(psi, dtype=float) - theta_p)
        return Projection(s, qx, qy, th, k, theta_p, kappa, lat, xi)


def chain(start_xy, start_heading, segments, reverse=False, guide_point=None):
    """Chain ``segments`` from a start point and direction of travel (see :class:`Path`)."""
    return Path(start_xy, start_heading, segments, reverse=reverse, guide_point=guide_point)


def paper_track(start_xy=(8.0, 4.0), start_heading=0.0, radius=1.24, straight=3.0, reverse=False):
    """The paper's validation track for guide point C (SPEC §8).

    An arc of ``radius`` [m] turning a quarter turn to the left, then ``straight`` [m]. The
    default start puts it inside the default lab (``plant/data/lab_map.json``).

    Returns
    -------
    Path
    """
    return Path(
        start_xy,
        start_heading,
        (arc(radius, math.pi / 2), line(straight)),
        reverse=reverse,
        guide_point="C",
    )


@dataclass(frozen=True)
class CurvatureJump:
    """A curvature discontinuity at a junction, as a steering demand.

    Parameters
    ----------
    s : float
        Arc length of the junction [m].
    kappa_before, kappa_after : float
        Curvature of travel on each side [1/m].
    gamma_jump : float
        Jump of the steering reference γ_ref for the path's guide point [rad].
    min_time : float
        Shortest time the steering needs for it at ``steer_rate_max`` [s].
    """

    s: float
    kappa_before: float
    kappa_after: float
    gamma_jump: float
    min_time: float


@dataclass(frozen=True)
class Feasibility:
    """Result of :func:`check_feasible`.

    Parameters
    ----------
    guide_point : str
        ``"C"`` or ``"O"``.
    max_curvature : float
        Largest |κ| on the path [1/m].
    min_radius : float
        Smallest radius the robot can follow with that guide point [m].
    jumps : tuple of CurvatureJump
        Curvature discontinuities (for O guidance each is a γ_ref jump that needs a clothoid).
    """

    guide_point: str
    max_curvature: float
    min_radius: float
    jumps: tuple

    @property
    def ok(self):
        """True when there is no unreported steering jump for O guidance."""
        return not (self.guide_point == "O" and self.jumps)


def _gamma_ref(kappa, wheelbase, guide_point):
    if guide_point == "C":
        return math.asin(max(-1.0, min(1.0, wheelbase * kappa)))
    return math.atan(wheelbase * kappa)


def check_feasible(path, robot, guide_point=None, strict=False):
    """Check a path against the robot's steering limit (SPEC §4.3).

    A C-guided arc needs R > L / sin γ_max, an O-guided one R > L / tan γ_max. Curvature
    jumps between segments are reported as steering-reference jumps; for O guidance they
    are an error when ``strict``.

    Parameters
    ----------
    path : Path
    robot : Robot
    guide_point : str, optional
        ``"C"`` or ``"O"``; default the path's own, else ``"C"``.
    strict : bool
        Raise on an O-guided curvature jump (a line–arc junction without a clothoid).

    Returns
    -------
    Feasibility

    Raises
    ------
    TricycleInputError
        A segment too tight for γ_max (the message gives the minimum radius), or a jump
        when ``strict``.
    """
    gp = guide_point or path.guide_point or "C"
    if gp not in ("C", "O"):
        raise input_error("check_feasible", "guide_point", gp, "'C' or 'O'")
    lw = robot.wheelbase
    if gp == "C":
        r_min = lw / math.sin(robot.steer_max)
    else:
        r_min = lw / math.tan(robot.steer_max)
    kmax, worst = 0.0, None
    for i, seg in enumerate(path.segments):
        k = max(abs(seg.k0), abs(seg.k1))
        if k > kmax:
            kmax, worst = k, i
    if kmax * r_min >= 1.0:
        seg = path.segments[worst]
        raise TricycleInputError(
            f"path segment {worst} ({seg.kind}): radius {1.0 / kmax:.4g} m is too tight for "
            f"guide point {gp}: the minimum radius is {r_min:.4g} m (L = {lw} m, "
            f"steer_max = {math.degrees(robot.steer_max):.4g} deg)",
            source="path",
            field=f"segments[{worst}]",
            value=1.0 / kmax,
        )
    jumps = []
    for s, kb, ka in path.curvature_jumps():
        dg = _gamma_ref(ka, lw, gp) - _gamma_ref(kb, lw, gp)
        jumps.append(CurvatureJump(s, kb, ka, dg, abs(dg) / robot.steer_rate_max))
    if strict and gp == "O" and jumps:
        j = jumps[0]
        raise TricycleInputError(
            f"path: O-guided curvature jump at s = {j.s:.4g} m ({j.kappa_before:.4g} -> "
            f"{j.kappa_after:.4g} 1/m): the steering reference jumps by "
            f"{math.degrees(j.gamma_jump):.3g} deg; insert a clothoid transition",
            source="path",
            field="segments",
            value=j.s,
        )
    return Feasibility(gp, kmax, r_min, tuple(jumps))


# -- files -----------------------------------------------------------------------------------
#: Longest path of a ``tricycle-path/1`` file, largest |x|, |y| of its start and largest arc
#: radius [m] (a 10 km site).
MAX_PATH_LENGTH_M = 10_000.0
#: Most segments of a path file.
MAX_PATH_SEGMENTS = 1000
#: Tightest arc radius [m] and largest |curvature| [1/m] of a path file.
MIN_RADIUS_M, MAX_CURVATURE_PER_M = 0.01, 100.0
#: Most turning of one segment [rad] (two full turns).
MAX_TURN_RAD = 4.0 * math.pi


def _segment_from(obj, source, where):
    if not isinstance(obj, dict) or "type" not in obj:
        raise input_error(source, where, obj, "a segment object with a 'type'")
    kind = obj["type"]

    def length():
        return require_range(
            obj["length_m"],
            source,
            f"{where}.length_m",
            0.0,
            MAX_PATH_LENGTH_M,
            unit="m",
            lo_open=True,
            why="a 10 km site",
        )

    def turn(name):
        return require_range(
            obj[name],
            source,
            f"{where}.{name}",
            -MAX_TURN_RAD,
            MAX_TURN_RAD,
            unit="rad",
            why="at most two full turns",
        )

    def curvature(name):
        return require_range(
            obj[name],
            source,
            f"{where}.{name}",
            -MAX_CURVATURE_PER_M,
            MAX_CURVATURE_PER_M,
            unit="1/m",
        )

    if kind == "line":
        check_fields(obj, source, required=("type", "length_m"), where=where)
        return line(length())
    if kind == "arc":
        check_fields(obj, source, required=("type", "radius_m", "angle_rad"), where=where)
        r = require_range(
            obj["radius_m"],
            source,
            f"{where}.radius_m",
            MIN_RADIUS_M,
            MAX_PATH_LENGTH_M,
            unit="m",
        )
        a = turn("angle_rad")
        if a == 0.0:
            raise input_error(source, f"{where}.angle_rad", a, "a non-zero turning angle")
        return arc(r, a)
    if kind == "clothoid":
        check_fields(
            obj, source, required=("type", "length_m", "k0_per_m", "k1_per_m"), where=where
        )
        ln, k0, k1 = length(), curvature("k0_per_m"), curvature("k1_per_m")
        total = (abs(k0) + 0.5 * abs(k1 - k0)) * ln
        if total > MAX_TURN_RAD:
            raise input_error(
                source,
                f"{where}.length_m",
                ln,
                f"a clothoid turning at most {MAX_TURN_RAD:.6g} rad (|k0| L + |k1 - k0| L / 2 "
                f"= {total:.4g} rad)",
            )
        return clothoid(ln, k0, k1)
    raise input_error(source, f"{where}.type", kind, "'line', 'arc' or 'clothoid'")


def path_from_file_dict(obj, source="path"):
    """Build a :class:`Path` from a ``tricycle-path/1`` object (already parsed JSON)."""
    check_fields(
        obj,
        source,
        required=("schema", "start", "segments"),
        optional=("reverse", "guide_point", "_comment"),
    )
    st = obj["start"]
    check_fields(st, source, required=("x_m", "y_m", "heading_rad"), where="start")
    segs = obj["segments"]
    if not isinstance(segs, list) or not segs:
        raise input_error(source, "segments", segs, "a non-empty list of segments")
    if len(segs) > MAX_PATH_SEGMENTS:
        raise input_error(
            source, "segments", f"<{len(segs)} segments>", f"at most {MAX_PATH_SEGMENTS}"
        )
    segments = [_segment_from(s, source, f"segments[{i}]") for i, s in enumerate(segs)]
    total = sum(seg.length for seg in segments)
    if total > MAX_PATH_LENGTH_M:
        raise input_error(
            source,
            "segments",
            f"<{total:.6g} m of path>",
            f"a path of at most {MAX_PATH_LENGTH_M:g} m",
        )
    reverse = obj.get("reverse", False)
    if not isinstance(reverse, bool):
        raise input_error(source, "reverse", reverse, "true or false")
    gp = obj.get("guide_point")
    if not (gp is None or isinstance(gp, str)) or gp not in (None, "C", "O"):
        raise input_error(source, "guide_point", gp, "'C' or 'O'")
    site = dict(lo=-MAX_PATH_LENGTH_M, hi=MAX_PATH_LENGTH_M, unit="m", why="a 10 km site")
    return Path(
        (
            require_range(st["x_m"], source, "start.x_m", **site),
            require_range(st["y_m"], source, "start.y_m", **site),
        ),
        require_range(
            st["heading_rad"],
            source,
            "start.heading_rad",
            -MAX_TURN_RAD,
            MAX_TURN_RAD,
            unit="rad",
        ),
        segments,
        reverse=reverse,
        guide_point=gp,
    )


def load_path(path):
    """Load a ``tricycle-path/1`` file.

    Raises
    ------
    TricycleInputError
        Unreadable file, bad JSON or schema, missing/unknown fields, bad values.
    """
    return path_from_file_dict(load_json(path, PATH_SCHEMA), str(path))


def path_to_file_dict(p):
    """A :class:`Path` as a ``tricycle-path/1`` JSON object."""
    segs = []
    for s in p.segments:
        if s.kind == "line":
            segs.append({"type": "line", "length_m": s.length})
        elif s.kind == "arc":
            segs.append({"type": "arc", "radius_m": 1.0 / abs(s.k0), "angle_rad": s.length * s.k0})
        else:
            segs.append(
                {"type": "clothoid", "length_m": s.length, "k0_per_m": s.k0, "k1_per_m": s.k1}
            )
    out = {
        "schema": PATH_SCHEMA,
        "start": {"x_m": p.start_xy[0], "y_m": p.start_xy[1], "heading_rad": p.start_heading},
        "reverse": p.reverse,
        "segments": segs,
    }
    if p.guide_point is not None:
        out["guide_point"] = p.guide_point
    return out
