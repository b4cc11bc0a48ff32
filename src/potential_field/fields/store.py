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


def load_array(folder: Path, name: str) -> np.ndarray:
    """A stored array, memory-mapped (read-only); a missing, foreign or truncated file is one error
    naming it and the stage that writes it (`potential_field.paths.stage_file`)."""
    path = stage_file(folder / f"{name}.npy", NPY)
    try:
        return np.load(path, mmap_mode="r")
    except (ValueError, EOFError, OSError) as exc:  # a cut-short header or data ("mmap length is greater than file size")
        raise stage_file_error(path, f"damaged or truncated .npy array ({exc})") from None
