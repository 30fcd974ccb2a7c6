"""Griffe extension used by the docs build and by tests/test_docs.py.

The project's docstrings are numpy style with Sphinx roles (``:class:`smc.ParticleFilter```)
and module constants documented by ``#:`` comments (the Sphinx convention). Griffe, which
mkdocstrings uses to read the source without importing it, understands neither, so this
extension

* turns a ``#:`` comment block right above a module or class attribute into its docstring;
* leaves undocumented ``__repr__``-like special methods out of the reference;
* rewrites every Sphinx role into Markdown: a cross-reference when the target is a public,
  rendered object of ``smc``, ``hand`` or ``experiments`` (so the link cannot dangle under
  ``mkdocs build --strict``), inline code otherwise (``numpy.ndarray``, private helpers).

It is loaded from ``mkdocs.yml`` (``extensions: [docs/_ext/griffe_handsmc.py:HandsmcDocs]``).
"""

from __future__ import annotations

import re
from typing import Any

import griffe

PACKAGES = ("smc", "hand", "experiments")

_ROLE = re.compile(r":(?:py:)?(class|func|meth|mod|attr|data|exc|obj|const|type):`(~?)([^`<>]+?)`")


def _is_rendered(obj: Any) -> bool:
    """Whether the API pages render ``obj`` (public at every level, inside our packages)."""
    if obj.path.split(".")[0] not in PACKAGES:
        return False
    node = obj
    while node is not None:
        if node.name.startswith("_") and not (node.name.startswith("__") and node.is_module):
            return False
        if node.parent is not None and not node.is_public:
            return False
        node = node.parent
    return True


def _lookup(collection: Any, path: str) -> Any | None:
    try:
        obj = collection.get_member(path)
    except Exception:  # noqa: BLE001 - missing member, unresolvable alias, ...
        return None
    try:
        return obj.final_target if obj.is_alias else obj
    except Exception:  # noqa: BLE001 - alias to something not loaded (numpy, ...)
        return None


def _scopes(obj: Any) -> list[str]:
    """Paths against which a relative role target is tried, nearest first."""
    scopes = []
    node = obj
    while node is not None:
        if not node.is_function and not node.is_attribute:
            scopes.append(node.path)
        node = node.parent
    return scopes


def resolve_role(collection: Any, obj: Any, target: str) -> Any | None:
    """The rendered object a role target written in ``obj``'s docstring refers to, or None."""
    target = target.strip().removesuffix("()")
    candidates = [target] + [f"{s}.{target}" for s in _scopes(obj)]
    candidates += [f"{p}.{target}" for p in PACKAGES]
    for cand in candidates:
        found = _lookup(collection, cand)
        if found is not None and _is_rendered(found):
            return found
    return None


def convert_roles(text: str, collection: Any, obj: Any) -> str:
    """``text`` with every Sphinx role replaced by a Markdown cross-reference or inline code."""

    def repl(m: re.Match[str]) -> str:
        tilde, target = m.group(2), m.group(3).strip()
        shown = target.rsplit(".", 1)[-1] if tilde else target
        found = resolve_role(collection, obj, target)
        if found is None:
            return f"`{shown}`"
        return f"[`{shown}`][{found.path}]"

    return _ROLE.sub(repl, text)


def comment_docstring(attr: Any) -> str | None:
    """The ``#:`` comment block right above ``attr``'s assignment, or None."""
    try:
        lines = attr.lines_collection[attr.filepath]
    except Exception:  # noqa: BLE001
        return None
    i = (attr.lineno or 0) - 2
    block: list[str] = []
    while i >= 0 and lines[i].strip().startswith("#:"):
        block.insert(0, lines[i].strip()[2:].strip())
        i -= 1
    return "\n".join(block) or None


def _walk(obj: Any):
    yield obj
    for member in obj.members.values():
        if member.is_alias:
            continue
        yield from _walk(member)


#: Undocumented special methods left out of the reference (they would show as bare signatures).
HIDDEN_SPECIALS = ("__repr__", "__str__", "__eq__", "__ne__", "__hash__", "__post_init__")


def process(pkg: Any, collection: Any) -> None:
    """Apply the fixes to every object of the package ``pkg``."""
    for obj in list(_walk(pkg)):
        if obj.is_class:
            for name in HIDDEN_SPECIALS:
                member = obj.members.get(name)
                if member is not None and not member.is_alias and member.docstring is None:
                    del obj.members[name]
        if obj.is_attribute and obj.docstring is None:
            text = comment_docstring(obj)
            if text:
                obj.docstring = griffe.Docstring(text, lineno=obj.lineno, parent=obj)
        if obj.docstring is not None and ":" in obj.docstring.value:
            obj.docstring.value = convert_roles(obj.docstring.value, collection, obj)


class HandsmcDocs(griffe.Extension):
    """Runs :func:`process` on every loaded package of ``smc``, ``hand`` and ``experiments``.

    Cross-package references (``hand`` docstrings naming ``smc`` classes) need the sibling
    packages loaded first, so the first package to finish loading pulls in the others (their
    own events are queued meanwhile) and then every queued package is processed. Processing
    is idempotent, so a package loaded twice is simply processed again.
    """

    def __init__(self) -> None:
        self._busy = False
        self._pending: list[Any] = []

    def on_package(self, *, pkg: Any, loader: Any, **kwargs: Any) -> None:
        """Queue ``pkg``; unless already busy, load missing siblings and process the queue."""
        if pkg.name not in PACKAGES:
            return
        self._pending.append(pkg)
        if self._busy:
            return
        self._busy = True
        try:
            for name in PACKAGES:
                if name not in loader.modules_collection.members:
                    try:
                        loader.load(name)
                    except Exception:  # noqa: BLE001 - a package not installed: skip it
                        continue
            while self._pending:
                process(self._pending.pop(0), loader.modules_collection)
        finally:
            self._busy = False
