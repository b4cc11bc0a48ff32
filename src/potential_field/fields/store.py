"""On-disk tensors: one folder of memory-mappable ``.npy`` arrays per source file, plus a Parquet index.

Fields are float16, images uint8, visited masks bit-packed uint8 along the last axis (a 64-cell row
is 8 bytes), so the whole ETH/UCY + SDD set stays small; ``np.load(mmap_mode="r")`` reads any row
without loading a shard.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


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
    """A stored array, memory-mapped (read-only)."""
    return np.load(folder / f"{name}.npy", mmap_mode="r")
