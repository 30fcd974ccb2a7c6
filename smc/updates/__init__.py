"""How new particles meet the observation: the ``update=`` argument of :class:`smc.ParticleFilter`.

* :class:`ImportanceUpdate` (the default): one reweighting by the likelihood;
* :class:`TemperedUpdate`: adaptive likelihood tempering with MCMC moves inside a frame;
* :class:`PartitionedUpdate`: partitioned sampling over ordered groups of dimensions;
* :class:`AnnealedUpdate`: the annealed particle filter, a search (no evidence estimate).

An update is any object with ``update(ctx: FrameContext) -> UpdateResult`` (and, optionally,
``check(...)`` run when the filter is built): see :class:`Update`.
"""

from smc.updates.annealed import AnnealedUpdate
from smc.updates.base import FrameContext, Update, UpdateResult
from smc.updates.importance import ImportanceUpdate
from smc.updates.moves import (
    IndependentMetropolis,
    MoveKernel,
    MoveTarget,
    random_walk_metropolis,
)
from smc.updates.partitioned import PartitionedUpdate
from smc.updates.tempered import TemperedUpdate

__all__ = [
    "AnnealedUpdate",
    "FrameContext",
    "ImportanceUpdate",
    "MoveKernel",
    "MoveTarget",
    "IndependentMetropolis",
    "PartitionedUpdate",
    "TemperedUpdate",
    "Update",
    "UpdateResult",
    "random_walk_metropolis",
]
