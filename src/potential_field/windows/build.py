"""Window construction per source file, vectorised over frames and agents."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from potential_field.errors import InputError
from potential_field.windows.schema import SORT_KEYS, window_schema, window_table


def _file_grid(rows: pa.Table, frames_per_step: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Dense (F, A) layout of one file: frame-grid index and agent index of each row."""
    frame = rows["frame"].to_numpy()
    first = int(frame.min())
    step_index = (frame - first) // frames_per_step
    agents, agent_index = np.unique(rows["agent_id"].to_numpy(), return_inverse=True)
    return first, step_index, agents, agent_index, frame


def _positions(rows: pa.Table) -> tuple[np.ndarray, np.ndarray]:
    xy = np.stack([rows["x"].to_numpy(), rows["y"].to_numpy()], axis=1)
    uv = np.stack([rows["u"].to_numpy(), rows["v"].to_numpy()], axis=1)
    return xy, uv


def scene_windows(
    rows: pa.Table, frames_per_step: int, steps: int, stride: int, min_agents: int,
    target_types: Sequence[str] | None = None,
) -> pa.Table:  # fmt: skip
    """ETH/UCY protocol on one file: every ``stride``-th start on the frame grid whose ``steps`` frames
    hold at least ``min_agents`` agents present throughout; those agents are the targets and every
    other agent seen in the window is a member (neighbour) with its presence mask.
    ``target_types``: only agents of these types (their first row's ``agent_type``) can be targets;
    ``None`` allows every type. Other agents remain members.
    """
    first, step_index, agents, agent_index, _ = _file_grid(rows, frames_per_step)
    n_steps, n_agents = int(step_index.max()) + 1, len(agents)
    xy_rows, uv_rows = _positions(rows)
    present = np.zeros((n_steps, n_agents), dtype=bool)
    present[step_index, agent_index] = True
    xy = np.zeros((n_steps, n_agents, 2))
    uv = np.zeros((n_steps, n_agents, 2))
    xy[step_index, agent_index] = xy_rows
    uv[step_index, agent_index] = uv_rows
    if n_steps < steps:
        return window_schema(steps).empty_table()
    counts = np.cumsum(np.vstack([np.zeros((1, n_agents), dtype=np.int64), present]), axis=0)
    in_window = counts[steps:] - counts[:-steps]  # (W, A) steps present in window starting at w
    full = in_window == steps
    if target_types is not None:
        first_row = np.unique(agent_index, return_index=True)[1]
        eligible = np.isin(rows["agent_type"].to_numpy(zero_copy_only=False)[first_row], list(target_types))
        full &= eligible[None, :]
    starts = np.arange(len(in_window))
    keep = (full.sum(axis=1) >= min_agents) & (starts % stride == 0)
    member_w, member_a = np.nonzero(in_window[keep] > 0)
    member_w = starts[keep][member_w]
    grid = member_w[:, None] + np.arange(steps)  # (M, T) frame-grid indices
    start_frame = first + member_w * frames_per_step
    return window_table(
        dataset=rows["dataset"][0].as_py(),
        scene=rows["scene"][0].as_py(),
        source_file=rows["source_file"][0].as_py(),
        window_id=start_frame,
        start_frame=start_frame,
        agent_id=agents[member_a],
        is_target=full[member_w, member_a],
        present=present[grid, member_a[:, None]],
        xy=xy[grid, member_a[:, None]],
        uv=uv[grid, member_a[:, None]],
    )


def segment_windows(rows: pa.Table, frames_per_step: int, steps: int, source: str) -> pa.Table:
    """TrajNet protocol on one file: each agent id is one ``steps``-long segment and one target;
    its members are every segment overlapping it in time, masked to the target's frames.
    """
    order = np.lexsort((rows["frame"].to_numpy(), rows["agent_id"].to_numpy()))
    rows = rows.take(pa.array(order))
    agents, counts = np.unique(rows["agent_id"].to_numpy(), return_counts=True)
    if (counts != steps).any():
        bad = int(np.flatnonzero(counts != steps)[0])
        raise InputError(source, f"agent {agents[bad]} has {counts[bad]} steps; segments must have {steps}")
    frame = rows["frame"].to_numpy().reshape(-1, steps)
    if (np.diff(frame, axis=1) != frames_per_step).any():
        bad = int(np.flatnonzero((np.diff(frame, axis=1) != frames_per_step).any(axis=1))[0])
        raise InputError(source, f"agent {agents[bad]} skips frames; segments must be {steps} consecutive steps")
    xy_rows, uv_rows = _positions(rows)
    xy, uv = xy_rows.reshape(-1, steps, 2), uv_rows.reshape(-1, steps, 2)
    start, end = frame[:, 0], frame[:, -1]
    target, member = np.nonzero((start[None, :] <= end[:, None]) & (start[:, None] <= end[None, :]))
    offset = (start[member] - start[target]) // frames_per_step  # member's step 0 in target steps
    member_step = np.arange(steps)[None, :] - offset[:, None]  # (P, T) index into the member's segment
    present = (member_step >= 0) & (member_step < steps)
    member_step = np.clip(member_step, 0, steps - 1)
    return window_table(
        dataset=rows["dataset"][0].as_py(),
        scene=rows["scene"][0].as_py(),
        source_file=rows["source_file"][0].as_py(),
        window_id=agents[target],
        start_frame=start[target],
        agent_id=agents[member],
        is_target=target == member,
        present=present,
        xy=xy[member[:, None], member_step],
        uv=uv[member[:, None], member_step],
    )


def build_windows(trajectories: pa.Table, cfg: Mapping[str, Any], frames_per_step: int, raw_dir: str) -> pa.Table:
    """Windows of every source file of a dataset, sorted by (source_file, window_id, agent_id).

    ``cfg`` is the dataset's ``windows`` config; ``raw_dir`` prefixes source files in error messages.
    """
    protocol = cfg["protocol"]
    steps = int(cfg["obs_len"]) + int(cfg["pred_len"])
    tables = []
    for source in sorted(pc.unique(trajectories["source_file"]).to_pylist()):
        rows = trajectories.filter(pc.equal(trajectories["source_file"], source))
        if protocol == "scene":
            tables.append(
                scene_windows(rows, frames_per_step, steps, int(cfg["stride"]), int(cfg["min_agents"]), cfg.get("target_types"))
            )
        elif protocol == "segment":
            tables.append(segment_windows(rows, frames_per_step, steps, f"{raw_dir}/{source}"))
        else:
            raise ValueError(f"unknown window protocol {protocol!r}")
    if not tables:
        return window_schema(steps).empty_table()
    return pa.concat_tables(tables).sort_by(SORT_KEYS)
