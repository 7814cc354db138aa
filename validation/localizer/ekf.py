"""Extended Kalman filter localizer (the paper's future work (b), SPEC §7.4), vectorised.

State (x_O, y_O, ψ) of N runs with covariance Σ. Prediction: the exact odometric arc of the
held sample (v, γ) and Σ' = FΣFᵀ + GQGᵀ — the same dead reckoning as
:class:`~validation.localizer.dynamic.DynamicLocalizer`, whose interface, association and
health bookkeeping this class inherits. Update: one bearing per detection,
h(x) = atan2(R_i − P) − ψ with P = O + p·e(ψ), Jacobian
H = [∂θ/∂x_P, ∂θ/∂y_P, −1 + p(−sin ψ ∂θ/∂x_P + cos ψ ∂θ/∂y_P)], innovation wrapped to
[−π, π), Joseph-form covariance update. The paper doubts an EKF because the bearing errors
(quantisation, odometric systematics) are not Gaussian; the tests measure it against the
consistent triangulation.

Statuses: every associated detection that updates the filter is reported as ``EST_FIX``
(``n_reflectors`` = 1); a detection outside the gate is ``EST_REJECTED``. The odometry check
and the re-acquisition from the map (``EST_REACQUIRED``) are the base class's.
"""

import numpy as np

from tricycle_workbench.core.angles import wrap_angle
from tricycle_workbench.validation.localizer.dynamic import EST_FIX, DynamicLocalizer

__all__ = ["EKFLocalizer"]


class EKFLocalizer(DynamicLocalizer):
    """EKF over (x_O, y_O, ψ) with one bearing update per detection (module docstring).

    Parameters
    ----------
    robot, reflector_map, n, config
        As :class:`~validation.localizer.dynamic.DynamicLocalizer` (``method``, ``solver``
        and ``compensate`` are not used).
    """

    _uses_gradient = True

    def _accept(self, ia, ka, t, z, d_pred, h_row, theta_pred):
        self.theta[ia, ka] = z
        self.range[ia, ka] = d_pred
        self.t_det[ia, ka] = t
        cov = self.cov[ia]
        innov = wrap_angle(z - theta_pred)
        ph = np.einsum("nij,nj->ni", cov, h_row)  # Σ Hᵀ
        r = self.sigma_bearing**2
        s = np.einsum("ni,ni->n", h_row, ph) + r
        k = ph / s[:, None]
        self.x[ia] += k[:, 0] * innov
        self.y[ia] += k[:, 1] * innov
        self.psi[ia] = wrap_angle(self.psi[ia] + k[:, 2] * innov)
        a = np.eye(3)[None] - k[:, :, None] * h_row[:, None, :]
        self.cov[ia] = a @ cov @ a.transpose(0, 2, 1) + r * k[:, :, None] * k[:, None, :]
        self.status[ia] = EST_FIX
        self.n_used[ia] = 1
        self.t_fix[ia] = t
        self.dist[ia] = 0.0
        self.t_good[ia] = t
        self.n_rej[ia] = 0
