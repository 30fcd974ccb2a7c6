"""MkDocs hooks of the handsmc docs (loaded by ``hooks:`` in mkdocs.yml).

* ``on_config``: drops the Results page from the nav while ``docs/results.md`` (written by the
  paper-comparison benchmark) does not exist yet, so a fresh clone still builds strictly.
* ``on_files``: generates the API reference pages ``api/smc.md``, ``api/hand.md`` and
  ``api/experiments.md`` from the packages themselves (read statically with griffe, nothing is
  imported): each page is the package docstring, a table of the package's ``__all__`` names
  linking to their definitions, and one mkdocstrings section per public module. A module added
  to a package therefore appears in the reference without editing the docs.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File

sys.path.insert(0, str(Path(__file__).parent))
import api_model  # noqa: E402

log = logging.getLogger("mkdocs.hooks.handsmc")

RESULTS = "results.md"


def _drop(nav: list[Any], page: str) -> list[Any]:
    out = []
    for item in nav:
        if isinstance(item, dict):
            ((title, value),) = item.items()
            if value == page:
                continue
            if isinstance(value, list):
                item = {title: _drop(value, page)}
        elif item == page:
            continue
        out.append(item)
    return out


def on_config(config: Any, **kwargs: Any) -> Any:
    """Hide the Results page until docs/results.md exists."""
    if not (Path(config["docs_dir"]) / RESULTS).is_file() and config["nav"]:
        log.info("docs/%s not written yet (benchmarks/paper_comparison.py): not in nav", RESULTS)
        config["nav"] = _drop(config["nav"], RESULTS)
    return config


def on_files(files: Any, config: Any, **kwargs: Any) -> Any:
    """Add the generated API reference pages."""
    root = Path(config["config_file_path"]).parent
    for package in api_model.PACKAGES:
        text = api_model.package_page(package, root)
        files.append(File.generated(config, f"api/{package}.md", content=text))
    return files
