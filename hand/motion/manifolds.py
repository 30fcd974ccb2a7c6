"""Segment geometry of the manifolds L_ij and the manifold graph.

A manifold is the segment ``L_ij = { s b_i + (1 - s) b_j : s in [0, 1] }`` between two basis
configurations. The projection of a point X onto it uses the corrected formula (the paper
divides by the norm, not its square)::

    t = (X - b_i)^T (b_j - b_i) / ||b_j - b_i||^2,   s = clip(1 - t, 0, 1),
    point = s b_i + (1 - s) b_j

All functions are vectorised over points ``(N, k)`` and edges ``(E, 2)``; the nearest-manifold
search works in blocks of points so memory stays bounded (``block_size * E`` floats, by default
:func:`smc.weighting.default_block_size`). :func:`nearest_manifold` is the one nearest-segment
search of the package (the manifold proposal locates its parents with it).

The manifold graph is a :class:`networkx.Graph` whose nodes ``0..M-1`` are the bases and
whose edges are the manifolds: complete, or learned from the transitions real trajectories
make between nearest bases (edge attribute ``count``), made connected with the shortest links
of a minimum spanning tree over the basis distances (those edges have ``count`` 0 and
``mst=True``).
"""

from __future__ import annotations

from collections.abc import Iterable

import networkx as nx
import numpy as np

from smc.weighting import default_block_size, in_row_blocks

__all__ = [
    "project_onto_segments",
    "segment_points",
    "nearest_manifold",
    "distance_to_manifolds",
    "nearest_basis",
    "graph_edges",
    "complete_graph",
    "transition_counts",
    "learned_graph",
]


def _as_points(points: np.ndarray, k: int | None = None, name: str = "points") -> np.ndarray:
    x = np.asarray(points, dtype=float)
    if x.ndim != 2:
        raise ValueError(f"{name} must be a 2-D (N, k) array, got shape {x.shape}")
    if k is not None and x.shape[1] != k:
        raise ValueError(f"{name} must have {k} columns (the bases' dimension), got {x.shape}")
    return x


def _as_edges(edges: np.ndarray, n_bases: int) -> np.ndarray:
    e = np.asarray(edges)
    if e.ndim != 2 or e.shape[1] != 2 or e.shape[0] == 0:
        raise ValueError(f"edges must be a non-empty (E, 2) integer array, got shape {e.shape}")
    if not np.issubdtype(e.dtype, np.integer):
        raise TypeError(f"edges must be integers (basis indices), got dtype {e.dtype}")
    if e.min() < 0 or e.max() >= n_bases:
        raise ValueError(f"edges refer to bases outside 0..{n_bases - 1}")
    return e.astype(np.intp)


def project_onto_segments(
    points: np.ndarray, bases: np.ndarray, edges: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Project every point onto every segment.

    Parameters
    ----------
    points
        ``(N, k)`` configurations.
    bases
        ``(M, k)`` basis configurations.
    edges
        ``(E, 2)`` basis index pairs ``(i, j)``.

    Returns
    -------
    s
        ``(N, E)`` weight of ``b_i`` of the nearest point on each segment, in ``[0, 1]``.
    dist2
        ``(N, E)`` squared distance to each segment.

    Examples
    --------
    >>> b = np.array([[0.0, 0.0], [2.0, 0.0]])
    >>> s, d2 = project_onto_segments(np.array([[0.5, 1.0]]), b, np.array([[0, 1]]))
    >>> float(s[0, 0]), float(d2[0, 0])
    (0.75, 1.0)
    """
    b = _as_points(bases, name="bases")
    x = _as_points(points, b.shape[1])
    e = _as_edges(edges, b.shape[0])
    bi, bj = b[e[:, 0]], b[e[:, 1]]
    d = bj - bi  # (E, k)
    dd = np.einsum("ek,ek->e", d, d)
    inv_dd = np.divide(1.0, dd, out=np.zeros_like(dd), where=dd > 0)  # degenerate edge: t = 0
    # (X - b_i).d = X.d - b_i.d, one matrix product over all points and edges.
    proj = x @ d.T
    proj -= np.einsum("ek,ek->e", bi, d)
    t = proj * inv_dd
    np.clip(t, 0.0, 1.0, out=t)
    # ||X - b_i - t d||^2 = ||X - b_i||^2 - t (2 (X - b_i).d - t ||d||^2), in place.
    dist2 = x @ (-2.0 * bi.T)
    dist2 += np.einsum("ek,ek->e", bi, bi)
    dist2 += np.einsum("nk,nk->n", x, x)[:, None]
    proj *= 2.0
    proj -= t * dd
    proj *= t
    dist2 -= proj
    np.maximum(dist2, 0.0, out=dist2)
    return 1.0 - t, dist2


def segment_points(bases: np.ndarray, i: np.ndarray, j: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points ``s * b_i + (1 - s) * b_j`` for per-point ``(i, j, s)``.

    Parameters
    ----------
    bases
        ``(M, k)`` bases.
    i, j
        ``(N,)`` basis indices.
    s
        ``(N,)`` weights of ``b_i``.

    Returns
    -------
    numpy.ndarray
        ``(N, k)`` points.
    """
    b = np.asarray(bases, dtype=float)
    s = np.asarray(s, dtype=float)[:, None]
    return s * b[np.asarray(i)] + (1.0 - s) * b[np.asarray(j)]


def nearest_manifold(
    points: np.ndarray,
    bases: np.ndarray,
    edges: np.ndarray,
    *,
    block_size: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nearest segment over all edges, for each point.

    Parameters
    ----------
    points
        ``(N, k)`` configurations.
    bases
        ``(M, k)`` basis configurations.
    edges
        ``(E, 2)`` basis index pairs (the graph's edges).
    block_size
        Points handled at once; default keeps each ``(block, E)`` temporary near 8 MiB.

    Returns
    -------
    i, j
        ``(N,)`` basis indices of the nearest segment (the edge's own order).
    s
        ``(N,)`` weight of ``b_i``: the nearest point is ``s b_i + (1 - s) b_j``.
    distance
        ``(N,)`` Euclidean distance to that point.
    """
    b = _as_points(bases, name="bases")
    x = _as_points(points, b.shape[1])
    e = _as_edges(edges, b.shape[0])
    if block_size is None:
        block_size = default_block_size(e.shape[0])
    if block_size < 1:
        raise ValueError(f"block_size must be >= 1, got {block_size}")

    def block(rows: slice) -> tuple[np.ndarray, np.ndarray]:
        s, d2 = project_onto_segments(x[rows], b, e)
        arg = np.argmin(d2, axis=1)  # first edge on ties
        return arg, np.take_along_axis(s, arg[:, None], 1)[:, 0]

    best, s_out = in_row_blocks(block, x.shape[0], block_size)
    i, j = e[best, 0], e[best, 1]
    # Recompute the chosen distance directly (no cancellation from the expanded form).
    distance = np.linalg.norm(x - segment_points(b, i, j, s_out), axis=1)
    return i, j, s_out, distance


def distance_to_manifolds(
    points: np.ndarray, bases: np.ndarray, edges: np.ndarray, *, block_size: int | None = None
) -> np.ndarray:
    """Distance ``(N,)`` from each point to the union of the segments."""
    return nearest_manifold(points, bases, edges, block_size=block_size)[3]


def nearest_basis(points: np.ndarray, bases: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest basis configuration of each point.

    Parameters
    ----------
    points
        ``(N, k)`` configurations.
    bases
        ``(M, k)`` bases.

    Returns
    -------
    index
        ``(N,)`` index of the nearest basis.
    distance
        ``(N,)`` Euclidean distance to it.
    """
    b = _as_points(bases, name="bases")
    x = _as_points(points, b.shape[1])
    d2 = (
        np.einsum("nk,nk->n", x, x)[:, None]
        - 2.0 * (x @ b.T)
        + np.einsum("mk,mk->m", b, b)[None, :]
    )
    idx = np.argmin(d2, axis=1)
    return idx, np.linalg.norm(x - b[idx], axis=1)


def graph_edges(graph: nx.Graph) -> np.ndarray:
    """The graph's edges as a sorted ``(E, 2)`` int array with ``i < j`` in each row."""
    rows = sorted((min(u, v), max(u, v)) for u, v in graph.edges() if u != v)
    if not rows:
        raise ValueError("the manifold graph has no edges")
    return np.array(rows, dtype=np.intp)


def complete_graph(n_bases: int) -> nx.Graph:
    """Complete manifold graph on ``n_bases`` nodes (every pair of bases is a manifold)."""
    if n_bases < 2:
        raise ValueError(f"n_bases must be >= 2 for a segment to exist, got {n_bases}")
    g = nx.complete_graph(n_bases)
    nx.set_edge_attributes(g, 0, "count")
    return g


def transition_counts(labels: Iterable[np.ndarray], n_bases: int) -> np.ndarray:
    """Count transitions between consecutive distinct nearest-basis labels.

    Parameters
    ----------
    labels
        One ``(T,)`` integer array per trajectory (nearest basis of each frame).
    n_bases
        Number of bases ``M``.

    Returns
    -------
    numpy.ndarray
        ``(M, M)`` symmetric counts; entry ``(i, j)`` counts moves ``i -> j`` plus ``j -> i``.
    """
    counts = np.zeros((n_bases, n_bases), dtype=np.int64)
    for lab in labels:
        lab = np.asarray(lab, dtype=np.intp)
        if lab.size < 2:
            continue
        a, b = lab[:-1], lab[1:]
        move = a != b
        np.add.at(counts, (a[move], b[move]), 1)
    return counts + counts.T


def learned_graph(
    bases: np.ndarray,
    trajectories: Iterable[np.ndarray],
    *,
    min_count: int = 1,
) -> nx.Graph:
    """Manifold graph of the transitions that trajectories make between nearest bases.

    Each frame of each trajectory is labelled with its nearest basis; every change of label
    from one frame to the next is a transition. Pairs seen at least ``min_count`` times become
    edges with attribute ``count``. If that graph is not connected, the shortest links
    between its components (a minimum spanning tree over the basis distances that contains
    the learned edges) are added; they carry ``count`` 0 and ``mst=True``.

    Parameters
    ----------
    bases
        ``(M, k)`` bases.
    trajectories
        ``(T, k)`` configuration trajectories (consecutive frames).
    min_count
        Fewest transitions for an edge.

    Returns
    -------
    networkx.Graph
        Nodes ``0..M-1``, connected.
    """
    b = _as_points(bases, name="bases")
    m = b.shape[0]
    if m < 2:
        raise ValueError(f"need at least 2 bases, got {m}")
    if min_count < 1:
        raise ValueError(f"min_count must be >= 1, got {min_count}")
    labels = [nearest_basis(_as_points(t, b.shape[1], "trajectory"), b)[0] for t in trajectories]
    counts = transition_counts(labels, m)
    g = nx.Graph()
    g.add_nodes_from(range(m))
    for i, j in zip(*np.nonzero(np.triu(counts >= min_count, 1)), strict=True):
        g.add_edge(int(i), int(j), count=int(counts[i, j]), mst=False)
    # Kruskal with the learned edges at weight -1 takes them first, so the tree's other edges
    # are exactly the shortest links that join the learned graph's components.
    full = nx.Graph()
    dist = np.linalg.norm(b[:, None, :] - b[None, :, :], axis=2)
    for i in range(m):
        for j in range(i + 1, m):
            full.add_edge(i, j, weight=-1.0 if g.has_edge(i, j) else float(dist[i, j]))
    for i, j in sorted(tuple(sorted(e)) for e in nx.minimum_spanning_edges(full, data=False)):
        if not g.has_edge(i, j):
            g.add_edge(int(i), int(j), count=0, mst=True)
    return g
