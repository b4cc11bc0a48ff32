"""Window table: one row per (window, member agent), positions as fixed-size lists over the window's steps."""

from __future__ import annotations

import numpy as np
import pyarrow as pa


def window_schema(steps: int) -> pa.Schema:
    """Schema of a window table whose windows have ``steps`` time steps."""
    return pa.schema(
        [
            pa.field("dataset", pa.string(), nullable=False),
            pa.field("scene", pa.string(), nullable=False),
            pa.field("source_file", pa.string(), nullable=False),
            pa.field("window_id", pa.int64(), nullable=False),  # unique within source_file
            pa.field("start_frame", pa.int64(), nullable=False),  # frame of the window's first step
            pa.field("agent_id", pa.int64(), nullable=False),
            pa.field("is_target", pa.bool_(), nullable=False),  # present in all steps: a prediction target
            pa.field("present", pa.list_(pa.bool_(), steps), nullable=False),  # (steps,)
            pa.field("xy", pa.list_(pa.float32(), 2 * steps), nullable=False),  # (steps, 2) meters, 0 where absent
            pa.field("uv", pa.list_(pa.float32(), 2 * steps), nullable=False),  # (steps, 2) image pixels
        ]
    )


SORT_KEYS = [("source_file", "ascending"), ("window_id", "ascending"), ("agent_id", "ascending")]


def target_keys(dataset: str) -> str:
    """The config keys that decide which agents of ``dataset``'s files become targets, in words: what
    to change when files yield none."""
    return (f"a target is present for windows.{dataset}.obs_len + pred_len consecutive steps of data.{dataset}.frames_per_step frames; "
            f"scene windows also start every windows.{dataset}.stride steps and need windows.{dataset}.min_agents targets of "
            f"windows.{dataset}.target_types")


def _fixed_list(values: np.ndarray, width: int, value_type: pa.DataType) -> pa.FixedSizeListArray:
    flat = pa.array(np.ascontiguousarray(values).reshape(-1), value_type)
    return pa.FixedSizeListArray.from_arrays(flat, width)


def window_table(
    *,
    dataset: str,
    scene: str,
    source_file: str,
    window_id: np.ndarray,
    start_frame: np.ndarray,
    agent_id: np.ndarray,
    is_target: np.ndarray,
    present: np.ndarray,
    xy: np.ndarray,
    uv: np.ndarray,
) -> pa.Table:
    """Table of M member rows; ``present`` is (M, T) bool, ``xy``/``uv`` are (M, T, 2)."""
    m, steps = present.shape
    columns = {
        "dataset": pa.array([dataset] * m, pa.string()),
        "scene": pa.array([scene] * m, pa.string()),
        "source_file": pa.array([source_file] * m, pa.string()),
        "window_id": pa.array(window_id, pa.int64()),
        "start_frame": pa.array(start_frame, pa.int64()),
        "agent_id": pa.array(agent_id, pa.int64()),
        "is_target": pa.array(is_target, pa.bool_()),
        "present": _fixed_list(present, steps, pa.bool_()),
        "xy": _fixed_list(np.where(present[..., None], xy, 0.0).astype(np.float32), 2 * steps, pa.float32()),
        "uv": _fixed_list(np.where(present[..., None], uv, 0.0).astype(np.float32), 2 * steps, pa.float32()),
    }
    return pa.table(columns, schema=window_schema(steps))


def fixed_list_to_numpy(column: pa.ChunkedArray | pa.FixedSizeListArray, shape: tuple[int, ...]) -> np.ndarray:
    """A fixed-size-list column as an (M, *shape) array, without a Python loop."""
    array = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    return array.flatten().to_numpy(zero_copy_only=False).reshape((len(array), *shape))
