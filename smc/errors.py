"""Exceptions raised by the SMC framework."""

from __future__ import annotations

__all__ = ["SMCError", "DegenerateWeightsError"]


class SMCError(Exception):
    """Base class of the errors the framework raises at run time (not input validation)."""


class DegenerateWeightsError(SMCError, RuntimeError):
    """Every particle weight of a frame is zero (log weight ``-inf``).

    The filter does not continue silently with NaN weights: it raises this error and leaves
    its state as it was before the failing frame, its random generator included (rewound
    to its state before the frame), so the caller may inspect
    :attr:`ParticleFilter.particles`, change a plug-in and step again: the retry draws the
    same random numbers the failed frame drew.

    Parameters
    ----------
    frame : int
        Index of the frame (0-based) whose weights all vanished.
    message : str, optional
        Extra explanation appended to the default message.

    Attributes
    ----------
    frame : int
        Index of the frame (0-based) whose weights all vanished.
    """

    def __init__(self, frame: int, message: str = "") -> None:
        self.frame = int(frame)
        text = f"frame {self.frame}: every particle weight is zero (all log weights are -inf)"
        if message:
            text = f"{text}; {message}"
        super().__init__(text)
