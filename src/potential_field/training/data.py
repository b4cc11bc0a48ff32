"""The fold's LightningDataModule over the stored shards, and its seeded epoch sampler."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import lightning as L
import pandas as pd
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from potential_field.errors import InputError
from potential_field.fields.store import ENVIRONMENT_INDEX, INDEX_SCHEMA
from potential_field.optional_keys import optional
from potential_field.paths import read_stage_table
from potential_field.samples.datasets import ConcatTargets, EnvironmentDataset, TargetDataset
from potential_field.samples.folds import fold_files
from potential_field.windows.schema import target_keys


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
        self.neighbours_dir = data_root / "neighbours" / dataset if net in ("social", "finetune") else None
        self.files = fold_files(data_root / "trajectories" / f"{dataset}_splits.json", fold, held_out_val, f"train.held_out_val.{dataset}")
        self.dataset, self.time_scaled_roots = dataset, []
        self.datasets: dict[str, Dataset] = {}

    def add_time_scaled(self, roots: Sequence[Path]) -> None:
        """Train also on the targets of these data roots: the training files' time-scaled copies
        (`samples.time_scaled`). Every network but κ, whose pieces are paths (the same at any speed);
        validation stays on the stored files."""
        self.time_scaled_roots = list(roots) if self.net != "env" else []

    def input_dirs(self) -> dict[str, Path]:
        """The stored folders ``setup`` and the loaders read, by role (a resume is keyed on their content)."""
        with_image = self.net in ("env", "motion", "social", "finetune")
        dirs = {"fields": self.fields_dir} if self.net != "env" else {}
        dirs |= {"patches": self.patches_dir} if with_image else {}
        return dirs | ({"neighbours": self.neighbours_dir} if self.neighbours_dir is not None else {})

    def setup(self, stage: str | None = None) -> None:
        if self.net == "env":
            index = read_stage_table(self.patches_dir / "environment.parquet", ENVIRONMENT_INDEX).to_pandas()
            make = lambda rows: EnvironmentDataset(rows, self.patches_dir)  # noqa: E731
        else:
            index = self._target_index(self.fields_dir)
            make = lambda rows: self._targets(rows, self.fields_dir, self.patches_dir, self.neighbours_dir)  # noqa: E731
        for split, files in self.files.items():
            rows = index[index.source_file.isin(files)].reset_index(drop=True)
            if rows.empty:
                raise InputError(self.patches_dir if self.net == "env" else self.fields_dir,
                                 f"no {self.net} samples in the {split} files {files} ({self._what_makes_samples()})")  # fmt: skip
            self.datasets[split] = make(rows)
        if self.time_scaled_roots:
            self.datasets["train"] = ConcatTargets([self.datasets["train"], *(self._time_scaled(root) for root in self.time_scaled_roots)])

    def _what_makes_samples(self) -> str:
        """The config keys that decide this network's samples: what to change when a split has none."""
        if self.net == "env":
            return f"the environment pieces follow patches.{self.dataset}.environment"
        social = f"a social sample is a target with a neighbour within fields.{self.dataset}.neighbour_radius_m; " if self.net == "social" else ""
        return social + target_keys(self.dataset)

    def _target_index(self, fields_dir: Path) -> pd.DataFrame:
        """The target index of ``fields_dir``; ρ's only the targets it can act on (F = 0 without a neighbour within r)."""
        index = read_stage_table(fields_dir / "index.parquet", INDEX_SCHEMA).to_pandas()
        return index[index.neighbour_count > 0] if self.net == "social" else index

    def _targets(self, rows: pd.DataFrame, fields_dir: Path, patches_dir: Path, neighbours_dir: Path | None) -> TargetDataset:
        """The targets ``rows`` of these stores, with the patch images for the networks that read them."""
        return TargetDataset(rows, fields_dir, patches_dir, self.net in ("motion", "social", "finetune"), neighbours_dir)

    def _time_scaled(self, root: Path) -> TargetDataset:
        """The targets of one factor's copies of the training files (`samples.time_scaled`), read as ``setup``
        reads the stored ones."""
        fields_dir = root / "fields" / self.dataset
        index = self._target_index(fields_dir)
        rows = index[index.source_file.isin(self.files["train"])].reset_index(drop=True)
        neighbours = root / "neighbours" / self.dataset if self.neighbours_dir is not None else None
        return self._targets(rows, fields_dir, root / "patches" / self.dataset, neighbours)

    def _loader(self, dataset: Dataset, sampler: Sampler[int] | list[int]) -> DataLoader:
        return DataLoader(
            dataset, batch_size=int(self.cfg["batch_size"]), sampler=sampler, shuffle=False,
            num_workers=int(self.cfg["num_workers"]), collate_fn=_identity,
        )  # fmt: skip

    def train_dataloader(self) -> DataLoader:
        train = self.datasets["train"]
        return self._loader(train, EpochSampler(len(train), int(self.cfg["train_samples_per_epoch"]), int(self.cfg["seed"])))

    def val_dataloader(self) -> DataLoader:
        """Each epoch's validation: ``val_epoch_samples`` of the val targets where set, else ``val_samples``."""
        per_epoch = optional(self.cfg, "train.common", "val_epoch_samples")
        return self.full_val_dataloader() if per_epoch is None else self._val_loader(int(per_epoch))

    def full_val_dataloader(self) -> DataLoader:
        """The final choice's validation: ``val_samples`` of the val targets."""
        return self._val_loader(int(self.cfg["val_samples"]))

    def _val_loader(self, at_least: int) -> DataLoader:
        val = self.datasets["val"]
        return self._loader(val, stride_subset(len(val), at_least))


def stride_subset(size: int, at_least: int) -> list[int]:
    """Every s-th of ``size`` samples in stored order (files, then windows), s = max(1, size // at_least):
    at least ``at_least`` samples (or all), spread evenly over every file and the whole recording, the
    same every epoch. Neighbouring windows of one agent are near copies (stride-1 windows), so an even
    stride ranks models better than as many random draws."""
    return list(range(0, size, max(1, size // at_least)))
