"""Project errors raised by the experiments package.

Every error carries a message meant for a person: it names the file, the field path and what
was expected, so a command-line user never sees a raw pydantic or numpy traceback.
"""

from __future__ import annotations

__all__ = ["ExperimentError", "ConfigError", "RegistryError", "SequenceError"]


class ExperimentError(Exception):
    """Base class of every error raised by :mod:`experiments`."""


class ConfigError(ExperimentError, ValueError):
    """An experiment file (or a ``--set`` override) is malformed or invalid.

    Parameters
    ----------
    message
        The readable message, already naming the file and the field path.
    source
        The file (or ``"<override>"``, ``"<dict>"``) the configuration came from.
    problems
        One ``(field_path, message)`` pair per problem found.
    """

    def __init__(
        self,
        message: str,
        source: str | None = None,
        problems: list[tuple[str, str]] | None = None,
    ) -> None:
        super().__init__(message)
        self.source = source
        self.problems = list(problems or [])


class RegistryError(ExperimentError, KeyError):
    """A plug-in name is unknown, or a user plug-in cannot be imported or registered."""

    def __str__(self) -> str:  # KeyError would quote the message; keep it readable
        return str(self.args[0]) if self.args else ""


class SequenceError(ExperimentError, ValueError):
    """A sequence (trajectory CSV, image folder, video) cannot be read or is malformed."""
