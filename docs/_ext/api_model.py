"""The public API of ``smc``, ``hand`` and ``experiments`` as the docs see it.

Shared by the MkDocs hook that writes the API reference pages and by tests/test_docs.py,
which asserts that every public name is documented. Everything is read statically with griffe
(the library mkdocstrings uses), with :mod:`griffe_handsmc` applied, so what the test checks
is exactly what the site renders.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import griffe

sys.path.insert(0, str(Path(__file__).parent))
from griffe_handsmc import PACKAGES, HandsmcDocs  # noqa: E402

__all__ = ["PACKAGES", "load_packages", "public_modules", "exported", "package_page"]

_CACHE: dict[str, Any] = {}


def load_packages(root: str | Path) -> dict[str, Any]:
    """The three packages as griffe modules, loaded from the source tree at ``root``."""
    key = str(Path(root).resolve())
    if key not in _CACHE:
        loader = griffe.GriffeLoader(
            extensions=griffe.load_extensions(HandsmcDocs()),
            search_paths=[key],
            docstring_parser=griffe.Parser.numpy,
            allow_inspection=False,
        )
        for name in PACKAGES:
            if name not in loader.modules_collection.members:  # loading twice would re-parse
                loader.load(name)
        loader.resolve_aliases(implicit=False, external=False)
        _CACHE[key] = {name: loader.modules_collection.members[name] for name in PACKAGES}
    return _CACHE[key]


def public_modules(module: Any) -> Iterator[Any]:
    """``module`` and its public submodules, recursively (no ``_private`` path segment)."""
    yield module
    for name in sorted(module.modules):
        sub = module.members[name]
        if not name.startswith("_") and not sub.is_alias:
            yield from public_modules(sub)


def exported(module: Any) -> list[tuple[str, Any]]:
    """``(name, object)`` of every public name of ``module``: its ``__all__`` in order, or,
    without ``__all__``, the names it defines that do not start with an underscore."""
    if module.exports is not None:
        names = [n if isinstance(n, str) else n.name for n in module.exports]
    else:
        names = [
            n
            for n, m in module.members.items()
            if not n.startswith("_") and not m.is_alias and not m.is_module
        ]
    out = []
    for name in names:
        try:
            obj = module.members[name]
        except KeyError:
            raise KeyError(
                f"{module.path}.__all__ lists {name!r}, which it does not define"
            ) from None
        out.append((name, obj.final_target if obj.is_alias else obj))
    return out


def _summary(obj: Any) -> str:
    text = obj.docstring.value.strip() if obj.docstring else ""
    first = text.split("\n\n", 1)[0].replace("\n", " ").replace("|", "\\|")
    return first


def _rendered_in_module(obj: Any) -> bool:
    return not any(part.startswith("_") for part in obj.module.path.split("."))


def package_page(package: str, root: str | Path) -> str:
    """The Markdown of the API page of ``package``."""
    pkg = load_packages(root)[package]
    lines = [
        f"::: {package}",
        "    options:",
        "      members: false",
        "      heading_level: 1",
        "",
        "*Generated from the docstrings by mkdocstrings (see `docs/_ext/hooks.py`).*",
        "",
    ]
    names = exported(pkg)
    direct = []
    if names:
        lines += [f"## Names exported by `{package}`", "", "| name | summary |", "|---|---|"]
        for name, obj in names:
            if _rendered_in_module(obj):
                lines.append(f"| [`{package}.{name}`][{obj.path}] | {_summary(obj)} |")
            else:
                direct.append(name)
                lines.append(f"| [`{package}.{name}`][{package}.{name}] | {_summary(obj)} |")
        lines.append("")
    for name in direct:
        lines += [f"::: {package}.{name}", "    options:", "      heading_level: 3", ""]
    for module in public_modules(pkg):
        if module is pkg:
            continue
        lines += [f"::: {module.path}", ""]
    return "\n".join(lines)
