"""Stage ``neighbours``: every target's nearest neighbours at the last observed step, in its agent frame.

The social network (ρ, ``potential_field.models.social``) draws its input channels from these
states: where each neighbour is, how it moves, and where constant velocity takes it. Only observed
data enter (positions at the last observed step, velocities from its last observed step), never a
neighbour's future. The rows follow the label stage's shards and offsets, so one index serves both.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from potential_field.data.atomic import atomic_directory
from potential_field.errors import InputError
from potential_field.fields.store import INDEX_SCHEMA, ShardWriter, load_array, source_key
from potential_field.fields.targets import ObservedTargets, observe_targets
from potential_field.paths import read_stage_table
from potential_field.windows.schema import fixed_list_to_numpy, window_schema

STATE_COLUMNS = ("col", "row", "velocity_col", "velocity_row")  # cells, cells per step


def neighbour_states(observed: ObservedTargets, max_neighbours: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``max_neighbours`` nearest neighbours of every target (member order), nearest first.

    A neighbour is another member of the target's window present at the last observed step within
    r of the target there (``observed``'s pairs, the neighbours of B). Its velocity is its last
    observed step (0 where it was absent at the step before).
    Returns states (K, max_neighbours, 4) float32 (``STATE_COLUMNS``: agent-frame cells and cells per
    step; 0 in empty slots) and present (K, max_neighbours) bool. Ties keep member order.
    """
    if max_neighbours < 1:
        raise ValueError(f"max_neighbours must be >= 1, got {max_neighbours}")
    xy, slot, member = observed.xy, observed.pair_slot, observed.pair_member
    distance = np.linalg.norm(xy[member, -1] - xy[observed.pair_target, -1], axis=1)
    order = np.lexsort((member, distance, slot))  # per target: nearest first, then member order
    slot, member = slot[order], member[order]
    rank = np.arange(len(slot)) - np.searchsorted(slot, slot)  # position within the target's neighbours
    keep = rank < max_neighbours
    slot, member, rank = slot[keep], member[keep], rank[keep]
    linear, shift = observed.world_to_cell[slot, :2, :2], observed.world_to_cell[slot, :2, 2]
    n_targets = len(observed.targets)
    states = np.zeros((n_targets, max_neighbours, 4), np.float32)
    states[slot, rank, :2] = np.einsum("pij,pj->pi", linear, xy[member, -1]) + shift
    states[slot, rank, 2:] = np.einsum("pij,pj->pi", linear, observed.last_velocity[member])
    occupied = np.zeros((n_targets, max_neighbours), bool)
    occupied[slot, rank] = True
    return states, occupied


def neighbours_dataset(
    windows_path: Path, fields_dir: Path, out_dir: Path, radius_m: float, max_neighbours: int, obs_len: int, pred_len: int
) -> dict[str, int]:
    """Neighbour states of every labelled target of a dataset, one shard per source file (the label
    stage's shard names and row order), written to ``out_dir`` atomically."""
    steps = obs_len + pred_len
    index = read_stage_table(fields_dir / "index.parquet", INDEX_SCHEMA, columns=["shard", "offset"]).to_pandas()
    windows = read_stage_table(windows_path, window_schema(steps), columns=["source_file", "window_id", "is_target", "present", "xy"])
    sources = sorted(pc.unique(windows["source_file"]).to_pylist())
    spec = {"neighbour_states": ((max_neighbours, 4), np.dtype(np.float32)), "neighbour_present": ((max_neighbours,), np.dtype(bool))}
    rows = 0
    with atomic_directory(out_dir) as tmp:
        for source in sources:
            shard = source_key(source)
            table = windows.filter(pc.equal(windows["source_file"], source))
            is_target = table["is_target"].to_numpy(zero_copy_only=False)
            labelled = int((index["shard"] == shard).sum())
            world_to_cell = np.asarray(load_array(fields_dir / shard, "world_to_cell", labelled))
            if labelled != int(is_target.sum()):
                raise InputError(fields_dir / shard, f"{labelled} labelled targets, but the windows of {source} hold {int(is_target.sum())}: rerun stage label")
            xy = fixed_list_to_numpy(table["xy"], (steps, 2))[:, :obs_len].astype(np.float64)
            present = fixed_list_to_numpy(table["present"], (steps,))[:, :obs_len]
            _, window_index = np.unique(table["window_id"].to_numpy(), return_inverse=True)
            observed = observe_targets(xy, present, window_index, is_target, world_to_cell, radius_m)
            states, occupied = neighbour_states(observed, max_neighbours)
            writer = ShardWriter(tmp / shard, labelled, spec)
            writer.write(0, {"neighbour_states": states, "neighbour_present": occupied})
            writer.close()
            rows += labelled
    return {"rows": rows, "files": len(sources)}

