"""Interaction subsets of the targets, from observed data only: who has a neighbour close by, and whom a
neighbour is walking into.

A neighbour of a target is another member of its window present at the last observed step (and, where
a velocity is needed, at the step before it); velocities are the last observed step's displacement per
second, the target's too. With r = p_n - p_t and v = v_n - v_t (neighbour relative to target):

- ``near_2m``: some neighbour with |r| <= ``near_radius_m``.
- ``approaching``: some neighbour that, all at once, is at least ``approach_min_distance_m`` away, closes
  in faster than ``closing_speed_mps`` (closing speed -(r . v) / |r|), and whose constant-velocity path
  comes within ``approach_radius_m`` of the target's own within the horizon H (the prediction's length):
  min over t in [0, H] of |r + t v| (synchronous closest approach).

Pairs are formed within each window only (every target with every other member of its window: windows
hold tens of agents, a fold a few million pairs at most), all at once with numpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from potential_field.evaluation.collisions import WindowMembers


@dataclass(frozen=True)
class SubsetRules:
    """The thresholds of ``eval.subsets`` (meters, meters per second)."""

    near_radius_m: float = 2.0
    approach_min_distance_m: float = 1.0
    closing_speed_mps: float = 0.2
    approach_radius_m: float = 1.0

    @classmethod
    def of(cls, cfg: Mapping[str, Any]) -> SubsetRules:
        """From the ``eval.subsets`` mapping."""
        return cls(*(float(cfg[key]) for key in ("near_radius_m", "approach_min_distance_m", "closing_speed_mps", "approach_radius_m")))


def window_pairs(members: WindowMembers) -> tuple[np.ndarray, np.ndarray]:
    """Every (target, other member of its window) pair: target indices (P,) and member rows (P,).

    Members are sorted by window; each target is repeated once per member of its window and paired
    with that window's run of the sorted rows; the target's own row is dropped.
    """
    order = np.argsort(members.member_window, kind="stable")
    windows, start, size = np.unique(members.member_window[order], return_index=True, return_counts=True)
    slot = np.searchsorted(windows, members.member_window[members.target_member])
    counts = size[slot]
    target = np.repeat(np.arange(len(counts)), counts)
    within = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    member = order[np.repeat(start[slot], counts) + within]
    other = member != members.target_member[target]
    return target[other], member[other]


def closest_approach(offset: np.ndarray, relative_velocity: np.ndarray, horizon_s: float) -> np.ndarray:
    """min over t in [0, H] of |r + t v| for (P, 2) offsets r and relative velocities v: at
    t* = clamp(-r . v / |v|^2, 0, H) (t* = 0 when v = 0). Returns (P,)."""
    speed_sq = (relative_velocity**2).sum(axis=-1)
    toward = -(offset * relative_velocity).sum(axis=-1)
    at = np.clip(toward / np.where(speed_sq > 0, speed_sq, 1.0), 0.0, horizon_s)
    return np.linalg.norm(offset + at[:, None] * relative_velocity, axis=-1)


def interaction_subsets(
    members: WindowMembers, observed_xy: np.ndarray, observed_present: np.ndarray, seconds_per_step: float, horizon_s: float,
    rules: SubsetRules,
) -> dict[str, np.ndarray]:  # fmt: skip
    """Which targets belong to each subset: ``{"near_2m": (N,) bool, "approaching": (N,) bool}``.

    observed_xy: (M, 2, 2) every member's positions (meters) at the last two observed steps (the one
    before the last, then the last); observed_present: (M, 2) whether it is there.
    """
    target, member = window_pairs(members)
    own = members.target_member[target]
    offset = observed_xy[member, 1] - observed_xy[own, 1]
    distance = np.linalg.norm(offset, axis=-1)
    seen = observed_present[member, 1] & observed_present[own, 1]
    moving = seen & observed_present[member, 0] & observed_present[own, 0]
    velocity = (observed_xy[:, 1] - observed_xy[:, 0]) / seconds_per_step  # (M, 2); only read where moving
    relative = velocity[member] - velocity[own]
    closing = -(offset * relative).sum(axis=-1) / np.maximum(distance, np.finfo(float).tiny)
    approaching = (
        moving
        & (distance >= rules.approach_min_distance_m)
        & (closing > rules.closing_speed_mps)
        & (closest_approach(offset, relative, horizon_s) <= rules.approach_radius_m)
    )
    n = len(members.target_member)
    return {
        "near_2m": np.bincount(target[seen & (distance <= rules.near_radius_m)], minlength=n) > 0,
        "approaching": np.bincount(target[approaching], minlength=n) > 0,
    }
