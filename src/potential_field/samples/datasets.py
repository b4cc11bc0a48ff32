"""Torch datasets over the memory-mapped label/patch shards, and the stored batch -> network inputs.

Lightning-free, so that evaluation, the prediction figures and the benchmarks read the stored
targets without importing the training stack.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from torch.utils.data import Dataset

from potential_field.errors import InputError
from potential_field.fields.store import load_array, unpack_mask

# Arrays read per target: stored name -> (needs unpacking as mask, adds a channel axis).
TARGET_ARRAYS = {
    "past_cells": (False, False),
    "inertial_field": (False, True),
    "inertial_visited": (True, True),
    "neighbour_field": (False, True),
    "neighbour_visited": (True, True),
    "future_cells": (False, False),
    "step_start_cells": (False, False),
    "step_direction": (False, False),
    "step_moving": (False, False),
    "step_speed_cells": (False, False),
    "observed_features": (False, False),  # (F,) float32, potential_field.fields.observed
}
# Arrays of stage neighbours (data/neighbours/<dataset>), read by the social network only.
NEIGHBOUR_ARRAYS = {
    "neighbour_states": (False, False),  # (M, 4) float32, potential_field.fields.neighbours
    "neighbour_present": (False, False),  # (M,) bool
}


class ShardRows(Dataset):
    """Rows (shard folder, offset) of stored arrays; ``__getitems__`` reads a whole batch per shard."""

    def __init__(self, rows: pd.DataFrame, sources: Mapping[str, tuple[Path, Mapping[str, tuple[bool, bool]]]]):
        self.shard = rows["shard"].to_numpy()
        self.offset = rows["offset"].to_numpy()
        self.sources = sources  # key -> (root folder, arrays to read there)
        self._open: dict[tuple[Path, str, str], np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.offset)

    def _array(self, root: Path, shard: str, name: str, least_rows: int = 0) -> np.ndarray:
        """The stored array, opened once; it must reach row ``least_rows - 1`` (`load_array` refuses it otherwise)."""
        key = (root, shard, name)
        if key not in self._open or len(self._open[key]) < least_rows:
            self._open[key] = load_array(root / shard, name, least_rows=least_rows)
        return self._open[key]

    def _read(self, indices: np.ndarray, offsets_of: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        batch: dict[str, list[np.ndarray]] = {}
        order = np.argsort(self.shard[indices], kind="stable")
        for shard in np.unique(self.shard[indices]):
            chosen = order[self.shard[indices][order] == shard]
            for key, (root, arrays) in self.sources.items():
                rows = offsets_of[key][indices[chosen]]
                for name, (is_mask, _) in arrays.items():
                    values = self._array(root, shard, name, int(rows.max()) + 1)[np.sort(rows)][np.argsort(np.argsort(rows))]
                    batch.setdefault(name, []).append(
                        unpack_mask(values, values.shape[-1] * 8)[..., : self.width(root, shard)] if is_mask else values
                    )
        restore = np.argsort(order)
        out = {}
        for name, parts in batch.items():
            values = np.concatenate(parts)[restore]
            channel = next(arrays[name][1] for _, arrays in self.sources.values() if name in arrays)
            tensor = torch.from_numpy(np.ascontiguousarray(values))
            out[name] = tensor.unsqueeze(1) if channel else tensor
        return out

    def width(self, root: Path, shard: str) -> int:
        """Patch width in cells, from any stored field of the shard."""
        for name in ("inertial_field", "field", "image"):
            if (root / shard / f"{name}.npy").exists():
                return int(self._array(root, shard, name).shape[2])
        raise InputError(root / shard, "no field or image array to read the patch width from")


def model_inputs(batch: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Stored batch -> network inputs: uint8 images to [0, 1] floats, float16 fields to float32."""
    return {
        key: value.float() / 255.0 if key == "image" else value.float() if value.dtype == torch.float16 else value
        for key, value in batch.items()
    }


class TargetDataset(ShardRows):
    """Labelled targets: image patch (3, H, W) uint8, past, fields (1, H, W), masks, motion targets,
    and with ``neighbours_dir`` (stage neighbours' folder) the neighbour states of the social network."""

    def __init__(self, rows: pd.DataFrame, fields_dir: Path, patches_dir: Path, with_image: bool, neighbours_dir: Path | None = None):
        sources = {"fields": (fields_dir, TARGET_ARRAYS)}
        if with_image:
            sources["patches"] = (patches_dir / "targets", {"image": (False, False)})
        if neighbours_dir is not None:
            sources["neighbours"] = (neighbours_dir, NEIGHBOUR_ARRAYS)
        super().__init__(rows, sources)

    def __getitems__(self, indices: list[int]) -> dict[str, torch.Tensor]:
        idx = np.asarray(indices)
        batch = self._read(idx, {key: self.offset for key in self.sources})
        if "image" in batch:
            batch["image"] = batch["image"].permute(0, 3, 1, 2)
        return batch

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        return {k: v[0] for k, v in self.__getitems__([index]).items()}


class EnvironmentDataset(ShardRows):
    """Environment pieces: rotated scene patch (3, H, W) uint8, the piece's field and mask (1, H, W)."""

    def __init__(self, rows: pd.DataFrame, patches_dir: Path):
        self.patch = rows["patch"].to_numpy()
        super().__init__(
            rows,
            {
                "field": (patches_dir / "environment", {"field": (False, True), "visited": (True, True)}),
                "image": (patches_dir / "environment", {"image": (False, False)}),
            },
        )

    def __getitems__(self, indices: list[int]) -> dict[str, torch.Tensor]:
        idx = np.asarray(indices)
        batch = self._read(idx, {"field": self.offset, "image": self.patch})
        batch["image"] = batch["image"].permute(0, 3, 1, 2)
        return batch

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        return {k: v[0] for k, v in self.__getitems__([index]).items()}


class ConcatTargets(Dataset):
    """Several `TargetDataset` one after the other (the stored training files, then their time-scaled
    copies), read a batch at a time: torch's ConcatDataset has no ``__getitems__``."""

    def __init__(self, parts: list[TargetDataset]):
        self.parts = parts
        self.ends = np.cumsum([len(part) for part in parts])

    def __len__(self) -> int:
        return int(self.ends[-1]) if len(self.ends) else 0

    def __getitems__(self, indices: list[int]) -> dict[str, torch.Tensor]:
        idx = np.asarray(indices)
        part = np.searchsorted(self.ends, idx, side="right")
        starts = np.r_[0, self.ends[:-1]]
        batches, order = [], []
        for p in np.unique(part):
            chosen = np.flatnonzero(part == p)
            batches.append(self.parts[p].__getitems__((idx[chosen] - starts[p]).tolist()))
            order.append(chosen)
        restore = np.argsort(np.concatenate(order))
        return {name: torch.cat([b[name] for b in batches])[restore] for name in batches[0]}

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        return {k: v[0] for k, v in self.__getitems__([index]).items()}
