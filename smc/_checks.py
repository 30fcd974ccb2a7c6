"""Small input-validation helpers shared by the plug-ins and the filter."""

from __future__ import annotations

import numbers

import numpy as np


def as_matrix(value: object, name: str, shape: tuple[int | None, int | None]) -> np.ndarray:
    """A finite float64 2-D array of the given shape (``None`` = any size); scalars -> 1x1."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric matrix, got {value!r}") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2 or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def as_vector(value: object, name: str, dim: int | None = None) -> np.ndarray:
    """A finite float64 1-D array (length ``dim`` if given); scalars -> length 1."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric vector, got {value!r}") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or (dim is not None and arr.shape[0] != dim):
        want = f"({dim},)" if dim is not None else "(D,)"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def check_states(states: object, name: str, dim: int) -> np.ndarray:
    """``states`` as an ``(N, dim)`` float array (no copy when already one)."""
    arr = np.asarray(states, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}), got {arr.shape}")
    return arr


def is_numeric_array(obj: object) -> bool:
    """True for numpy arrays of a number dtype and for real Python/numpy scalars."""
    if isinstance(obj, np.ndarray):
        return obj.dtype.kind in "biufc"
    return isinstance(obj, numbers.Number) and not isinstance(obj, bool)


def positive_int(value: object, name: str) -> int:
    """``value`` as an ``int >= 1`` or a ValueError/TypeError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer >= 1, got {value!r}")
    if int(value) < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)
