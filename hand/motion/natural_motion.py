"""The natural-motion model: PCA configuration space, basis configurations, manifold graph.

Joint angles ``theta`` (20, degrees) map to configurations ``X = P^T (theta - theta_0)`` with
``P`` the leading principal axes of the training data (rows of :attr:`components`). Because
the axes are orthonormal, distances between configurations are in degrees (Euclidean over
the 20 joints, within the subspace). Basis configurations ``b_1..b_M`` live in that space and
the manifolds ``L_ij`` are the segments between them, the edges of :attr:`graph`.

The model saves to a small versioned JSON file that reloads bit-identically (floats are
written with ``repr``, the shortest form that round-trips). Parameters are rounded to
:data:`SIGNIFICANT_DIGITS` significant digits when learned, so a rebuild on another machine
(other BLAS, other last bits) writes the same file.

Examples
--------
>>> from hand.motion.natural_motion import NaturalMotionModel
>>> m = NaturalMotionModel.default()
>>> theta = m.to_joint_angles(m.bases[:2])
>>> np.allclose(m.to_configuration(theta), m.bases[:2])
True
"""

from __future__ import annotations

import importlib.resources
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import networkx as nx
import numpy as np

from hand.model.joints import JOINT_NAMES, N_JOINTS
from hand.motion import manifolds
from hand.motion.bases import BasisMethod, make_bases
from hand.motion.glove import load_r2g
from hand.motion.trajectory import JointTrajectory

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "SIGNIFICANT_DIGITS",
    "DEFAULT_MODEL_FILE",
    "K12_MODEL_FILE",
    "SHIPPED_MODELS",
    "DEFAULT_SETTINGS",
    "GraphKind",
    "fit_pca",
    "NaturalMotionModel",
    "learn",
    "rebuild_default",
]

#: The ``format`` tag of a saved natural-motion model file.
FORMAT = "handsmc.natural_motion_model"
#: Version of the saved-model file format.
FORMAT_VERSION = 1
#: Significant digits the learned parameters are rounded to (so a rebuild reproduces them).
SIGNIFICANT_DIGITS = 10
#: File name of the shipped model inside ``hand/data``.
DEFAULT_MODEL_FILE = "natural_motion_model.json"

#: The manifold graph: edges learned from real transitions, or complete.
GraphKind = Literal["learned", "complete"]

#: Settings of the shipped model (rebuild_default reproduces it from these).
DEFAULT_SETTINGS: dict[str, Any] = {
    "subjects": [1, 2, 3, 4, 5],
    "data": "West & Hogan CyberGlove, raw reach-to-grasp (X/t_R2G_SUBJECTbyOBJECT_raw.mat)",
    "cleaning": "repeated glove packets dropped, joint limits clipped, resampled at 30 Hz",
    "rate_hz": 30.0,
    "limits": "clip",
    "variance": 0.95,
    "n_bases": 28,
    "basis_method": "kmeans",
    "graph": "learned",
    "min_count": 1,
    "n_init": 8,
    "seed": 20010707,
}

#: File of the shipped 12-component model (:data:`SHIPPED_MODELS` ``"k12"``).
K12_MODEL_FILE = "natural_motion_model_k12.json"

#: The shipped models by name: ``(file in hand/data, settings)``. ``"default"`` keeps 95 %
#: of the training variance (k = 8, the paper's "about 7-D"): the paper's methods use it.
#: ``"k12"`` keeps 12 components (99.3 %), the same data and settings otherwise: the test
#: subjects' hands lie a median 1.3-1.9 degrees RMS off it on the wire-harness recordings,
#: against 7.5-10.1 off the 8-D space, which cannot represent them (docs/results.md).
SHIPPED_MODELS: dict[str, tuple[str, dict[str, Any]]] = {
    "default": (DEFAULT_MODEL_FILE, DEFAULT_SETTINGS),
    "k12": (K12_MODEL_FILE, {**DEFAULT_SETTINGS, "n_components": 12}),
}


def shipped_entry(name: str) -> tuple[str, dict[str, Any]]:
    """``(file, settings)`` of the shipped model ``name``; a clear error for another name."""
    if name not in SHIPPED_MODELS:
        known = sorted(SHIPPED_MODELS)
        raise ValueError(f"no shipped natural-motion model named {name!r}; choose one of {known}")
    return SHIPPED_MODELS[name]


def _round(a: np.ndarray) -> np.ndarray:
    """Round to SIGNIFICANT_DIGITS significant digits (exactly representable via repr)."""
    a = np.asarray(a, dtype=float)
    flat = [float(f"{v:.{SIGNIFICANT_DIGITS}g}") for v in a.ravel()]
    return np.array(flat, dtype=float).reshape(a.shape)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def fit_pca(
    theta: np.ndarray, *, n_components: int | None = None, variance: float = 0.95
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Principal axes of joint-angle data (numpy SVD of the centred data).

    Parameters
    ----------
    theta
        ``(N, 20)`` joint angles in degrees.
    n_components
        Number of axes ``k``; ``None`` picks the fewest whose cumulative explained variance
        reaches ``variance``.
    variance
        Explained-variance target in (0, 1] when ``n_components`` is ``None``.

    Returns
    -------
    mean
        ``(20,)`` mean joint angles ``theta_0``.
    components
        ``(k, 20)`` orthonormal axes (rows), each signed so its largest entry is positive.
    variances
        ``(20,)`` variance along every axis (degrees squared), all 20, decreasing.
    """
    theta = np.asarray(theta, dtype=float)
    if theta.ndim != 2 or theta.shape[1] != N_JOINTS or theta.shape[0] < 2:
        raise ValueError(f"theta must have shape (N >= 2, {N_JOINTS}), got {theta.shape}")
    if not np.all(np.isfinite(theta)):
        raise ValueError("theta contains non-finite values")
    mean = theta.mean(axis=0)
    _, sv, vt = np.linalg.svd(theta - mean, full_matrices=False)
    variances = sv**2 / (theta.shape[0] - 1)
    # Deterministic signs: the largest-magnitude entry of each axis is positive.
    big = np.argmax(np.abs(vt), axis=1)
    vt = vt * np.sign(vt[np.arange(vt.shape[0]), big])[:, None]
    if n_components is None:
        if not 0.0 < variance <= 1.0:
            raise ValueError(f"variance must be in (0, 1], got {variance}")
        cum = np.cumsum(variances) / variances.sum()
        n_components = int(np.searchsorted(cum, variance - 1e-12) + 1)
    if not 1 <= n_components <= N_JOINTS:
        raise ValueError(f"n_components must be in 1..{N_JOINTS}, got {n_components}")
    full = np.zeros(N_JOINTS)
    full[: variances.shape[0]] = variances
    return mean, vt[:n_components], full


class NaturalMotionModel:
    """PCA configuration space + basis configurations + manifold graph.

    Parameters
    ----------
    mean
        ``(20,)`` mean joint angles ``theta_0`` (degrees).
    components
        ``(k, 20)`` orthonormal principal axes (rows).
    variances
        ``(20,)`` variance along all 20 principal axes of the training data (deg^2); the
        first ``k`` are the retained components' variances.
    bases
        ``(M, k)`` basis configurations.
    graph
        Manifold graph, nodes ``0..M-1``.
    info
        Provenance (data, settings, cleaning counts); JSON-serialisable.
    """

    def __init__(
        self,
        *,
        mean: np.ndarray,
        components: np.ndarray,
        variances: np.ndarray,
        bases: np.ndarray,
        graph: nx.Graph,
        info: Mapping[str, Any] | None = None,
    ) -> None:
        mean, components = np.asarray(mean, float), np.asarray(components, float)
        variances, bases = np.asarray(variances, float), np.asarray(bases, float)
        if mean.shape != (N_JOINTS,):
            raise ValueError(f"mean must have shape ({N_JOINTS},), got {mean.shape}")
        if components.ndim != 2 or components.shape[1] != N_JOINTS:
            raise ValueError(f"components must have shape (k, {N_JOINTS}), got {components.shape}")
        k = components.shape[0]
        if not np.allclose(components @ components.T, np.eye(k), atol=1e-8):
            raise ValueError("components must be orthonormal rows")
        if variances.shape != (N_JOINTS,) or np.any(variances < 0):
            raise ValueError(f"variances must be ({N_JOINTS},) and >= 0, got {variances.shape}")
        if bases.ndim != 2 or bases.shape[1] != k or bases.shape[0] < 2:
            raise ValueError(f"bases must have shape (M >= 2, {k}), got {bases.shape}")
        if set(graph.nodes) != set(range(bases.shape[0])):
            raise ValueError(f"graph nodes must be 0..{bases.shape[0] - 1} (one per basis)")
        if graph.number_of_edges() == 0 or not nx.is_connected(graph):
            raise ValueError("the manifold graph must be connected with at least one edge")
        self._mean = _frozen(mean)
        self._components = _frozen(components)
        self._variances = _frozen(variances)
        self._bases = _frozen(bases)
        self._graph = graph
        self._edges = manifolds.graph_edges(graph)
        self._edges.setflags(write=False)
        self.info: dict[str, Any] = dict(info or {})

    # -- parameters -------------------------------------------------------------------------
    @property
    def joint_names(self) -> tuple[str, ...]:
        """The 20 joint names, the column order of joint-angle arrays."""
        return JOINT_NAMES

    @property
    def mean(self) -> np.ndarray:
        """``(20,)`` mean joint angles ``theta_0`` in degrees."""
        return self._mean

    @property
    def components(self) -> np.ndarray:
        """``(k, 20)`` principal axes (rows, orthonormal); ``P^T`` of the paper."""
        return self._components

    @property
    def n_components(self) -> int:
        """Dimension ``k`` of the configuration space."""
        return int(self._components.shape[0])

    @property
    def all_variances(self) -> np.ndarray:
        """``(20,)`` variance along every principal axis of the training data (deg^2)."""
        return self._variances

    @property
    def component_variances(self) -> np.ndarray:
        """``(k,)`` variance of the training data along each retained axis (deg^2)."""
        return self._variances[: self.n_components]

    @property
    def explained_variance_ratio(self) -> np.ndarray:
        """``(k,)`` fraction of the total variance along each retained axis."""
        return self.component_variances / self._variances.sum()

    @property
    def explained_variance_curve(self) -> np.ndarray:
        """``(20,)`` cumulative explained variance for 1..20 components."""
        return np.cumsum(self._variances) / self._variances.sum()

    @property
    def bases(self) -> np.ndarray:
        """``(M, k)`` basis configurations."""
        return self._bases

    @property
    def n_bases(self) -> int:
        """Number of bases ``M``."""
        return int(self._bases.shape[0])

    @property
    def graph(self) -> nx.Graph:
        """Manifold graph: nodes ``0..M-1`` are the bases, edges the manifolds ``L_ij``."""
        return self._graph

    @property
    def edges(self) -> np.ndarray:
        """``(E, 2)`` the graph's edges, sorted, ``i < j`` in each row."""
        return self._edges

    # -- maps -------------------------------------------------------------------------------
    def to_configuration(self, theta: np.ndarray) -> np.ndarray:
        """Joint angles ``(..., 20)`` degrees -> configurations ``(..., k)``."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-1:] != (N_JOINTS,):
            raise ValueError(f"theta must have {N_JOINTS} columns (JOINT_NAMES), got {theta.shape}")
        return (theta - self._mean) @ self._components.T

    def to_joint_angles(self, configurations: np.ndarray) -> np.ndarray:
        """Configurations ``(..., k)`` -> joint angles ``(..., 20)`` degrees."""
        x = np.asarray(configurations, dtype=float)
        if x.shape[-1:] != (self.n_components,):
            raise ValueError(f"configurations must have {self.n_components} columns, got {x.shape}")
        return x @ self._components + self._mean

    def project_to_subspace(self, theta: np.ndarray) -> np.ndarray:
        """Nearest joint angles ``(..., 20)`` inside the k-D PCA subspace."""
        return self.to_joint_angles(self.to_configuration(theta))

    def distance_to_subspace(self, theta: np.ndarray) -> np.ndarray:
        """Euclidean distance (degrees, over 20 joints) from joint angles to the subspace."""
        theta = np.asarray(theta, dtype=float)
        return np.linalg.norm(theta - self.project_to_subspace(theta), axis=-1)

    # -- manifold queries -------------------------------------------------------------------
    def nearest_manifold(
        self, configurations: np.ndarray, *, block_size: int | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Nearest manifold of each configuration.

        Parameters
        ----------
        configurations
            ``(N, k)`` points.
        block_size
            Points per block (bounded memory), see :func:`hand.motion.manifolds.nearest_manifold`.

        Returns
        -------
        i, j, s, distance
            ``(N,)`` each: the edge ``(i, j)``, the weight ``s`` of ``b_i`` (the nearest point
            is ``s b_i + (1 - s) b_j``, ``s`` in [0, 1]) and the distance to it.
        """
        return manifolds.nearest_manifold(
            configurations, self._bases, self._edges, block_size=block_size
        )

    def nearest_basis(self, configurations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Index and distance ``(N,)`` of the nearest basis of each ``(N, k)`` point."""
        return manifolds.nearest_basis(configurations, self._bases)

    def distance_to_manifolds(self, configurations: np.ndarray) -> np.ndarray:
        """Distance ``(N,)`` from ``(N, k)`` points to the union of the manifolds."""
        return self.nearest_manifold(configurations)[3]

    # -- persistence ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready representation (the file format, version :data:`FORMAT_VERSION`)."""
        edges = [
            [int(i), int(j), int(self._graph.edges[i, j].get("count", 0)),
             bool(self._graph.edges[i, j].get("mst", False))]
            for i, j in self._edges
        ]  # fmt: skip
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "joint_names": list(JOINT_NAMES),
            "mean": self._mean.tolist(),
            "components": self._components.tolist(),
            "variances": self._variances.tolist(),
            "bases": self._bases.tolist(),
            "edges": edges,
            "edge_fields": ["i", "j", "count", "mst"],
            "info": self.info,
        }

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], *, source: str = "model data"
    ) -> NaturalMotionModel:
        """Inverse of :meth:`to_dict`; errors name ``source`` and the offending field."""
        if data.get("format") != FORMAT:
            raise ValueError(
                f"{source}: field 'format' must be {FORMAT!r}, got {data.get('format')!r}"
            )
        if data.get("version") != FORMAT_VERSION:
            raise ValueError(
                f"{source}: field 'version' is {data.get('version')!r}; this code reads "
                f"version {FORMAT_VERSION}"
            )
        if tuple(data.get("joint_names", ())) != JOINT_NAMES:
            raise ValueError(f"{source}: field 'joint_names' differs from hand.JOINT_NAMES")
        for key in ("mean", "components", "variances", "bases", "edges"):
            if key not in data:
                raise KeyError(f"{source}: missing field {key!r}")
        bases = np.array(data["bases"], dtype=float)
        g = nx.Graph()
        g.add_nodes_from(range(bases.shape[0]))
        for n, row in enumerate(data["edges"]):
            try:
                i, j, count, mst = row
                g.add_edge(int(i), int(j), count=int(count), mst=bool(mst))
            except (TypeError, ValueError):
                raise ValueError(
                    f"{source}: field 'edges'[{n}] must be [i, j, count, mst], got {row!r}"
                ) from None
        try:
            return cls(
                mean=np.array(data["mean"], dtype=float),
                components=np.array(data["components"], dtype=float),
                variances=np.array(data["variances"], dtype=float),
                bases=bases,
                graph=g,
                info=data.get("info", {}),
            )
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None

    def save(self, path: str | Path) -> Path:
        """Write the model as JSON (deterministic bytes: same model -> same file).

        Parameters
        ----------
        path
            Output file.

        Returns
        -------
        pathlib.Path
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":")) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path) -> NaturalMotionModel:
        """Read a model written by :meth:`save`."""
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: not a JSON model file ({exc})") from None
        return cls.from_dict(data, source=str(path))

    @classmethod
    def default(cls) -> NaturalMotionModel:
        """The shipped model, learned from the training subjects (see hand/data/README.md)."""
        return cls.shipped("default")

    @classmethod
    def shipped(cls, name: str = "default") -> NaturalMotionModel:
        """A shipped model by name (:data:`SHIPPED_MODELS`: ``"default"``, ``"k12"``).

        Examples
        --------
        >>> NaturalMotionModel.shipped("k12").n_components
        12
        """
        file = shipped_entry(name)[0]
        res = importlib.resources.files("hand") / "data" / file
        return cls.from_dict(json.loads(res.read_text()), source=f"hand/data/{file}")

    @classmethod
    def fit(
        cls, trajectories: Sequence[np.ndarray | JointTrajectory], **options: Any
    ) -> NaturalMotionModel:
        """Learn a model from trajectories; same as :func:`learn`."""
        return learn(trajectories, **options)

    def __eq__(self, other: object) -> bool:
        """Exact equality of all parameters, the graph (with edge attributes) and ``info``."""
        if not isinstance(other, NaturalMotionModel):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        """Short summary: k, M, number of manifolds."""
        return (
            f"NaturalMotionModel(k={self.n_components}, M={self.n_bases}, "
            f"manifolds={self._edges.shape[0]})"
        )


def _as_angle_arrays(trajectories: Sequence[np.ndarray | JointTrajectory]) -> list[np.ndarray]:
    out = []
    for n, t in enumerate(trajectories):
        a = t.angles if isinstance(t, JointTrajectory) else np.asarray(t, dtype=float)
        if a.ndim != 2 or a.shape[1] != N_JOINTS:
            raise ValueError(f"trajectories[{n}] must have shape (T, {N_JOINTS}), got {a.shape}")
        out.append(a)
    if not out:
        raise ValueError("trajectories is empty")
    return out


def learn(
    trajectories: Sequence[np.ndarray | JointTrajectory],
    *,
    rng: np.random.Generator,
    n_components: int | None = None,
    variance: float = 0.95,
    n_bases: int = 28,
    basis_method: BasisMethod = "kmeans",
    graph: GraphKind = "learned",
    min_count: int = 1,
    n_init: int = 8,
    levels: int = 2,
    info: Mapping[str, Any] | None = None,
) -> NaturalMotionModel:
    """Learn a natural-motion model from joint-angle trajectories.

    Parameters
    ----------
    trajectories
        ``(T, 20)`` degree arrays or :class:`JointTrajectory`, each a consecutive recording
        (the learned graph uses frame-to-frame transitions within each).
    rng
        Random generator (k-means seeding).
    n_components, variance
        PCA dimension, or the explained-variance target that picks it (see :func:`fit_pca`).
    n_bases
        Number of basis configurations ``M``.
    basis_method
        ``"kmeans"`` or ``"finger_state"`` (see :mod:`hand.motion.bases`).
    graph
        ``"learned"`` (transitions seen in the data, made connected) or ``"complete"``.
        Both carry the transition counts as the edge attribute ``count``.
    min_count
        Fewest transitions for a learned edge.
    n_init
        k-means restarts.
    levels
        Finger levels for the finger-state rule.
    info
        Extra provenance stored in the model.

    Returns
    -------
    NaturalMotionModel
        Parameters rounded to :data:`SIGNIFICANT_DIGITS` digits (what a saved file holds).
    """
    arrays = _as_angle_arrays(trajectories)
    theta = np.concatenate(arrays)
    mean, components, variances = fit_pca(theta, n_components=n_components, variance=variance)
    mean, variances = _round(mean), _round(variances)
    # Rounding to 10 digits keeps the rows orthonormal to ~1e-10, so no re-orthonormalising.
    components = _round(components)
    x = (theta - mean) @ components.T
    options = {"n_init": n_init} if basis_method == "kmeans" else {"levels": levels}
    basis_set = make_bases(basis_method, theta, x, n_bases, rng, **options)
    bases = _round(basis_set.bases)
    trajs_x = [(a - mean) @ components.T for a in arrays]
    if graph == "learned":
        g = manifolds.learned_graph(bases, trajs_x, min_count=min_count)
    elif graph == "complete":
        labels = [manifolds.nearest_basis(t, bases)[0] for t in trajs_x]
        counts = manifolds.transition_counts(labels, bases.shape[0])
        g = manifolds.complete_graph(bases.shape[0])
        for i, j in g.edges:
            g.edges[i, j]["count"] = int(counts[i, j])
            g.edges[i, j]["mst"] = False
    else:
        raise ValueError(f"graph must be 'learned' or 'complete', got {graph!r}")
    meta = {
        "n_frames": int(theta.shape[0]),
        "n_trajectories": len(arrays),
        "basis_method": basis_method,
        "graph": graph,
        "basis_frames": [int(c) for c in basis_set.counts],
    }
    if basis_set.states is not None:
        meta["basis_finger_states"] = basis_set.states.tolist()
    meta.update(dict(info or {}))
    return NaturalMotionModel(
        mean=mean, components=components, variances=variances, bases=bases, graph=g, info=meta
    )


def rebuild_default(
    shared_dir: str | Path | None, out_path: str | Path | None = None, name: str = "default"
) -> NaturalMotionModel:
    """Re-learn a shipped model from the shared recordings; reproduces its file exactly.

    Parameters
    ----------
    shared_dir
        The ``real_glove`` data folder (or its ``west_hogan_cyberglove`` subfolder); ``None``
        reads the environment variable ``HANDSMC_SHARED_DATA``.
    out_path
        Where to write the model (``None``: do not write).
    name
        Which shipped model (:data:`SHIPPED_MODELS`).

    Returns
    -------
    NaturalMotionModel
        Equal to :meth:`NaturalMotionModel.shipped` ``(name)`` when the data are unchanged.
    """
    s = shipped_entry(name)[1]
    trajectories, report = load_r2g(
        shared_dir, tuple(s["subjects"]), rate_hz=s["rate_hz"], limits=s["limits"]
    )
    info = {
        "settings": s,
        "cleaning": report.model_dump(),
        "citation": (
            'A. M. West Jr. & N. Hogan, "Kinematic Hand Synergies Differ Between '
            'Reach-and-Grasp and Functional Object Manipulation"'
        ),
    }
    model = learn(
        trajectories,
        rng=np.random.default_rng(s["seed"]),
        n_components=s.get("n_components"),
        variance=s["variance"],
        n_bases=s["n_bases"],
        basis_method=s["basis_method"],
        graph=s["graph"],
        min_count=s["min_count"],
        n_init=s["n_init"],
        info=info,
    )
    if out_path is not None:
        model.save(out_path)
    return model
