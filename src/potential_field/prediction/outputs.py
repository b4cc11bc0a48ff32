"""The outputs of ``predict``: checked before any work, written all or none, never onto an input.

``--out`` is a table whose format follows its extension (``.parquet`` or ``.csv``); ``--plot`` an
image in any format matplotlib saves without LaTeX (png, pdf, svg, jpg, ...). Each path is checked
before the networks load: a known extension, not a folder, not the other output, and not resolving
to any input file (symlinks and hard links included: ``os.path.realpath`` and ``os.path.samefile``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import pyarrow as pa
import pyarrow.csv as pacsv

from potential_field.data.atomic import write_parquet_file
from potential_field.errors import InputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

TABLE_FORMATS = (".parquet", ".csv")


def plot_formats() -> tuple[str, ...]:
    """Extensions matplotlib's Agg canvas saves; pgf is left out (it needs a LaTeX installation)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    return tuple(sorted(f".{ext}" for ext in FigureCanvasAgg.get_supported_filetypes() if ext != "pgf"))


def output_format(path: Path, option: str, formats: Sequence[str]) -> str:
    """The lower-case extension of ``path`` (``.csv``), which must be one of ``formats``."""
    suffix = path.suffix.lower()
    if suffix not in formats:
        shown = repr(path.suffix) if path.suffix else "no extension"
        raise InputError(option, f"{path}: unknown format ({shown}); use one of {', '.join(formats)}")
    return suffix


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` are one file: the same resolved path, or (both existing) the same inode."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one does not exist (yet): only the resolved paths could tell
        return False


def check_outputs(outputs: Sequence[tuple[str, Path | None, Sequence[str]]], inputs: Sequence[Path]) -> None:
    """Every given output (option, path, formats): a known format, not a folder, distinct from the
    other outputs, and not any of ``inputs`` (which the run would overwrite)."""
    given = [(option, path, formats) for option, path, formats in outputs if path is not None]
    for i, (option, path, formats) in enumerate(given):
        output_format(path, option, formats)
        if path.is_dir():
            raise InputError(option, f"{path} is a folder; give a file path")
        if path.exists() and not path.is_file():
            raise InputError(option, f"{path} exists and is not a regular file")
        for source in inputs:
            if _same_file(path, source):
                raise InputError(option, f"{path} is the input file {source}; writing it would destroy the input")
        for other_option, other, _ in given[:i]:
            if _same_file(path, other):
                raise InputError(option, f"{path} is also the {other_option} file; give two different paths")


def write_table(table: pa.Table, path: Path, suffix: str) -> None:
    """Write ``table`` to ``path`` in the format of ``suffix`` (``.parquet`` or ``.csv``)."""
    if suffix == ".parquet":
        write_parquet_file(table, path)
    else:
        pacsv.write_csv(table, path)


def save_figure(fig: Figure, path: Path, suffix: str) -> None:
    """Save ``fig`` to ``path`` in the format of ``suffix`` (fixed DPI, no timestamp where the format has one), and close it."""
    import matplotlib.pyplot as plt

    metadata = {".png": {"Software": None}, ".pdf": {"CreationDate": None}, ".svg": {"Date": None}, ".svgz": {"Date": None}}
    fig.savefig(path, format=suffix[1:], dpi=110, metadata=metadata.get(suffix))
    plt.close(fig)
