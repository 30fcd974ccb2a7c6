"""The exact Kalman filter (via :mod:`filterpy`) for linear-Gaussian models: the oracle.

On a model built from :class:`GaussianInitial`, :class:`LinearGaussianPrior` and
:class:`LinearGaussianLikelihood` the Kalman filter gives the exact filtering posterior and
the exact log evidence, with the same frame convention as :class:`ParticleFilter` (frame 0
is an update of the initial distribution, later frames predict then update).
:func:`rts_smoother` gives the exact smoothing posterior (the oracle of :mod:`smc.smoothing`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from smc.dynamics import LinearGaussianPrior
from smc.initial import GaussianInitial
from smc.likelihoods import LinearGaussianLikelihood

__all__ = ["KalmanResult", "kalman_filter", "rts_smoother"]


@dataclass(frozen=True, eq=False)
class KalmanResult:
    """Exact filtering output.

    Parameters
    ----------
    means : numpy.ndarray
        ``(T, D)`` posterior means.
    covs : numpy.ndarray
        ``(T, D, D)`` posterior covariances.
    log_evidence_increments : numpy.ndarray
        ``(T,)`` exact ``log p(z_t | z_{0:t-1})``.
    """

    means: np.ndarray
    covs: np.ndarray
    log_evidence_increments: np.ndarray

    @property
    def log_evidence(self) -> float:
        """Exact ``log p(z_{0:T-1})``."""
        return float(np.sum(self.log_evidence_increments))


def kalman_filter(
    initial: GaussianInitial,
    prior: LinearGaussianPrior,
    likelihood: LinearGaussianLikelihood,
    observations: np.ndarray,
) -> KalmanResult:
    """Run filterpy's Kalman filter on a linear-Gaussian model.

    Parameters
    ----------
    initial : GaussianInitial
        Distribution of the frame-0 state.
    prior : LinearGaussianPrior
        Dynamics.
    likelihood : LinearGaussianLikelihood
        Observation model.
    observations : numpy.ndarray
        ``(T, dz)`` observations.

    Returns
    -------
    KalmanResult
        Means, covariances and exact log-evidence increments.

    Examples
    --------
    >>> import numpy as np, smc
    >>> kf = smc.kalman_filter(smc.GaussianInitial([0.0], 1.0), smc.LinearGaussianPrior(1.0, 1.0),
    ...                        smc.LinearGaussianLikelihood(1.0, 1.0), np.zeros((3, 1)))
    >>> kf.means.shape
    (3, 1)
    """
    z = np.asarray(observations, dtype=np.float64)
    if z.ndim == 1 and likelihood.obs_dim == 1:
        z = z[:, None]
    if z.ndim != 2 or z.shape[1] != likelihood.obs_dim:
        raise ValueError(f"observations must have shape (T, {likelihood.obs_dim}), got {z.shape}")
    d = initial.dim
    if prior.dim != d or likelihood.dim != d:
        raise ValueError(
            f"state dimensions differ: initial {d}, prior {prior.dim}, likelihood {likelihood.dim}"
        )
    kf = KalmanFilter(dim_x=d, dim_z=likelihood.obs_dim)
    kf.x = initial.mean.reshape(d, 1).copy()
    kf.P = initial.cov.copy()
    kf.F = prior.A.copy()
    kf.Q = prior.Q.copy()
    kf.H = likelihood.H.copy()
    kf.R = likelihood.R.copy()
    means = np.empty((z.shape[0], d))
    covs = np.empty((z.shape[0], d, d))
    incs = np.empty(z.shape[0])
    for t in range(z.shape[0]):
        if t > 0:
            kf.predict()
        kf.update(z[t].reshape(-1, 1))
        means[t] = kf.x.ravel()
        covs[t] = kf.P
        incs[t] = kf.log_likelihood
    return KalmanResult(means=means, covs=covs, log_evidence_increments=incs)


def rts_smoother(
    initial: GaussianInitial,
    prior: LinearGaussianPrior,
    likelihood: LinearGaussianLikelihood,
    observations: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The exact smoothing posterior ``p(x_t | z_{0:T-1})``: Rauch-Tung-Striebel (filterpy).

    Parameters
    ----------
    initial, prior, likelihood : GaussianInitial, LinearGaussianPrior, LinearGaussianLikelihood
        The linear-Gaussian model (as in :func:`kalman_filter`).
    observations : numpy.ndarray
        ``(T, dz)`` observations.

    Returns
    -------
    means : numpy.ndarray
        ``(T, D)`` smoothed means.
    covs : numpy.ndarray
        ``(T, D, D)`` smoothed covariances.

    Examples
    --------
    >>> import numpy as np, smc
    >>> m, P = smc.rts_smoother(smc.GaussianInitial([0.0], 1.0), smc.LinearGaussianPrior(1.0, 1.0),
    ...                         smc.LinearGaussianLikelihood(1.0, 1.0), np.zeros((3, 1)))
    >>> m.shape, P.shape
    ((3, 1), (3, 1, 1))
    """
    kf = kalman_filter(initial, prior, likelihood, observations)
    d = initial.dim
    smoother = KalmanFilter(dim_x=d, dim_z=likelihood.obs_dim)
    smoother.F = prior.A.copy()
    smoother.Q = prior.Q.copy()
    xs, ps, _, _ = smoother.rts_smoother(kf.means[:, :, None], kf.covs)
    return xs[:, :, 0], ps
