"""Content hashes of trajectory rows, to find a test row that a fold's networks trained on.

Names cannot tell: the same recording is ``crowds_zara01_train.txt`` in ETH/UCY and ``zara01/tracks.csv``
in the generic example, its agents may be renumbered and its frames counted from another origin. What a
copy keeps is where the agents walk, so a row's key is one agent's step: its position and the same
agent's position one step (``frames_per_step``) later, each rounded to ``PRECISION_M``. No recording,
frame or agent id enters the key. A step (two positions, four coordinates) rather than a lone position:
on the bundled ETH/UCY folds 3 to 12 test positions meet a train/val position by chance, and no step
does (benchmarks/overlap_keys.py). A standing agent's step is one cell twice, which two videos on one
pixel lattice (SDD's boxes) can share, so steps shorter than ``PRECISION_M`` carry no key. A track's
last row has no step.

The side file ``<dataset>_rows.parquet`` holds the keys (``source_file``, ``row_hash`` uint64), so the
trajectory table and its schema stay as they are and a transfer pair reads its source fold's keys without
reading the source dataset.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from potential_field.paths import read_stage_table

PRECISION_M = 1e-3  # the Zara example's 6-decimal CSV keeps 4991 of crowds_zara01's 5005 keys (benchmarks/overlap_keys.py)
ROW_HASH_SCHEMA = pa.schema([pa.field("source_file", pa.string(), nullable=False), pa.field("row_hash", pa.uint64(), nullable=False)])


def rows_path(trajectories_dir: Path, dataset: str) -> Path:
    """Where ingest writes a dataset's row hashes, beside its trajectories."""
    return trajectories_dir / f"{dataset}_rows.parquet"


def row_hashes(table: pa.Table, frames_per_step: int) -> pa.Table:
    """One key per agent step of the trajectory ``table`` (ROW_HASH_SCHEMA), vectorised.

    A step joins a row to the same agent's row ``frames_per_step`` frames later in the same source file;
    steps that move less than PRECISION_M in both coordinates are left out (module docstring)."""
    frame = pd.DataFrame(
        {
            "source_file": table["source_file"].to_numpy(zero_copy_only=False),
            "agent_id": table["agent_id"].to_numpy(),
            "frame": table["frame"].to_numpy(),
            "x": np.rint(table["x"].to_numpy() / PRECISION_M).astype(np.int64),
            "y": np.rint(table["y"].to_numpy() / PRECISION_M).astype(np.int64),
        }
    )
    later = frame.assign(frame=frame["frame"] - frames_per_step)  # a row, filed at the frame one step before it
    steps = frame.merge(later, on=["source_file", "agent_id", "frame"], suffixes=("", "_next"), sort=True)
    steps = steps[(steps["x"] != steps["x_next"]) | (steps["y"] != steps["y_next"])]
    hashes = pd.util.hash_pandas_object(steps[["x", "y", "x_next", "y_next"]], index=False).to_numpy()
    return pa.table({"source_file": pa.array(steps["source_file"].to_numpy(), pa.string()), "row_hash": pa.array(hashes, pa.uint64())}, schema=ROW_HASH_SCHEMA)


def read_row_hashes(path: Path) -> pa.Table:
    """The row hashes ingest wrote; a missing or foreign file is an error naming it and stage ingest (`read_stage_table`)."""
    return read_stage_table(path, ROW_HASH_SCHEMA)


def hashes_of(table: pa.Table, files: list[str]) -> np.ndarray:
    """The distinct row hashes of ``files`` (uint64, sorted)."""
    chosen = table.filter(pc.is_in(table["source_file"], pa.array(files, pa.string())))
    return np.unique(chosen["row_hash"].to_numpy())
