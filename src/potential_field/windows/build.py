"""Window construction per source file, vectorised over frames and agents."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from potential_field.errors import InputError
from potential_field.windows.schema import SORT_KEYS, window_schema, window_table


def _positions(rows: pa.Table) -> tuple[np.ndarray, np.ndarray]:
    xy = np.stack([rows["x"].to_numpy(), rows["y"].to_numpy()], axis=1)
    uv = np.stack([rows["u"].to_numpy(), rows["v"].to_numpy()], axis=1)
    return xy, uv


def _ranges(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(owner, value) for every integer value in each half-open range [lo[i], hi[i]); empty ranges add nothing."""
    length = np.maximum(hi - lo, 0)
    owner = np.repeat(np.arange(len(lo)), length)
    offset = np.arange(len(owner)) - np.repeat(np.cumsum(length) - length, length)
    return owner, lo[owner] + offset


class _Tracks:
    """One file's rows as runs of consecutive grid steps per agent (sparse: no steps x agents grid).

    ``step`` is each row's index on the file's frame grid; rows are kept sorted by (agent, step), so
    the row of (agent, step) is found by binary search and memory follows the number of rows,
    whatever the frame span.
    """

    def __init__(self, rows: pa.Table, frames_per_step: int):
        frame = rows["frame"].to_numpy()
        self.first = int(frame.min())
        step = (frame - self.first) // frames_per_step
        self.agents, agent_index = np.unique(rows["agent_id"].to_numpy(), return_inverse=True)
        first_row = np.unique(agent_index, return_index=True)[1]  # each agent's first row in file order
        self.first_type = rows["agent_type"].to_numpy(zero_copy_only=False)[first_row]
        self.order = np.lexsort((step, agent_index))
        self.agent, self.step = agent_index[self.order], step[self.order]
        new_run = np.ones(len(self.step), bool)
        new_run[1:] = (self.agent[1:] != self.agent[:-1]) | (self.step[1:] != self.step[:-1] + 1)
        starts = np.flatnonzero(new_run)
        ends = np.append(starts[1:], len(self.step)) - 1
        self.run_agent, self.run_first, self.run_last = self.agent[starts], self.step[starts], self.step[ends]
        self.steps_seen = np.unique(self.step)  # compact step codes: (agent, code) keys cannot overflow

    def rows_at(self, agent: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(found, row in the input order) of each (agent index, grid step) query; row is 0 where not found."""
        n_codes = len(self.steps_seen)
        code = np.minimum(np.searchsorted(self.steps_seen, step), n_codes - 1)
        found = self.steps_seen[code] == step
        keys = self.agent * n_codes + np.searchsorted(self.steps_seen, self.step)
        wanted = agent * n_codes + code
        at = np.minimum(np.searchsorted(keys, wanted), len(keys) - 1)
        found &= keys[at] == wanted
        return found, np.where(found, self.order[at], 0)


def scene_windows(
    rows: pa.Table, frames_per_step: int, steps: int, stride: int, min_agents: int,
    target_types: Sequence[str] | None = None,
) -> pa.Table:  # fmt: skip
    """ETH/UCY protocol on one file: every ``stride``-th start on the frame grid whose ``steps`` frames
    hold at least ``min_agents`` agents present throughout; those agents are the targets and every
    other agent seen in the window is a member (neighbour) with its presence mask.
    ``target_types``: only agents of these types (their first row's ``agent_type``) can be targets;
    ``None`` allows every type. Other agents remain members.

    Sparse over the frame grid: the starts an agent is fully present from are read off its runs of
    consecutive steps, so time and memory follow the rows and the windows, not the frame span.
    """
    tracks = _Tracks(rows, frames_per_step)
    eligible = np.ones(len(tracks.agents), bool) if target_types is None else np.isin(tracks.first_type, list(target_types))
    full_run = eligible[tracks.run_agent] & (tracks.run_last - tracks.run_first + 1 >= steps)
    first_step = tracks.run_first[full_run]
    _, full_start = _ranges(first_step, tracks.run_last[full_run] - steps + 2)  # starts of full windows, per run
    starts, n_full = np.unique(full_start[full_start % stride == 0], return_counts=True)
    starts = starts[n_full >= min_agents]
    if not len(starts):
        return window_schema(steps).empty_table()
    # A run [first, last] touches the windows starting in [first - steps + 1, last].
    lo = np.searchsorted(starts, tracks.run_first - steps + 1)
    hi = np.searchsorted(starts, tracks.run_last, side="right")
    run, window = _ranges(lo, hi)
    member = np.unique(window * len(tracks.agents) + tracks.run_agent[run])  # (window, agent) sorted, once
    member_w, member_a = starts[member // len(tracks.agents)], member % len(tracks.agents)
    grid = member_w[:, None] + np.arange(steps)  # (M, T) frame-grid steps
    present, at = tracks.rows_at(np.broadcast_to(member_a[:, None], grid.shape), grid)
    xy_rows, uv_rows = _positions(rows)
    start_frame = tracks.first + member_w * frames_per_step
    return window_table(
        dataset=rows["dataset"][0].as_py(),
        scene=rows["scene"][0].as_py(),
        source_file=rows["source_file"][0].as_py(),
        window_id=start_frame,
        start_frame=start_frame,
        agent_id=tracks.agents[member_a],
        is_target=present.all(axis=1) & eligible[member_a],
        present=present,
        xy=xy_rows[at],
        uv=uv_rows[at],
    )


def longest_track(trajectories: pa.Table, frames_per_step: int) -> int:
    """The most consecutive grid steps any agent of any source file is present for (0 without rows)."""
    longest = 0
    for source in pc.unique(trajectories["source_file"]).to_pylist():
        tracks = _Tracks(trajectories.filter(pc.equal(trajectories["source_file"], source)), frames_per_step)
        longest = max(longest, int((tracks.run_last - tracks.run_first).max()) + 1)
    return longest


def no_windows_reason(dataset: str, cfg: Mapping[str, Any], frames_per_step: int, longest: int) -> str:
    """Why ``dataset``'s windows config (``cfg``) gives no window, in the values of the keys that decide
    it; ``longest``: the longest track's steps (`longest_track`)."""
    steps = f"obs_len + pred_len = {int(cfg['obs_len']) + int(cfg['pred_len'])} consecutive steps of data.{dataset}.frames_per_step = {frames_per_step} frames"
    scene = ""
    if cfg["protocol"] == "scene":
        types = f" of target_types {list(cfg['target_types'])}" if cfg.get("target_types") is not None else ""
        scene = f" with min_agents = {cfg['min_agents']} targets{types} present throughout, starting at a multiple of stride = {cfg['stride']}"
    spans = f"{longest} step" + ("" if longest == 1 else "s")
    return f"windows.{dataset}: no window of {steps}{scene} (the longest track spans {spans}); lower these values"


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
    start = frame[:, 0]
    # Every segment spans the same (steps - 1) * frames_per_step frames: two overlap when their starts
    # differ by at most that. A sweep over the sorted starts lists exactly those pairs (no N x N matrix).
    by_start = np.argsort(start, kind="stable")
    sorted_start, span = start[by_start], (steps - 1) * frames_per_step
    lo = np.searchsorted(sorted_start, start - span)
    target, rank = _ranges(lo, np.searchsorted(sorted_start, start + span, side="right"))
    member = by_start[rank]
    pair_order = np.lexsort((member, target))  # by target, then member (the agent-id order)
    target, member = target[pair_order], member[pair_order]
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
