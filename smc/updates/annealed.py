"""The annealed particle filter (Deutscher, Blake & Reid, CVPR 2000): a layered search."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from smc._checks import positive_int
from smc.errors import DegenerateWeightsError
from smc.updates._tempering import incremental_ess, next_delta
from smc.updates.base import (
    FrameContext,
    UpdateResult,
    check_partitions_in_range,
    require_standard,
    validate_partitions,
    weighted_covariance,
)
from smc.updates.moves import safe_cholesky

__all__ = ["AnnealedUpdate"]


def _fraction(value: Any, name: str, *, closed_right: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {value!r}")
    v = float(value)
    ok = 0.0 < v <= 1.0 if closed_right else 0.0 < v < 1.0
    if not ok:
        interval = "(0, 1]" if closed_right else "(0, 1)"
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return v


class AnnealedUpdate:
    """Annealed particle filtering: layers of soft reweighting, resampling and diffusion.

    From the predicted particles (``initial`` at frame 0) run ``layers`` layers
    ``m = 0..M-1``: evaluate the likelihood ``L`` at every particle; choose ``beta_m`` in
    ``(0, 1]`` by a bracketing search so that the survival rate of the weighting function
    ``L^beta_m`` (its ESS over ``N``) equals ``survival`` (``beta_m = 1`` if even ``L`` itself keeps
    more); weight by ``L^beta_m`` (times the carried weights in layer 0); unless it is the
    last layer, resample and diffuse every particle with Gaussian noise of covariance
    ``diffusion * shrink**m * C_m``, ``C_m`` the weighted covariance of layer ``m``'s cloud.
    With ``partitions`` the diffusion after layer ``m`` moves only group ``m mod K``
    (hierarchical / partitioned annealing, Deutscher & Reid, IJCV 2005). The output is the
    last layer's cloud weighted by ``L^beta_{M-1}`` as the schedule gives it (not forced to
    ``beta = 1``).

    This is a **search, not a consistent Bayesian update**: the diffusion has no
    corresponding weight and the exponents stop where the survival rate says, so the
    weighted set does not target the filtering posterior and there is no evidence estimate.
    Every frame reports ``nan`` as its log-evidence increment, so ``FilterResult.log_evidence``
    is NaN. Use it to locate the likelihood's mode with few particles; use
    :class:`TemperedUpdate` for posterior inference. Frame 0 is annealed too (no density of
    ``initial`` is needed).

    Parameters
    ----------
    layers : int, optional
        Number of layers ``M >= 1`` (``M`` likelihood evaluations per particle per frame).
    survival : float, optional
        Target survival rate ``alpha`` in ``(0, 1)``.
    diffusion : float, optional
        Scale ``>= 0`` of the diffusion covariance relative to the cloud's covariance.
    shrink : float or None, optional
        Per-layer factor in ``(0, 1]`` of the diffusion; ``None`` uses ``survival`` (the
        paper's choice: the diffusion shrinks with the survival rate).
    partitions : list of list of int or None, optional
        Groups of state dimensions diffused in turn; dimensions in no group are diffused
        with the first group. ``None``: every layer diffuses every dimension.

    Notes
    -----
    Requires ``weighting="standard"`` (layer 0 starts from the standard weights without the
    likelihood). ``FrameDiagnostics.stages`` is ``M`` and ``n_likelihood_evals`` is ``M N``.

    Examples
    --------
    >>> import numpy as np, smc
    >>> pf = smc.ParticleFilter(
    ...     initial=smc.GaussianInitial(np.zeros(1), np.eye(1)),
    ...     prior=smc.LinearGaussianPrior(np.eye(1), 0.1 * np.eye(1)),
    ...     likelihood=smc.LinearGaussianLikelihood(np.eye(1), np.eye(1)),
    ...     update=smc.AnnealedUpdate(layers=5), n_particles=100, seed=0)
    >>> diag = pf.step(np.zeros(1))
    >>> diag.stages, diag.n_likelihood_evals, bool(np.isnan(diag.log_evidence_increment))
    (5, 500, True)
    """

    def __init__(
        self,
        layers: int = 10,
        survival: float = 0.5,
        diffusion: float = 1.0,
        shrink: float | None = None,
        partitions: list[list[int]] | None = None,
    ) -> None:
        self.layers = positive_int(layers, "layers")
        self.survival = _fraction(survival, "survival", closed_right=False)
        if isinstance(diffusion, bool) or not isinstance(diffusion, numbers.Real):
            raise TypeError(f"diffusion must be a number >= 0, got {diffusion!r}")
        if not (math.isfinite(float(diffusion)) and float(diffusion) >= 0.0):
            raise ValueError(f"diffusion must be a finite number >= 0, got {diffusion!r}")
        self.diffusion = float(diffusion)
        self.shrink = None if shrink is None else _fraction(shrink, "shrink", closed_right=True)
        self.partitions = (
            None if partitions is None else validate_partitions(partitions, "partitions")
        )

    def check(
        self, *, initial: Any, prior: Any, likelihood: Any, proposal: Any, weighting: str
    ) -> None:
        """Require the standard weighting and partition indices in range.

        The arguments are those of :meth:`smc.updates.Update.check`.

        Raises
        ------
        ValueError
            If ``weighting != "standard"`` or a partition index is out of range.
        """
        require_standard("AnnealedUpdate", weighting)
        if self.partitions is not None:
            for p in (prior, likelihood, initial, proposal):
                d = getattr(p, "dim", None)
                if isinstance(d, int | np.integer) and not isinstance(d, bool):
                    check_partitions_in_range(self.partitions, int(d), "partitions")
                    break

    def _groups(self, dim: int) -> list[np.ndarray]:
        if self.partitions is None:
            return [np.arange(dim)]
        check_partitions_in_range(self.partitions, dim, "partitions")
        groups = [np.asarray(g, dtype=np.int64) for g in self.partitions]
        covered = np.zeros(dim, dtype=bool)
        for g in groups:
            covered[g] = True
        groups[0] = np.concatenate([groups[0], np.flatnonzero(~covered)])
        return groups

    def update(self, ctx: FrameContext) -> UpdateResult:
        """Run the annealing layers of one frame.

        Parameters
        ----------
        ctx : FrameContext
            The frame's context.

        Returns
        -------
        UpdateResult
            The last layer's weighted cloud, ``nan`` as the evidence increment, ``M``
            stages and the exponents ``beta_m``.
        """
        if ctx.is_first:
            x = ctx.sample_initial()
            log_w = ctx.log_carried.copy()
        else:
            assert ctx.parents is not None
            x = ctx.propose(ctx.parents)
            log_w = ctx.base_log_weights(x, ctx.parents)
        n, dim = x.shape
        groups = self._groups(dim)
        shrink = self.survival if self.shrink is None else self.shrink
        ancestors = ctx.ancestors
        betas: list[float] = []
        for m in range(self.layers):
            log_lik = ctx.log_likelihood(x)

            beta = next_delta(
                lambda betas, log_lik=log_lik: incremental_ess(betas, log_lik), 1.0, self.survival
            )
            layer_w = log_w + beta * log_lik
            betas.append(beta)
            if m == self.layers - 1:
                return UpdateResult(
                    x,
                    layer_w,
                    math.nan,
                    ancestors=ancestors,
                    stages=self.layers,
                    betas=tuple(betas),
                )
            if not np.isfinite(np.max(layer_w)):
                raise DegenerateWeightsError(ctx.frame, f"in annealing layer {m}")
            dims = groups[m % len(groups)]
            cov = weighted_covariance(x[:, dims], layer_w)
            idx = ctx.resample(layer_w)
            x = x[idx]
            if ancestors is not None:
                ancestors = ancestors[idx]
            log_w = np.full(n, -math.log(n))
            if self.diffusion > 0.0:
                chol = safe_cholesky(self.diffusion * shrink**m * cov)
                x = x.copy()
                x[:, dims] += ctx.rng.standard_normal((n, dims.shape[0])) @ chol.T
        raise AssertionError("unreachable")  # pragma: no cover

    def __repr__(self) -> str:
        parts = None if self.partitions is None else [list(g) for g in self.partitions]
        return (
            f"AnnealedUpdate(layers={self.layers}, survival={self.survival}, "
            f"diffusion={self.diffusion}, shrink={self.shrink}, partitions={parts})"
        )
