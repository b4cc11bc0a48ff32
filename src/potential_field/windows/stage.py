"""Stage ``windows``: ``<dataset>.parquet`` trajectories -> ``<dataset>.parquet`` windows."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pyarrow.compute as pc

from potential_field.data.atomic import write_parquet
from potential_field.config import PARAMS_FILE
from potential_field.data.schema import TRAJECTORY_SCHEMA, stored_target_types
from potential_field.errors import InputError
from potential_field.paths import read_stage_table
from potential_field.windows.build import build_windows, longest_track, no_windows_reason


def make_windows(
    trajectories_path: Path, windows_cfg: Mapping[str, Any], data_cfg: Mapping[str, Any], out_path: Path, dataset: str | None = None
) -> dict[str, int]:
    """Build and write the windows of one dataset; returns row, window and target counts.

    Without ``target_types`` in ``windows_cfg``, the target types a generic dataset's ingest stored
    in the trajectories' schema metadata (its dataset.yaml's) apply. ``dataset``: the name of the
    dataset stage ``windows`` windows, whose config must give at least one window (an error naming
    its keys, before anything is written); a time-scaled copy (None) may give none.
    """
    raw_dir = Path(data_cfg["root"]) / data_cfg.get("split_dir", "")  # prefix of source files in errors
    trajectories = read_stage_table(trajectories_path, TRAJECTORY_SCHEMA)
    stored = stored_target_types(trajectories, trajectories_path)
    if windows_cfg.get("target_types") is None and stored is not None:
        windows_cfg = {**windows_cfg, "target_types": stored}
    frames_per_step = int(data_cfg["frames_per_step"])
    table = build_windows(trajectories, windows_cfg, frames_per_step, str(raw_dir))
    if dataset is not None and table.num_rows == 0:
        raise InputError(PARAMS_FILE, no_windows_reason(dataset, windows_cfg, frames_per_step, longest_track(trajectories, frames_per_step)))
    write_parquet(table, out_path)
    targets = table.filter(table["is_target"])
    windows = len(pc.unique(pc.binary_join_element_wise(targets["source_file"], pc.cast(targets["window_id"], "string"), ":")))
    return {"rows": table.num_rows, "windows": windows, "targets": targets.num_rows}
