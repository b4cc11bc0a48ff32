"""Strict reading of whitespace-separated annotation files, with file:line errors."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from potential_field.errors import InputError
from potential_field.paths import read_text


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
            raise InputError(self.path, f"non-numeric {name} {str(raw[bad])!r}", int(self.line[bad])) from None
        finite = np.isfinite(values)
        if not finite.all():
            bad = int(np.flatnonzero(~finite)[0])
            raise InputError(self.path, f"{name} is {raw[bad]} (NaN/inf not allowed)", int(self.line[bad]))
        return values

    def integer(self, index: int, name: str) -> np.ndarray:
        """Column ``index`` as int64, parsed exactly (see `exact_integers`; ``780.0`` is accepted)."""
        return exact_integers(self.columns[index], name, self.path, self.line)


# An integer written in decimal, optionally with a zero fraction: 780, -3, +7, 780.0, 780.
_INTEGER_TEXT = r"^[+-]?[0-9]+(\.0*)?$"
_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


def exact_integers(values: np.ndarray, name: str, source: Path, lines: np.ndarray | None) -> np.ndarray:
    """Identifiers (frames, agent ids) as int64, exactly: each must be an integer within int64.

    ``values``: text tokens, or a typed column (Parquet, pandas: integer, float or object).
    Text is parsed as text, never through float64, which would round ids beyond 2**53 and merge
    two agents; a float column's values must be whole. ``1.5``, ``1e30``, ``7a``, ``nan`` and
    ``9223372036854775808`` are each an `InputError` naming ``source`` and the value's line
    (``lines[row]``; no line where ``lines`` is None, as for Parquet).
    """
    values = np.asarray(values)
    kind = values.dtype.kind
    if kind == "i":
        return values.astype(np.int64)
    if kind == "u":
        bad = values > _INT64_MAX
    elif kind == "f":
        finite = np.isfinite(values)
        bad = ~finite | (values != np.round(values)) | (values < -(2.0**63)) | (values >= 2.0**63)
    elif kind in "USO":
        return _parse_integer_text(values.astype(str), values, name, source, lines)
    elif kind in "mM":  # numpy counts a duration as an integer; neither it nor a date is a frame number
        raise InputError(source, f"{name} holds {values.dtype} values (dates or durations), need integers", None if lines is None else int(lines[0]))
    else:  # bool, complex: not identifiers
        bad = np.ones(len(values), bool)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        _raise_not_integer(values[row], name, source, lines, row)
    return values.astype(np.int64)


def _parse_integer_text(text: np.ndarray, shown: np.ndarray, name: str, source: Path, lines: np.ndarray | None) -> np.ndarray:
    """Tokens -> int64 through Arrow's exact string-to-integer cast (vectorised, range-checked)."""
    tokens = pa.array(text.tolist(), pa.string())  # from a list: 15x faster than from a numpy str array
    well_formed = pc.match_substring_regex(tokens, _INTEGER_TEXT)
    if not pc.all(well_formed).as_py():
        row = pc.index(well_formed, False).as_py()
        _raise_not_integer(shown[row], name, source, lines, row)
    digits = pc.replace_substring_regex(tokens, r"^\+|\.0*$", "")
    try:
        return pc.cast(digits, pa.int64()).to_numpy()
    except pa.ArrowInvalid:  # well formed, so out of range: find the first such row (the error path only)
        row = next(i for i, token in enumerate(digits.to_pylist()) if not _INT64_MIN <= int(token) <= _INT64_MAX)
        _raise_not_integer(shown[row], name, source, lines, row)
        raise  # unreachable: _raise_not_integer raises


def _raise_not_integer(value: object, name: str, source: Path, lines: np.ndarray | None, row: int) -> None:
    """The error for the first bad identifier: not an integer, or an integer beyond int64."""
    shown = repr(str(value)) if isinstance(value, str) else str(value)  # '7a' (not np.str_('7a')), nan, 1e+30
    line = None if lines is None else int(lines[row])
    whole = _whole(str(value) if isinstance(value, str) else value)
    if whole is None:
        raise InputError(source, f"{name} {shown} is not an integer", line)
    raise InputError(source, f"{name} {shown} is outside the int64 range of identifiers", line)


def _whole(value: object) -> int | None:
    """The exact integer ``value`` stands for (``7``, ``7.0``, ``'7.0'``), or None when it is none."""
    if isinstance(value, str):
        return int(re.sub(r"\.0*$", "", value)) if re.fullmatch(_INTEGER_TEXT, value) else None
    if isinstance(value, float | np.floating):
        return int(value) if np.isfinite(value) and float(value).is_integer() else None
    if isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_):
        return int(value)
    return None


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def numbered_lines(text: str) -> Iterator[tuple[int, str]]:
    """(1-based number, content) of each line of ``text``, lines ended by "\\n" only (a CRLF's "\\r" dropped),
    as editors and ``wc -l`` count them: ``str.splitlines`` also ends a line at "\\v", "\\f", "\\x1c"-"\\x1e",
    "\\x85", "\\u2028" and "\\u2029", so one of them inside a line shifted every later line's number."""
    for number, content in enumerate(text.split("\n"), start=1):
        yield number, content.removesuffix("\r")


def read_text_table(path: Path, ncols: int) -> TextTable:
    """Read ``path`` as rows of exactly ``ncols`` whitespace-separated tokens (blank lines skipped)."""
    rows: list[list[str]] = []
    numbers: list[int] = []
    for number, content in numbered_lines(read_text(path)):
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
