"""Branch partitions of an articulated model, for partitioned sampling.

Partitioned sampling (MacCormick & Isard, ECCV 2000) proposes and weights the state in
ordered groups of dimensions. For a kinematic tree the natural groups are its *branches*:
the root link with the global pose first, then each subtree hanging from the root (for the
hand: palm and pose, thumb, index, middle, ring, little). :func:`branch_partitions` gives
both sides of that split: the state dimensions of each group (what the update proposes) and
the links of each group (which part of the likelihood weights it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Partitions", "branch_partitions"]


@dataclass(frozen=True)
class Partitions:
    """Ordered groups of a model: names, state dimensions and links.

    Attributes
    ----------
    names
        One name per group (the group's first link).
    state_dims
        Per group, the state-column indices it owns (the pose columns go with the root).
    links
        Per group, the indices into ``model.link_names`` of its links.
    """

    names: tuple[str, ...]
    state_dims: tuple[tuple[int, ...], ...]
    links: tuple[tuple[int, ...], ...]

    @property
    def state_partitions(self) -> list[list[int]]:
        """``state_dims`` as lists (the argument of :class:`smc.PartitionedUpdate`)."""
        return [list(g) for g in self.state_dims]

    @property
    def link_partitions(self) -> list[list[int]]:
        """``links`` as lists."""
        return [list(g) for g in self.links]


def branch_partitions(model: Any, state_space: Any) -> Partitions:
    """Split ``model`` into its root and the subtrees below it.

    Parameters
    ----------
    model
        A :class:`hand.ArticulatedModel`.
    state_space
        A joint-angle :class:`hand.tracking.state_space.StateSpace` of that model (a configuration
        space mixes every joint into every coordinate and cannot be split by branch).

    Returns
    -------
    Partitions
        Group 0 is the root link(s) with the pose columns (and any root joints); then one
        group per child subtree of the roots, in link order. Groups without state
        dimensions (a subtree without joints) are dropped.

    Examples
    --------
    >>> from hand import ArticulatedModel, cardboard_hand
    >>> from hand.tracking.state_space import StateSpace
    >>> m = ArticulatedModel(cardboard_hand())
    >>> p = branch_partitions(m, StateSpace.joint_space(m.joint_names))
    >>> p.names[:3]
    ('palm', 'thumb_metacarpal', 'index_proximal')
    >>> p.state_dims[0], p.state_dims[1]
    ((0, 1), (2, 3, 4, 5))
    """
    if getattr(state_space, "kind", "joint") != "joint":
        raise ValueError(
            "branch partitions need a joint-angle state space (state_space: joint); a "
            "configuration space mixes every joint into every coordinate"
        )
    if tuple(state_space.joint_names) != tuple(model.joint_names):
        raise ValueError("state_space.joint_names must equal model.joint_names")
    parents = np.asarray(model.parents)
    n_links = parents.shape[0]
    # the branch of each link: itself for a root, else the root-child above it
    branch = np.empty(n_links, dtype=int)
    for i in range(n_links):  # links are listed parents first
        p = int(parents[i])
        branch[i] = -1 if p < 0 else (i if parents[p] < 0 else branch[p])
    heads = [-1] + [i for i in range(n_links) if parents[i] >= 0 and parents[parents[i]] < 0]
    col = {name: i for i, name in enumerate(model.joint_names)}
    pose_dim = int(state_space.pose_dim)
    names, dims, links = [], [], []
    for h in heads:
        members = [i for i in range(n_links) if branch[i] == h]
        cols = [
            pose_dim + col[j.name]
            for i in members
            for j in model.spec.link(model.link_names[i]).joints
        ]
        if h < 0:
            cols = list(range(pose_dim)) + cols
        if not cols:
            continue
        names.append(model.link_names[members[0]])
        dims.append(tuple(sorted(cols)))
        links.append(tuple(members))
    return Partitions(tuple(names), tuple(dims), tuple(links))
