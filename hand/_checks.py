"""Argument checks shared by the hand package (private)."""

from __future__ import annotations

import math
import numbers

__all__ = ["is_positive_number", "positive_number"]


def is_positive_number(value: object) -> bool:
    """A finite real number > 0 (numpy scalars included, booleans not)."""
    return (
        isinstance(value, numbers.Real) and not isinstance(value, bool)
        and math.isfinite(value) and value > 0
    )  # fmt: skip


def positive_number(value: object, name: str) -> float:
    """``value`` as a float, or a ValueError naming ``name`` when it is not a finite number > 0.

    >>> positive_number(2, "sigma_px")
    2.0
    """
    if not is_positive_number(value):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return float(value)  # type: ignore[arg-type]
