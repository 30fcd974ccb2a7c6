"""Reading experiment files: YAML, ``--set`` overrides, readable errors, hashing, dumping.

Errors name the file (and line, when the field is in the file), the field path and the
allowed values::

    invalid experiment config bad.yaml:
      bad.yaml:7: methods[0].n_partcles: unknown field; allowed: name, state_space, ...

Examples
--------
>>> from experiments.loading import parse_override
>>> parse_override("methods.*.n_particles=200")
('methods.*.n_particles', 200)
"""

from __future__ import annotations

import copy
import hashlib
import json
import re
import types
import typing
from collections.abc import Iterable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from experiments.config import METHOD_PATH_FIELDS, PACKAGE_SCHEME, PATH_FIELDS, ExperimentConfig
from experiments.errors import ConfigError, RegistryError
from experiments.registry import Registry

__all__ = [
    "load_config",
    "load_config_text",
    "config_from_dict",
    "parse_override",
    "split_key",
    "apply_overrides",
    "select_methods",
    "dump_config",
    "config_hash",
    "resolve_package_path",
    "builtin_config_path",
]

_FLOAT_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


# -- overrides ------------------------------------------------------------------------------
def parse_override(text: str) -> tuple[str, Any]:
    """Split ``"dotted.key=value"``; the value is parsed as YAML (numbers, lists, booleans).

    Raises
    ------
    ConfigError
        When there is no ``=`` or the key is empty.
    """
    key, eq, raw = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise ConfigError(
            f"bad override {text!r}: expected dotted.key=value (e.g. sequence.n_frames=50)",
            source="--set",
        )
    return key, _parse_value(raw)


def _parse_value(raw: str) -> Any:
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        return raw
    if isinstance(value, str) and _FLOAT_RE.match(value.strip()):
        return float(value)  # YAML 1.1 reads "1e3" as a string
    return value


def _step_into(node: Any, part: str, path: str, create: bool) -> list[tuple[Any, Any]]:
    """Containers and keys addressed by ``part`` inside ``node``: ``[(container, key), ...]``."""
    if isinstance(node, list):
        if part == "*":
            return [(node, i) for i in range(len(node))]
        if re.fullmatch(r"-?\d+", part):
            i = int(part)
            if not -len(node) <= i < len(node):
                raise ConfigError(f"override {path!r}: index {i} out of range (length {len(node)})")
            return [(node, i)]
        hits = [i for i, v in enumerate(node) if isinstance(v, Mapping) and v.get("name") == part]
        if not hits:
            names = [v.get("name") for v in node if isinstance(v, Mapping)]
            raise ConfigError(
                f"override {path!r}: no entry named {part!r}; names: "
                f"{', '.join(str(n) for n in names) or '(none)'}",
                source="--set",
            )
        return [(node, i) for i in hits]
    if isinstance(node, dict):
        if part == "*":
            return [(node, k) for k in list(node)]
        if part not in node and create:
            node[part] = {}
        return [(node, part)]
    raise ConfigError(
        f"override {path!r}: cannot descend into {type(node).__name__} value {node!r} at {part!r}",
        source="--set",
    )


def split_key(key: str) -> list[str]:
    """The parts of a dotted override key; ``a[3].b`` and ``a[*]`` index lists like ``a.3.b``.

    Examples
    --------
    >>> split_key("methods[4].n_particles")
    ['methods', '4', 'n_particles']
    >>> split_key("methods.*.proposal.params.sigma")
    ['methods', '*', 'proposal', 'params', 'sigma']

    Raises
    ------
    ConfigError
        For an empty part (``a..b``) or an unclosed bracket.
    """
    text = re.sub(r"\[([^\[\]]*)\]", r".\1", key.strip())
    parts = text.split(".")
    if "[" in text or "]" in text or any(not p.strip() for p in parts):
        raise ConfigError(
            f"bad override key {key!r}: expected dotted.key, with list entries as .3, [3], "
            ".name or .* (e.g. methods[0].n_particles)",
            source="--set",
        )
    return [p.strip() for p in parts]


def apply_overrides(
    data: dict[str, Any],
    overrides: Iterable[tuple[str, Any]],
    applied: list[tuple[Any, ...]] | None = None,
) -> dict[str, Any]:
    """Apply ``(dotted_key, value)`` overrides to a raw config mapping (a modified copy).

    Path parts address mapping keys, list indices, list entries by their ``name`` (``methods.
    manifold_is.n_particles``) or every entry (``*``). A plug-in given by bare name is expanded
    to ``{name, params}`` when an override descends into it. ``applied``, when given, receives
    the concrete location (keys and list indices) of every value set.
    """
    out = copy.deepcopy(data)
    for key, value in overrides:
        parts = split_key(key)
        nodes: list[tuple[Any, tuple[Any, ...]]] = [(out, ())]
        for depth, part in enumerate(parts):
            last = depth == len(parts) - 1
            nxt: list[tuple[Any, Any, tuple[Any, ...]]] = []
            for node, loc in nodes:
                nxt.extend((c, k, (*loc, k)) for c, k in _step_into(node, part, key, create=True))
            if last:
                for cont, k, loc in nxt:
                    cont[k] = copy.deepcopy(value)
                    if applied is not None:
                        applied.append(loc)
                break
            nodes = []
            for cont, k, loc in nxt:
                child = cont[k]
                if isinstance(child, str) and parts[depth + 1] in ("name", "params"):
                    child = cont[k] = {"name": child, "params": {}}  # plug-in shorthand
                elif child is None:
                    child = cont[k] = {}
                nodes.append((child, loc))
    return out


# -- errors ---------------------------------------------------------------------------------
def _unwrap(ann: Any) -> list[Any]:
    """The candidate types inside Optional/Union/list/dict annotations."""
    origin = typing.get_origin(ann)
    if origin in (typing.Union, types.UnionType):
        return [t for a in typing.get_args(ann) for t in _unwrap(a)]
    if origin in (list, tuple, Sequence):
        return [t for a in typing.get_args(ann) for t in _unwrap(a)]
    if origin in (dict, Mapping):
        args = typing.get_args(ann)
        return _unwrap(args[1]) if len(args) == 2 else []
    return [ann]


def _model_at(loc: Sequence[Any]) -> type[BaseModel] | None:
    """The config model class at a validation-error location (for listing allowed keys)."""
    current: list[Any] = [ExperimentConfig]
    for part in loc:
        if isinstance(part, int):
            continue
        nxt = []
        for cls in current:
            if isinstance(cls, type) and issubclass(cls, BaseModel) and part in cls.model_fields:
                nxt.extend(_unwrap(cls.model_fields[part].annotation))
        current = nxt
    for cls in current:
        if isinstance(cls, type) and issubclass(cls, BaseModel):
            return cls
    return None


def _loc_text(loc: Sequence[Any]) -> str:
    out = ""
    for p in loc:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _line_of(node: yaml.Node | None, loc: Sequence[Any]) -> int | None:
    """1-based line of the YAML node at ``loc`` (the deepest one that exists)."""
    line = None
    for part in loc:
        if node is None:
            break
        line = node.start_mark.line + 1
        if isinstance(node, yaml.MappingNode):
            found = None
            for k, v in node.value:
                if getattr(k, "value", None) == str(part):
                    found = (k, v)
                    break
            if found is None:
                return line
            line = found[0].start_mark.line + 1
            node = found[1]
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
            node = node.value[part] if 0 <= part < len(node.value) else None
        else:
            return line
    return line


def _problems(
    err: ValidationError, source: str, root: yaml.Node | None, overridden: Sequence[tuple]
) -> list[tuple[str, str, int | None]]:
    rows = []
    for e in err.errors():
        loc = [p for p in e["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
        msg = e["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        if e["type"] == "extra_forbidden":
            model = _model_at(loc[:-1])
            allowed = ", ".join(model.model_fields) if model else "?"
            msg = f"unknown field {loc[-1]!r}; allowed fields: {allowed}"
        elif e["type"] == "missing":
            msg = "field required"
        elif "input" in e and e["type"] not in ("value_error", "assertion_error"):
            got = e["input"]
            if not isinstance(got, dict | list) or len(repr(got)) < 60:
                msg = f"{msg} (got {got!r})"
        path = _loc_text(loc)
        # an override set this field, or a container holding it, or a value inside it
        if any(tuple(loc[: len(o)]) == o or tuple(o[: len(loc)]) == tuple(loc) for o in overridden):
            msg += " [from --set]"
        rows.append((path, msg, _line_of(root, loc)))
    return rows


def _raise_config_error(
    err: ValidationError, source: str, root: yaml.Node | None, overridden: Sequence[tuple]
) -> typing.NoReturn:
    rows = _problems(err, source, root, overridden)
    lines = [f"invalid experiment config {source}:"]
    for path, msg, line in rows:
        where = f"{source}:{line}: " if line is not None else ""
        lines.append(f"  {where}{path or '(top level)'}: {msg}")
    raise ConfigError("\n".join(lines), source=source, problems=[(p, m) for p, m, _ in rows])


# -- loading --------------------------------------------------------------------------------
def _resolve_file_paths(data: dict[str, Any], base_dir: Path) -> None:
    """Make the file's relative paths absolute against the file's folder (in place)."""

    def fix(v: Any) -> Any:
        if isinstance(v, str) and not v.startswith(PACKAGE_SCHEME) and not Path(v).is_absolute():
            return str((base_dir / Path(v).expanduser()).resolve())
        return v

    def fix_at(root: Any, dotted: str) -> None:
        head, _, leaf = dotted.rpartition(".")
        node: Any = root
        for part in head.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and leaf in node:
            node[leaf] = fix(node[leaf])

    for dotted in PATH_FIELDS:
        fix_at(data, dotted)
    for method in data.get("methods") or []:
        for dotted in METHOD_PATH_FIELDS:
            fix_at(method, dotted)
    grid = data.get("grid")
    if isinstance(grid, dict):
        for key, values in grid.items():
            if key in PATH_FIELDS and isinstance(values, list):
                grid[key] = [fix(v) for v in values]


def config_from_dict(
    data: Mapping[str, Any],
    source: str = "<dict>",
    overrides: Iterable[str | tuple[str, Any]] = (),
    registry: Registry | None = None,
    base_dir: str | Path | None = None,
    _root: yaml.Node | None = None,
) -> ExperimentConfig:
    """Validate a raw mapping (after ``overrides``) into an :class:`ExperimentConfig`.

    Raises
    ------
    ConfigError
        Naming ``source``, each bad field path and what is allowed.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"invalid experiment config {source}: the top level must be a mapping of "
            f"fields, got {type(data).__name__}",
            source=source,
        )
    pairs = [parse_override(o) if isinstance(o, str) else tuple(o) for o in overrides]
    applied: list[tuple[Any, ...]] = []
    raw = apply_overrides(dict(data), pairs, applied)
    ctx = {"registry": registry, "base_dir": base_dir}
    try:
        return ExperimentConfig.model_validate(raw, context=ctx)
    except ValidationError as err:
        _raise_config_error(err, source, _root, applied)
    except RegistryError as err:  # raised outside a field validator (e.g. a bad entry point)
        raise ConfigError(f"invalid experiment config {source}: {err}", source=source) from err


def load_config_text(
    text: str,
    source: str = "<text>",
    overrides: Iterable[str | tuple[str, Any]] = (),
    registry: Registry | None = None,
    base_dir: str | Path | None = None,
) -> ExperimentConfig:
    """Parse YAML (or JSON) ``text`` and validate it; see :func:`config_from_dict`."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"{source}:{mark.line + 1}" if mark is not None else source
        problem = getattr(err, "problem", None) or str(err)
        raise ConfigError(f"{where}: not valid YAML: {problem}", source=source) from None
    if data is None:
        raise ConfigError(f"invalid experiment config {source}: the file is empty", source=source)
    if isinstance(data, dict) and base_dir is not None:
        _resolve_file_paths(data, Path(base_dir))
    return config_from_dict(data, source, overrides, registry, None, _root=root)


def load_config(
    path: str | Path,
    overrides: Iterable[str | tuple[str, Any]] = (),
    registry: Registry | None = None,
) -> ExperimentConfig:
    """Load and validate an experiment file.

    Parameters
    ----------
    path
        A YAML or JSON file, or the name of a built-in config (``"demo"``,
        ``"paper_comparison"``; see :func:`builtin_config_path`).
    overrides
        ``"dotted.key=value"`` strings or ``(key, value)`` pairs applied before validation.
        Relative paths in the file resolve against its folder; in overrides, against the
        current directory.
    registry
        The plug-in registry (default: the process-wide one).

    Returns
    -------
    ExperimentConfig

    Raises
    ------
    ConfigError
        If the file is missing, not YAML, or invalid (naming the file, line, field and the
        allowed values).
    """
    p = Path(path)
    if not p.exists():
        p = builtin_config_path(str(path)) or p
    if not p.is_file():
        raise ConfigError(f"experiment file {str(path)!r} not found", source=str(path))
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"cannot read experiment file {str(p)!r}: {err}", source=str(p)) from err
    return load_config_text(text, str(p), overrides, registry, base_dir=p.parent.resolve())


def builtin_config_path(name: str) -> Path | None:
    """Path of a config shipped in ``experiments/configs`` (``"demo"`` or ``"demo.yaml"``)."""
    stem = name[:-5] if name.endswith(".yaml") else name
    if "/" in stem or "\\" in stem:
        return None
    candidate = Path(str(resources.files("experiments") / "configs" / f"{stem}.yaml"))
    return candidate if candidate.is_file() else None


def resolve_package_path(path: str) -> Path:
    """A real filesystem path for ``path``, expanding ``package://pkg/rel/path``.

    Raises
    ------
    FileNotFoundError
        Naming the path, when nothing is there.
    """
    if path.startswith(PACKAGE_SCHEME):
        pkg, _, rel = path[len(PACKAGE_SCHEME) :].partition("/")
        try:
            p = Path(str(resources.files(pkg) / rel))
        except ModuleNotFoundError:
            raise FileNotFoundError(f"{path!r}: no installed package {pkg!r}") from None
    else:
        p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{path!r}: no such file or folder")
    return p


def select_methods(config: ExperimentConfig, names: Iterable[str] | None) -> ExperimentConfig:
    """A copy of ``config`` keeping only the named methods, in the given order.

    Raises
    ------
    ConfigError
        For a name that is not a method of the config (listing the ones that are).
    """
    if names is None:
        return config
    wanted = [n.strip() for n in names if n.strip()]
    known = [m.name for m in config.methods]
    bad = [n for n in wanted if n not in known]
    if bad or not wanted:
        raise ConfigError(
            f"--methods: unknown method(s) {', '.join(bad) or '(none given)'}; "
            f"methods of this config: {', '.join(known)}"
        )
    return config.model_copy(update={"methods": [config.method(n) for n in wanted]})


def dump_config(config: ExperimentConfig) -> str:
    """The fully resolved config as YAML (every default and plug-in parameter written out)."""
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False, allow_unicode=True)


#: Settings added after configs were first hashed, with the value that keeps the old
#: behaviour: ``(section, key) -> value``. A top-level section by its name, a method's own
#: fields as ``"method"``, a plug-in's parameter as ``"role.name"``.
LATER_DEFAULTS: dict[tuple[str, str], Any] = {
    ("motion_model", "name"): "default",
    ("method", "smoother"): None,
    ("method", "motion_model"): None,
    ("update.tempered", "chain_length"): None,
    ("likelihood.edge_silhouette", "natural_prior_adapt"): 0.0,
    ("likelihood.edge_silhouette", "natural_prior_adapt_within"): None,
    ("likelihood.edge_silhouette", "natural_prior_adapt_frames"): 30.0,
    ("likelihood.edge_silhouette", "natural_prior_dof"): None,
    ("proposal.manifold", "anchor"): "manifold",
    ("proposal.manifold", "defensive"): "random_walk",
    ("likelihood.edge_silhouette", "silhouette.rasterise"): False,
    ("likelihood.silhouette", "rasterise"): False,
}


def _drop_later(section: str, values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``values`` without the later defaults at their old value; a nested parameter group
    (e.g. the edge + silhouette likelihood's ``silhouette``) as ``"group.key"``."""
    out = {}
    for k, v in values.items():
        key = prefix + k
        if isinstance(v, dict):
            out[k] = _drop_later(section, v, key + ".")
        elif LATER_DEFAULTS.get((section, key), ...) != v:
            out[k] = v
    return out


def _without_later_defaults(method: Any) -> Any:
    """A method's dump without the :data:`LATER_DEFAULTS` that are at their old value."""
    if not isinstance(method, dict):
        return method
    out = _drop_later("method", method)
    for role in ("initial", "prior", "proposal", "likelihood", "resampler", "update"):
        spec = out.get(role)
        if not (isinstance(spec, dict) and isinstance(spec.get("params"), dict)):
            continue
        out[role] = {**spec, "params": _drop_later(f"{role}.{spec.get('name')}", spec["params"])}
    return out


def config_hash(config: ExperimentConfig | Mapping[str, Any], length: int = 16) -> str:
    """A stable hash of everything that determines results.

    ``name``, ``description``, ``output`` and ``grid`` are left out: they change where and how
    results are shown, not what they are. The settings in :data:`LATER_DEFAULTS` are left
    out while they have the value that reproduces the behaviour before they existed, so
    configs written before them keep their hash (and sweeps stay resumable). Settings added
    before that table existed are not in it: they changed the hash when they came.
    """
    data = config.model_dump(mode="json") if isinstance(config, BaseModel) else dict(config)
    for k in ("name", "description", "output", "grid"):
        data.pop(k, None)
    for k, v in data.items():
        if k != "methods" and isinstance(v, dict):
            data[k] = _drop_later(k, v)
    if isinstance(data.get("methods"), list):
        data["methods"] = [_without_later_defaults(m) for m in data["methods"]]
    blob = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:length]
