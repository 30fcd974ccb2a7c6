"""Particle smoothing: forward filtering-backward simulation and its fixed-lag variant.

The filter gives weighted sets ``{x_t^i, w_t^i}`` approximating ``p(x_t | z_{0:t})``. The
smoothing distribution factorises backwards,

    p(x_{0:T-1} | z_{0:T-1}) = p(x_{T-1} | z_{0:T-1}) prod_t p(x_t | x_{t+1}, z_{0:t}),
    p(x_t | x_{t+1}, z_{0:t}) ∝ p(x_{t+1} | x_t) p(x_t | z_{0:t}),

so, replacing each filtering distribution by its particles, a smoothed trajectory is drawn
from the last frame's weights and then, frame by frame backwards, from the *backward
weights* ``b_t^i ∝ w_t^i p(x_{t+1} | x_t^i)`` (Godsill, Doucet & West 2004, "Monte Carlo
smoothing for nonlinear time series"). :func:`backward_simulation` draws ``M`` such
trajectories at once, evaluating the prior's pairwise ``log_density`` in row blocks; its
means and covariances are Rao-Blackwellised (each frame's moments average the backward
weights of the ``M`` trajectories instead of only their draws). :class:`FixedLagSmoother`
estimates ``x_t`` from ``z_{0:t+L}`` online, keeping only ``L + 1`` frames, for sequences
too long to store.

Every draw comes from an explicit :class:`numpy.random.Generator`.
"""

from __future__ import annotations

import numbers
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from smc._checks import positive_int
from smc.errors import DegenerateWeightsError
from smc.particle_set import ParticleSet
from smc.weighting import default_block_size

__all__ = ["ParticleHistory", "SmoothingResult", "backward_simulation", "FixedLagSmoother"]


@dataclass(frozen=True, eq=False)
class ParticleHistory:
    """The weighted particle sets of consecutive frames (``ParticleFilter(store_history=True)``).

    Parameters
    ----------
    sets : tuple of ParticleSet
        One weighted set per frame, in frame order, all with the same ``N`` and ``D``.
    first_frame : int, optional
        Index of the frame of ``sets[0]``.

    Notes
    -----
    It holds ``T N (D + 2)`` numbers of 8 bytes: the states, the log weights and the
    ancestor indices of every frame (:attr:`nbytes`), e.g. 19 MB for 100 frames of 1000
    particles of 22 dimensions.
    """

    sets: tuple[ParticleSet, ...]
    first_frame: int = 0

    def __post_init__(self) -> None:
        sets = tuple(self.sets)
        if not sets:
            raise ValueError("a particle history needs at least one frame")
        for t, s in enumerate(sets):
            if not isinstance(s, ParticleSet):
                raise TypeError(
                    f"history frame {t} must be an smc.ParticleSet, got {type(s).__name__}"
                )
            if s.states.shape != sets[0].states.shape:
                raise ValueError(
                    f"history frame {t} has states of shape {s.states.shape}, frame 0 "
                    f"{sets[0].states.shape}: every frame needs the same (N, D)"
                )
        object.__setattr__(self, "sets", sets)
        object.__setattr__(self, "first_frame", int(self.first_frame))

    def __len__(self) -> int:
        return len(self.sets)

    def __getitem__(self, t: int) -> ParticleSet:
        return self.sets[t]

    @property
    def n_frames(self) -> int:
        """Number of frames ``T``."""
        return len(self.sets)

    @property
    def n_particles(self) -> int:
        """Particles per frame ``N``."""
        return self.sets[0].n_particles

    @property
    def dim(self) -> int:
        """State dimension ``D``."""
        return self.sets[0].dim

    @property
    def nbytes(self) -> int:
        """Bytes held by the states, log weights and ancestors of every frame."""
        total = 0
        for s in self.sets:
            total += s.states.nbytes + s.log_weights.nbytes
            total += 0 if s.ancestors is None else s.ancestors.nbytes
        return total


@dataclass(frozen=True, eq=False)
class SmoothingResult:
    """Output of :func:`backward_simulation`.

    Parameters
    ----------
    means : numpy.ndarray
        ``(T, D)`` smoothed means ``E[x_t | z_{0:T-1}]`` (Rao-Blackwellised over the
        backward weights).
    covs : numpy.ndarray
        ``(T, D, D)`` smoothed covariances.
    trajectories : numpy.ndarray
        ``(M, T, D)`` draws from the joint smoothing distribution.
    indices : numpy.ndarray
        ``(M, T)`` int64: trajectory ``m`` passes through particle ``indices[m, t]`` of
        frame ``t``.
    first_frame : int, optional
        Frame index of row 0.
    """

    means: np.ndarray
    covs: np.ndarray
    trajectories: np.ndarray
    indices: np.ndarray
    first_frame: int = 0

    @property
    def n_frames(self) -> int:
        """Number of frames ``T``."""
        return int(self.means.shape[0])

    @property
    def n_trajectories(self) -> int:
        """Number of trajectories ``M``."""
        return int(self.indices.shape[0])


def _check_rng(rng: Any) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            "rng must be a numpy.random.Generator (e.g. numpy.random.default_rng(0)), "
            f"got {type(rng).__name__}"
        )
    return rng


def _check_prior(prior: Any) -> None:
    if not callable(getattr(prior, "log_density", None)):
        raise TypeError(
            "prior must implement smc.TransitionPrior's pairwise log_density(new (M, D), "
            f"old (N, D)) -> (M, N) for smoothing, got {type(prior).__name__}"
        )


def _as_sets(history: Any) -> tuple[tuple[ParticleSet, ...], int]:
    if isinstance(history, ParticleHistory):
        return history.sets, history.first_frame
    if isinstance(history, Sequence) and not isinstance(history, str | bytes):
        h = ParticleHistory(tuple(history))
        return h.sets, 0
    raise TypeError(
        "history must be an smc.ParticleHistory (ParticleFilter(store_history=True).history) "
        f"or a sequence of ParticleSet, got {type(history).__name__}"
    )


def _draw(cdf: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Row-wise inverse-CDF draws: ``cdf (B, N)`` increasing rows, ``u (B,)`` in [0, 1)."""
    j = (cdf <= (u * cdf[:, -1])[:, None]).sum(axis=1)  # skips zero-weight particles
    return np.minimum(j, cdf.shape[1] - 1)


def _moments(states: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    w = weights / weights.sum()
    mean = w @ states
    centred = states - mean
    return mean, (centred * w[:, None]).T @ centred


def _backward_pass(
    sets: Sequence[ParticleSet],
    prior: Any,
    m: int,
    rng: np.random.Generator,
    block: int,
    first_frame: int,
) -> SmoothingResult:
    n_frames = len(sets)
    n, d = sets[0].states.shape
    idx = np.empty((m, n_frames), dtype=np.int64)
    means = np.empty((n_frames, d))
    covs = np.empty((n_frames, d, d))
    last = sets[-1]
    cdf = np.cumsum(last.weights)
    idx[:, -1] = np.minimum(np.searchsorted(cdf, rng.random(m) * cdf[-1], side="right"), n - 1)
    means[-1], covs[-1] = _moments(last.states, last.weights)
    for t in range(n_frames - 2, -1, -1):
        cur = sets[t]
        x = cur.states
        log_w = cur.log_weights - cur.log_normaliser
        x_next = sets[t + 1].states[idx[:, t + 1]]
        u = rng.random(m)  # drawn before the blocks: the block size never changes the draws
        mass = np.zeros(n)
        for start in range(0, m, block):
            stop = min(m, start + block)
            lp = np.asarray(prior.log_density(x_next[start:stop], x), dtype=np.float64)
            if lp.shape != (stop - start, n):
                raise ValueError(
                    f"frame {first_frame + t + 1}: prior.log_density must return shape "
                    f"({stop - start}, {n}) for smoothing, got {lp.shape}"
                )
            if np.isnan(lp).any() or np.isposinf(lp).any():
                raise ValueError(
                    f"frame {first_frame + t + 1}: prior.log_density returned NaN or +inf"
                )
            lb = lp + log_w
            peak = lb.max(axis=1)
            if (peak == -np.inf).any():
                row = start + int(np.argmax(peak == -np.inf))
                raise DegenerateWeightsError(
                    first_frame + t,
                    f"backward simulation: trajectory {row} has zero transition density "
                    f"from every particle of frame {first_frame + t} (all backward weights "
                    "are zero)",
                )
            b = np.exp(lb - peak[:, None])
            b /= b.sum(axis=1, keepdims=True)
            idx[start:stop, t] = _draw(np.cumsum(b, axis=1), u[start:stop])
            mass += b.sum(axis=0)
        means[t], covs[t] = _moments(x, mass)
    trajectories = np.stack([sets[t].states[idx[:, t]] for t in range(n_frames)], axis=1)
    for a in (means, covs, trajectories, idx):
        a.flags.writeable = False
    return SmoothingResult(means, covs, trajectories, idx, first_frame)


def _block(block_size: Any, n: int) -> int:
    if block_size is None:
        return default_block_size(n)
    return positive_int(block_size, "block_size")


def backward_simulation(
    history: ParticleHistory | Sequence[ParticleSet],
    prior: Any,
    n_trajectories: int,
    rng: np.random.Generator,
    *,
    block_size: int | None = None,
) -> SmoothingResult:
    """Forward filtering-backward simulation (Godsill, Doucet & West 2004).

    Draws ``M = n_trajectories`` trajectories from the particle approximation of
    ``p(x_{0:T-1} | z_{0:T-1})``: ``j_{T-1} ~ w_{T-1}``, then for ``t = T-2, ..., 0``
    ``j_t ~ b_t`` with ``b_t^i ∝ w_t^i p(x_{t+1}^{j_{t+1}} | x_t^i)``. Cost ``O(T M N)``
    density evaluations; memory ``block_size * N`` pairwise entries at a time plus the
    ``(M, T, D)`` trajectories.

    Parameters
    ----------
    history : ParticleHistory or sequence of ParticleSet
        The filter's weighted sets, one per frame (``ParticleFilter(store_history=True)``).
    prior : TransitionPrior
        The dynamics the filter used; only its pairwise ``log_density(new, old) -> (M, N)``
        is called, with ``new`` the ``M`` trajectories' states at ``t + 1`` (in row blocks)
        and ``old`` the ``N`` particles of frame ``t``.
    n_trajectories : int
        ``M >= 1``.
    rng : numpy.random.Generator
        Source of every draw (the same generator state gives the same trajectories).
    block_size : int, optional
        Trajectories per pairwise block (default: about ``2**20 / N``, 8 MiB a block);
        it does not change the result.

    Returns
    -------
    SmoothingResult
        Smoothed means and covariances (Rao-Blackwellised: frame ``t``'s moments weight
        its particles by the backward weights summed over the trajectories), the
        trajectories and their particle indices.

    Raises
    ------
    DegenerateWeightsError
        If a trajectory's backward weights all vanish.
    TypeError, ValueError
        On a bad argument or a prior returning the wrong shape, NaN or ``+inf``.

    Examples
    --------
    >>> import numpy as np, smc
    >>> pf = smc.ParticleFilter(
    ...     initial=smc.GaussianInitial([0.0], 1.0),
    ...     prior=smc.LinearGaussianPrior(0.9, 0.1),
    ...     likelihood=smc.LinearGaussianLikelihood(1.0, 0.5),
    ...     n_particles=200, seed=0, store_history=True)
    >>> result = pf.run(np.zeros((5, 1)))
    >>> s = smc.backward_simulation(result.history, pf.prior, 50, np.random.default_rng(1))
    >>> s.means.shape, s.trajectories.shape
    ((5, 1), (50, 5, 1))
    """
    sets, first = _as_sets(history)
    _check_prior(prior)
    m = positive_int(n_trajectories, "n_trajectories")
    rng = _check_rng(rng)
    return _backward_pass(sets, prior, m, rng, _block(block_size, sets[0].n_particles), first)


class FixedLagSmoother:
    """Online fixed-lag smoothing: ``E[x_t | z_{0:t+L}]`` from the last ``L + 1`` frames.

    Feed it the filter's weighted set after every frame (:meth:`push`, or pass the smoother
    as :meth:`ParticleFilter.run`'s ``callback``). Once frame ``t + L`` has arrived, a
    backward simulation over frames ``t..t+L`` (:func:`backward_simulation` on that window)
    gives frame ``t``'s estimate; :meth:`finish` smooths the last ``L`` frames with all
    the data. Memory: the ``L + 1`` most recent sets, ``(L + 1) N (D + 2)`` numbers, whatever
    the sequence length; cost ``O(L M N)`` density evaluations per frame. ``lag=0`` gives
    the filter's own moments; a lag of at least ``T`` gives exactly
    :func:`backward_simulation` over the whole sequence (same generator, same draws).

    Parameters
    ----------
    prior : TransitionPrior
        The filter's dynamics (pairwise ``log_density``).
    lag : int
        ``L >= 0``.
    n_trajectories : int
        Trajectories ``M`` per backward simulation.
    rng : numpy.random.Generator
        Source of every draw.
    block_size : int, optional
        Trajectories per pairwise block (see :func:`backward_simulation`).

    Examples
    --------
    >>> import numpy as np, smc
    >>> pf = smc.ParticleFilter(
    ...     initial=smc.GaussianInitial([0.0], 1.0),
    ...     prior=smc.LinearGaussianPrior(0.9, 0.1),
    ...     likelihood=smc.LinearGaussianLikelihood(1.0, 0.5), n_particles=200, seed=0)
    >>> fls = smc.FixedLagSmoother(pf.prior, lag=2, n_trajectories=50,
    ...                            rng=np.random.default_rng(1))
    >>> _ = pf.run(np.zeros((6, 1)), callback=fls)
    >>> fls.finish().means.shape
    (6, 1)
    """

    def __init__(
        self,
        prior: Any,
        lag: int,
        n_trajectories: int,
        rng: np.random.Generator,
        *,
        block_size: int | None = None,
    ) -> None:
        _check_prior(prior)
        if isinstance(lag, bool) or not isinstance(lag, numbers.Integral) or lag < 0:
            raise ValueError(f"lag must be an integer >= 0, got {lag!r}")
        self.prior = prior
        self.lag = int(lag)
        self.n_trajectories = positive_int(n_trajectories, "n_trajectories")
        self.rng = _check_rng(rng)
        self.block_size = None if block_size is None else positive_int(block_size, "block_size")
        self._window: deque[ParticleSet] = deque(maxlen=self.lag + 1)
        self._pushed = 0
        self._means: list[np.ndarray] = []
        self._covs: list[np.ndarray] = []
        self._finished = False

    @property
    def n_done(self) -> int:
        """Frames whose smoothed estimate is final."""
        return len(self._means)

    def push(self, particles: ParticleSet) -> int | None:
        """Add the next frame's weighted set.

        Parameters
        ----------
        particles : ParticleSet
            The filter's set after frame ``t`` (frames must come in order).

        Returns
        -------
        int or None
            The frame ``t - L`` whose estimate just became final, or ``None`` while fewer
            than ``L + 1`` frames have arrived.
        """
        if self._finished:
            raise RuntimeError("FixedLagSmoother.push after finish(); make a new smoother")
        if not isinstance(particles, ParticleSet):
            raise TypeError(f"push needs an smc.ParticleSet, got {type(particles).__name__}")
        if self._window and particles.states.shape != self._window[-1].states.shape:
            raise ValueError(
                f"frame {self._pushed}: states of shape {particles.states.shape}, the previous "
                f"frame {self._window[-1].states.shape}"
            )
        self._window.append(particles)
        self._pushed += 1
        if len(self._window) < self.lag + 1:
            return None
        out = self._smooth_window()
        self._means.append(out.means[0])
        self._covs.append(out.covs[0])
        return self.n_done - 1

    def __call__(self, frame: int, particles: ParticleSet, diagnostics: Any = None) -> None:
        """:meth:`ParticleFilter.run` callback form of :meth:`push` (never stops the run)."""
        if frame != self._pushed:
            raise ValueError(
                f"FixedLagSmoother expected frame {self._pushed}, got frame {frame} (use one "
                "smoother per run, from frame 0)"
            )
        self.push(particles)

    def _smooth_window(self) -> SmoothingResult:
        sets = tuple(self._window)
        block = (
            default_block_size(sets[0].n_particles) if self.block_size is None else self.block_size
        )
        first = self._pushed - len(sets)
        return _backward_pass(sets, self.prior, self.n_trajectories, self.rng, block, first)

    def finish(self) -> SmoothingResult:
        """Smooth the last frames with all the data and return every frame's estimate.

        Returns
        -------
        SmoothingResult
            ``means`` and ``covs`` of every pushed frame (frame ``t`` given
            ``z_{0:min(t+L, T-1)}``); ``trajectories`` and ``indices`` are those of the
            last window's backward simulation, starting at frame ``first_frame``.
        """
        if not self._window:
            raise ValueError("FixedLagSmoother.finish: no frame was pushed")
        if not self._finished:
            out = self._smooth_window()
            todo = self._pushed - self.n_done  # frames of the window not yet final
            for k in range(len(self._window) - todo, len(self._window)):
                self._means.append(out.means[k])
                self._covs.append(out.covs[k])
            self._last = out
            self._finished = True
        means = np.stack(self._means)
        covs = np.stack(self._covs)
        means.flags.writeable = False
        covs.flags.writeable = False
        last = self._last
        return SmoothingResult(means, covs, last.trajectories, last.indices, last.first_frame)
