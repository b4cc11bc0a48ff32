"""Collision rate: the share of predicted targets that come within a radius of another agent's
ground-truth position at the same future step (positions in meters)."""

from __future__ import annotations

import numpy as np


def neighbour_pairs_by_window(target_window: np.ndarray, target_member: np.ndarray, member_window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(target index, member index) for every other member of each target's window.

    target_window: (N,) window key of each target; target_member: (N,) the target's own member row;
    member_window: (M,) window key of each member. Keys are integers (e.g. a file-and-window code).
    """
    order = np.argsort(member_window, kind="stable")
    keys, first, count = np.unique(member_window[order], return_index=True, return_counts=True)
    slot = np.searchsorted(keys, target_window)
    n_candidates = count[slot]
    target = np.repeat(np.arange(len(target_window)), n_candidates)
    rank = np.arange(n_candidates.sum()) - np.repeat(np.cumsum(n_candidates) - n_candidates, n_candidates)
    member = order[np.repeat(first[slot], n_candidates) + rank]
    keep = member != target_member[target]
    return target[keep], member[keep]


def collided(
    predicted: np.ndarray, pairs: tuple[np.ndarray, np.ndarray], member_xy: np.ndarray, member_present: np.ndarray, radius: float
) -> np.ndarray:
    """Per target (and sample), whether it comes within ``radius`` of another agent's true position.

    predicted: (N, T, 2) or (N, K, T, 2) meters; member_xy: (M, T, 2) true future positions of every
    window member, member_present: (M, T). Returns (N,) or (N, K) bool.
    """
    target, member = pairs
    samples = predicted if predicted.ndim == 4 else predicted[:, None]
    hit = np.zeros(samples.shape[:2], dtype=bool)
    for k in range(samples.shape[1]):  # one sample at a time bounds memory: (pairs, T)
        gap = np.linalg.norm(samples[target, k] - member_xy[member], axis=-1)
        close = ((gap < radius) & member_present[member]).any(axis=1)
        np.logical_or.at(hit[:, k], target[close], True)
    return hit if predicted.ndim == 4 else hit[:, 0]


def collision_rate(predicted: np.ndarray, pairs: tuple[np.ndarray, np.ndarray], member_xy: np.ndarray, member_present: np.ndarray, radius: float) -> float:
    """Share of targets colliding (for K samples: averaged over the samples)."""
    return float(collided(predicted, pairs, member_xy, member_present, radius).mean())
