"""Where a checkout's tests and benchmarks find the shared CyberGlove recordings.

The recordings are not part of the repository. They are found, in this order, at
``$HANDSMC_SHARED_DATA`` (the folder holding ``west_hogan_cyberglove/``), else at
``../shared/data/real_glove`` beside the clone, as CI lays it out (the repository at
``<work>/main`` and the data at ``<work>/shared``). Nothing here depends on the machine.
Generated pages name the folder by :func:`display_path`, never by an absolute path.

Examples
--------
>>> from experiments.shared_data import shared_data_dir, repository_root
>>> shared_data_dir(environ={}) == repository_root().parent / "shared" / "data" / "real_glove"
True
>>> str(shared_data_dir(environ={"HANDSMC_SHARED_DATA": "my-glove-data"}))
'my-glove-data'
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

__all__ = [
    "SHARED_DATA_ENV",
    "SHARED_DATA_BESIDE_CLONE",
    "repository_root",
    "shared_data_dir",
    "in_ci",
    "REAL_VIDEO_ENV",
    "REAL_VIDEO_BESIDE_CLONE",
    "real_video_dir",
    "display_path",
]

#: The environment variable naming the shared glove-data folder.
SHARED_DATA_ENV = "HANDSMC_SHARED_DATA"

#: The folder's default place, relative to the repository root (CI's layout).
SHARED_DATA_BESIDE_CLONE = Path("..") / "shared" / "data" / "real_glove"


def repository_root() -> Path:
    """The root of the checkout this package was imported from (the folder above it)."""
    return Path(__file__).resolve().parents[1]


def shared_data_dir(environ: Mapping[str, str] | None = None) -> Path:
    """The shared glove-data folder: ``$HANDSMC_SHARED_DATA``, else beside the clone.

    Parameters
    ----------
    environ
        The environment to read (default :data:`os.environ`).

    Returns
    -------
    pathlib.Path
        The folder; it may not exist (callers check for the files they need).
    """
    env = os.environ if environ is None else environ
    value = (env.get(SHARED_DATA_ENV) or "").strip()
    if value:
        return Path(value).expanduser()
    # normalised, not resolved: a ../shared that is a symbolic link keeps its name
    return Path(os.path.normpath(repository_root() / SHARED_DATA_BESIDE_CLONE))


#: The environment variable naming the real-video folder (``ge2019_realworld``).
REAL_VIDEO_ENV = "HANDSMC_REAL_VIDEO"
#: Its default place, relative to the repository root (CI's layout).
REAL_VIDEO_BESIDE_CLONE = Path("..") / "shared" / "data" / "real_video" / "ge2019_realworld"


def real_video_dir(environ: Mapping[str, str] | None = None) -> Path:
    """The shared real-video folder: ``$HANDSMC_REAL_VIDEO``, else beside the clone.

    The frames are under a non-commercial licence: tests and benchmarks read them from
    there, nothing ships them.

    Parameters
    ----------
    environ
        The environment to read (default :data:`os.environ`).
    """
    env = os.environ if environ is None else environ
    value = (env.get(REAL_VIDEO_ENV) or "").strip()
    if value:
        return Path(value).expanduser()
    return Path(os.path.normpath(repository_root() / REAL_VIDEO_BESIDE_CLONE))


def in_ci(environ: Mapping[str, str] | None = None) -> bool:
    """Whether ``CI=true`` (then missing shared data fails the tests instead of skipping).

    Parameters
    ----------
    environ
        The environment to read (default :data:`os.environ`).
    """
    env = os.environ if environ is None else environ
    return (env.get("CI") or "").strip().lower() == "true"


def display_path(path: str | Path, environ: Mapping[str, str] | None = None) -> str:
    """A machine-independent name of ``path`` for generated pages.

    Relative to the repository root when ``path`` is the repository's neighbourhood
    (``../shared/data/real_glove``), ``$HANDSMC_SHARED_DATA`` when it is that folder, else
    only its last two components.

    Parameters
    ----------
    path
        A folder or file.
    environ
        The environment to read (default :data:`os.environ`).

    Examples
    --------
    >>> from experiments.shared_data import display_path, repository_root
    >>> display_path(repository_root().parent / "shared" / "data" / "real_glove", environ={})
    '../shared/data/real_glove'
    >>> elsewhere = Path.home().parent / "someone" / "data" / "real_glove"  # outside the clone
    >>> display_path(elsewhere, environ={})
    '.../data/real_glove'
    """
    env = os.environ if environ is None else environ
    # as written first (a ../shared that is a symbolic link still reads ../shared), then
    # with links resolved
    given = Path(os.path.abspath(Path(path).expanduser()))
    p = Path(path).expanduser().resolve()
    value = (env.get(SHARED_DATA_ENV) or "").strip()
    if value and Path(value).expanduser().resolve() == p:
        return f"${SHARED_DATA_ENV}"
    root = repository_root()
    bases = (root, root.parent) if len(root.parent.parts) > 1 else (root,)  # never "/"
    for base in bases:
        if given == base or base in given.parents:
            p = given
            break
    for base in bases:
        if p == base or base in p.parents:
            return Path(os.path.relpath(p, root)).as_posix()
    return "/".join(("...", *p.parts[-2:])) if len(p.parts) > 2 else p.name
