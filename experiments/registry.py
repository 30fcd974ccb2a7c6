"""The plug-in registry: every proposal, prior, likelihood, resampler and initial distribution
an experiment file can name.

A plug-in is any callable (usually a class) that builds the object the particle filter
needs. It is known by a *role* and a *name*:

- built-in plug-ins register themselves by short names (``"systematic"``, ``"manifold"``, ...);
- a user's plug-in needs no edit of the project: name it in the experiment file by its import
  path (``"mypkg.module:MyProposal"``), or publish it under the entry point group
  ``handsmc.plugins`` (entry point name ``"<role>.<name>"``, value ``"mypkg.module:MyProposal"``;
  or a name without a role whose value is a ``register(registry)`` function).

An experiment file is data people share, so it must not be able to run code: an import path
must resolve to a *class* that implements its role's interface (:data:`ROLE_METHODS`),
checked on the class before anything is called; a function, a module or any other callable
is refused, and standard-library modules (``"os:system"``) are not even imported.
Entry-point plug-ins, installed by the user, are trusted and may be factories.

Parameters are typed. A plug-in may carry a pydantic model in a ``Params`` attribute; otherwise
a model is built from its signature (annotations and defaults). Constructor arguments whose
names are in :data:`CONTEXT_NAMES` are not parameters: the runner injects them (the state
space, the articulated model, the natural-motion model, ...).

Examples
--------
>>> from experiments.registry import Registry
>>> reg = Registry(builtins=False)
>>> class Jitter:
...     def __init__(self, scale: float = 1.0):
...         self.scale = scale
>>> _ = reg.register("proposal", "jitter", Jitter)
>>> reg.validate_params("proposal", "jitter", {})
{'scale': 1.0}
"""

from __future__ import annotations

import importlib
import inspect
import sys
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError, create_model

from experiments.errors import RegistryError
from experiments.plugins import register_builtins

__all__ = [
    "ROLES",
    "ROLE_METHODS",
    "CONTEXT_NAMES",
    "ENTRY_POINT_GROUP",
    "PluginEntry",
    "check_plugin_class",
    "Registry",
    "default_registry",
    "register_plugin",
]

#: The plug-in roles, one per argument of :class:`smc.ParticleFilter`.
ROLES: tuple[str, ...] = ("initial", "prior", "proposal", "likelihood", "resampler", "update")

#: The methods a class named by an import path must define for each role (the interface of
#: :mod:`smc.interfaces`, or :class:`smc.Update` for ``"update"``). Checked on the class,
#: before it is instantiated or anything else is called.
ROLE_METHODS: dict[str, tuple[str, ...]] = {
    "initial": ("sample",),
    "prior": ("sample",),
    "proposal": ("propose",),
    "likelihood": ("log_likelihood",),
    "resampler": ("__call__",),
    "update": ("update",),
}

_ROLE_INTERFACE = {
    "initial": "smc.Initial",
    "prior": "smc.TransitionPrior",
    "proposal": "smc.Proposal",
    "likelihood": "smc.Likelihood",
    "resampler": "smc.Resampler",
    "update": "smc.Update",
}

#: Constructor arguments the runner supplies itself (never read from the experiment file).
CONTEXT_NAMES: tuple[str, ...] = (
    "state_space",
    "model",  # the articulated model (the name hand's likelihoods use)
    "articulated_model",
    "motion_model",
    "spec",
    "image_shape",
    "initial_state",
    "dim",
)

#: The entry-point group third-party packages publish plug-ins under.
ENTRY_POINT_GROUP = "handsmc.plugins"


def _format_validation_error(err: ValidationError) -> str:
    parts = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "(params)"
        if e["type"] == "extra_forbidden":
            parts.append(f"unknown parameter {loc!r}")
        elif e["type"] == "missing":
            parts.append(f"{loc}: required")
        else:
            parts.append(f"{loc}: {e['msg']} (got {e.get('input')!r})")
    return "; ".join(parts)


def _params_model_from_signature(
    factory: Callable[..., Any], model_name: str
) -> tuple[type[BaseModel], tuple[str, ...]]:
    """A strict pydantic model of ``factory``'s keyword parameters, and the injected names."""
    target = factory.__init__ if inspect.isclass(factory) else factory
    sig = inspect.signature(factory)
    try:
        hints = typing.get_type_hints(target)
    except Exception:  # unresolvable annotations: fall back to Any, still check names
        hints = {}
    fields: dict[str, Any] = {}
    inject: list[str] = []
    for pname, p in sig.parameters.items():
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) or pname == "self":
            continue
        if pname in CONTEXT_NAMES:
            inject.append(pname)
            continue
        ann = hints.get(pname, Any)
        default = ... if p.default is p.empty else p.default
        fields[pname] = (ann, default)
    cfg = ConfigDict(extra="forbid", arbitrary_types_allowed=True)
    try:
        model = create_model(model_name, __config__=cfg, **fields)
    except Exception:  # an annotation pydantic cannot handle: validate names only
        loose = {k: (Any, d) for k, (_, d) in fields.items()}
        model = create_model(model_name, __config__=cfg, **loose)
    return model, tuple(inject)


@dataclass(frozen=True)
class PluginEntry:
    """One registered plug-in.

    Attributes
    ----------
    role
        One of :data:`ROLES`.
    name
        The name experiment files use.
    factory
        The callable that builds the plug-in: ``factory(**params, **injected)``.
    params_model
        The strict pydantic model of its parameters.
    inject
        The constructor arguments the runner supplies from its context.
    origin
        Where it came from (``"builtin"``, an import path, an entry point).
    """

    role: str
    name: str
    factory: Callable[..., Any]
    params_model: type[BaseModel]
    inject: tuple[str, ...] = ()
    origin: str = "builtin"
    description: str = field(default="", compare=False)

    def validate(self, params: Mapping[str, Any] | None) -> dict[str, Any]:
        """Validate ``params`` and return them fully resolved (defaults filled, JSON-able).

        Raises
        ------
        ValueError
            Naming each bad parameter and what was expected.
        """
        try:
            model = self.params_model.model_validate(dict(params or {}))
        except ValidationError as err:
            allowed = ", ".join(self.params_model.model_fields) or "(none)"
            raise ValueError(
                f"bad params for {self.role} {self.name!r}: {_format_validation_error(err)} "
                f"(parameters: {allowed})"
            ) from None
        return model.model_dump(mode="json")

    def build(self, params: Mapping[str, Any] | None, context: Mapping[str, Any]) -> Any:
        """Construct the plug-in from validated ``params`` plus the injected ``context``."""
        model = self.params_model.model_validate(dict(params or {}))
        kwargs = {k: getattr(model, k) for k in self.params_model.model_fields}
        for k in self.inject:
            if k not in context:
                raise RegistryError(
                    f"{self.role} {self.name!r} needs {k!r}, which this run does not provide "
                    f"(available: {', '.join(sorted(context))})"
                )
            kwargs[k] = context[k]
        return self.factory(**kwargs)


def _first_paragraph(doc: str) -> str:
    """The docstring's first paragraph as one line (a summary that wraps stays whole)."""
    return " ".join(doc.strip().split("\n\n", 1)[0].split())


class Registry:
    """Plug-ins by role and name.

    Parameters
    ----------
    builtins
        Register the project's built-in plug-ins (lazily, at the first look-up).
    entry_points
        Also load plug-ins published under :data:`ENTRY_POINT_GROUP` (lazily).
    """

    def __init__(self, builtins: bool = True, entry_points: bool = True) -> None:
        self._entries: dict[str, dict[str, PluginEntry]] = {r: {} for r in ROLES}
        self._want_builtins = builtins
        self._want_entry_points = entry_points
        self._loaded = False

    # -- registration -------------------------------------------------------------------
    def register(
        self,
        role: str,
        name: str,
        factory: Callable[..., Any],
        *,
        params_model: type[BaseModel] | None = None,
        inject: tuple[str, ...] | None = None,
        origin: str = "builtin",
        replace: bool = False,
    ) -> PluginEntry:
        """Register ``factory`` as plug-in ``name`` of ``role``.

        Parameters
        ----------
        role
            One of :data:`ROLES`.
        name
            The name experiment files will use.
        factory
            A class or function building the plug-in.
        params_model
            Its parameter model; default: ``factory.Params`` if that is a pydantic model, else
            one derived from the signature.
        inject
            Arguments supplied by the runner; default: the parameters named in
            :data:`CONTEXT_NAMES`.
        origin
            A note on where the plug-in came from, shown in listings.
        replace
            Allow replacing an existing registration of the same name.

        Returns
        -------
        PluginEntry
        """
        self._check_role(role)
        if not callable(factory):
            raise TypeError(f"plug-in {name!r} for role {role!r} must be callable, got {factory!r}")
        if name in self._entries[role] and not replace:
            raise RegistryError(f"{role} {name!r} is already registered")
        own = getattr(factory, "Params", None)
        sig_model, sig_inject = _params_model_from_signature(
            factory, f"{name.replace(':', '_').replace('.', '_')}Params"
        )
        if params_model is None:
            params_model = own if isinstance(own, type) and issubclass(own, BaseModel) else None
        if params_model is None:
            params_model = sig_model
        entry = PluginEntry(
            role=role,
            name=name,
            factory=factory,
            params_model=params_model,
            inject=tuple(sig_inject if inject is None else inject),
            origin=origin,
            description=_first_paragraph(inspect.getdoc(factory) or ""),
        )
        self._entries[role][name] = entry
        return entry

    # -- look-up ------------------------------------------------------------------------
    def get(self, role: str, name: str) -> PluginEntry:
        """The entry of plug-in ``name`` of ``role``; resolves ``"module:attr"`` import paths.

        Raises
        ------
        RegistryError
            For an unknown name (listing the registered ones) or an import path that fails.
        """
        self._check_role(role)
        self._ensure_loaded()
        if name in self._entries[role]:
            return self._entries[role][name]
        if ":" in name:
            obj = _import_object(name)
            check_plugin_class(role, name, obj)
            return self.register(role, name, obj, origin=name)
        known = ", ".join(self.names(role)) or "(none)"
        raise RegistryError(
            f"unknown {role} {name!r}; registered {role}s: {known} "
            f"(or give an import path 'package.module:Object')"
        )

    def names(self, role: str) -> list[str]:
        """Registered names of ``role`` (import-path registrations excluded), sorted."""
        self._check_role(role)
        self._ensure_loaded()
        return sorted(n for n in self._entries[role] if ":" not in n)

    def validate_params(
        self, role: str, name: str, params: Mapping[str, Any] | None
    ) -> dict[str, Any]:
        """Validate the parameters of a plug-in and return them fully resolved."""
        return self.get(role, name).validate(params)

    def build(
        self, role: str, name: str, params: Mapping[str, Any] | None, context: Mapping[str, Any]
    ) -> Any:
        """Build plug-in ``name`` of ``role`` with ``params`` and the runner's ``context``."""
        return self.get(role, name).build(params, context)

    def describe(self) -> dict[str, list[dict[str, Any]]]:
        """Every registered plug-in with its parameters and defaults, by role (for listings)."""
        self._ensure_loaded()
        out: dict[str, list[dict[str, Any]]] = {}
        for role in ROLES:
            rows = []
            for name in self.names(role):
                e = self._entries[role][name]
                params = {}
                for k, f in e.params_model.model_fields.items():
                    v = None if f.is_required() else f.get_default(call_default_factory=True)
                    params[k] = v.model_dump(mode="json") if isinstance(v, BaseModel) else v
                rows.append({"name": name, "params": params, "doc": e.description})
            out[role] = rows
        return out

    @staticmethod
    def params_model_from_signature(
        factory: Callable[..., Any], model_name: str
    ) -> tuple[type[BaseModel], tuple[str, ...]]:
        """A strict pydantic model of ``factory``'s keyword parameters, and the injected names.

        The names in :data:`CONTEXT_NAMES` are injected by the runner, not read from the
        file; the others become the model's fields (typed by the annotations).
        """
        return _params_model_from_signature(factory, model_name)

    # -- internals ----------------------------------------------------------------------
    @staticmethod
    def _check_role(role: str) -> None:
        if role not in ROLES:
            raise RegistryError(
                f"unknown plug-in role {role!r}; expected one of {', '.join(ROLES)}"
            )

    def _ensure_loaded(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        if self._want_builtins:
            register_builtins(self)
        if self._want_entry_points:
            self._load_entry_points()

    def _load_entry_points(self) -> None:
        for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
            try:
                obj = ep.load()
            except Exception as exc:
                raise RegistryError(
                    f"entry point {ep.name!r} = {ep.value!r} of group {ENTRY_POINT_GROUP!r} "
                    f"failed to load: {exc}"
                ) from exc
            role, dot, name = ep.name.partition(".")
            if dot and role in ROLES:
                self.register(role, name, obj, origin=f"entry point {ep.value}", replace=True)
            elif callable(obj):
                obj(self)  # a register(registry) hook
            else:
                raise RegistryError(
                    f"entry point {ep.name!r} of group {ENTRY_POINT_GROUP!r}: name it "
                    f"'<role>.<name>' with role in {', '.join(ROLES)}, or point it at a "
                    f"register(registry) function"
                )


def _defines(cls: type, method: str) -> bool:
    """Whether a class of ``cls``'s MRO other than ``object`` defines a callable ``method``.

    Looked up in the classes' own ``__dict__``: nothing is called, no descriptor runs, and
    the metaclass's ``__call__`` (which every class has) does not count.
    """
    for klass in cls.__mro__:
        if klass is object:
            continue
        attr = vars(klass).get(method)
        if attr is not None:
            return callable(attr) or isinstance(attr, staticmethod | classmethod)
    return False


def check_plugin_class(role: str, path: str, obj: Any) -> None:
    """Refuse an import-path plug-in that is not a class implementing ``role``'s interface.

    Parameters
    ----------
    role
        One of :data:`ROLES`.
    path
        The import path as the experiment file wrote it (for the message).
    obj
        What the path resolved to. Nothing of it is called.

    Raises
    ------
    RegistryError
        Naming the path, what it resolved to and the methods the role needs.
    """
    needs = ROLE_METHODS[role]
    iface = _ROLE_INTERFACE[role]
    listing = ", ".join(needs)
    how = (
        "an experiment file may only name a class by import path, so that a config cannot "
        "run code; publish a factory under the entry point group "
        f"{ENTRY_POINT_GROUP!r} or register it with experiments.register_plugin instead"
    )
    if not inspect.isclass(obj):
        kind = "a module" if inspect.ismodule(obj) else f"a {type(obj).__name__}"
        raise RegistryError(
            f"{role} {path!r} resolves to {kind}, not a class implementing {iface} "
            f"(method(s) {listing}): {how}"
        )
    missing = [m for m in needs if not _defines(obj, m)]
    if missing:
        raise RegistryError(
            f"{role} {path!r} resolves to class {obj.__module__}.{obj.__qualname__}, which does "
            f"not implement {iface}: it has no method {', '.join(missing)} (refused before "
            f"anything was called; {how})"
        )


def _import_object(path: str) -> Any:
    module_name, _, attr = path.partition(":")
    if not module_name or not attr:
        raise RegistryError(f"import path {path!r} must look like 'package.module:Object'")
    top = module_name.split(".", 1)[0]
    if top in sys.stdlib_module_names:
        raise RegistryError(
            f"import path {path!r} names the standard-library module {top!r}: a plug-in "
            "lives in the user's own module, and importing some standard modules has side "
            "effects, so an experiment file may not import them (refused before importing)"
        )
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise RegistryError(
            f"cannot import module {module_name!r} of plug-in {path!r}: {exc}"
        ) from None
    obj: Any = module
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise RegistryError(
                f"module {module_name!r} has no attribute {attr!r} (plug-in {path!r})"
            ) from None
    return obj


_DEFAULT: Registry | None = None


def default_registry() -> Registry:
    """The process-wide registry used when none is given (built-ins and entry points)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = Registry()
    return _DEFAULT


def register_plugin(
    role: str, name: str | None = None, *, params_model: type[BaseModel] | None = None
) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorator registering a class or factory in the default registry.

    Examples
    --------
    >>> from experiments.registry import register_plugin
    >>> @register_plugin("resampler", "always_first_doc_example")
    ... class AlwaysFirst:
    ...     def __call__(self, weights, rng):
    ...         return weights.argmax() + 0 * weights.astype(int)
    """

    def deco(factory: Callable[..., Any]) -> Callable[..., Any]:
        default_registry().register(
            role, name or factory.__name__, factory, params_model=params_model, origin="user"
        )
        return factory

    return deco
