"""The documentation cannot drift from the code.

* ``mkdocs build --strict`` passes (a broken link, reference or page fails), and the API
  reference renders every public name of ``smc``, ``hand`` and ``experiments``;
* every public module, class, function, method and constant has a docstring;
* every ``python`` block of every page runs (per page, in order, in a fresh namespace); every
  ``yaml`` block is a valid experiment config (or spec); every ``handsmc`` command line in a
  ``bash`` block parses with the real CLI;
* every docstring example (``>>>``) of the public modules passes;
* every tutorial script under ``docs/examples`` runs (``HANDSMC_DOCS_QUICK=1``: few frames,
  few particles).

A block that must not run is preceded by the line ``<!-- docs-test: skip -->`` (kept for the
Dask-cluster address example only). Blocks holding only ``--8<--`` snippet includes show
tutorial scripts, which run as scripts.
"""

from __future__ import annotations

import copy
import doctest
import importlib
import os
import pkgutil
import re
import shlex
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLES = DOCS / "examples"
PACKAGES = ("smc", "hand", "experiments")
SKIP_MARKER = "<!-- docs-test: skip -->"
QUICK_ENV = {"HANDSMC_DOCS_QUICK": "1", "MPLBACKEND": "Agg", "NO_MKDOCS_2_WARNING": "1"}

# Pages the docs helper does not own are still checked; these are the pages written by tools.
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_ext" not in p.parts)
SCRIPTS = sorted(p for p in EXAMPLES.glob("*.py") if not p.name.startswith("_"))
# Plug-in modules imported by a tutorial (not tutorials themselves).
LIBRARY_MODULES = {"my_plugins.py"}
# Tutorials that take more than a few seconds even in quick mode (they still run in CI).
SLOW_SCRIPTS = {"dask_sweep.py", "quickstart.py"}


# ---------------------------------------------------------------------------- helpers
@dataclass
class Block:
    """One fenced code block of a Markdown page."""

    page: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    skip: bool

    @property
    def where(self) -> str:
        return f"{_rel(self.page)}:{self.line}"

    @property
    def is_snippet(self) -> bool:
        lines = [ln.strip() for ln in self.code.splitlines() if ln.strip()]
        return bool(lines) and all(ln.startswith("--8<--") for ln in lines)


_FENCE = re.compile(r"^(?P<indent>\s*)(?P<fence>```+|~~~+)\s*(?P<info>[^`]*)$")


def extract_blocks(page: Path) -> list[Block]:
    """Every fenced block of ``page``, dedented, with its language and skip flag."""
    lines = page.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence = m.group("indent"), m.group("fence")
        info = m.group("info").strip()
        lang = info.split()[0].lstrip(".{").rstrip("}") if info else ""
        prev = next((lines[k].strip() for k in range(i - 1, -1, -1) if lines[k].strip()), "")
        body: list[str] = []
        j = i + 1
        while j < len(lines) and not (
            lines[j].strip().startswith(fence[0] * len(fence))
            and lines[j].strip().strip(fence[0]) == ""
            and len(lines[j]) - len(lines[j].lstrip()) <= len(indent)
        ):
            body.append(lines[j][len(indent) :] if lines[j].startswith(indent) else lines[j])
            j += 1
        if j == len(lines):
            raise AssertionError(f"{_rel(page)}:{i + 1}: unclosed code fence")
        blocks.append(Block(page, i + 1, lang.lower(), "\n".join(body) + "\n", prev == SKIP_MARKER))
        i = j + 1
    return blocks


def _rel(p: Path) -> str:
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _blocks_of(lang: str) -> list[Block]:
    return [b for p in PAGES for b in extract_blocks(p) if b.lang == lang]


def _pages_with(lang: str) -> list[Path]:
    return [
        p for p in PAGES
        if any(b.lang == lang and not (b.is_snippet or b.skip) for b in extract_blocks(p))
    ]  # fmt: skip


def _griffe_api():
    pytest.importorskip("griffe", reason="griffe (installed with mkdocstrings) reads the API")
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        import api_model
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    return api_model


def _public_objects():
    """``(path, griffe object)`` of every public module, exported name and class member."""
    api = _griffe_api()
    for pkg in api.load_packages(ROOT).values():
        for module in api.public_modules(pkg):
            yield module.path, module
            for name, obj in api.exported(module):
                yield f"{module.path}.{name}", obj
                if obj.is_class:
                    for mname, member in obj.members.items():
                        if member.is_alias or mname.startswith("_"):
                            continue
                        if member.is_function or member.is_class:
                            yield f"{module.path}.{name}.{mname}", member


def _has_doc(obj) -> bool:
    return obj.docstring is not None and bool(obj.docstring.value.strip())


# ---------------------------------------------------------------------------- docstrings
def test_every_public_module_class_function_and_method_has_a_docstring():
    missing = [
        f"{path} ({obj.kind.value})"
        for path, obj in _public_objects()
        if not obj.is_attribute and not _has_doc(obj)
    ]
    assert not missing, "public names without a docstring:\n  " + "\n  ".join(missing)


def test_every_public_constant_has_a_docstring():
    """A constant in ``__all__`` is documented by a ``#:`` comment above it or a string
    literal right after it (what the API reference shows as its description)."""
    missing = sorted(
        {obj.path for _, obj in _public_objects() if obj.is_attribute and not _has_doc(obj)}
    )
    assert not missing, (
        "public constants without a docstring (add a '#: ...' comment line right above the "
        "assignment):\n  " + "\n  ".join(missing)
    )


def test_api_model_sees_every_public_module():
    """The docs' static view of the packages agrees with the files on disk."""
    api = _griffe_api()
    pkgs = api.load_packages(ROOT)
    for name in PACKAGES:
        seen = {m.path for m in api.public_modules(pkgs[name])}
        on_disk = {name} | {
            f"{name}.{p.stem}" for p in (ROOT / name).glob("*.py") if not p.stem.startswith("_")
        }
        assert on_disk <= seen, f"modules missing from the API reference: {on_disk - seen}"


# ---------------------------------------------------------------------------- site build
@pytest.fixture(scope="module")
def built_site(tmp_path_factory):
    """The site built strictly into a temporary folder."""
    pytest.importorskip("mkdocs", reason="the docs extra is not installed")
    site = tmp_path_factory.mktemp("site")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT, capture_output=True, text=True, env={**os.environ, **QUICK_ENV}, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    return site


def test_mkdocs_build_strict_passes(built_site):
    assert (built_site / "index.html").is_file()
    for page in PAGES:
        rel = page.relative_to(DOCS).with_suffix("")
        folder = rel.parent if rel.name == "index" else rel
        assert (built_site / folder / "index.html").is_file(), f"{_rel(page)} was not rendered"


def test_api_reference_renders_every_public_name(built_site):
    """Every public module, exported name and class member has an anchor in the reference."""
    api = _griffe_api()
    html = {p: (built_site / "api" / p / "index.html").read_text(encoding="utf-8")
            for p in PACKAGES}  # fmt: skip
    missing = []
    for path, obj in _public_objects():
        if obj.is_module:
            anchor = obj.path
        elif not any(part.startswith("_") for part in obj.module.path.split(".")):
            anchor = obj.path  # rendered where it is defined
        else:
            anchor = path  # defined in a private module: rendered under the exported name
        if f'id="{anchor}"' not in html[anchor.split(".")[0]]:
            missing.append(anchor)
    assert api.PACKAGES == PACKAGES
    assert not missing, "not rendered in the API reference:\n  " + "\n  ".join(missing)


# ---------------------------------------------------------------------------- code blocks
@pytest.mark.parametrize("page", _pages_with("python"), ids=_rel)
def test_python_blocks_of_page_run(page, tmp_path, monkeypatch):
    """All python blocks of a page, in order, in one fresh namespace (in a scratch folder)."""
    for key, value in QUICK_ENV.items():
        monkeypatch.setenv(key, value)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(EXAMPLES))
    namespace: dict = {"__name__": "__docs__"}
    ran = 0
    for block in extract_blocks(page):
        if block.lang != "python" or block.skip or block.is_snippet:
            continue
        code = compile(block.code, block.where, "exec")
        try:
            exec(code, namespace)
        except Exception as err:
            raise AssertionError(f"python block at {block.where} failed: {err!r}") from err
        ran += 1
    assert ran > 0


def _base_config() -> dict:
    return {
        "sequence": {"source": "synthetic", "n_frames": 3},
        "methods": [{"name": "m", "state_space": "joint", "prior": "gaussian_ax",
                     "likelihood": "edge_silhouette", "n_particles": 4}],
    }  # fmt: skip


def _merge(base: dict, extra: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _validate_yaml(text: str, where: str) -> None:
    from experiments.config import ExperimentConfig
    from experiments.loading import config_from_dict

    data = yaml.safe_load(text)
    assert isinstance(data, dict), f"{where}: a YAML block must be a mapping"
    if "links" in data:  # an articulated-object spec
        from hand.model.spec import ArticulatedSpec

        ArticulatedSpec.from_yaml(text, source=where)
    elif set(data) <= set(ExperimentConfig.model_fields):
        full = data if {"sequence", "methods"} <= set(data) else _merge(_base_config(), data)
        config_from_dict(full, source=where, base_dir=ROOT)
    else:
        raise AssertionError(f"{where}: neither an experiment config nor a spec: {sorted(data)}")


@pytest.mark.parametrize("block", [b for b in _blocks_of("yaml") if not b.is_snippet],
                         ids=lambda b: b.where)  # fmt: skip
def test_yaml_blocks_are_valid_configs(block, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    _validate_yaml(block.code, block.where)


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.yaml")), ids=_rel)
def test_example_config_files_are_valid(path, monkeypatch):
    from experiments.loading import load_config

    monkeypatch.syspath_prepend(str(EXAMPLES))
    load_config(path)


def _command_lines(code: str) -> list[str]:
    joined = code.replace("\\\n", " ")
    out = []
    for line in joined.splitlines():
        line = line.strip().removeprefix("$ ")
        for part in re.split(r"&&|;", line.split(" #", 1)[0]):
            part = part.strip()
            words = part.split()
            while words and "=" in words[0] and not words[0].startswith("-"):
                words.pop(0)  # leading VAR=value assignments
            if words:
                out.append(" ".join(words))
    return out


def test_bash_blocks_use_real_commands_and_files():
    """``handsmc ...`` lines parse with the real CLI; referenced scripts and configs exist."""
    from experiments.cli import build_parser

    parser = build_parser()
    checked = 0
    for block in _blocks_of("bash"):
        for line in _command_lines(block.code):
            argv = shlex.split(line)
            if argv[0] == "handsmc":
                try:
                    parser.parse_args(argv[1:])
                except SystemExit as err:
                    raise AssertionError(f"{block.where}: {line!r} is not a valid command") from err
                checked += 1
            for word in argv:
                if word.startswith(("docs/", "experiments/configs/", "benchmarks/")):
                    assert (ROOT / word).exists(), f"{block.where}: {word} does not exist"
    assert checked >= 5


def test_toml_blocks_parse():
    for block in _blocks_of("toml"):
        tomllib.loads(block.code)


def test_skip_markers_are_rare():
    skipped = [b.where for p in PAGES for b in extract_blocks(p) if b.skip]
    assert len(skipped) <= 2, f"too many blocks excluded from the tests: {skipped}"


# ---------------------------------------------------------------------------- doctests
def _public_module_names() -> list[str]:
    """Every public module of the packages, sub-packages' modules included."""
    names = []
    for pkg in PACKAGES:
        names.append(pkg)
        mod = importlib.import_module(pkg)
        names += [
            m.name
            for m in pkgutil.walk_packages(mod.__path__, prefix=f"{pkg}.")
            if not any(part.startswith("_") for part in m.name.split("."))
        ]
    return names


@pytest.mark.parametrize("module_name", _public_module_names())
def test_docstring_examples_pass(module_name):
    module = importlib.import_module(module_name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report: list[str] = []
    for test in finder.find(module, module_name):
        if test.name.split(".")[-1].startswith("_") and test.name != module_name:
            continue
        runner.run(test, out=report.append)
    assert runner.failures == 0, "".join(report)


# ---------------------------------------------------------------------------- tutorials
def _script_params():
    out = []
    for p in SCRIPTS:
        if p.name in LIBRARY_MODULES:
            continue
        marks = [pytest.mark.slow] if p.name in SLOW_SCRIPTS else []
        out.append(pytest.param(p, id=p.name, marks=marks))
    return out


@pytest.mark.parametrize("script", _script_params())
def test_tutorial_script_runs(script, tmp_path):
    env = {**os.environ, **QUICK_ENV}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, f"{_rel(script)} failed:\n{proc.stdout}\n{proc.stderr}"


def test_every_tutorial_script_is_walked_through_by_a_page():
    text = "\n".join(p.read_text(encoding="utf-8") for p in PAGES)
    for script in SCRIPTS:
        assert f"docs/examples/{script.name}" in text, f"no page shows {_rel(script)}"
    for cfg in EXAMPLES.glob("*.yaml"):
        assert f"docs/examples/{cfg.name}" in text, f"no page shows {_rel(cfg)}"


def test_block_extraction_finds_fences_and_markers(tmp_path):
    page = tmp_path / "p.md"
    page.write_text(
        "text\n```python\nx = 1\n```\n\n" + SKIP_MARKER + "\n\n```bash\nhandsmc demo\n```\n"
        "!!! note\n    ```yaml\n    a: 1\n    ```\n"
    )
    blocks = extract_blocks(page)
    assert [(b.lang, b.skip, b.code) for b in blocks] == [
        ("python", False, "x = 1\n"), ("bash", True, "handsmc demo\n"), ("yaml", False, "a: 1\n"),
    ]  # fmt: skip
    bad = tmp_path / "bad.md"
    bad.write_text("```python\nx = 1\n")
    with pytest.raises(AssertionError, match="unclosed"):
        extract_blocks(bad)
