"""Relative-angle triangulation by intersection of arcs (the paper's Fig. 1b), vectorised.

P sees the chord R_iR_j under α_ij = θ_j − θ_i, so it lies on the circle through R_i, R_j
with centre C_ij = M_ij + ½ cot(α_ij)·J(R_j − R_i) (J = rotation by +90°). Two such circles
sharing a reflector R_k meet at R_k and at P, the mirror image of R_k in their line of centres.
The shared ("pivot") reflector is the one *not* in the pair with the smallest |sin α|, so a
pose with P aligned with two reflectors uses the two finite circles and stays exact. On the
critical circle the centres coincide and the method is indeterminate (``STATUS_SINGULAR``).
"""

import numpy as np

from tricycle_workbench.validation.localizer.geometry import (
    check_inputs,
    clipped_cot,
    status_and_finish,
)

__all__ = ["circle_centres", "relative"]

# pair order used throughout the localizer: (0, 1), (0, 2), (1, 2)
_I = np.array([0, 0, 1])
_J = np.array([1, 2, 2])


def circle_centres(reflectors, bearings):
    """Centres C_ij of the circles through R_i, R_j and P, for the pairs (01, 02, 12).

    Parameters
    ----------
    reflectors : ndarray, shape (N, 3, 2)
        Reflector positions [m].
    bearings : ndarray, shape (N, 3)
        Bearings [rad].

    Returns
    -------
    ndarray, complex, shape (N, 3)
        C_01, C_02, C_12 as complex numbers x + iy [m] (cotangents clipped to ±1e8).
    """
    z = reflectors[..., 0] + 1j * reflectors[..., 1]
    zi, zj = z[:, _I], z[:, _J]
    cot = clipped_cot(bearings[:, _J] - bearings[:, _I])
    return 0.5 * (zi + zj) + 0.5j * cot * (zj - zi)


@np.errstate(all="ignore")
def relative(reflectors, bearings, heading=None):
    """Intersection-of-arcs resection for N configurations.

    Parameters
    ----------
    reflectors : array_like, shape (N, 3, 2)
        Reflector positions [m].
    bearings : array_like, shape (N, 3)
        Bearings relative to the chassis axis, at P [rad].
    heading : array_like, optional
        Ignored (relative-angle method).

    Returns
    -------
    x, y, psi : ndarray, shape (N,)
        Pose of P [m, m, rad].
    status : ndarray of int8, shape (N,)
        As :func:`tricycle_workbench.validation.localizer.total.total`.
    """
    r, b, _, bad = check_inputs(reflectors, bearings)
    n = r.shape[0]
    z = r[..., 0] + 1j * r[..., 1]
    c = circle_centres(r, b)
    s = np.abs(np.sin(b[:, _J] - b[:, _I]))
    worst = np.argmin(np.where(np.isfinite(s), s, 0.0), axis=1)  # pair index 0:01, 1:02, 2:12
    # pivot = reflector not in the worst pair; the two circles through it
    pivot = np.array([2, 1, 0])[worst]
    ca_idx = np.array([1, 0, 0])[worst]  # pairs containing the pivot
    cb_idx = np.array([2, 2, 1])[worst]
    rows = np.arange(n)
    zk = z[rows, pivot]
    ca = c[rows, ca_idx]
    cb = c[rows, cb_idx]
    u = cb - ca
    uu = (u * u.conjugate()).real
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((zk - ca) * u.conjugate()).real / uu
        p = 2.0 * (ca + t * u) - zk
        w = (z - p[:, None]) * np.exp(-1j * b)  # each = d_i e^{iψ}
        psi = np.angle(w.sum(axis=1))
    scale2 = np.abs(ca - zk) ** 2 + np.abs(cb - zk) ** 2
    singular = ~(uu > 1e-14 * scale2)
    return status_and_finish(r, b, bad, p.real, p.imag, psi, singular)
