"""The one trajectory schema every dataset is ingested into (columns aligned with trajdata's)."""

from __future__ import annotations

import json
import os

import numpy as np
import pyarrow as pa

from potential_field.paths import stage_file_error

TRAJECTORY_SCHEMA = pa.schema(
    [
        pa.field("dataset", pa.string(), nullable=False),  # eth_ucy | sdd_trajnet | sdd_raw
        pa.field("scene", pa.string(), nullable=False),  # benchmark scene (eth, zara1, gates_2, ...)
        pa.field("source_file", pa.string(), nullable=False),  # path relative to data/raw/<dataset root>
        pa.field("frame", pa.int64(), nullable=False),  # frame id as in the source file
        pa.field("t", pa.float64(), nullable=False),  # seconds, frame / frames_per_step * seconds_per_step
        pa.field("agent_id", pa.int64(), nullable=False),  # unique within source_file
        pa.field("x", pa.float64(), nullable=False),  # meters, the benchmark's world frame
        pa.field("y", pa.float64(), nullable=False),
        pa.field("u", pa.float64(), nullable=False),  # pixels of the scene's reference image (column)
        pa.field("v", pa.float64(), nullable=False),  # pixels (row), origin top-left
        pa.field("agent_type", pa.string(), nullable=False),  # Pedestrian, Biker, ...
    ]
)

# Schema metadata of a generic dataset's table: a JSON list of the agent types that can be prediction targets.
TARGET_TYPES_KEY = b"potential_field.target_types"


def stored_target_types(table: pa.Table, path: str | os.PathLike[str]) -> list[str] | None:
    """The target types a generic dataset's ingest stored in the schema metadata of the trajectories at
    ``path`` (`TARGET_TYPES_KEY`), None where there are none; anything but a non-empty JSON list of type names
    is a `stage_file_error` naming the file (it was a JSONDecodeError or TypeError traceback, and a list of
    numbers was blamed on params.yaml's windows keys)."""
    stored = (table.schema.metadata or {}).get(TARGET_TYPES_KEY)
    if stored is None:
        return None
    try:
        types = json.loads(stored)
    except (UnicodeDecodeError, ValueError):
        types = None
    if not isinstance(types, list) or not types or not all(isinstance(name, str) for name in types):
        raise stage_file_error(path, f"its schema metadata {TARGET_TYPES_KEY.decode()} is {stored.decode('utf-8', 'replace')[:40]!r}, not a JSON list of agent type names")
    return types

SORT_KEYS = [("source_file", "ascending"), ("frame", "ascending"), ("agent_id", "ascending")]


def trajectory_table(
    *,
    dataset: str,
    scene: str,
    source_file: str,
    frame: np.ndarray,
    t: np.ndarray,
    agent_id: np.ndarray,
    xy: np.ndarray,
    uv: np.ndarray,
    agent_type: np.ndarray | str,
) -> pa.Table:
    """Build a schema-conforming table for one source file; arrays are (R,) and (R, 2)."""
    n = len(frame)
    types = np.full(n, agent_type, dtype=object) if isinstance(agent_type, str) else agent_type
    return pa.table(
        {
            "dataset": pa.array([dataset] * n, pa.string()),
            "scene": pa.array([scene] * n, pa.string()),
            "source_file": pa.array([source_file] * n, pa.string()),
            "frame": pa.array(frame, pa.int64()),
            "t": pa.array(t, pa.float64()),
            "agent_id": pa.array(agent_id, pa.int64()),
            "x": pa.array(xy[:, 0], pa.float64()),
            "y": pa.array(xy[:, 1], pa.float64()),
            "u": pa.array(uv[:, 0], pa.float64()),
            "v": pa.array(uv[:, 1], pa.float64()),
            "agent_type": pa.array(types, pa.string()),
        },
        schema=TRAJECTORY_SCHEMA,
    )


def concat_sorted(tables: list[pa.Table]) -> pa.Table:
    """Concatenate per-file tables and sort rows deterministically."""
    if not tables:
        return TRAJECTORY_SCHEMA.empty_table()
    return pa.concat_tables(tables).sort_by(SORT_KEYS)
