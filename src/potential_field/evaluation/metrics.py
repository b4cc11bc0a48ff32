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
