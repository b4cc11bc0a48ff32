"""Per-target training arrays from windows: inertial field, neighbours' field, future motion, observed features.

A batch of windows is given member-wise: member m of window `window_index[m]` has positions
xy_world[m] (total_len steps, world meters) present where present[m]. Targets (is_target) must be
present at every step. Everything is expressed in each target's agent frame
(`potential_field.geometry.frames`) with the cell convention of `potential_field.fields.raster`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from potential_field.fields.observed import observed_columns
from potential_field.fields.potential import potential_values_batch
from potential_field.fields.raster import rasterize_potentials, rasterize_potentials_summed
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell, transform_points


@dataclass(frozen=True)
class TargetSamples:
    """Training arrays of K targets (K = is_target.sum(), in member order); pred = total - obs.

    member_index: (K,) int, the target's row in the member arrays.
    world_to_cell: (K, 3, 3) float64, world meters -> agent-frame cells.
    observed: the observed steps with the targets' neighbours (``observe_targets``), for the
        arrays built from the same pairs (``observed_features``).
    inertial_field, inertial_visited: (K, H, W) float32 / bool, field of the full sample (Eq. 7
        over all total_len steps).
    neighbour_field, neighbour_visited: (K, H, W) float32 / bool, B = sum of the neighbours'
        observed-track fields and the union of their masks. neighbour_count: (K,) int.
    future_cells: (K, pred, 2) float64, true positions (col, row) at steps obs_len .. total_len-1.
    step_start_cells: (K, pred, 2) float64, positions at steps obs_len-1 .. total_len-2, where
        future step k starts (where the rollout reads its fields).
    step_direction: (K, pred, 2) float64, unit (col, row) direction of future step k
        (start -> future position); 0 where not step_moving.
    step_moving: (K, pred) bool, step longer than min_step_m (its direction is defined).
    step_speed_cells: (K, pred) float64, step length in cells per step (per δt).
    step_speed_m: (K, pred) float64, step length in meters per step (per δt).
    """

    member_index: np.ndarray
    world_to_cell: np.ndarray
    observed: ObservedTargets
    inertial_field: np.ndarray
    inertial_visited: np.ndarray
    neighbour_field: np.ndarray
    neighbour_visited: np.ndarray
    neighbour_count: np.ndarray
    future_cells: np.ndarray
    step_start_cells: np.ndarray
    step_direction: np.ndarray
    step_moving: np.ndarray
    step_speed_cells: np.ndarray
    step_speed_m: np.ndarray


MAX_PAIRS = 1 << 18  # (target, neighbour) pairs rasterised at once: about 0.5 kB each, so ~130 MB


class NeighbourIndex:
    """Spatial index of the members present at the last observed step, one KD-tree for all windows.

    Each member is the point (window code x spacing, x, y) with spacing > 2 r: members of different
    windows are farther apart than r, so one tree serves every window, and a query costs the pairs
    within r, not every (target, member) pair of a window. The tree only proposes candidates (its
    radius is widened by 1e-9 against rounding); the test ``‖x_t^c - x_t‖ <= r`` is applied exactly
    as written, so the pairs are those of the all-pairs definition.

    last_xy_world: (M, 2) world meters at the last observed step. present_last: (M,) bool.
    window_index: (M,) int. radius_m: r in meters (inclusive), finite.
    """

    def __init__(self, last_xy_world: np.ndarray, present_last: np.ndarray, window_index: np.ndarray, radius_m: float):
        if not np.isfinite(radius_m) or radius_m < 0:
            raise ValueError(f"neighbour radius must be finite and >= 0, got {radius_m}")
        self.xy = np.asarray(last_xy_world, dtype=np.float64)
        self.present = np.asarray(present_last, dtype=bool)
        self.radius = float(radius_m)
        window = np.unique(np.asarray(window_index), return_inverse=True)[1].reshape(-1)
        self.points = np.column_stack([window * (2.0 * self.radius + 1.0), self.xy])
        self.members = np.flatnonzero(self.present)
        self.tree = cKDTree(self.points[self.members])
        self.query_radius = self.radius * (1.0 + 1e-9) + 1e-9

    def pairs(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(target_member (P,), neighbour_member (P,)) of the member rows ``targets``, sorted by target then member."""
        targets = np.asarray(targets)[self.present[targets]]
        if not len(targets) or not len(self.members):
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        found = cKDTree(self.points[targets]).sparse_distance_matrix(self.tree, self.query_radius, output_type="ndarray")
        target_member, member = targets[found["i"]].astype(np.int64), self.members[found["j"]].astype(np.int64)
        gap = self.xy[member] - self.xy[target_member]
        keep = (member != target_member) & (np.linalg.norm(gap, axis=1) <= self.radius)
        order = np.lexsort((member[keep], target_member[keep]))
        return target_member[keep][order], member[keep][order]


def neighbour_pairs(
    last_xy_world: np.ndarray,
    present_last: np.ndarray,
    window_index: np.ndarray,
    is_target: np.ndarray,
    radius_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(target, neighbour) member pairs: same window, neighbour present, ‖x_t^c - x_t‖ <= r.

    last_xy_world: (M, 2) world meters at the last observed step. present_last: (M,) bool.
    window_index: (M,) int. is_target: (M,) bool. radius_m: r in meters (inclusive).
    Returns (target_member (P,), neighbour_member (P,)) int, sorted by target then member.
    Memory follows the pairs within r (``NeighbourIndex``), not the members of a window squared.
    """
    index = NeighbourIndex(last_xy_world, present_last, window_index, radius_m)
    return index.pairs(np.flatnonzero(is_target))


@dataclass(frozen=True)
class ObservedTargets:
    """The observed steps of a batch of windows with its targets' frames and neighbours, checked and
    found once for every array built from them (B, the observed features, the neighbour states).

    xy: (M, t_obs, 2) world meters (any value where absent); present: (M, t_obs) bool; window:
    (M,) window codes 0..; targets: (K,) the targets' member rows; world_to_cell: (K, 3, 3) their
    agent frames; radius_m: r. pair_target, pair_member: (P,) member rows of the (target, neighbour)
    pairs within r at the last observed step, sorted by target then member (``NeighbourIndex``);
    pair_slot: (P,) the pair's target index 0..K-1. last_velocity: (M, 2) meters per step of the
    last observed step, 0 for a member absent at either of the last two steps.
    """

    xy: np.ndarray
    present: np.ndarray
    window: np.ndarray
    targets: np.ndarray
    world_to_cell: np.ndarray
    radius_m: float
    pair_target: np.ndarray
    pair_member: np.ndarray
    pair_slot: np.ndarray
    last_velocity: np.ndarray


def observe_targets(
    observed_xy_world: np.ndarray,
    observed_present: np.ndarray,
    window_index: np.ndarray,
    is_target: np.ndarray,
    world_to_cell: np.ndarray,
    neighbour_radius_m: float,
) -> ObservedTargets:
    """``ObservedTargets`` of member-wise observed steps (module docstring): targets are the members
    ``is_target``, present at every observed step; world_to_cell are their frames in member order.
    Raises ValueError on inconsistent shapes, fewer than two observed steps or a target missing."""
    xy = np.asarray(observed_xy_world, dtype=np.float64)
    present = np.asarray(observed_present, dtype=bool)
    targets = np.flatnonzero(is_target)
    if xy.ndim != 3 or xy.shape[1] < 2 or present.shape != xy.shape[:2]:
        raise ValueError(f"need observed_xy_world (M, t_obs >= 2, 2) and observed_present (M, t_obs), got {xy.shape}, {present.shape}")
    if np.shape(window_index) != (len(xy),) or np.shape(is_target) != (len(xy),):
        raise ValueError("window_index and is_target must be (M,)")
    if np.shape(world_to_cell) != (len(targets), 3, 3):
        raise ValueError(f"need world_to_cell ({len(targets)}, 3, 3) for the targets, got {np.shape(world_to_cell)}")
    if not present[targets].all():
        raise ValueError("targets must be present at every observed step")
    window = np.unique(np.asarray(window_index), return_inverse=True)[1].reshape(-1)
    pair_target, pair_member = NeighbourIndex(xy[:, -1], present[:, -1], window, neighbour_radius_m).pairs(targets)
    slot = np.full(len(xy), -1)
    slot[targets] = np.arange(len(targets))
    moving_known = (present[:, -1] & present[:, -2])[:, None]
    return ObservedTargets(
        xy=xy, present=present, window=window, targets=targets, world_to_cell=np.asarray(world_to_cell, dtype=np.float64),
        radius_m=float(neighbour_radius_m), pair_target=pair_target, pair_member=pair_member, pair_slot=slot[pair_target],
        last_velocity=np.where(moving_known, xy[:, -1] - xy[:, -2], 0.0),
    )  # fmt: skip


def pair_chunks(counts: np.ndarray, max_pairs: int) -> list[slice]:
    """Consecutive slices of the targets whose ``counts`` (pairs per target) sum to at most
    ``max_pairs``, or one target per slice where that alone is more."""
    chunks, start = [], 0
    total = np.cumsum(counts)
    while start < len(counts):
        base = total[start - 1] if start else 0
        stop = max(int(np.searchsorted(total, base + max_pairs, side="right")), start + 1)
        chunks.append(slice(start, stop))
        start = stop
    return chunks


def neighbours_field(observed: ObservedTargets, geometry: PatchGeometry, width_cells: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """B = sum of the neighbours' observed-track fields, in each target's agent frame.

    A neighbour is another member of the target's window present at the last observed step within
    r of the target there (``observed``'s pairs); its track is its contiguous present run ending at
    that step, labelled with Eq. 7.
    Returns (field (K, H, W) float32, visited (K, H, W) bool, neighbour count (K,) int).
    """
    xy, n_targets = observed.xy, len(observed.targets)
    # Contiguous present run ending at the last observed step.
    observed_run = np.cumprod(observed.present[:, ::-1], axis=1)[:, ::-1].astype(bool)
    observed_potentials = potential_values_batch(xy, observed_run)
    field = np.zeros((n_targets, *geometry.hw), np.float32)
    visited = np.zeros((n_targets, *geometry.hw), bool)
    count = np.bincount(observed.pair_slot, minlength=n_targets).astype(np.int64)
    first_pair = np.r_[0, np.cumsum(count)]
    # Targets in chunks of at most MAX_PAIRS pairs: a crowd within r of each other costs time, not memory.
    # Each target's sum runs over its neighbours in member order whatever the chunking (same bytes).
    for chunk in pair_chunks(count, MAX_PAIRS):
        pairs = slice(first_pair[chunk.start], first_pair[chunk.stop])
        pair_slot, pair_member = observed.pair_slot[pairs], observed.pair_member[pairs]
        field[chunk], visited[chunk] = rasterize_potentials_summed(
            transform_points(observed.world_to_cell[pair_slot], xy[pair_member]),
            observed_potentials[pair_member], observed_run[pair_member],
            pair_slot - chunk.start, chunk.stop - chunk.start, geometry.hw, width_cells,
        )
    return field, visited, count


def _window_medians(values: np.ndarray, window: np.ndarray, n_windows: int) -> np.ndarray:
    """(n_windows,) median of ``values`` per window (the mean of the two middle ones for an even
    count; NaN for a window without values), by one sort."""
    order = np.lexsort((values, window))
    counts = np.bincount(window, minlength=n_windows)
    starts = np.cumsum(counts) - counts
    sorted_values = np.r_[values[order], np.nan]  # the sentinel answers empty windows
    low = np.where(counts > 0, starts + (counts - 1) // 2, len(values))
    high = np.where(counts > 0, starts + counts // 2, len(values))
    return 0.5 * (sorted_values[low] + sorted_values[high])


def observed_features(observed: ObservedTargets, stopped_step_m: float) -> np.ndarray:
    """The observed features (`potential_field.fields.observed`) of every target, in member order.

    stopped_step_m: the stopped threshold, meters per step.
    Returns (K, F) float32, the columns of `observed_columns(t_obs)` in order.
    """
    xy, targets, last_velocity = observed.xy, observed.targets, observed.last_velocity
    linear = observed.world_to_cell[:, :2, :2]  # meters -> cells (rotation x scale)
    cells_per_m = np.linalg.norm(linear[:, 0], axis=1)

    steps_m = np.diff(xy[targets], axis=1)  # (K, t_obs - 1, 2)
    step_speeds = np.linalg.norm(np.einsum("kij,ktj->kti", linear, steps_m), axis=2)
    stopped = np.linalg.norm(steps_m[:, -1], axis=1) < stopped_step_m

    pair_target, pair_member, pair_slot = observed.pair_target, observed.pair_member, observed.pair_slot
    count = np.bincount(pair_slot, minlength=len(targets))
    gap = np.einsum("pij,pj->pi", linear[pair_slot], xy[pair_member, -1] - xy[pair_target, -1])  # cells
    distance = np.linalg.norm(gap, axis=1)
    relative = np.einsum("pij,pj->pi", linear[pair_slot], last_velocity[pair_target] - last_velocity[pair_member])
    closing = np.where(distance > 0, np.sum(relative * gap, axis=1) / np.where(distance > 0, distance, 1.0), 0.0)
    ahead = np.flatnonzero(gap[:, 0] > 0)
    nearest = ahead[np.lexsort((distance[ahead], pair_slot[ahead]))]  # pairs stay in member order within a tie
    first = nearest[np.unique(pair_slot[nearest], return_index=True)[1]]
    ahead_distance = observed.radius_m * cells_per_m
    ahead_closing = np.zeros(len(targets))
    ahead_present = np.zeros(len(targets))
    ahead_distance[pair_slot[first]] = distance[first]
    ahead_closing[pair_slot[first]] = closing[first]
    ahead_present[pair_slot[first]] = 1.0

    window = observed.window
    known = np.flatnonzero(observed.present[:, -1] & observed.present[:, -2])
    median_m = _window_medians(np.linalg.norm(last_velocity[known], axis=1), window[known], int(window.max(initial=-1)) + 1)
    scene_speed = median_m[window[targets]] * cells_per_m

    families = {
        "step_speeds": step_speeds,
        "speed_changes": np.diff(step_speeds, axis=1),
        "stopped": stopped[:, None],
        "neighbours": count[:, None],
        "nearest_ahead": np.stack([ahead_distance, ahead_closing, ahead_present], axis=1),
        "scene_speed": scene_speed[:, None],
    }
    return np.concatenate([families[family] for family in observed_columns(xy.shape[1])], axis=1, dtype=np.float32)


def target_samples(
    xy_world: np.ndarray,
    present: np.ndarray,
    window_index: np.ndarray,
    is_target: np.ndarray,
    geometry: PatchGeometry,
    width_cells: float,
    neighbour_radius_m: float,
    obs_len: int,
    total_len: int,
    min_step_m: float = 1e-3,
) -> TargetSamples:
    """Inertial field, neighbours' field B and future motion of every target, in its agent frame.

    xy_world: (M, total_len, 2) world meters (any value where absent). present: (M, total_len) bool.
    window_index: (M,) int grouping members into windows. is_target: (M,) bool.
    width_cells: trajectory width w in cells. neighbour_radius_m: r in meters.
    A neighbour is another member of the target's window present at step obs_len - 1 within r of
    the target there; its observed track is its contiguous present run ending at step obs_len - 1
    (steps before a gap are dropped), labelled with Eq. 7 over that run.
    min_step_m: future steps shorter than this (meters) have no direction (step_moving False).
    Raises ValueError on inconsistent shapes or a target missing at some step.
    """
    xy_world = np.asarray(xy_world, dtype=np.float64)
    present = np.asarray(present, dtype=bool)
    is_target = np.asarray(is_target, dtype=bool)
    n_members = xy_world.shape[0]
    if xy_world.shape != (n_members, total_len, 2) or present.shape != (n_members, total_len):
        raise ValueError(
            f"need xy_world (M, {total_len}, 2) and present (M, {total_len}), "
            f"got {xy_world.shape} and {present.shape}"
        )
    if np.shape(window_index) != (n_members,) or is_target.shape != (n_members,):
        raise ValueError("window_index and is_target must be (M,)")
    if not 1 <= obs_len < total_len:
        raise ValueError(f"need 1 <= obs_len < total_len, got {obs_len}, {total_len}")
    targets = np.flatnonzero(is_target)
    if not present[targets].all():
        raise ValueError("targets must be present at every step")
    grid_hw = geometry.hw

    world_to_cell = agent_world_to_cell(xy_world[targets, :obs_len], geometry)
    sample_cells = transform_points(world_to_cell, xy_world[targets])
    inertial_field, inertial_visited = rasterize_potentials(
        sample_cells, potential_values_batch(xy_world[targets]),
        np.ones((len(targets), total_len), bool), grid_hw, width_cells,
    )

    observed = observe_targets(xy_world[:, :obs_len], present[:, :obs_len], window_index, is_target, world_to_cell, neighbour_radius_m)
    neighbour_field, neighbour_visited, neighbour_count = neighbours_field(observed, geometry, width_cells)

    step_start_cells = sample_cells[:, obs_len - 1 : -1]
    future_cells = sample_cells[:, obs_len:]
    step_cells = future_cells - step_start_cells
    step_speed_cells = np.linalg.norm(step_cells, axis=2)
    step_speed_m = np.linalg.norm(np.diff(xy_world[targets, obs_len - 1 :], axis=1), axis=2)
    step_moving = step_speed_m > min_step_m
    step_direction = np.where(
        step_moving[..., None],
        step_cells / np.where(step_moving, step_speed_cells, 1.0)[..., None],
        0.0,
    )
    return TargetSamples(
        member_index=targets,
        world_to_cell=world_to_cell,
        observed=observed,
        inertial_field=inertial_field,
        inertial_visited=inertial_visited,
        neighbour_field=neighbour_field,
        neighbour_visited=neighbour_visited,
        neighbour_count=neighbour_count,
        future_cells=future_cells,
        step_start_cells=step_start_cells,
        step_direction=step_direction,
        step_moving=step_moving,
        step_speed_cells=step_speed_cells,
        step_speed_m=step_speed_m,
    )
