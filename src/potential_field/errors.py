"""Errors the user can fix, so every stage can report them the same way and exit non-zero."""

from __future__ import annotations

from os import PathLike


class PipelineError(Exception):
    """An error reported as one line, ``<file>:<line>: <message>`` (or ``<file>: <message>``)."""

    def __init__(self, source: str | PathLike[str], message: str, line: int | None = None):
        self.source = str(source)
        self.line = line
        self.reason = " ".join(message.split())  # one line, whatever the wrapped library's message held
        where = self.source if line is None else f"{self.source}:{line}"
        super().__init__(f"{where}: {self.reason}")


class InputError(PipelineError, ValueError):
    """Bad input data or configuration."""


class OutputError(PipelineError):
    """An output that could not be written (the disk is full, no permission), named by its path."""
