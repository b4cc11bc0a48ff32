"""One error type for bad input, so every stage can report it the same way and exit non-zero."""

from __future__ import annotations

from os import PathLike


class InputError(ValueError):
    """Bad input data or configuration, reported as ``<file>:<line>: <message>``."""

    def __init__(self, source: str | PathLike[str], message: str, line: int | None = None):
        self.source = str(source)
        self.line = line
        self.reason = message
        where = self.source if line is None else f"{self.source}:{line}"
        super().__init__(f"{where}: {message}")
