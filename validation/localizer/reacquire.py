"""Re-acquisition of a lost pose from the map, without reflector ids (issue 11).

When the dynamic localizer has rejected every detection for a whole head revolution (its
dead-reckoned pose no longer predicts the bearings), the raw readings of the last revolution
are enough to find the pose again. Each reading i was taken at a dead-reckoned head pose
(x_i, y_i, ψ_i); over one revolution the *relative* dead reckoning is accurate even when the
absolute pose is off by a constant offset (the effect of one bad odometry sample or a gap), so
every reading is expressed in the current dead-reckoned chassis frame (centred at P) as a ray:
origin a_i (where P was, [m]) and direction φ_i [rad].

:func:`reacquire` then searches the reflector triples consistent with the bearings:

1. reading triples among the newest readings, with directions at least
   :data:`MIN_SEPARATION` apart;
2. for each reading, the plausible map reflectors: in laser range of the prior head position
   and seen from it within ``asin(radius/d) + heading_window`` of the reading's direction
   (the last good pose, dead-reckoned, is the prior);
3. each (reading triple, reflector triple) is solved by ToTal
   (:func:`~validation.localizer.total.total_core`) as if the three rays left P, then three times
   re-solved with the rays' origins a_i taken into account (the reflector's foot point on the
   ray, seen from P);
4. solutions farther than ``radius`` from the prior are dropped; the others are scored by the
   number of the window's readings whose ray passes within the association gate of some map
   reflector in range (inliers);
5. the best solution is returned when it has at least :data:`MIN_INLIERS` inliers, at least
   half of the readings, and no solution farther than :data:`AMBIGUITY_DISTANCE` from it has
   as many (otherwise the search reports no pose: an ambiguous map).

Everything is vectorised over the candidates (NumPy arrays (C, ...)); the caller loops over the
(rare) runs that need a search.
"""

from itertools import combinations

import numpy as np

from tricycle_workbench.core.angles import wrap_angle
from tricycle_workbench.validation.localizer.total import SINGULAR_TOL, total_core

__all__ = ["AMBIGUITY_DISTANCE", "MIN_INLIERS", "MIN_SEPARATION", "Reacquired", "reacquire"]

#: Smallest angle between two rays of a triple [rad] (10°).
MIN_SEPARATION = np.radians(10.0)
#: Fewest readings a re-acquired pose must explain (the triple and at least one more).
MIN_INLIERS = 4
#: A second solution this far [m] from the best one with as many inliers makes it ambiguous.
AMBIGUITY_DISTANCE = 0.05
#: Newest readings from which the triples are drawn.
MAX_TRIPLE_READINGS = 8


class Reacquired:
    """The result of :func:`reacquire` (plain attributes).

    Attributes
    ----------
    found : bool
        A pose was found.
    x, y, psi : float
        Head centre P and chassis heading in the world, at the current instant [m, m, rad].
    triple : ndarray of int, shape (3,)
        Map indices of the reflectors of the solving triple.
    reflector : ndarray of int, shape (F,)
        Map index each reading was matched to (−1: outlier).
    bearing, range : ndarray, shape (F,)
        Each matched reading's bearing and range seen from the current P [rad, m].
    inliers : int
        Readings explained.
    candidates : int
        Candidates solved.
    """

    def __init__(self, **kw):
        self.found = False
        self.x = self.y = self.psi = np.nan
        self.triple = np.full(3, -1)
        self.reflector = self.bearing = self.range = None
        self.inliers = 0
        self.candidates = 0
        self.__dict__.update(kw)


def _rays_to_bearings(ax, ay, phi, rx, ry, px, py, psi):
    """Bearing and range from the current P of each reflector's foot point on its ray.

    All arrays broadcast: ray origin (ax, ay) and direction φ in the current chassis frame,
    reflector (rx, ry) and candidate pose (px, py, ψ) in the world [m, rad].
    """
    c, s = np.cos(psi), np.sin(psi)
    qx = c * (rx - px) + s * (ry - py)  # the reflector in the current chassis frame
    qy = -s * (rx - px) + c * (ry - py)
    ex, ey = np.cos(phi), np.sin(phi)
    t = (qx - ax) * ex + (qy - ay) * ey
    fx, fy = ax + t * ex, ay + t * ey
    return np.arctan2(fy, fx), np.hypot(fx, fy), t


@np.errstate(all="ignore")
def reacquire(
    xy,
    ax,
    ay,
    phi,
    prior,
    *,
    radius,
    heading_window,
    range_limits,
    gate,
):
    """Search the pose from rays of one revolution and the map (module docstring).

    Parameters
    ----------
    xy : ndarray, shape (M, 2)
        Map reflector positions [m].
    ax, ay, phi : ndarray, shape (F,)
        Each reading's ray in the current dead-reckoned chassis frame: origin [m] and
        direction [rad]; newest first.
    prior : tuple of float
        Dead-reckoned head centre and heading ``(x, y, psi)`` [m, m, rad].
    radius : float
        Largest distance of the solution from the prior position [m].
    heading_window : float
        Largest heading error of the prior [rad].
    range_limits : tuple of float
        Laser range limits (min, max) [m].
    gate : float
        Angular gate of an inlier [rad].

    Returns
    -------
    Reacquired
    """
    xy = np.asarray(xy, dtype=float)
    ax, ay, phi = (np.asarray(a, dtype=float) for a in (ax, ay, phi))
    f = phi.size
    px0, py0, psi0 = (float(v) for v in prior)
    lo, hi = range_limits
    out = Reacquired(reflector=np.full(f, -1), bearing=np.full(f, np.nan), range=np.full(f, np.nan))
    if f < 3 or xy.shape[0] < 3:
        return out
    # plausible reflectors per reading, from the prior
    dx, dy = xy[:, 0] - px0, xy[:, 1] - py0
    d = np.hypot(dx, dy)
    reach = (d >= lo - radius) & (d <= hi + radius)
    seen = np.arctan2(dy, dx) - psi0  # (M,)
    win = np.arcsin(np.minimum(1.0, radius / np.maximum(d, 1e-9))) + heading_window
    plaus = reach[None, :] & (np.abs(wrap_angle(phi[:, None] - seen[None, :])) <= win[None, :])
    # reading triples among the newest, well separated
    k = min(f, MAX_TRIPLE_READINGS)
    rt = np.array(list(combinations(range(k), 3)), dtype=np.intp)
    sep = np.minimum.reduce(
        [np.abs(np.sin(phi[rt[:, i]] - phi[rt[:, j]])) for i, j in ((0, 1), (0, 2), (1, 2))]
    )
    rt = rt[sep >= np.sin(MIN_SEPARATION)]
    if rt.size == 0:
        return out
    # candidates: (reading triple, distinct plausible reflectors for each of its readings),
    # over the reflectors plausible for some reading only (a large map stays small here)
    cols = np.flatnonzero(plaus.any(axis=0))
    sub = plaus[:, cols]
    pa, pb, pc = sub[rt[:, 0]], sub[rt[:, 1]], sub[rt[:, 2]]
    mask = pa[:, :, None, None] & pb[:, None, :, None] & pc[:, None, None, :]
    ii = np.arange(cols.size)
    mask &= (ii[:, None, None] != ii[None, :, None]) & (ii[:, None, None] != ii[None, None, :])
    mask &= ii[None, :, None] != ii[None, None, :]
    ti, ra, rb, rc = np.nonzero(mask)
    ra, rb, rc = cols[ra], cols[rb], cols[rc]
    n_c = ti.size
    out.candidates = int(n_c)
    if n_c == 0:
        return out
    reads = rt[ti]  # (C, 3) reading indices
    refl = np.stack([ra, rb, rc], -1)  # (C, 3) map indices
    rxy = xy[refl]  # (C, 3, 2)
    bear = phi[reads]  # first pass: rays from P
    for _ in range(3):
        x, y, psi, den, scale2 = total_core(rxy, bear)
        okc = np.isfinite(x) & np.isfinite(y) & (np.abs(den) > SINGULAR_TOL * scale2)
        b2, _, t = _rays_to_bearings(
            ax[reads], ay[reads], phi[reads], rxy[..., 0], rxy[..., 1],
            x[:, None], y[:, None], psi[:, None],
        )  # fmt: skip
        okc &= (t > 0).all(axis=1)
        bear = np.where(np.isfinite(b2), b2, bear)
    x, y, psi, den, scale2 = total_core(rxy, bear)
    okc &= np.isfinite(x) & np.isfinite(y) & (np.abs(den) > SINGULAR_TOL * scale2)
    okc &= np.hypot(x - px0, y - py0) <= radius
    okc &= np.abs(wrap_angle(psi - psi0)) <= heading_window
    if not okc.any():
        return out
    sel = np.flatnonzero(okc)
    x, y, psi = x[sel], y[sel], wrap_angle(psi[sel])
    triples = refl[sel]
    # score: every reading's ray against every reflector in range, at each candidate
    c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
    ox = x[:, None] + c * ax[None, :] - s * ay[None, :]  # (C, F) world ray origins
    oy = y[:, None] + s * ax[None, :] + c * ay[None, :]
    ex = xy[None, None, :, 0] - ox[..., None]  # (C, F, M)
    ey = xy[None, None, :, 1] - oy[..., None]
    dist = np.hypot(ex, ey)
    res = np.abs(wrap_angle(np.arctan2(ey, ex) - (psi[:, None, None] + phi[None, :, None])))
    res = np.where((dist >= lo) & (dist <= hi), res, np.inf)
    best_m = np.argmin(res, axis=2)  # (C, F)
    best_r = np.take_along_axis(res, best_m[..., None], 2)[..., 0]
    inl = best_r <= gate
    n_in = inl.sum(axis=1)
    sse = np.where(inl, best_r**2, 0.0).sum(axis=1)
    order = np.lexsort((sse, -n_in))
    b = order[0]
    nb = int(n_in[b])
    out.inliers = nb
    if nb < max(MIN_INLIERS, (f + 1) // 2):
        return out
    rival = (n_in >= nb) & (np.hypot(x - x[b], y - y[b]) > AMBIGUITY_DISTANCE)
    if rival.any():
        return out
    matched = np.where(inl[b], best_m[b], -1)
    # a reflector matched twice keeps its newest reading (readings are newest first)
    first = np.full(xy.shape[0], -1)
    for_idx = np.flatnonzero(matched >= 0)[::-1]
    first[matched[for_idx]] = for_idx
    keep = np.zeros(f, dtype=bool)
    keep[first[first >= 0]] = True
    matched = np.where(keep, matched, -1)
    mi = np.flatnonzero(matched >= 0)
    bb, rr, _ = _rays_to_bearings(
        ax[mi], ay[mi], phi[mi], xy[matched[mi], 0], xy[matched[mi], 1], x[b], y[b], psi[b]
    )
    out.bearing[mi] = bb
    out.range[mi] = rr
    out.found = True
    out.x, out.y, out.psi = float(x[b]), float(y[b]), float(psi[b])
    out.triple = triples[b]
    out.reflector = matched
    return out
