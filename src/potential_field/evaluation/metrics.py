"""Displacement errors of predicted futures against ground truth.

Shapes: ground truth ``(N, T_pred, 2)``; a single prediction ``(N, T_pred, 2)``; K samples
``(N, K, T_pred, 2)``. Errors are Euclidean distances in the units of the inputs (meters for
ETH/UCY, pixels for SDD). Averages are over target agents; best-of-K takes the minimum per agent
over the K samples, for ADE and FDE independently (the Social-GAN protocol).
"""

from __future__ import annotations

import numpy as np


def displacement(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Per-step Euclidean error, broadcast over leading sample axes: ``(..., T_pred)``."""
    return np.linalg.norm(pred - truth, axis=-1)


def ade(pred: np.ndarray, truth: np.ndarray) -> float:
    """Average displacement error: mean over agents of the mean error over future steps."""
    return float(displacement(pred, truth).mean())


def fde(pred: np.ndarray, truth: np.ndarray) -> float:
    """Final displacement error: mean over agents of the error at the last future step."""
    return float(displacement(pred, truth)[:, -1].mean())


def min_ade(samples: np.ndarray, truth: np.ndarray) -> float:
    """minADE_K: per agent, the smallest ADE among K samples; then the mean over agents."""
    per_sample = displacement(samples, truth[:, None]).mean(axis=-1)  # (N, K)
    return float(per_sample.min(axis=1).mean())


def min_fde(samples: np.ndarray, truth: np.ndarray) -> float:
    """minFDE_K: per agent, the smallest final error among K samples; then the mean over agents."""
    per_sample = displacement(samples, truth[:, None])[..., -1]  # (N, K)
    return float(per_sample.min(axis=1).mean())


def up_to_horizon(future: np.ndarray, horizon_s: float, seconds_per_step: float) -> np.ndarray:
    """Positions of a future up to ``horizon_s`` seconds, for errors "at 1 s, 2 s, ..." (paper Table 2).

    ``future`` is ``(..., T_pred, 2)`` with future step k (0-based) at time (k + 1) * seconds_per_step.
    Returns ``(..., S, 2)``: every step at or before the horizon, then the position at the horizon
    itself, linearly interpolated between its two neighbouring steps, when it falls between steps
    (at 0.4 s per step, 1 s lies halfway between steps at 0.8 s and 1.2 s). Applied to prediction and
    ground truth alike, ADE/FDE of the result are the errors up to / at the horizon.
    """
    position = horizon_s / seconds_per_step  # in steps, 1-based
    last = future.shape[-2]
    if not 1.0 - 1e-9 <= position <= last + 1e-9:
        raise ValueError(f"horizon {horizon_s} s is outside the predicted {last} steps of {seconds_per_step} s")
    whole = int(np.floor(position + 1e-9))
    steps = future[..., :whole, :]
    frac = position - whole
    if frac < 1e-9:
        return steps
    at_horizon = (1.0 - frac) * future[..., whole - 1, :] + frac * future[..., whole, :]
    return np.concatenate([steps, at_horizon[..., None, :]], axis=-2)
