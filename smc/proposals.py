"""Proposals ``q(x_t | x_{t-1}, z_t)``."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from smc._checks import check_states
from smc.gaussian import GaussianKernel, as_covariance
from smc.interfaces import TransitionPrior

__all__ = ["BootstrapProposal", "GaussianRandomWalkProposal", "proposes_from_prior"]


def proposes_from_prior(proposal: Any) -> bool:
    """Whether ``proposal`` declares that it proposes from the transition prior.

    The declaration is the class attribute ``proposes_from_prior = True``, and it counts only
    when it is made by the class that defines the ``propose`` method in use: a subclass of
    :class:`BootstrapProposal` that overrides ``propose`` does not inherit the ``p / q = 1``
    shortcut (its weights would silently be wrong), unless it sets the attribute again in
    its own body. Instance attributes are ignored.

    Parameters
    ----------
    proposal : object
        A :class:`smc.Proposal`.

    Returns
    -------
    bool

    Examples
    --------
    >>> class Shifted(BootstrapProposal):
    ...     def propose(self, parents, observation, rng, prior):
    ...         return prior.sample(parents, rng) + 1.0
    >>> proposes_from_prior(BootstrapProposal()), proposes_from_prior(Shifted())
    (True, False)
    """
    for klass in type(proposal).__mro__:
        if "propose" in vars(klass):
            return vars(klass).get("proposes_from_prior", False) is True
    return False


class BootstrapProposal:
    """Propose from the transition prior itself (CONDENSATION): a :class:`smc.Proposal`.

    With this proposal the prior and proposal terms of the standard weight cancel, so the
    weight is the likelihood alone. The class attribute ``proposes_from_prior = True``
    tells :class:`smc.ParticleFilter` it may skip computing them; it is not inherited by a
    subclass that overrides :meth:`propose` (see :func:`proposes_from_prior`).

    Examples
    --------
    >>> import numpy as np, smc
    >>> prior = smc.LinearGaussianPrior(np.eye(1), 1.0)
    >>> BootstrapProposal().propose(np.zeros((3, 1)), None, np.random.default_rng(0), prior).shape
    (3, 1)
    """

    proposes_from_prior: ClassVar[bool] = True

    def propose(
        self,
        parents: np.ndarray,
        observation: Any,
        rng: np.random.Generator,
        prior: TransitionPrior,
    ) -> np.ndarray:
        """Draw one child per parent from ``prior``.

        Parameters
        ----------
        parents : numpy.ndarray
            ``(N, D)`` parents.
        observation : object
            Ignored.
        rng : numpy.random.Generator
            Source of randomness.
        prior : TransitionPrior
            The filter's transition prior.

        Returns
        -------
        numpy.ndarray
            ``(N, D)`` children.
        """
        return prior.sample(parents, rng)

    def log_density(
        self, new: np.ndarray, parents: np.ndarray, observation: Any, prior: TransitionPrior
    ) -> np.ndarray:
        """Pairwise ``log p(new[m] | parents[n])`` (the prior's density).

        Parameters
        ----------
        new : numpy.ndarray
            ``(M, D)`` children.
        parents : numpy.ndarray
            ``(N, D)`` parents.
        observation : object
            Ignored.
        prior : TransitionPrior
            The filter's transition prior.

        Returns
        -------
        numpy.ndarray
            ``(M, N)`` log densities.
        """
        return prior.log_density(new, parents)

    def log_density_paired(
        self, new: np.ndarray, parents: np.ndarray, observation: Any, prior: TransitionPrior
    ) -> np.ndarray:
        """Paired ``log p(new[i] | parents[i])`` (the prior's density).

        Parameters
        ----------
        new, parents : numpy.ndarray
            ``(N, D)`` children and their parents.
        observation : object
            Ignored.
        prior : TransitionPrior
            The filter's transition prior.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log densities.
        """
        return prior.log_density_paired(new, parents)

    def __repr__(self) -> str:
        return "BootstrapProposal()"


class GaussianRandomWalkProposal:
    """``x_t ~ N(x_{t-1}, cov)``, ignoring the dynamics: a :class:`smc.Proposal`.

    A proposal that differs from the prior, so the weight correction
    ``p(x_t | x_{t-1}) / q(x_t | x_{t-1})`` is exercised. It should be at least as wide as
    the prior for the importance weights to have finite variance.

    Parameters
    ----------
    cov : array_like or float
        ``(D, D)`` symmetric positive-definite covariance, its diagonal ``(D,)``, or an
        isotropic variance (then any dimension is accepted).

    Examples
    --------
    >>> import numpy as np
    >>> q = GaussianRandomWalkProposal(0.5)
    >>> x = np.zeros((4, 3))
    >>> q.log_density(q.propose(x, None, np.random.default_rng(0), None), x, None, None).shape
    (4, 4)
    """

    def __init__(self, cov: object) -> None:
        arr = np.asarray(cov, dtype=np.float64) if not isinstance(cov, np.ndarray) else cov
        self._isotropic = arr.ndim == 0
        if self._isotropic:
            as_covariance(arr, "cov", dim=1)  # validates the value
            if float(arr) <= 0.0:
                raise ValueError("cov must be positive definite")
            self.cov: np.ndarray | float = float(arr)
            self._kernels: dict[int, GaussianKernel] = {}
        else:
            kernel = GaussianKernel(cov, "cov")
            self.cov = kernel.cov
            self._kernels = {kernel.dim: kernel}

    def _kernel(self, dim: int) -> GaussianKernel:
        kernel = self._kernels.get(dim)
        if kernel is None:
            if not self._isotropic:
                (d,) = self._kernels
                raise ValueError(f"states must have {d} columns for this proposal, got {dim}")
            kernel = self._kernels[dim] = GaussianKernel(np.eye(dim) * self.cov, "cov")
        return kernel

    def propose(
        self,
        parents: np.ndarray,
        observation: Any,
        rng: np.random.Generator,
        prior: TransitionPrior | None,
    ) -> np.ndarray:
        """Draw ``parents[i] + noise``.

        Parameters
        ----------
        parents : numpy.ndarray
            ``(N, D)`` parents.
        observation : object
            Ignored.
        rng : numpy.random.Generator
            Source of randomness.
        prior : TransitionPrior or None
            Ignored.

        Returns
        -------
        numpy.ndarray
            ``(N, D)`` children.
        """
        x = np.asarray(parents, dtype=np.float64)
        if x.ndim != 2:
            raise ValueError(f"parents must have shape (N, D), got {x.shape}")
        out = self._kernel(x.shape[1]).noise(x.shape[0], rng)
        out += x
        return out

    def log_density(
        self,
        new: np.ndarray,
        parents: np.ndarray,
        observation: Any,
        prior: TransitionPrior | None,
    ) -> np.ndarray:
        """Pairwise ``log N(new[m]; parents[n], cov)``.

        Parameters
        ----------
        new : numpy.ndarray
            ``(M, D)`` children.
        parents : numpy.ndarray
            ``(N, D)`` parents.
        observation : object
            Ignored.
        prior : TransitionPrior or None
            Ignored.

        Returns
        -------
        numpy.ndarray
            ``(M, N)`` log densities.
        """
        x = np.asarray(parents, dtype=np.float64)
        if x.ndim != 2:
            raise ValueError(f"parents must have shape (N, D), got {x.shape}")
        kernel = self._kernel(x.shape[1])
        return kernel.log_density_pairwise(check_states(new, "new", x.shape[1]), x)

    def log_density_paired(
        self,
        new: np.ndarray,
        parents: np.ndarray,
        observation: Any,
        prior: TransitionPrior | None,
    ) -> np.ndarray:
        """Paired ``log N(new[i]; parents[i], cov)``.

        Parameters
        ----------
        new, parents : numpy.ndarray
            ``(N, D)`` children and their parents.
        observation : object
            Ignored.
        prior : TransitionPrior or None
            Ignored.

        Returns
        -------
        numpy.ndarray
            ``(N,)`` log densities.
        """
        x = np.asarray(parents, dtype=np.float64)
        if x.ndim != 2:
            raise ValueError(f"parents must have shape (N, D), got {x.shape}")
        new = check_states(new, "new", x.shape[1])
        if new.shape[0] != x.shape[0]:
            raise ValueError(
                f"new and parents must have the same length, got {new.shape} and {x.shape}"
            )
        return self._kernel(x.shape[1]).log_density_paired(new, x)

    def __repr__(self) -> str:
        return f"GaussianRandomWalkProposal(cov={self.cov!r})"
