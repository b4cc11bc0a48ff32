"""Errors the user can fix, so every stage can report them the same way and exit non-zero."""

from __future__ import annotations

import errno
import os
from os import PathLike

DISK_FULL = (errno.ENOSPC, errno.EDQUOT)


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

    @classmethod
    def of(cls, target: str | PathLike[str], exc: OSError) -> OutputError:
        """``exc``, raised while writing ``target``, as one line naming ``target``: a full disk, or a
        place that cannot be written (no permission, a read-only file system, a folder where the output
        file goes, a file where its folder goes)."""
        reason = os.strerror(exc.errno).lower() if exc.errno else str(exc)
        if exc.errno in DISK_FULL:
            return cls(target, f"cannot write output: {reason}; free some space and rerun")
        return cls(target, f"cannot write output here: {reason}")
