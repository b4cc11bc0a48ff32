"""Potential labels of trajectory points (paper Eq. 7).

The potential drop over a segment is proportional to its squared length d_τ², with
p(x_1) = +1 and p(x_T) = -1. Writing C_i = Σ_{τ<i} d_τ² (squared length before point i) and
S = Σ_τ d_τ², Eq. 7 is p(x_i) = (S - C_i - C_i) / S = 1 - 2 C_i / S.

Stationary case (S = 0, an agent standing still): the potential falls linearly in the point
index, p_k = 1 - 2 k / (T - 1), so it stays defined, NaN-free and runs from +1 to -1.
A single point (T = 1) gets potential 0, the midpoint of the two end values.
Potentials are invariant to translation, rotation and uniform scaling of the points.
"""

import numpy as np


def potential_values(points_xy: np.ndarray) -> np.ndarray:
    """Eq. 7 potentials of one trajectory.

    points_xy: (T, 2) float, any length unit (meters or cells); T >= 1.
    Returns (T,) float64 in [-1, 1]: +1 at the first point, -1 at the last.
    """
    points_xy = np.asarray(points_xy)
    if points_xy.ndim != 2 or points_xy.shape[1] != 2:
        raise ValueError(f"points_xy must be (T, 2), got {points_xy.shape}")
    return potential_values_batch(points_xy[None])[0]


def potential_values_batch(points_xy: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Eq. 7 potentials of N trajectories, each over its valid run (agents entering/leaving).

    points_xy: (N, T, 2) float, any length unit; values at invalid points are ignored (may be NaN).
    valid: (N, T) bool or None (all valid); each row's True entries must form one contiguous run
    (or none).
    Returns (N, T) float64: Eq. 7 applied to each valid run alone (+1 at its first point, -1 at
    its last) and 0 at invalid points, which `valid` keeps flagging (0 is also a valid mid-run
    potential, so the mask, not the value, says which points carry a label).
    Raises ValueError on a non-contiguous run or a non-finite valid point.
    """
    points_xy = np.asarray(points_xy, dtype=np.float64)
    if points_xy.ndim != 3 or points_xy.shape[2] != 2:
        raise ValueError(f"points_xy must be (N, T, 2), got {points_xy.shape}")
    valid = np.ones(points_xy.shape[:2], bool) if valid is None else np.asarray(valid, bool)
    if valid.shape != points_xy.shape[:2]:
        raise ValueError(f"valid must be {points_xy.shape[:2]}, got {valid.shape}")
    run_starts = valid[:, :1].sum(axis=1) + (valid[:, 1:] & ~valid[:, :-1]).sum(axis=1)
    if np.any(run_starts > 1):
        raise ValueError("valid points of a trajectory must form one contiguous run")
    if not np.all(np.isfinite(points_xy[valid])):
        raise ValueError("valid points must be finite")

    points_xy = np.where(valid[..., None], points_xy, 0.0)
    segment_valid = valid[:, 1:] & valid[:, :-1]
    segment_sq = np.where(segment_valid, np.sum(np.diff(points_xy, axis=1) ** 2, axis=2), 0.0)
    # Squared length before each point; segments outside the run contribute nothing, so the
    # row total equals the run's total and C at the run's first point is 0.
    before_sq = np.concatenate(
        [np.zeros((len(segment_sq), 1)), np.cumsum(segment_sq, axis=1)], axis=1
    )
    total_sq = before_sq[:, -1:]
    moving = total_sq > 0.0
    by_length = 1.0 - 2.0 * before_sq / np.where(moving, total_sq, 1.0)

    # Stationary fallback: linear in the index within the run; a one-point run gets 0.
    index_in_run = np.cumsum(valid, axis=1) - 1
    run_steps = valid.sum(axis=1, keepdims=True) - 1
    by_index = np.where(
        run_steps > 0, 1.0 - 2.0 * index_in_run / np.maximum(run_steps, 1), 0.0
    )
    return np.where(valid, np.where(moving, by_length, by_index), 0.0)
