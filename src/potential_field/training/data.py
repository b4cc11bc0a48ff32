"""Datasets over the memory-mapped label/patch shards, and the fold's LightningDataModule.

A fold is a selection of source files: ETH/UCY folds use the Social-GAN train/val files; the SDD
TrajNet split has no validation files, so a configured list of its training videos is held out for
validation (model selection never sees a test file).
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from potential_field.errors import InputError
from potential_field.fields.store import load_array, unpack_mask

# Arrays read per target: stored name -> (needs unpacking as mask, adds a channel axis).
TARGET_ARRAYS = {
    "past_cells": (False, False),
    "inertial_field": (False, True),
    "inertial_visited": (True, True),
    "neighbour_field": (False, True),
    "future_cells": (False, False),
    "step_start_cells": (False, False),
    "step_direction": (False, False),
    "step_moving": (False, False),
    "step_speed_cells": (False, False),
}


def fold_files(splits_path: Path, fold: str, held_out_val: Sequence[str] = ()) -> dict[str, list[str]]:
    """Train and val source files of a fold; ``held_out_val`` moves train files to val (SDD)."""
    splits = json.loads(splits_path.read_text())
    if fold not in splits:
        raise InputError(splits_path, f"unknown fold {fold!r} (known: {', '.join(sorted(splits))})")
    train = [f for f in splits[fold]["train"] if f not in held_out_val]
    val = splits[fold].get("val") or [f for f in splits[fold]["train"] if f in held_out_val]
    if not train or not val:
        raise InputError(splits_path, f"fold {fold!r} needs train and val files, got {len(train)} and {len(val)}")
    return {"train": sorted(train), "val": sorted(val)}


class ShardRows(Dataset):
    """Rows (shard folder, offset) of stored arrays; ``__getitems__`` reads a whole batch per shard."""

    def __init__(self, rows: pd.DataFrame, sources: Mapping[str, tuple[Path, Mapping[str, tuple[bool, bool]]]]):
        self.shard = rows["shard"].to_numpy()
        self.offset = rows["offset"].to_numpy()
        self.sources = sources  # key -> (root folder, arrays to read there)
        self._open: dict[tuple[Path, str, str], np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.offset)

    def _array(self, root: Path, shard: str, name: str) -> np.ndarray:
        key = (root, shard, name)
        if key not in self._open:
            self._open[key] = load_array(root / shard, name)
        return self._open[key]

    def _read(self, indices: np.ndarray, offsets_of: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        batch: dict[str, list[np.ndarray]] = {}
        order = np.argsort(self.shard[indices], kind="stable")
        for shard in np.unique(self.shard[indices]):
            chosen = order[self.shard[indices][order] == shard]
            for key, (root, arrays) in self.sources.items():
                rows = offsets_of[key][indices[chosen]]
                for name, (is_mask, _) in arrays.items():
                    values = self._array(root, shard, name)[np.sort(rows)][np.argsort(np.argsort(rows))]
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
    """Labelled targets: image patch (3, H, W) uint8, past, fields (1, H, W), masks, motion targets."""

    def __init__(self, rows: pd.DataFrame, fields_dir: Path, patches_dir: Path, with_image: bool):
        sources = {"fields": (fields_dir, TARGET_ARRAYS)}
        if with_image:
            sources["patches"] = (patches_dir / "targets", {"image": (False, False)})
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


class EpochSampler(Sampler[int]):
    """``num_samples`` distinct random indices per epoch, seeded by (seed, epoch).

    Lightning calls ``set_epoch`` before every epoch, so a run resumed from a checkpoint draws the
    same samples in each epoch as an uninterrupted one.
    """

    def __init__(self, size: int, num_samples: int, seed: int) -> None:
        self.size, self.num_samples, self.seed, self.epoch = size, min(num_samples, size), seed, 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return self.num_samples

    def __iter__(self) -> Iterator[int]:
        generator = torch.Generator().manual_seed(self.seed * 100_003 + self.epoch)
        return iter(torch.randperm(self.size, generator=generator)[: self.num_samples].tolist())


def _identity(batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return batch


class FieldDataModule(L.LightningDataModule):
    """Train/val loaders of one fold for one network: targets, or environment pieces for ``env``."""

    def __init__(
        self, *, dataset: str, fold: str, net: str, data_root: Path, cfg: Mapping[str, Any], held_out_val: Sequence[str] = ()
    ) -> None:  # fmt: skip
        super().__init__()
        self.net = net
        self.cfg = cfg
        self.fields_dir = data_root / "fields" / dataset
        self.patches_dir = data_root / "patches" / dataset
        self.files = fold_files(data_root / "trajectories" / f"{dataset}_splits.json", fold, held_out_val)
        self.datasets: dict[str, Dataset] = {}

    def setup(self, stage: str | None = None) -> None:
        if self.net == "env":
            index = pq.read_table(self.patches_dir / "environment.parquet").to_pandas()
            make = lambda rows: EnvironmentDataset(rows, self.patches_dir)  # noqa: E731
        else:
            index = pq.read_table(self.fields_dir / "index.parquet").to_pandas()
            with_image = self.net in ("motion", "social")
            make = lambda rows: TargetDataset(rows, self.fields_dir, self.patches_dir, with_image)  # noqa: E731
        for split, files in self.files.items():
            rows = index[index.source_file.isin(files)].reset_index(drop=True)
            if rows.empty:
                raise InputError(self.fields_dir, f"no {self.net} samples in the {split} files {files}")
            self.datasets[split] = make(rows)

    def _loader(self, split: str, samples: int, shuffle: bool) -> DataLoader:
        dataset = self.datasets[split]
        sampler = EpochSampler(len(dataset), samples, int(self.cfg["seed"]) + (split == "val"))
        if not shuffle:  # the same subset every epoch
            sampler = sorted(sampler)
        return DataLoader(
            dataset, batch_size=int(self.cfg["batch_size"]), sampler=sampler, shuffle=False,
            num_workers=int(self.cfg["num_workers"]), collate_fn=_identity,
        )  # fmt: skip

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", int(self.cfg["train_samples_per_epoch"]), shuffle=True)

    def val_dataloader(self) -> DataLoader:
        # A fixed, seeded subset of the val files, the same every epoch (comparable val losses).
        return self._loader("val", int(self.cfg["val_samples"]), shuffle=False)
