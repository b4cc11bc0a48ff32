"""Stage ``ingest``: one dataset's raw files -> ``<out>/<dataset>.parquet`` (+ ``_splits.json``, ``_rows.parquet``).

``_rows.parquet`` holds every agent step's content hash (`row_hashes`); a split whose fold would test
on steps of its own train/val files stops ingest (`overlap.check_folds`).

A dataset whose config says ``format: generic`` is read by `generic.ingest_generic`, whatever its name;
its target types go into the Parquet schema metadata (`schema.TARGET_TYPES_KEY`), for the windows stage.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pyarrow.compute as pc

from potential_field.data.atomic import atomic_paths, disk_full_as_output_error, json_text, write_parquet_file
from potential_field.data.eth_ucy import ingest_eth_ucy
from potential_field.data.generic import ingest_generic
from potential_field.data.overlap import check_folds
from potential_field.data.row_hashes import row_hashes, rows_path
from potential_field.data.sdd import ingest_sdd_raw, ingest_sdd_trajnet, split_by_video
from potential_field.data.schema import TARGET_TYPES_KEY
from potential_field.data.split_guard import guard_split_file
from potential_field.errors import InputError

DATASETS = ("eth_ucy", "sdd_trajnet", "sdd_raw")


def trajnet_splits(source_files: list[str], splits: list[str]) -> dict[str, dict[str, list[str]]]:
    """TrajNet has one 'fold', ``trajnet``: its splits are the files under ``<split>/``."""
    return {"trajnet": {split: sorted(f for f in source_files if f.startswith(f"{split}/")) for split in splits}}


def ingest(dataset: str, cfg: Mapping[str, Any], out_dir: Path) -> dict[str, int]:
    """Read, validate and write one dataset; nothing is written unless every file is valid and the
    committed split file stays as it is (or ``regenerate_splits`` is set: `guard_split_file`) and no fold
    tests on its own train/val rows (`check_folds`)."""
    target_types = None
    if cfg.get("format") == "generic":
        table, splits, target_types = ingest_generic(dataset, cfg)
    elif dataset == "eth_ucy":
        table, splits = ingest_eth_ucy(cfg)
    elif dataset == "sdd_trajnet":
        table = ingest_sdd_trajnet(cfg)
        splits = trajnet_splits(pc.unique(table["source_file"]).to_pylist(), list(cfg["splits"]))
    elif dataset == "sdd_raw":
        table = ingest_sdd_raw(cfg)
        files = sorted(pc.unique(table["source_file"]).to_pylist())
        split = cfg["split"]
        splits = {"paper": split_by_video(files, float(split["test_fraction"]), float(split["val_fraction"]), int(split["seed"]))}
    else:
        raise InputError("--dataset", f"unknown dataset {dataset!r} (known: {', '.join(DATASETS)})")
    splits_file = out_dir / f"{dataset}_splits.json"
    guard_split_file(splits_file, splits, bool(cfg["regenerate_splits"]), f"data.{dataset}.regenerate_splits")
    hashes = row_hashes(table, int(cfg["frames_per_step"]))
    check_folds(splits, hashes, splits_file)
    metadata = None if target_types is None else {TARGET_TYPES_KEY: json.dumps(target_types).encode()}
    targets = [out_dir / f"{dataset}.parquet", rows_path(out_dir, dataset), splits_file]
    with atomic_paths(targets) as (table_tmp, rows_tmp, splits_tmp):  # all three or none: one in the way fails before any is written
        with disk_full_as_output_error(targets[0]):
            write_parquet_file(table, table_tmp, metadata)
        with disk_full_as_output_error(targets[1]):
            write_parquet_file(hashes, rows_tmp)
        with disk_full_as_output_error(splits_file):
            splits_tmp.write_text(json_text(splits))
    return {"rows": table.num_rows, "files": len(pc.unique(table["source_file"]))}
