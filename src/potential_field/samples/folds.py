"""The train and val source files of a fold.

A fold is a selection of source files: ETH/UCY folds use the Social-GAN train/val files; the SDD
TrajNet split has no validation files, so a configured list of its training videos is held out for
validation (model selection never sees a test file).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from potential_field.errors import InputError
from potential_field.paths import read_split_file


def check_held_out(split: dict[str, list[str]], fold: str, held_out_val: Sequence[str], key: str, splits_path: Path) -> None:
    """``held_out_val`` (the param ``key``) names train files of a fold without val files: a typo would
    otherwise hold nothing out, and a fold with val files of its own would just lose those train files."""
    if held_out_val and split.get("val"):
        raise InputError(key, f"fold {fold!r} has val files of its own in {splits_path}; held_out_val is for folds without")
    unknown = [name for name in held_out_val if name not in split["train"]]
    if unknown:
        raise InputError(key, f"{', '.join(map(repr, unknown))} not a train file of fold {fold!r} in {splits_path}")


def fold_files(splits_path: Path, fold: str, held_out_val: Sequence[str] = (), held_out_key: str = "train.held_out_val") -> dict[str, list[str]]:
    """Train and val source files of a fold; ``held_out_val`` (the param ``held_out_key``) moves train
    files to val (SDD), each checked to be one (`check_held_out`)."""
    splits = read_split_file(splits_path)
    if fold not in splits:
        raise InputError(splits_path, f"unknown fold {fold!r} (known: {', '.join(sorted(splits))})")
    check_held_out(splits[fold], fold, held_out_val, held_out_key, splits_path)
    train = [f for f in splits[fold]["train"] if f not in held_out_val]
    val = splits[fold].get("val") or [f for f in splits[fold]["train"] if f in held_out_val]
    if not train or not val:
        raise InputError(splits_path, f"fold {fold!r} needs train and val files, got {len(train)} and {len(val)}")
    return {"train": sorted(train), "val": sorted(val)}
