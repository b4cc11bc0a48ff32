"""Measures of the intermediate fields against their ground truth (stage ``fields_report``).

Each function is one formula, on plain arrays, so that a test can check it against a hand-computed
value. Positions are agent-frame cells (col, row); every dense map is read bilinearly where a true
step starts (``models.sampling.read_at``), exactly as the losses and the rollout read it.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.stats import rankdata, spearmanr

from potential_field.geometry.frames import constant_velocity_path
from potential_field.models.motion import signed_angle
from potential_field.models.sampling import read_at

SIGMA_LEVELS = (1, 2)  # calibration: the share of residuals within 1σ and 2σ of the predicted variance
NOMINAL = {1: 0.6827, 2: 0.9545}  # a Gaussian's share within kσ


def masked_squared_error(pred: np.ndarray, target: np.ndarray, mask: np.ndarray) -> tuple[float, int]:
    """Σ over the masked cells of (pred − target)², and how many cells: pooled over any number of
    fields (a mean is the sum over the count)."""
    mask = np.asarray(mask, dtype=bool)
    diff = (np.asarray(pred, dtype=np.float64) - np.asarray(target, dtype=np.float64))[mask]
    return float(np.square(diff).sum()), int(mask.sum())


def auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve of ``scores`` separating ``positive`` cells from the others: the
    Mann–Whitney probability that a positive outscores a negative, ties counting one half (so a
    constant score gives exactly 0.5). NaN when either class is empty."""
    scores, positive = np.asarray(scores, dtype=np.float64).ravel(), np.asarray(positive, dtype=bool).ravel()
    n_pos, n_neg = int(positive.sum()), int((~positive).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    ranks = rankdata(scores)  # average ranks of ties
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def descent_along_u(field: np.ndarray) -> np.ndarray:
    """−∂P/∂col of fields (..., H, W) by central differences (one-sided at the borders), per cell.

    Along a walked path the potential falls from +1 where it enters the patch to −1 where it leaves
    (left to right, Eq. 7), so the descent is positive there and about 0 on a flat, unwalked field."""
    return -np.gradient(np.asarray(field, dtype=np.float64), axis=-1)


def angular_errors(direction: torch.Tensor, positions_cr: torch.Tensor, true_direction: torch.Tensor) -> torch.Tensor:
    """|wrapped angle| (N, T) radians between a direction field (N, 2, H, W) read at ``positions_cr``
    (N, T, 2) and the true unit step directions (N, T, 2)."""
    return signed_angle(read_at(direction, positions_cr), true_direction.to(direction.dtype)).abs()


def constant_velocity_direction(past_cr: torch.Tensor) -> torch.Tensor:
    """(N, 2) unit direction of the last observed step, the constant-velocity model's heading; +col
    (the agent frame's heading) where the last step has no length."""
    step = past_cr[:, -1] - past_cr[:, -2]
    length = step.norm(dim=-1, keepdim=True)
    return torch.where(length > 0, step / length.clamp_min(1e-12), step.new_tensor([1.0, 0.0]))


def within_sigmas(residual: np.ndarray, variance: np.ndarray, levels: tuple[int, ...] = SIGMA_LEVELS) -> np.ndarray:
    """(len(levels), ...) bool: |residual| ≤ k·σ for each k, σ = √variance."""
    sigma = np.sqrt(np.asarray(variance, dtype=np.float64))
    return np.stack([np.abs(residual) <= k * sigma for k in levels])


def net_turn(past_cr: np.ndarray, future_cr: np.ndarray, min_step: float, min_moved: float) -> np.ndarray:
    """(N,) |wrapped angle| radians from the last observed step to the whole future's displacement
    (last future position minus last observed); NaN where the last step is shorter than ``min_step``
    or the displacement than ``min_moved`` (no heading to turn from, or no motion to turn into)."""
    heading = past_cr[:, -1] - past_cr[:, -2]
    moved = future_cr[:, -1] - past_cr[:, -1]
    cross = heading[:, 0] * moved[:, 1] - heading[:, 1] * moved[:, 0]
    dot = (heading * moved).sum(axis=1)
    defined = (np.linalg.norm(heading, axis=1) >= min_step) & (np.linalg.norm(moved, axis=1) >= min_moved)
    return np.where(defined, np.abs(np.arctan2(cross, dot)), np.nan)


def rank_correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's ρ over the pairs where both are finite; NaN with fewer than 3 or a constant side."""
    keep = np.isfinite(x) & np.isfinite(y)
    if keep.sum() < 3 or np.ptp(x[keep]) == 0 or np.ptp(y[keep]) == 0:
        return float("nan")
    return float(spearmanr(x[keep], y[keep]).statistic)


def bin_sums(distance_m: np.ndarray, values: np.ndarray, bin_m: float, max_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Per distance bin [i·bin_m, (i+1)·bin_m) below ``max_m``: the sum of ``values`` and their count;
    non-finite distances and those at or beyond ``max_m`` are left out."""
    bins = int(round(max_m / bin_m))
    index = np.floor(np.asarray(distance_m, dtype=np.float64).ravel() / bin_m)
    keep = np.isfinite(index) & (index >= 0) & (index < bins)
    chosen = index[keep].astype(np.int64)
    return np.bincount(chosen, np.asarray(values, dtype=np.float64).ravel()[keep], bins), np.bincount(chosen, minlength=bins).astype(np.float64)


def constant_velocity(states: np.ndarray, steps: int) -> np.ndarray:
    """(N, M, steps + 1, 2) neighbours' constant-velocity positions p + s·v, s = 0..steps, cells."""
    return constant_velocity_path(states[..., :2], states[..., 2:], steps + 1, first=0)


def step_force_and_distance(
    force: np.ndarray, mean: np.ndarray, start: np.ndarray, states: np.ndarray, present: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """|F| (N, T) cells per step read where a path takes step τ (x_0 = start, x_τ = mean[τ-1]), from
    the force map of step τ (map ⌊τG/T⌋), and the distance (N, T) cells from x_τ to the nearest
    neighbour's constant-velocity position p + τ·v (inf without neighbours). force (N, 2G, H, W);
    ``mean`` (N, T, 2) is the path: a mean prediction, or the true future."""
    steps, groups = mean.shape[1], force.shape[1] // 2
    position = np.concatenate([start[:, None], mean[:, :-1]], axis=1)  # (N, T, 2)
    read = read_at(torch.from_numpy(force), torch.from_numpy(position).float()).numpy()  # (N, T, 2G)
    group = np.arange(steps) * groups // steps
    pair = read.reshape(*read.shape[:2], groups, 2)[:, np.arange(steps), group]  # (N, T, 2)
    neighbours = constant_velocity(states, steps - 1)  # (N, M, T, 2)
    distance = np.linalg.norm(neighbours - position[:, None], axis=-1)
    return np.linalg.norm(pair, axis=-1), np.where(present[..., None], distance, np.inf).min(axis=1)
