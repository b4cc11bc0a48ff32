"""The train and val source files of a fold.

A fold is a selection of source files: ETH/UCY folds use the Social-GAN train/val files; the SDD
TrajNet split has no validation files, so a configured list of its training videos is held out for
validation (model selection never sees a test file).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from potential_field.errors import InputError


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
