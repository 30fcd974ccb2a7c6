"""Simulate state and observation sequences from a state-space model."""

from __future__ import annotations

from typing import Any

import numpy as np

from smc._checks import positive_int

__all__ = ["simulate"]


def simulate(
    initial: Any, prior: Any, likelihood: Any, n_frames: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Draw a trajectory ``x_0 ~ initial``, ``x_t ~ prior(x_{t-1})``, ``z_t ~ likelihood(x_t)``.

    Parameters
    ----------
    initial : Initial
        Frame-0 distribution.
    prior : TransitionPrior
        Dynamics.
    likelihood : object
        An observation model with a ``sample(states, rng) -> (N, dz)`` method, such as
        :class:`LinearGaussianLikelihood`.
    n_frames : int
        Number of frames ``T``.
    rng : numpy.random.Generator
        Source of randomness.

    Returns
    -------
    states : numpy.ndarray
        ``(T, D)`` true states.
    observations : numpy.ndarray
        ``(T, dz)`` observations.

    Examples
    --------
    >>> import numpy as np, smc
    >>> x, z = smc.simulate(smc.GaussianInitial([0.0], 1.0), smc.LinearGaussianPrior(1.0, 1.0),
    ...                     smc.LinearGaussianLikelihood(1.0, 1.0), 4, np.random.default_rng(0))
    >>> x.shape, z.shape
    ((4, 1), (4, 1))
    """
    n_frames = positive_int(n_frames, "n_frames")
    if not callable(getattr(likelihood, "sample", None)):
        raise TypeError(
            f"likelihood must have a sample(states, rng) method, got {type(likelihood).__name__}"
        )
    x = np.asarray(initial.sample(1, rng), dtype=np.float64)
    states = [x[0]]
    for _ in range(1, n_frames):
        x = np.asarray(prior.sample(x, rng), dtype=np.float64)
        states.append(x[0])
    xs = np.stack(states)
    return xs, np.asarray(likelihood.sample(xs, rng), dtype=np.float64)
