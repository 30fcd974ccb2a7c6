"""Atomic file writes and the per-frame CSV format of results.

Every result file is written to a temporary file in the same folder and then moved into place
with :func:`os.replace`, so a reader (or a resumed sweep) never sees a half-written file.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "atomic_write_text",
    "atomic_write_bytes",
    "atomic_path",
    "write_json",
    "read_json",
    "format_csv",
    "parse_csv",
    "to_jsonable",
]


def _file_mode() -> int:
    """The mode a plain ``open(path, "w")`` would give (mkstemp's own is 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_MODE = _file_mode()


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it onto ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "x.txt") as tmp:
    ...     _ = tmp.write_text("hello")
    >>> (d / "x.txt").read_text()
    'hello'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent
    )
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, _MODE)
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats (-> None) for strict JSON."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def write_json(path: str | Path, data: Any) -> Path:
    """Write ``data`` as indented, strict JSON (NaN/inf become null), atomically."""
    text = json.dumps(to_jsonable(data), indent=2, sort_keys=False, allow_nan=False)
    return atomic_write_text(path, text + "\n")


def read_json(path: str | Path) -> Any:
    """Read a JSON file (a clear error naming the file when it is malformed)."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from None


def _cell(v: Any) -> str:
    if isinstance(v, bool | np.bool_):
        return "1" if v else "0"
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        f = float(v)
        return "" if math.isnan(f) else repr(f)  # repr: shortest exact round trip
    return str(v)


def format_csv(columns: Mapping[str, Sequence[Any] | np.ndarray]) -> str:
    """Columns (equal lengths) -> CSV text with a header; floats written exactly.

    Raises
    ------
    ValueError
        When the columns differ in length.
    """
    names = list(columns)
    lengths = {k: len(v) for k, v in columns.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"CSV columns differ in length: {lengths}")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    n = next(iter(lengths.values()), 0)
    cols = [columns[k] for k in names]
    for i in range(n):
        w.writerow([_cell(c[i]) for c in cols])
    return buf.getvalue()


def parse_csv(text: str) -> dict[str, np.ndarray]:
    """Inverse of :func:`format_csv` for numeric columns (empty cells -> NaN).

    Raises
    ------
    ValueError
        Naming the line and column of a short row or a cell that is not a number.
    """
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    values = np.empty((len(body), len(header)))
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise ValueError(f"CSV line {i + 2}: {len(r)} fields, the header has {len(header)}")
        for j, cell in enumerate(r):
            try:
                values[i, j] = float(cell) if cell != "" else np.nan
            except ValueError:
                raise ValueError(
                    f"CSV line {i + 2}, column {header[j]!r}: {cell!r} is not a number"
                ) from None
    return {name: values[:, j].copy() for j, name in enumerate(header)}
