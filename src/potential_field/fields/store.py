"""On-disk tensors: one folder of memory-mappable ``.npy`` arrays per source file, plus a Parquet index.

Fields are float16, images uint8, visited masks bit-packed uint8 along the last axis (a 64-cell row
is 8 bytes), so the whole ETH/UCY + SDD set stays small; ``np.load(mmap_mode="r")`` reads any row
without loading a shard. ``INDEX_SCHEMA`` (stage ``label``'s ``index.parquet``) and
``ENVIRONMENT_INDEX`` (stage ``patches``' ``environment.parquet``) are the indexes' schemas, here so that
every stage reading a shard can check its index (`potential_field.paths.read_stage_table`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyarrow as pa

from potential_field.paths import NPY, stage_file, stage_file_error

INDEX_SCHEMA = pa.schema(
    [
        pa.field("dataset", pa.string(), nullable=False),
        pa.field("scene", pa.string(), nullable=False),
        pa.field("source_file", pa.string(), nullable=False),
        pa.field("shard", pa.string(), nullable=False),  # folder of the source file's arrays
        pa.field("offset", pa.int64(), nullable=False),  # row in that folder's arrays
        pa.field("window_id", pa.int64(), nullable=False),
        pa.field("agent_id", pa.int64(), nullable=False),
        pa.field("neighbour_count", pa.int32(), nullable=False),
    ]
)

ENVIRONMENT_INDEX = pa.schema(
    [
        pa.field("source_file", pa.string(), nullable=False),
        pa.field("shard", pa.string(), nullable=False),
        pa.field("offset", pa.int64(), nullable=False),  # row of the piece's field/visited arrays
        pa.field("patch", pa.int64(), nullable=False),  # row of the shard's image array
        pa.field("rotation", pa.int32(), nullable=False),  # +u along world angle rotation * 360 / R
        pa.field("agent_id", pa.int64(), nullable=False),
        pa.field("first_frame", pa.int64(), nullable=False),
        pa.field("last_frame", pa.int64(), nullable=False),
    ]
)


ROW_SHAPES: dict[str, tuple[int | None, ...]] = {
    "world_to_cell": (3, 3),  # label's targets and patches' environment patches
    "past_cells": (None, 2),
    "inertial_field": (None, None),
    "inertial_visited": (None, None),
    "neighbour_field": (None, None),
    "neighbour_visited": (None, None),
    "future_cells": (None, 2),
    "step_start_cells": (None, 2),
    "step_direction": (None, 2),
    "step_moving": (None,),
    "step_speed_cells": (None,),
    "step_speed_m": (None,),
    "observed_features": (None,),
    "neighbour_states": (None, 4),  # stage neighbours
    "neighbour_present": (None,),
    "image": (None, None, 3),  # patches: the targets' and the environment's
    "field": (None, None),  # patches: the environment pieces'
    "visited": (None, None),
}
"""The shape of one row of each stored array, by its name, as label (`fields.label.target_spec`), neighbours and
patches write it; None: a size the config sets (the patch's cells, the steps, the features, the neighbours kept)."""

ROW_DTYPES: dict[str, str] = {
    "world_to_cell": "float64",
    "inertial_field": "float16",
    "neighbour_field": "float16",
    "field": "float16",
    "inertial_visited": "uint8",
    "neighbour_visited": "uint8",
    "visited": "uint8",
    "image": "uint8",
    "step_moving": "bool",
    "neighbour_present": "bool",
} | {name: "float32" for name in ("past_cells", "future_cells", "step_start_cells", "step_direction", "step_speed_cells", "step_speed_m",
                                   "observed_features", "neighbour_states")}  # fmt: skip
"""The dtype of each stored array, by its name, as its stage writes it (`fields.label.target_spec`, neighbours, patches)."""
CHECK_ROWS = 2**16
"""Rows of a stored array checked for NaN/inf at a time (`load_array`): memory follows the chunk, not the shard."""


def source_key(source_file: str) -> str:
    """Folder name of a source file's shard: ``train/gates_2.txt`` -> ``train__gates_2``."""
    return source_file.removesuffix(".txt").replace("/", "__")


def pack_mask(mask: np.ndarray) -> np.ndarray:
    """Bool (..., W) -> bit-packed uint8 (..., ceil(W / 8))."""
    return np.packbits(np.asarray(mask, dtype=bool), axis=-1)


def unpack_mask(packed: np.ndarray, width: int) -> np.ndarray:
    """Inverse of ``pack_mask``: uint8 (..., ceil(W / 8)) -> bool (..., W)."""
    return np.unpackbits(np.asarray(packed), axis=-1, count=width).astype(bool)


def _reserve_blocks(path: Path) -> None:
    """Claim a new file's disk blocks now. A memory-mapped write into a sparse file on a full disk
    kills the process with SIGBUS; ``posix_fallocate`` fails first, with ENOSPC (a clear error)."""
    with open(path, "r+b") as file:
        os.posix_fallocate(file.fileno(), 0, os.fstat(file.fileno()).st_size)


class ShardWriter:
    """Fills preallocated ``.npy`` arrays of ``rows`` rows chunk by chunk (bounded memory)."""

    def __init__(self, folder: Path, rows: int, spec: dict[str, tuple[tuple[int, ...], np.dtype]]):
        folder.mkdir(parents=True, exist_ok=True)
        self.arrays = {}
        for name, (shape, dtype) in spec.items():
            path = folder / f"{name}.npy"
            self.arrays[name] = np.lib.format.open_memmap(path, mode="w+", dtype=dtype, shape=(rows, *shape))
            _reserve_blocks(path)

    def write(self, start: int, values: dict[str, np.ndarray]) -> None:
        """Store rows ``start .. start + len`` of every array (all arrays must be given)."""
        if values.keys() != self.arrays.keys():
            raise ValueError(f"expected arrays {sorted(self.arrays)}, got {sorted(values)}")
        for name, value in values.items():
            self.arrays[name][start : start + len(value)] = value

    def close(self) -> None:
        for array in self.arrays.values():
            array.flush()
        self.arrays.clear()


def write_rows(folder: Path, start: int, values: dict[str, np.ndarray]) -> None:
    """Store rows ``start .. start + len`` of arrays a ``ShardWriter`` allocated in ``folder``, each
    through its own memory map: worker processes fill disjoint rows of one shard this way, and the
    rows never travel back through the parent process. The pages are shared with the writer's maps,
    whose ``close`` writes them to disk."""
    for name, value in values.items():
        array = np.load(folder / f"{name}.npy", mmap_mode="r+")
        if value.dtype != array.dtype or value.shape[1:] != array.shape[1:] or start + len(value) > len(array):
            raise ValueError(f"{folder / name}.npy holds {len(array)} rows of {array.shape[1:]} {array.dtype}, "
                             f"cannot store {value.shape} {value.dtype} at row {start}")  # fmt: skip
        array[start : start + len(value)] = value
        del array  # unmapped; the dirty pages stay in the page cache


def load_array(folder: Path, name: str, rows: int | None = None, least_rows: int = 0) -> np.ndarray:
    """A stored array, memory-mapped read-only (``allow_pickle=False``: never a pickled object), of the shape
    its stage writes: rows of `ROW_SHAPES` ``[name]``, ``rows`` of them (one per entry of the shard's
    index), or where the reader sees only part of the index (None), at least ``least_rows`` (one past the
    last row it reads). A missing, foreign or truncated file, or one of another shape, is one error naming
    it, the shape found and the shape wanted, and the stage that writes it (`potential_field.paths.stage_file`); so is
    one of another dtype than `ROW_DTYPES` gives, or a floating-point one holding a NaN or an infinity."""
    path = stage_file(folder / f"{name}.npy", NPY)
    try:
        with path.open("rb") as file:  # the dtype from the header first: an object array cannot be memory-mapped at all
            version = np.lib.format.read_magic(file)
            read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            dtype = read_header(file)[2]
    except (ValueError, EOFError, OSError, SyntaxError) as exc:  # a header cut short or of another content
        raise stage_file_error(path, f"damaged or truncated .npy array ({exc})") from None
    if dtype != np.dtype(ROW_DTYPES[name]):  # an int64 copy of float matrices truncated them, a bool one read 0 and 1
        raise stage_file_error(path, f"holds {dtype} values, want {ROW_DTYPES[name]}")
    try:
        array = np.load(path, mmap_mode="r", allow_pickle=False)
    except (ValueError, EOFError, OSError) as exc:  # a cut-short header or data ("mmap length is greater than file size")
        raise stage_file_error(path, f"damaged or truncated .npy array ({exc})") from None
    row_shape = ROW_SHAPES[name]
    fits = array.ndim == 1 + len(row_shape) and all(want in (None, found) for want, found in zip(row_shape, array.shape[1:]))
    if not fits or not (len(array) == rows if rows is not None else len(array) >= least_rows):
        count = f"{rows} rows (one per entry of its index)" if rows is not None else f"at least {least_rows} rows" if least_rows else "rows"
        row = ", ".join("any" if size is None else str(size) for size in row_shape)
        raise stage_file_error(path, f"holds an array of shape {tuple(array.shape)}, want {count} of shape ({row})")
    if array.dtype.kind == "f":
        for start in range(0, len(array), CHECK_ROWS):
            finite = np.isfinite(array[start : start + CHECK_ROWS])
            if not finite.all():
                first = int(np.argmin(finite.reshape(len(finite), -1).all(axis=1))) + start
                raise stage_file_error(path, f"row {first + 1} holds NaN or inf (NaN/inf not allowed; rows counted from 1)")
    return array
