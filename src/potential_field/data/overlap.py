"""Test rows must be new to the networks: no fold or transfer pair tests on an agent step it trained on.

A fold's networks learn from its train and val files (``train.held_out_val`` only moves files between
the two). Ingest refuses a split whose fold tests on steps of its own train/val files (`check_folds`);
the transfer stage refuses a pair whose test steps are in the training fold's train/val files, which
may be another dataset holding the same recording under another name (`check_transfer_pair`). Steps
are compared by content (`row_hashes`), so renamed files, renumbered agents and shifted frames do not
hide a copy. The same scene file in one fold's train and another fold's test is fine: only within one
fold does it matter.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from potential_field.data.row_hashes import hashes_of, read_row_hashes, rows_path
from potential_field.errors import InputError
from potential_field.paths import read_split_file

SHOWN = 3  # train/val files named per shared test file; the rest are counted


def _listed(names: list[str]) -> str:
    shown = ", ".join(names[:SHOWN])
    return shown if len(names) <= SHOWN else f"{shown} and {len(names) - SHOWN} more"


def learned_files(split: Mapping[str, Any]) -> list[str]:
    """The files a fold's networks learn from: its train and val files."""
    return [*split.get("train", []), *split.get("val", [])]


def shared_steps(test: pa.Table, test_files: list[str], seen: pa.Table, seen_files: list[str]) -> list[str]:
    """One phrase per test file with agent steps that ``seen_files`` hold too:
    ``<test file> shares <n> of its <m> agent steps with <seen files>``."""
    seen_keys = {name: hashes_of(seen, [name]) for name in sorted(set(seen_files))}
    phrases = []
    for name in sorted(set(test_files)):
        keys = hashes_of(test, [name])
        shared = np.zeros(len(keys), dtype=bool)
        sources = []
        for other, other_keys in seen_keys.items():
            hit = np.isin(keys, other_keys, assume_unique=True)
            if hit.any():
                sources.append(other)
                shared |= hit
        if sources:
            phrases.append(f"{name} shares {int(shared.sum())} of its {len(keys)} agent steps with {_listed(sources)}")
    return phrases


def check_folds(splits: Mapping[str, Mapping[str, list[str]]], hashes: pa.Table, where: str | Path) -> None:
    """Within one dataset: no fold's test file shares an agent step with the same fold's train/val files."""
    problems = [f"fold {fold!r}: {phrase}" for fold, split in sorted(splits.items())
                for phrase in shared_steps(hashes, list(split.get("test", [])), hashes, learned_files(split))]  # fmt: skip
    if problems:
        raise InputError(where, f"a fold would test on rows its networks train on: {'; '.join(problems)}")


def fold_split(trajectories_dir: Path, dataset: str, fold: str) -> dict[str, list[str]]:
    """The split lists of ``fold`` in ``dataset``'s split file."""
    path = trajectories_dir / f"{dataset}_splits.json"
    splits = read_split_file(path, "the split definitions are missing")
    if fold not in splits:
        raise InputError(path, f"unknown fold {fold!r} (known: {', '.join(sorted(splits))})")
    return splits[fold]


def check_transfer_pair(pair: str, cfg: Mapping[str, Any], test_split: str, trajectories_dir: Path) -> None:
    """``transfer.pairs.<pair>`` (``cfg``): the test fold's ``test_split`` files share no agent step with
    the training fold's train/val files, whichever datasets the two folds come from."""
    train_dataset, test_dataset = str(cfg["train_dataset"]), str(cfg["test_dataset"])
    test_files = list(fold_split(trajectories_dir, test_dataset, str(cfg["test"]))[test_split])
    seen_files = learned_files(fold_split(trajectories_dir, train_dataset, str(cfg["train"])))
    test_hashes = read_row_hashes(rows_path(trajectories_dir, test_dataset))
    seen_hashes = test_hashes if train_dataset == test_dataset else read_row_hashes(rows_path(trajectories_dir, train_dataset))
    phrases = shared_steps(test_hashes, test_files, seen_hashes, seen_files)
    if phrases:
        raise InputError(
            f"transfer.pairs.{pair}",
            f"{test_dataset} fold {cfg['test']!r} would be tested on rows that {train_dataset} fold {cfg['train']!r} trains on: "
            f"{'; '.join(phrases)}; pair the networks with test recordings they never saw",
        )
