"""The adaptive tempering engine shared by TemperedUpdate and PartitionedUpdate (private).

A :class:`Cloud` is the particle system of one frame while it is being updated: states,
each particle's parent and ancestor (carried along through every internal resampling),
log weights and the cached target terms ``log_b`` (transition density), ``fixed`` and
``tempered`` (see :class:`smc.updates.moves.MoveTarget`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from smc.errors import DegenerateWeightsError
from smc.logmath import log_sum_exp
from smc.updates.base import FrameContext, check_states_output, weighted_mean_and_covariance
from smc.updates.moves import MoveKernel, MoveTarget

Evaluate = Callable[[np.ndarray, np.ndarray | None], tuple[np.ndarray, np.ndarray, np.ndarray]]
Transition = Callable[[np.ndarray, np.ndarray | None], np.ndarray]

#: Grid points per round and rounds of the search for the next exponent.
GRID_POINTS = 33
GRID_ROUNDS = 4
#: Acceptance rate the adaptive random-walk scale aims at.
TARGET_ACCEPTANCE = 0.234


@dataclass
class Settings:
    """Tempering settings (from a TemperedUpdate)."""

    target_ess: float
    criterion: str
    n_moves: int
    max_stages: int
    scale: float | None
    move: MoveKernel
    chain_length: int | None = None

    @property
    def moves_per_stage(self) -> int:
        """MCMC moves per intermediate stage: ``n_moves`` to every particle, or, waste-free,
        ``chain_length - 1`` along each chain (0: the moves' transition term is not needed)."""
        return self.n_moves if self.chain_length is None else self.chain_length - 1


class Cloud:
    """Mutable per-frame particle system (see the module docstring)."""

    def __init__(
        self,
        x: np.ndarray,
        parents: np.ndarray | None,
        ancestors: np.ndarray | None,
        log_w: np.ndarray,
        log_b: np.ndarray,
        fixed: np.ndarray,
        tempered: np.ndarray,
    ) -> None:
        self.x = x
        self.parents = parents
        self.ancestors = ancestors
        self.log_w = log_w
        self.log_b = log_b
        self.fixed = fixed
        self.tempered = tempered

    def take(self, idx: np.ndarray) -> None:
        """Keep rows ``idx`` (resampling): every per-particle array moves together."""
        self.x = self.x[idx]
        if self.parents is not None:
            self.parents = self.parents[idx]
        if self.ancestors is not None:
            self.ancestors = self.ancestors[idx]
        self.log_b = self.log_b[idx]
        self.fixed = self.fixed[idx]
        self.tempered = self.tempered[idx]

    def snapshot(self) -> tuple[Any, ...]:
        """The per-particle arrays as they are now (the moves replace the cached terms; the
        states are copied in case a custom kernel reuses its output buffer)."""
        return (self.x.copy(), self.parents, self.ancestors, self.log_b, self.fixed, self.tempered)

    def stack(self, snapshots: list[tuple[Any, ...]]) -> None:
        """Become the rows of ``snapshots`` one after another (a waste-free stage's chains)."""
        cols = list(zip(*snapshots, strict=True))
        joined = [None if c[0] is None else np.concatenate(c) for c in cols]
        self.x, self.parents, self.ancestors, self.log_b, self.fixed, self.tempered = joined


def _criterion(
    name: str, log_w: np.ndarray, tempered: np.ndarray
) -> Callable[[np.ndarray], np.ndarray]:
    """The stage criterion as a function of a batch of exponent increments ``(K,) -> (K,)``."""
    if name == "ess":
        return lambda deltas: incremental_ess(deltas, tempered)
    # conditional ESS (Zhou, Johansen & Aston 2016): (sum w u)^2 / (sum w u^2), w normalised
    log_wn = log_w - log_sum_exp(log_w)

    def cess(deltas: np.ndarray) -> np.ndarray:
        a = deltas[:, None] * tempered[None, :]
        num = 2.0 * log_sum_exp(log_wn + a, axis=1)
        den = log_sum_exp(log_wn + 2.0 * a, axis=1)
        with np.errstate(invalid="ignore"):
            out = np.exp(num - den)
        return np.where(np.isfinite(den), out, 0.0)

    return cess


def incremental_ess(deltas: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``ESS / N`` of the weights ``exp(delta * values)`` for each ``delta > 0``: ``(K,)``."""
    a = deltas[:, None] * values[None, :]
    m = np.max(a, axis=1, keepdims=True)
    ok = np.isfinite(m[:, 0])
    u = np.exp(a - np.where(np.isfinite(m), m, 0.0))
    s = u.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = s * s / (np.einsum("ij,ij->i", u, u) * values.shape[0])
    return np.where(ok, out, 0.0)


def next_delta(
    criterion: Callable[[np.ndarray], np.ndarray], remaining: float, target: float
) -> float:
    """The largest exponent increment in ``(0, remaining]`` keeping ``criterion >= target``;
    ``remaining`` when that is already fine.

    A vectorised bracketing search: each round evaluates the criterion on a grid of
    ``GRID_POINTS`` increments in the current bracket and keeps the sub-interval where it
    crosses the target (``GRID_ROUNDS`` rounds: relative precision about ``31**-4``).
    """
    if criterion(np.array([remaining]))[0] >= target:
        return remaining
    lo, hi = 0.0, remaining
    for _ in range(GRID_ROUNDS):
        grid = np.linspace(lo, hi, GRID_POINTS)[1:-1]
        ok = criterion(grid) >= target
        below = np.flatnonzero(~ok)
        first_bad = int(below[0]) if below.size else grid.shape[0]
        new_lo = float(grid[first_bad - 1]) if first_bad > 0 else lo
        new_hi = float(grid[first_bad]) if first_bad < grid.shape[0] else hi
        lo, hi = new_lo, new_hi
    return lo if lo > 0.0 else hi


def _move(
    ctx: FrameContext,
    cloud: Cloud,
    target: MoveTarget,
    evaluate: Evaluate,
    settings: Settings,
) -> float:
    """One move of every particle; returns the acceptance rate (rows that changed)."""
    current = target.combine(cloud.log_b, cloud.fixed, cloud.tempered)
    target.last = None
    new = settings.move(cloud.x, current, target, ctx.rng)
    new = check_states_output(new, cloud.x.shape[0], "move", ctx.frame, cloud.x.shape[1])
    same = np.all(new == cloud.x, axis=1)
    moved = ~same
    if not moved.any():
        return 0.0
    log_b, fixed, tempered = cloud.log_b.copy(), cloud.fixed.copy(), cloud.tempered.copy()
    todo = moved
    last = target.last
    if last is not None and last[0].shape == new.shape:
        hit = moved & np.all(new == last[0], axis=1)
        log_b[hit], fixed[hit], tempered[hit] = last[1][hit], last[2][hit], last[3][hit]
        todo = moved & ~hit
    if todo.any():  # a kernel whose rows are not its last evaluated proposal
        parents = None if cloud.parents is None else cloud.parents[todo]
        b, f, t = evaluate(new[todo], parents)
        log_b[todo], fixed[todo], tempered[todo] = b, f, t
    cloud.x, cloud.log_b, cloud.fixed, cloud.tempered = new, log_b, fixed, tempered
    return float(np.mean(moved))


def temper(
    ctx: FrameContext,
    cloud: Cloud,
    settings: Settings,
    evaluate: Evaluate,
    transition: Transition,
    dims: np.ndarray,
) -> tuple[float, list[float]]:
    """Raise the exponent of ``cloud.tempered`` from 0 to 1.

    At each stage: pick the increment by a bracketing search on the criterion, reweight, add the
    stage's log normaliser to the evidence; unless the exponent reached 1, resample and apply
    ``n_moves`` moves on ``dims`` invariant for ``b * exp(fixed) * exp(beta * tempered)``.
    With ``settings.chain_length`` (waste-free SMC, Dau & Chopin 2022) it resamples
    ``N / chain_length`` particles instead, runs each as a chain of ``chain_length - 1``
    moves and keeps every state of every chain: ``N`` particles again.

    Returns
    -------
    increment : float
        Sum over stages of ``logsumexp(new log w) - logsumexp(old log w)``.
    betas : list of float
        The exponent after each stage.
    """
    n = cloud.x.shape[0]
    check_chain_length(settings.chain_length, n)  # every frame, not only when a stage needs it
    d = int(dims.shape[0])
    adaptive = settings.scale is None
    scale = 2.38 / math.sqrt(d) if adaptive else float(settings.scale)  # type: ignore[arg-type]
    beta = 0.0
    betas: list[float] = []
    increment = 0.0
    total = float(log_sum_exp(cloud.log_w))
    while True:
        remaining = 1.0 - beta
        if len(betas) >= settings.max_stages - 1:
            delta = remaining
        else:
            crit = _criterion(settings.criterion, cloud.log_w, cloud.tempered)
            delta = next_delta(crit, remaining, settings.target_ess)
        log_w = cloud.log_w + delta * cloud.tempered
        new_total = float(log_sum_exp(log_w))
        if new_total == -math.inf:
            raise DegenerateWeightsError(
                ctx.frame, f"at likelihood exponent {beta + delta:.3g} while tempering"
            )
        increment += new_total - total
        cloud.log_w, total = log_w, new_total
        beta = 1.0 if delta >= remaining else beta + delta
        betas.append(beta)
        if beta >= 1.0:
            return increment, betas
        mean, cov = weighted_mean_and_covariance(cloud.x[:, dims], cloud.log_w)
        chain = settings.chain_length
        if chain is None:
            cloud.take(ctx.resample(cloud.log_w))
            steps, kept = settings.n_moves, None
        else:
            cloud.take(chain_starts(ctx, cloud.log_w, chain))
            steps, kept, rates = chain - 1, [cloud.snapshot()], []
        total = 0.0
        for _ in range(steps):
            target = MoveTarget(
                beta=beta,
                dims=dims,
                cov=scale * scale * cov,
                parents=cloud.parents,
                evaluate=evaluate,
                transition=transition,
                cloud_mean=mean,
                cloud_cov=cov,
            )
            rate = _move(ctx, cloud, target, evaluate, settings)
            if kept is not None:
                # a chain's kernel must not depend on the chain's own past: the scale
                # stays fixed within a waste-free stage and adapts between stages
                kept.append(cloud.snapshot())
                rates.append(rate)
            elif adaptive:
                scale = _adapted(scale, rate)
        if kept is not None:
            cloud.stack(kept)
            if adaptive and rates:
                scale = _adapted(scale, float(np.mean(rates)))
        cloud.log_w = np.full(n, -math.log(n))


def _adapted(scale: float, rate: float) -> float:
    """The random-walk scale moved towards :data:`TARGET_ACCEPTANCE` after acceptance ``rate``."""
    return min(max(scale * math.exp(rate - TARGET_ACCEPTANCE), 1e-3), 1e2)


def check_chain_length(chain_length: int | None, n: int) -> None:
    """Refuse a waste-free ``chain_length`` that does not divide the ``n`` particles."""
    if chain_length is not None and n % chain_length:
        divisors = [p for p in range(2, n + 1) if n % p == 0][:6]
        raise ValueError(
            f"chain_length ({chain_length}) must divide the number of particles ({n}): a "
            "waste-free stage keeps N / chain_length chains of chain_length states "
            f"(chain lengths that divide {n}: {', '.join(map(str, divisors))}, ...)"
        )


def chain_starts(ctx: FrameContext, log_w: np.ndarray, chain_length: int) -> np.ndarray:
    """``N / chain_length`` starting rows of a waste-free stage, drawn from ``exp(log_w)``.

    The filter's resampler draws ``N`` rows and a uniformly random subset of them is kept:
    each row's expected count is then ``N w_i / chain_length`` for any unbiased resampler.
    """
    n = log_w.shape[0]  # temper() has checked that chain_length divides n
    idx = ctx.resample(log_w)
    keep = np.sort(ctx.rng.choice(n, size=n // chain_length, replace=False))
    return idx[keep]


def as_settings(update: Any) -> Settings:
    """The tempering settings of a TemperedUpdate-like object."""
    return Settings(
        target_ess=update.target_ess,
        criterion=update.criterion,
        n_moves=update.n_moves,
        max_stages=update.max_stages,
        scale=update.scale,
        move=update.move,
        chain_length=getattr(update, "chain_length", None),
    )
