"""Linear-Gaussian test models and the statistics that compare a particle filter to Kalman."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import smc


@dataclass(frozen=True)
class Model:
    """A linear-Gaussian state-space model with a simulated observation sequence."""

    name: str
    initial: smc.GaussianInitial
    prior: smc.LinearGaussianPrior
    likelihood: smc.LinearGaussianLikelihood
    observations: np.ndarray
    rw_cov: float  # random-walk proposal variance (wider than the prior's)


def model_1d(n_frames: int = 10) -> Model:
    """x_t = 0.95 x_{t-1} + N(0, 0.3), z_t = x_t + N(0, 0.5)."""
    init = smc.GaussianInitial([0.5], 1.0)
    prior = smc.LinearGaussianPrior([[0.95]], [[0.3]])
    lik = smc.LinearGaussianLikelihood([[1.0]], [[0.5]])
    _, z = smc.simulate(init, prior, lik, n_frames, np.random.default_rng(11))
    return Model("1d", init, prior, lik, z, rw_cov=0.45)


def model_4d(n_frames: int = 10) -> Model:
    """Coupled 4-D dynamics, 2-D partial observation of a rotated state."""
    a = 0.95 * np.eye(4) + 0.04 * np.eye(4, k=1)
    q = 0.2 * np.eye(4) + 0.05 * (np.eye(4, k=1) + np.eye(4, k=-1))
    h = np.array([[1.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, -0.5]])
    init = smc.GaussianInitial([0.2, -0.1, 0.0, 0.3], 0.5 * np.eye(4))
    prior = smc.LinearGaussianPrior(a, q)
    lik = smc.LinearGaussianLikelihood(h, np.diag([0.4, 0.6]))
    _, z = smc.simulate(init, prior, lik, n_frames, np.random.default_rng(12))
    return Model("4d", init, prior, lik, z, rw_cov=0.3)


def make_proposal(model: Model, name: str) -> object:
    """The bootstrap or the random-walk proposal for ``model``."""
    if name == "bootstrap":
        return smc.BootstrapProposal()
    return smc.GaussianRandomWalkProposal(model.rw_cov)


@dataclass(frozen=True)
class Comparison:
    """Repeated-seed statistics of a particle filter against the Kalman filter."""

    evidence_ratio_mean: float  # mean of exp(logZhat - logZ)
    evidence_ratio_se: float  # its standard error over seeds
    bias_z_max: float  # max over (t, d) of |mean error| / (its standard error)
    scaled_mse: float  # mean over seeds, t, d of error^2 / (P_kf / ESS)
    resample_fraction: float  # fraction of frames t >= 1 that resampled
    mean_stages: float = 1.0  # the update's stages per frame (frames >= 1)

    @property
    def evidence_ok(self) -> bool:
        """Mean of Zhat / Z within 3 standard errors of 1."""
        return abs(self.evidence_ratio_mean - 1.0) < 3.0 * self.evidence_ratio_se

    @property
    def means_ok(self) -> bool:
        """Every (frame, dim) mean error within 5 standard errors of 0."""
        return self.bias_z_max < 5.0


def compare_to_kalman(
    model: Model,
    proposal: str,
    weighting: str,
    resampler: str,
    ess_threshold: float,
    n_particles: int,
    n_frames: int,
    seeds: range,
    update: object = None,
) -> Comparison:
    """Run the filter (with ``update``, default the importance update) once per seed and
    summarise its errors against the exact answer."""
    z = model.observations[:n_frames]
    kf = smc.kalman_filter(model.initial, model.prior, model.likelihood, z)
    var = np.diagonal(kf.covs, axis1=1, axis2=2)
    pf = smc.ParticleFilter(
        initial=model.initial,
        prior=model.prior,
        likelihood=model.likelihood,
        proposal=make_proposal(model, proposal),
        resampler=smc.make_resampler(resampler),
        n_particles=n_particles,
        weighting=weighting,
        ess_threshold=ess_threshold,
        update=update,
        seed=0,
    )
    ratios, errors, scaled, flags, stages = [], [], [], [], []
    for seed in seeds:
        pf.reset(seed)
        res = pf.run(z, reset=False)
        ratios.append(np.exp(res.log_evidence - kf.log_evidence))
        err = res.means - kf.means
        errors.append(err)
        scaled.append(err**2 * res.ess[:, None] / var)
        flags.append(res.resampled[1:])
        stages.append(res.stages[1:])
    r = np.asarray(ratios)
    e = np.asarray(errors)
    bias_z = np.abs(e.mean(axis=0)) / (e.std(axis=0, ddof=1) / np.sqrt(len(r)))
    return Comparison(
        evidence_ratio_mean=float(r.mean()),
        evidence_ratio_se=float(r.std(ddof=1) / np.sqrt(len(r))),
        bias_z_max=float(bias_z.max()),
        scaled_mse=float(np.mean(scaled)),
        resample_fraction=float(np.mean(flags)) if n_frames > 1 else 0.0,
        mean_stages=float(np.mean(stages)) if n_frames > 1 else 1.0,
    )
