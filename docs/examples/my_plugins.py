"""A user's plug-in module for tutorial 4: a heavy-tailed random-walk proposal.

Nothing here imports the project's internals: a proposal is any class with ``propose``,
``log_density`` and ``log_density_paired`` (the :class:`smc.Proposal` protocol). The
``register_plugin`` decorator also makes it available to experiment files as ``student_t``
once this module is imported; an experiment file can always name it by import path,
``my_plugins:StudentTProposal``.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.special import gammaln

from experiments.registry import register_plugin


@register_plugin("proposal", "student_t")
class StudentTProposal:
    """``x' = x + scale * t_df``: a multivariate Student t step around each parent.

    Heavier tails than a Gaussian random walk, so a few hypotheses land far from their
    parents (recovering from a fast motion) while most stay close.

    Parameters
    ----------
    state_space
        Injected by the runner (a :class:`hand.tracking.state_space.StateSpace`): the first
        ``state_space.pose_dim`` columns are the global pose (pixels), the rest the
        articulation (degrees, or configuration units).
    df
        Degrees of freedom (> 0; large values approach a Gaussian).
    scale_px, scale_deg
        Scale of the step for the pose and the articulation columns.
    """

    class Params(BaseModel):
        """The parameters an experiment file may set (validated, with defaults)."""

        model_config = ConfigDict(extra="forbid")
        df: float = Field(3.0, gt=0, description="degrees of freedom")
        scale_px: float = Field(2.0, gt=0, description="pose step scale, pixels")
        scale_deg: float = Field(3.0, gt=0, description="articulation step scale")

    def __init__(self, state_space, df: float = 3.0, scale_px: float = 2.0,
                 scale_deg: float = 3.0) -> None:  # fmt: skip
        p = state_space.pose_dim
        self.scale = np.r_[np.full(p, scale_px), np.full(state_space.dim - p, scale_deg)]
        self.df = float(df)
        d = self.scale.size
        self._log_norm = (gammaln((self.df + d) / 2) - gammaln(self.df / 2)
                          - d / 2 * np.log(self.df * np.pi) - np.log(self.scale).sum())  # fmt: skip

    def propose(self, parents, observation, rng, prior):
        """One child per parent: ``(N, D) -> (N, D)``."""
        n, d = parents.shape
        g = rng.standard_normal((n, d))
        w = rng.chisquare(self.df, size=(n, 1)) / self.df
        return parents + self.scale * g / np.sqrt(w)

    def _log_t(self, sq):
        return self._log_norm - (self.df + self.scale.size) / 2 * np.log1p(sq / self.df)

    def log_density(self, new, parents, observation, prior):
        """Pairwise ``log q(new[m] | parents[n])``: ``(M, N)``."""
        a, b = new / self.scale, parents / self.scale
        sq = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
        return self._log_t(np.maximum(sq, 0.0))

    def log_density_paired(self, new, parents, observation, prior):
        """Paired ``log q(new[i] | parents[i])``: ``(N,)``."""
        return self._log_t((((new - parents) / self.scale) ** 2).sum(1))

    def __repr__(self) -> str:
        return f"StudentTProposal(df={self.df}, scale={self.scale.tolist()})"
