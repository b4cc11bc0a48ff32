"""Stage ``label``: windows -> per-target fields and motion targets, one shard per source file."""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Iterator, Mapping
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import torch
from tqdm import tqdm

from potential_field.data.atomic import atomic_directory, write_parquet
from potential_field.fields.observed import column_names
from potential_field.fields.store import INDEX_SCHEMA, ShardWriter, pack_mask, source_key, write_rows
from potential_field.fields.targets import observed_features, target_samples
from potential_field.geometry.frames import PatchGeometry, geometry_of, transform_points
from potential_field.paths import read_stage_table
from potential_field.windows.schema import fixed_list_to_numpy, window_schema


def target_spec(geometry: PatchGeometry, obs_len: int, pred_len: int) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Arrays stored per target (row shapes and dtypes)."""
    h, w = geometry.hw
    packed = (h, (w + 7) // 8)
    f16, f32, u8 = np.dtype(np.float16), np.dtype(np.float32), np.dtype(np.uint8)
    return {
        "world_to_cell": ((3, 3), np.dtype(np.float64)),  # world meters -> agent-frame cells
        "past_cells": ((obs_len, 2), f32),  # observed steps, (col, row)
        "inertial_field": ((h, w), f16),  # Eq. 7 field of the full sample
        "inertial_visited": (packed, u8),
        "neighbour_field": ((h, w), f16),  # B: sum of neighbours' observed-track fields
        "neighbour_visited": (packed, u8),
        "future_cells": ((pred_len, 2), f32),
        "step_start_cells": ((pred_len, 2), f32),  # where future step k starts
        "step_direction": ((pred_len, 2), f32),  # unit (col, row); 0 where not moving
        "step_moving": ((pred_len,), np.dtype(bool)),
        "step_speed_cells": ((pred_len,), f32),  # cells per step
        "step_speed_m": ((pred_len,), f32),  # meters per step
        "observed_features": ((len(column_names(obs_len)),), f32),  # fields.observed: cells, cells per step
    }


def _chunks(window_index: np.ndarray, is_target: np.ndarray, chunk_targets: int, workers: int = 1) -> list[np.ndarray]:
    """Member-row slices covering whole windows, at most about ``chunk_targets`` targets each, in a
    multiple of ``workers`` chunks of about equal size (so the labelling processes finish together):
    a window goes to the chunk its middle target falls in."""
    total = int(is_target.sum())
    n_chunks = workers * max(1, math.ceil(total / (workers * chunk_targets)))
    targets_before = np.cumsum(is_target) - is_target  # targets in rows before this one
    starts = np.flatnonzero(np.r_[True, window_index[1:] != window_index[:-1]])
    in_window = np.diff(np.r_[targets_before[starts], total])
    chunk_of_window = (2 * targets_before[starts] + in_window) * n_chunks // (2 * max(total, 1))
    boundaries = starts[np.r_[True, chunk_of_window[1:] != chunk_of_window[:-1]]]
    edges = np.r_[boundaries, len(window_index)]
    return [np.arange(a, b) for a, b in zip(edges[:-1], edges[1:])]


def chunk_arrays(
    xy: np.ndarray, present: np.ndarray, window_index: np.ndarray, is_target: np.ndarray,
    geometry: PatchGeometry, cfg: Mapping[str, Any], obs_len: int, pred_len: int, seconds_per_step: float,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The stored arrays (``target_spec`` dtypes) of the targets of whole windows, in member order,
    and each target's neighbour count. ``seconds_per_step`` turns ``cfg["stopped_speed_mps"]``
    into the stopped feature's meters per step."""
    s = target_samples(
        xy, present, window_index, is_target, geometry,
        float(cfg["width_cells"]), float(cfg["neighbour_radius_m"]), obs_len, obs_len + pred_len,
    )  # fmt: skip
    arrays = {
        "world_to_cell": s.world_to_cell,
        "past_cells": transform_points(s.world_to_cell, xy[s.member_index, :obs_len]),
        "inertial_field": s.inertial_field,
        "inertial_visited": pack_mask(s.inertial_visited),
        "neighbour_field": s.neighbour_field,
        "neighbour_visited": pack_mask(s.neighbour_visited),
        "future_cells": s.future_cells,
        "step_start_cells": s.step_start_cells,
        "step_direction": s.step_direction,
        "step_moving": s.step_moving,
        "step_speed_cells": s.step_speed_cells,
        "step_speed_m": s.step_speed_m,
        "observed_features": observed_features(s.observed, float(cfg["stopped_speed_mps"]) * seconds_per_step),
    }
    spec = target_spec(geometry, obs_len, pred_len)
    return {name: _cast(value, spec[name][1]) for name, value in arrays.items()}, s.neighbour_count


def _cast(value: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """``value`` as ``dtype``; float32 -> float16 through torch (vectorised, twice numpy's speed here,
    the same round-to-nearest-even bits)."""
    if dtype == np.float16 and value.dtype == np.float32:
        return torch.from_numpy(np.ascontiguousarray(value)).to(torch.float16).numpy()
    return np.asarray(value, dtype=dtype)


def label_chunk(
    xy: np.ndarray, present: np.ndarray, window_index: np.ndarray, is_target: np.ndarray,
    geometry: PatchGeometry, cfg: Mapping[str, Any], obs_len: int, pred_len: int, seconds_per_step: float,
    folder: Path, first_row: int,
) -> np.ndarray:
    """Label whole windows into rows ``first_row ..`` of the shard in ``folder`` (runs in a worker
    process); returns the targets' neighbour counts."""
    arrays, neighbour_count = chunk_arrays(xy, present, window_index, is_target, geometry, cfg, obs_len, pred_len, seconds_per_step)
    write_rows(folder, first_row, arrays)
    return neighbour_count


def _init_worker() -> None:
    """One torch thread per labelling process: the processes, not the threads, share the cores."""
    torch.set_num_threads(1)


@contextmanager
def labelling_pool(workers: int) -> Iterator[Executor | None]:
    """``workers`` labelling processes (spawned: no forked torch state), or None for in-process work."""
    if workers <= 1:
        yield None
        return
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker) as pool:
        yield pool


def label_source(
    rows: pa.Table, geometry: PatchGeometry, cfg: Mapping[str, Any], obs_len: int, pred_len: int, folder: Path,
    pool: Executor | None = None, *, seconds_per_step: float,
) -> pa.Table:
    """All targets of one source file's windows -> arrays in ``folder``; returns their index rows.
    ``seconds_per_step``: the step duration (``data.<dataset>.seconds_per_step``).

    Chunks of whole windows (at most about ``cfg["chunk_targets"]`` targets, a multiple of
    ``cfg["workers"]`` of them) run in ``pool``'s processes if given, each writing its own rows of
    the shard. Every target's arrays depend on its own window
    only, so neither the split nor the processes change a bit of the output."""
    steps = obs_len + pred_len
    xy = fixed_list_to_numpy(rows["xy"], (steps, 2)).astype(np.float64)
    present = fixed_list_to_numpy(rows["present"], (steps,))
    is_target = rows["is_target"].to_numpy(zero_copy_only=False)
    _, window_index = np.unique(rows["window_id"].to_numpy(), return_inverse=True)
    chunks = _chunks(window_index, is_target, int(cfg["chunk_targets"]), int(cfg["workers"]) if pool is not None else 1)
    first_rows = np.cumsum([0] + [int(is_target[c].sum()) for c in chunks])[:-1].tolist()
    writer = ShardWriter(folder, int(is_target.sum()), target_spec(geometry, obs_len, pred_len))
    args = [(xy[c], present[c], window_index[c], is_target[c], geometry, dict(cfg), obs_len, pred_len, seconds_per_step, folder, first)
            for c, first in zip(chunks, first_rows)]  # fmt: skip
    counts = list(pool.map(label_chunk, *zip(*args)) if pool is not None and args else (label_chunk(*a) for a in args))
    writer.close()
    targets = rows.filter(rows["is_target"])
    n = targets.num_rows
    return pa.table(
        {
            "dataset": targets["dataset"],
            "scene": targets["scene"],
            "source_file": targets["source_file"],
            "shard": pa.array([folder.name] * n, pa.string()),
            "offset": pa.array(np.arange(n), pa.int64()),
            "window_id": targets["window_id"],
            "agent_id": targets["agent_id"],
            "neighbour_count": pa.array(np.concatenate(counts) if counts else [], pa.int32()),
        },
        schema=INDEX_SCHEMA,
    )


def label_dataset(
    windows_path: Path, cfg: Mapping[str, Any], obs_len: int, pred_len: int, out_dir: Path, seconds_per_step: float
) -> dict[str, int]:
    """Label every source file of a dataset into ``out_dir`` (replaced atomically when complete), in
    ``cfg["workers"]`` processes; ``seconds_per_step``: the dataset's step duration."""
    geometry = geometry_of(cfg)
    windows = read_stage_table(windows_path, window_schema(obs_len + pred_len))
    sources = sorted(pc.unique(windows["source_file"]).to_pylist())
    with atomic_directory(out_dir) as tmp, labelling_pool(int(cfg["workers"])) as pool:
        indexes = []
        for source in tqdm(sources, desc=f"label {out_dir.name}", unit="file"):
            rows = windows.filter(pc.equal(windows["source_file"], source))
            indexes.append(label_source(rows, geometry, cfg, obs_len, pred_len, tmp / source_key(source), pool,
                                        seconds_per_step=seconds_per_step))  # fmt: skip
        index = pa.concat_tables(indexes) if indexes else INDEX_SCHEMA.empty_table()
        write_parquet(index, tmp / "index.parquet")
    return {"rows": index.num_rows, "files": len(sources)}
