"""Models and the Kalman comparison for the ``update=`` tests (tempered, partitioned, annealed).

``compare_update_to_kalman`` is :func:`tests.smc.models.compare_to_kalman` with an update:
the filter runs once per seed and its evidence ratio, mean errors and stage counts are
summarised against the exact Kalman answer.
"""

from __future__ import annotations

import numpy as np

import smc
from tests.smc.models import Comparison, Model, compare_to_kalman

# ---------------------------------------------------------------------------- models
GROUPS = [[0, 1], [2, 3]]


def sharp_1d(n_frames: int = 8) -> Model:
    """The 1-D model of ``model_1d`` with a sharp likelihood (R = 0.02): tempering needs
    several stages per frame."""
    init = smc.GaussianInitial([0.5], 1.0)
    prior = smc.LinearGaussianPrior([[0.95]], [[0.3]])
    lik = smc.LinearGaussianLikelihood([[1.0]], [[0.02]])
    _, z = smc.simulate(init, prior, lik, n_frames, np.random.default_rng(11))
    return Model("sharp1d", init, prior, lik, z, rw_cov=0.45)


class BlockLikelihood(smc.LinearGaussianLikelihood):
    """``z = x + N(0, diag(r))`` with parts = per-group Gaussian log densities times ``scale``.

    With ``scale = 1`` the parts are the exact factors (they sum to the log likelihood);
    otherwise they are only importance functions.
    """

    def __init__(self, groups: list[list[int]], r: list[float], scale: float = 1.0) -> None:
        super().__init__(np.eye(len(r)), np.diag(r))
        self.groups = [list(g) for g in groups]
        self.r = np.asarray(r, dtype=float)
        self.scale = float(scale)

    def log_likelihood_parts(self, states: np.ndarray, observation: np.ndarray) -> np.ndarray:
        per_dim = -0.5 * (states - observation) ** 2 / self.r - 0.5 * np.log(2 * np.pi * self.r)
        return self.scale * np.stack([per_dim[:, g].sum(axis=1) for g in self.groups], axis=1)


def block_model(scale: float = 1.0, coupled: bool = False, n_frames: int = 6) -> Model:
    """4-D state in two groups, block-diagonal Q (and A unless ``coupled``), H = I."""
    a = np.zeros((4, 4))
    a[:2, :2] = [[0.9, 0.1], [0.0, 0.9]]
    a[2:, 2:] = [[0.95, 0.0], [0.1, 0.9]]
    if coupled:  # the mean of each group depends on the other group's parent coordinates
        a[0, 3] = a[3, 0] = 0.2
    q = np.zeros((4, 4))
    q[:2, :2] = [[0.3, 0.1], [0.1, 0.3]]
    q[2:, 2:] = [[0.2, 0.05], [0.05, 0.2]]
    init = smc.GaussianInitial(np.zeros(4), np.eye(4))
    prior = smc.LinearGaussianPrior(a, q)
    lik = BlockLikelihood(GROUPS, [0.4, 0.5, 0.4, 0.6], scale)
    _, z = smc.simulate(init, prior, lik, n_frames, np.random.default_rng(5))
    return Model(f"blocks-{scale}-{coupled}", init, prior, lik, z, rw_cov=0.5)


# ---------------------------------------------------------------------------- oracle
def compare_update_to_kalman(
    model: Model,
    proposal: str,
    update: object,
    ess_threshold: float,
    n_particles: int,
    n_frames: int,
    seeds: range = range(50),
    resampler: str = "systematic",
    weighting: str = "standard",
) -> Comparison:
    """Run the filter with ``update`` once per seed and summarise it against Kalman."""
    return compare_to_kalman(
        model, proposal, weighting, resampler, ess_threshold, n_particles, n_frames, seeds,
        update=update,
    )
