"""Collisions: which predicted targets come within a radius of another agent's ground-truth position at
the same future step (positions in meters). The collision rate is the share of them (for K samples:
averaged over the samples), over all targets or a subset's rows (evaluate.py)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class WindowMembers:
    """Who can collide with whom: every other member of a target's window.

    target_member: (N,) each target's own member row; member_window: (M,) integer window key of each
    member (e.g. a file-and-window code). The (target, member) pairs are never listed: a window of
    10,000 agents would make 10^8 of them; ``collided`` finds the close ones with a spatial index.
    """

    target_member: np.ndarray
    member_window: np.ndarray


def collided(predicted: np.ndarray, members: WindowMembers, member_xy: np.ndarray, member_present: np.ndarray, radius: float) -> np.ndarray:
    """Per target (and sample), whether it comes within ``radius`` of another agent's true position:
    (N,) or (N, K) bool (``collided_within`` at one radius)."""
    return collided_within(predicted, members, member_xy, member_present, (radius,))[0]


def collided_within(
    predicted: np.ndarray, members: WindowMembers, member_xy: np.ndarray, member_present: np.ndarray, radii: Sequence[float]
) -> np.ndarray:
    """Per radius, target (and sample), whether it comes within that radius of another agent's true position.

    predicted: (N, T, 2) or (N, K, T, 2) meters; member_xy: (M, T, 2) true future positions of every
    window member, member_present: (M, T). Returns (R, N) or (R, N, K) bool, one row per radius.

    Per step, one KD-tree holds the present members as points (window code x spacing, x, y), spacing
    > 2 x the largest radius, so members of other windows are never within reach; it proposes candidates
    within the largest radius (widened by 1e-9 against rounding) and the test ``‖prediction - member‖ <
    radius`` is applied as written, per radius: one search serves every radius. Memory follows the
    agents and the close pairs, not the members of a window squared.
    """
    samples = predicted if predicted.ndim == 4 else predicted[:, None]
    radius = np.asarray(radii, dtype=float)
    hit = np.zeros((len(radius), *samples.shape[:2]), dtype=bool)
    spacing = 2.0 * radius.max() + 1.0
    window = np.unique(members.member_window, return_inverse=True)[1].reshape(-1) * spacing
    target_window = window[members.target_member]
    reach = radius.max() * (1.0 + 1e-9) + 1e-9
    for step in range(samples.shape[2]):  # a loop over the predicted steps and the samples, not the agents
        present = np.flatnonzero(member_present[:, step])
        if not len(present):
            continue
        tree = cKDTree(np.column_stack([window[present], member_xy[present, step]]))
        for k in range(samples.shape[1]):
            position = samples[:, k, step]
            finite = np.flatnonzero(np.isfinite(position).all(axis=1))  # a non-finite prediction collides with nothing
            query = cKDTree(np.column_stack([target_window[finite], position[finite]]))
            found = query.sparse_distance_matrix(tree, reach, output_type="ndarray")
            target, member = finite[found["i"]], present[found["j"]]
            gap = np.linalg.norm(position[target] - member_xy[member, step], axis=-1)
            other = member != members.target_member[target]
            for r, within in enumerate(radius):  # a loop over the radii (two)
                hit[r, target[other & (gap < within)], k] = True
    return hit if predicted.ndim == 4 else hit[:, :, 0]
