"""Articulated objects described as data: a validated kinematic tree of planar links.

An :class:`ArticulatedSpec` is a list of :class:`LinkSpec` (planar "cardboard" patches) joined
into a tree by their ``parent`` names. Every link carries its own joints
(:class:`JointSpec`), each a rotation about an axis in the link's attachment frame. Nothing
here knows about hands: the hand is one spec (:func:`hand.cardboard_hand`), a 2-D human figure
another (``hand/specs/figure2d.yaml``).

Frames
------
Every link has a right-handed local frame ``(u, v, w)``: ``u`` runs along the link from its
base to its tip, ``v`` is the lateral (width) direction and ``w = u x v`` the patch normal. The
front face is the side ``w`` points to. A link's attachment frame is its parent's frame moved
to ``offset`` and turned in-plane by ``rest_angle`` about the parent's ``w``; its joints then
rotate it in the order listed (intrinsic rotations: each axis is given in the frame produced by
the rest rotation and the joints listed before it). The model frame (the parent frame of a root
link) has ``u`` pointing up in the image, ``v`` to the image left and ``w`` towards the camera.

Examples
--------
>>> spec = ArticulatedSpec(name="stick", links=[
...     LinkSpec(name="a", length=40, width_base=10,
...              joints=[JointSpec(name="bend", axis=(0, 0, 1), limits=(-90, 90))])])
>>> spec.joint_names
('bend',)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import networkx as nx
import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator, model_validator

__all__ = [
    "JointSpec",
    "LinkSpec",
    "ArticulatedSpec",
    "SpecError",
    "load_spec",
    "save_spec",
    "register_spec",
]

SPEC_DIR = Path(__file__).resolve().parent.parent / "specs"

# name -> builder of the specs made in code (register_spec); hand.model.cardboard adds "hand"
_BUILDERS: dict[str, Callable[[], ArticulatedSpec]] = {}


class SpecError(ValueError):
    """An articulated-object spec (or the file holding it) is invalid."""


def _finite(values: tuple[float, ...], what: str) -> None:
    if not all(math.isfinite(x) for x in values):
        raise ValueError(f"{what} must be finite numbers, got {list(values)}")


class JointSpec(BaseModel):
    """One rotational degree of freedom of a link.

    Parameters
    ----------
    name : str
        Joint name, unique within the spec.
    axis : tuple of 3 floats
        Rotation axis in the link's attachment frame ``(u, v, w)``; need not be unit length.
        ``(0, 0, 1)`` turns the link in the image plane (from ``u`` towards ``v``),
        ``(0, -1, 0)`` flexes it towards the camera.
    limits : tuple of 2 floats
        ``(min, max)`` in degrees; ``min <= max`` (checked by the owning :class:`LinkSpec`,
        so that the error names the link).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    axis: tuple[float, float, float]
    limits: tuple[float, float]

    @field_validator("name")
    @classmethod
    def _name_not_empty(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("joint field 'name' must be a non-empty string")
        return v

    def problems(self) -> list[str]:
        """Descriptions of what is wrong with this joint (empty when valid).

        The owning :class:`LinkSpec` reports them with its own name, so a bad joint is named
        with its link.
        """
        out = []
        if not all(math.isfinite(x) for x in self.axis) or math.hypot(*self.axis) < 1e-12:
            out.append(f"field 'axis' must be a finite non-zero vector, got {list(self.axis)}")
        lo, hi = self.limits
        if not (math.isfinite(lo) and math.isfinite(hi)):
            out.append(f"field 'limits' must be finite, got {list(self.limits)}")
        elif lo > hi:
            out.append(f"field 'limits' has min {lo} > max {hi}")
        return out


class LinkSpec(BaseModel):
    """One planar patch (a trapezoid) of an articulated object.

    Parameters
    ----------
    name : str
        Link name, unique within the spec.
    parent : str or None
        Name of the parent link; ``None`` for a root (attached to the model frame).
    length : float
        Base-to-tip length (> 0), in model units (pixels at scale 1).
    width_base, width_tip : float
        Patch widths at the base and at the tip (>= 0, not both 0). ``width_tip`` defaults to
        ``width_base``.
    offset : tuple of 2 floats or None
        Position of the link's base in the parent frame as ``(along u, along v)``. ``None``
        means the parent's tip ``(parent.length, 0)`` (for a root: the model origin).
    rest_angle : float
        In-plane rotation (degrees, about the parent's ``w``, from ``u`` towards ``v``) applied
        before the joints.
    joints : list of JointSpec
        The link's joints, in the order they are applied.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    parent: str | None = None
    length: float
    width_base: float
    width_tip: float | None = None
    offset: tuple[float, float] | None = None
    rest_angle: float = 0.0
    joints: tuple[JointSpec, ...] = ()

    @field_validator("name")
    @classmethod
    def _name_not_empty(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("link field 'name' must be a non-empty string")
        return v

    @model_validator(mode="after")
    def _check(self) -> LinkSpec:
        where = f"link {self.name!r}"
        if not math.isfinite(self.length) or self.length <= 0:
            raise ValueError(
                f"{where}: field 'length' must be a positive number, got {self.length}"
            )
        for field in ("width_base", "width_tip"):
            value = getattr(self, field)
            if value is not None and (not math.isfinite(value) or value < 0):
                raise ValueError(f"{where}: field {field!r} must be >= 0, got {value}")
        if self.width_base == 0 and (self.width_tip or 0) == 0:
            raise ValueError(f"{where}: fields 'width_base' and 'width_tip' are both 0")
        if self.offset is not None:
            _finite(self.offset, f"{where}: field 'offset'")
        if not math.isfinite(self.rest_angle):
            raise ValueError(f"{where}: field 'rest_angle' must be finite, got {self.rest_angle}")
        for j in self.joints:
            for problem in j.problems():
                raise ValueError(f"{where}: joint {j.name!r}: {problem}")
        names = [j.name for j in self.joints]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"{where}: field 'joints' repeats joint name(s) {dup}")
        return self

    @property
    def tip_width(self) -> float:
        """Width at the tip (``width_tip``, or ``width_base`` when that is unset)."""
        return self.width_base if self.width_tip is None else self.width_tip


class ArticulatedSpec(BaseModel):
    """A validated kinematic tree of planar links.

    Parameters
    ----------
    name : str
        Name of the object.
    links : list of LinkSpec
        The links; any order (parents need not come first).
    joint_order : list of str or None
        Column order of the joint-angle vector; a permutation of all joint names. ``None``: the
        order in which joints appear in ``links``.
    end_effectors : list of str
        Names of links whose tips are the object's end effectors (fingertips, hands, feet).
    description : str
        Free text.

    Raises
    ------
    pydantic.ValidationError
        (a ``ValueError``) naming the link and field: unknown parent, cycle, non-positive
        length, negative width, limits with min > max, duplicate names, ...
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    links: tuple[LinkSpec, ...]
    joint_order: tuple[str, ...] | None = None
    end_effectors: tuple[str, ...] = ()
    description: str = ""

    @model_validator(mode="after")
    def _check_tree(self) -> ArticulatedSpec:
        if not self.links:
            raise ValueError(f"spec {self.name!r}: field 'links' is empty")
        names = [link.name for link in self.links]
        seen: set[str] = set()
        for n in names:
            if n in seen:
                raise ValueError(f"link {n!r}: field 'name' is used by more than one link")
            seen.add(n)
        parent = {link.name: link.parent for link in self.links}
        for link in self.links:
            if link.parent is not None and link.parent not in parent:
                raise ValueError(
                    f"link {link.name!r}: field 'parent' names {link.parent!r}, which is not a "
                    f"link of this spec (links: {', '.join(names)})"
                )
        for link in self.links:
            chain = [link.name]
            p = link.parent
            while p is not None:
                if p in chain:
                    cycle = " -> ".join([*chain[chain.index(p) :], p])
                    raise ValueError(f"link {link.name!r}: field 'parent' forms a cycle {cycle}")
                chain.append(p)
                p = parent[p]
        joint_owner: dict[str, str] = {}
        for link in self.links:
            for j in link.joints:
                if j.name in joint_owner:
                    raise ValueError(
                        f"link {link.name!r}: field 'joints': joint {j.name!r} is also defined "
                        f"on link {joint_owner[j.name]!r}"
                    )
                joint_owner[j.name] = link.name
        if self.joint_order is not None:
            order = list(self.joint_order)
            missing = [j for j in joint_owner if j not in order]
            unknown = [j for j in order if j not in joint_owner]
            if missing or unknown or len(set(order)) != len(order):
                raise ValueError(
                    f"spec {self.name!r}: field 'joint_order' must list every joint exactly "
                    f"once; missing {missing}, unknown {unknown}"
                )
        for e in self.end_effectors:
            if e not in parent:
                raise ValueError(
                    f"spec {self.name!r}: field 'end_effectors' names {e!r}, which is not a link"
                )
        return self

    # ----------------------------------------------------------------- derived views
    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in column order."""
        if self.joint_order is not None:
            return tuple(self.joint_order)
        return tuple(j.name for link in self.links for j in link.joints)

    @property
    def link_names(self) -> tuple[str, ...]:
        """Link names, parents before children (spec order where the tree allows)."""
        index = {link.name: i for i, link in enumerate(self.links)}
        return tuple(nx.lexicographical_topological_sort(self.graph, key=index.__getitem__))

    @property
    def graph(self) -> nx.DiGraph:
        """The tree as a ``networkx.DiGraph``: edges parent -> child.

        Node attributes: ``link`` (the :class:`LinkSpec`); edge attributes: ``joints`` (tuple
        of joint names of the child).
        """
        g = nx.DiGraph(name=self.name)
        for link in self.links:
            g.add_node(link.name, link=link)
        for link in self.links:
            if link.parent is not None:
                g.add_edge(link.parent, link.name, joints=tuple(j.name for j in link.joints))
        return g

    def link(self, name: str) -> LinkSpec:
        """The link called ``name``; ``KeyError`` listing the known links otherwise."""
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f"no link {name!r} in spec {self.name!r}; links: {self.link_names}")

    def joint_limits(self) -> dict[str, tuple[float, float]]:
        """``{joint name: (min, max)}`` in degrees."""
        return {j.name: j.limits for link in self.links for j in link.joints}

    # ----------------------------------------------------------------- YAML
    def to_yaml(self) -> str:
        """The spec as YAML text (reloads to an equal spec with :meth:`from_yaml`)."""
        data = self.model_dump(mode="json", exclude_defaults=True)
        return yaml.safe_dump(data, sort_keys=False)

    @classmethod
    def from_yaml(cls, text: str, source: str = "<string>") -> ArticulatedSpec:
        """Parse and validate YAML text; errors are :class:`SpecError` naming ``source``."""
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise SpecError(f"{source}: not valid YAML: {exc}") from None
        if not isinstance(data, dict):
            raise SpecError(f"{source}: expected a mapping with 'name' and 'links' at top level")
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            msgs = "; ".join(
                f"{'.'.join(str(p) for p in e['loc']) or 'spec'}: {e['msg']}" for e in exc.errors()
            )
            raise SpecError(f"{source}: invalid articulated spec: {msgs}") from None


def register_spec(name: str, builder: Callable[[], ArticulatedSpec]) -> None:
    """Make ``load_spec(name)`` return ``builder()``: a spec built in code, known by name.

    :mod:`hand.model.cardboard` registers ``"hand"`` (:func:`hand.cardboard_hand`) when
    :mod:`hand.model` is imported; this module itself knows no object.

    Parameters
    ----------
    name : str
        The name :func:`load_spec` accepts; it takes precedence over a shipped YAML file of
        the same name, and a later registration of the name replaces an earlier one.
    builder : callable
        Called with no arguments, returns an :class:`ArticulatedSpec`.

    Raises
    ------
    ValueError
        ``name`` is not a non-empty string.
    TypeError
        ``builder`` is not callable.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"spec name must be a non-empty string, got {name!r}")
    if not callable(builder):
        raise TypeError(f"builder must be callable, got {type(builder).__name__}")
    _BUILDERS[name] = builder


def load_spec(name_or_path: str | Path) -> ArticulatedSpec:
    """Load a spec by name (registered or shipped) or from a YAML path.

    Parameters
    ----------
    name_or_path : str or Path
        A registered name (:func:`register_spec`; ``"hand"`` is the default
        :func:`hand.cardboard_hand`), a shipped spec name such as ``"figure2d"`` (file
        ``hand/specs/figure2d.yaml``), or a path to a YAML file.

    Raises
    ------
    FileNotFoundError
        Neither a shipped spec nor an existing file.
    SpecError
        The file is not a valid spec.
    """
    builder = _BUILDERS.get(str(name_or_path))
    if builder is not None:
        return builder()
    path = Path(name_or_path)
    shipped = SPEC_DIR / f"{name_or_path}.yaml"
    if not path.is_file() and shipped.is_file():
        path = shipped
    if not path.is_file():
        known = sorted(p.stem for p in SPEC_DIR.glob("*.yaml"))
        raise FileNotFoundError(
            f"spec {str(name_or_path)!r}: no such file and no shipped spec of that name "
            f"(shipped: {', '.join([*sorted(_BUILDERS), *known])})"
        )
    return ArticulatedSpec.from_yaml(path.read_text(), source=str(path))


def save_spec(spec: ArticulatedSpec, path: str | Path) -> Path:
    """Write ``spec`` as YAML to ``path`` and return the path."""
    path = Path(path)
    path.write_text(spec.to_yaml())
    return path
