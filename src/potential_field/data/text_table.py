"""Strict reading of whitespace-separated annotation files, with file:line errors."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from potential_field.errors import InputError


@dataclass(frozen=True)
class TextTable:
    """Columns of a text file. ``line`` holds each row's 1-based line number for error messages."""

    path: Path
    line: np.ndarray  # (R,) int64
    columns: list[np.ndarray]  # ncols arrays of str, (R,) each

    def numeric(self, index: int, name: str) -> np.ndarray:
        """Column ``index`` as finite float64; the first bad value is reported with its line."""
        raw = self.columns[index]
        try:
            values = raw.astype(np.float64)
        except ValueError:
            bad = next(i for i, s in enumerate(raw) if not _is_float(s))
            raise InputError(self.path, f"non-numeric {name} {raw[bad]!r}", int(self.line[bad])) from None
        finite = np.isfinite(values)
        if not finite.all():
            bad = int(np.flatnonzero(~finite)[0])
            raise InputError(self.path, f"{name} is {raw[bad]} (NaN/inf not allowed)", int(self.line[bad]))
        return values

    def integer(self, index: int, name: str) -> np.ndarray:
        """Column ``index`` as int64; values must be whole numbers (``780.0`` is accepted)."""
        values = self.numeric(index, name)
        whole = values == np.round(values)
        if not whole.all():
            bad = int(np.flatnonzero(~whole)[0])
            raise InputError(self.path, f"{name} {self.columns[index][bad]!r} is not an integer", int(self.line[bad]))
        return values.astype(np.int64)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_text_table(path: Path, ncols: int) -> TextTable:
    """Read ``path`` as rows of exactly ``ncols`` whitespace-separated tokens (blank lines skipped)."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(path, f"cannot read file ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise InputError(path, "not UTF-8 text", line) from None
    rows: list[list[str]] = []
    numbers: list[int] = []
    for number, content in enumerate(text.splitlines(), start=1):
        tokens = content.split()
        if not tokens:
            continue
        if len(tokens) != ncols:
            raise InputError(path, f"expected {ncols} columns, found {len(tokens)}", number)
        rows.append(tokens)
        numbers.append(number)
    if not rows:
        raise InputError(path, "file has no data rows")
    table = np.array(rows, dtype=str)
    return TextTable(path=path, line=np.array(numbers, dtype=np.int64), columns=list(table.T))
