"""Interaction subsets: each rule's boundary on hand-made neighbours, the closest approach by hand, and
that a subset's scores are the metrics of its rows."""

from __future__ import annotations

import numpy as np
import pytest

from potential_field.evaluation import metrics
from potential_field.evaluation.collisions import WindowMembers
from potential_field.evaluation.evaluate import scores_with_subsets
from potential_field.evaluation.likelihood import kde_nll
from potential_field.evaluation.report import SUBSETS
from potential_field.evaluation.subsets import SubsetRules, closest_approach, interaction_subsets, window_pairs

STEP_S, HORIZON_S = 0.4, 4.8
MOVING = ((-0.4, 0.0), (0.0, 0.0))  # the target: at the origin, walking +x at 1 m/s
STANDING = ((0.0, 0.0), (0.0, 0.0))


def subsets_of(rows: list[tuple[int, tuple, tuple[bool, bool], bool]]) -> dict[str, list[bool]]:
    """rows: (window, (position one step before the last, last position), presence at those steps, is target)."""
    window = np.array([r[0] for r in rows])
    xy = np.array([r[1] for r in rows], dtype=float)
    present = np.array([r[2] for r in rows])
    xy[~present] = 0.0  # absent steps hold zeros, as in the windows table
    members = WindowMembers(np.flatnonzero([r[3] for r in rows]), window)
    return {name: hit.tolist() for name, hit in interaction_subsets(members, xy, present, STEP_S, HORIZON_S, SubsetRules()).items()}


def pair(neighbour: tuple, target: tuple = MOVING, present: tuple[bool, bool] = (True, True)) -> dict[str, list[bool]]:
    """A target and one other member of its window."""
    return subsets_of([(0, target, (True, True), True), (0, neighbour, present, False)])


@pytest.mark.parametrize(
    ("neighbour", "target", "near", "approaching"),
    [
        (((1.3, 0.0), (0.9, 0.0)), MOVING, True, False),  # head-on at 0.9 m: near, but closer than 1 m
        (((3.2, 0.5), (3.0, 0.5)), MOVING, False, True),  # 3.04 m, closing at 1.48 m/s, passes 0.5 m off at t = 2 s
        (((1.24, 0.0), (1.2, 0.0)), STANDING, True, False),  # closing at 0.1 m/s (would pass 0.72 m off at 4.8 s)
        (((1.32, 0.0), (1.2, 0.0)), STANDING, True, True),  # the same at 0.3 m/s
        (((3.12, 0.0), (3.0, 0.0)), STANDING, False, False),  # 3 m, 0.3 m/s: still 1.56 m away after 4.8 s
        (((0.7, 0.0), (1.5, 0.0)), MOVING, True, False),  # diverging: 2 m/s ahead of a 1 m/s target
        (((3.4, 1.5), (3.0, 1.5)), MOVING, False, False),  # closing at 1.79 m/s, but passes 1.5 m apart
    ],
)  # fmt: skip
def test_each_rule_at_its_boundary(neighbour: tuple, target: tuple, near: bool, approaching: bool) -> None:
    assert pair(neighbour, target) == {"near_2m": [near], "approaching": [approaching]}


def test_the_same_neighbour_must_meet_every_approach_rule() -> None:
    """One neighbour close and closing but under 1 m, another far and passing wide: neither approaches."""
    rows = [(0, MOVING, (True, True), True), (0, ((1.3, 0.0), (0.9, 0.0)), (True, True), False), (0, ((3.4, 1.5), (3.0, 1.5)), (True, True), False)]
    assert subsets_of(rows) == {"near_2m": [True], "approaching": [False]}


def test_presence_at_the_last_steps() -> None:
    """Absent at the last observed step: no neighbour at all; absent the step before: near, but no
    velocity, so never approaching."""
    assert pair(((1.3, 0.0), (0.0, 0.0)), present=(True, False)) == {"near_2m": [False], "approaching": [False]}
    # the zeros of the absent step would make it run at 3 m/s straight into the target standing at 2.4 m
    assert pair(((0.0, 0.0), (1.2, 0.0)), ((2.4, 0.0), (2.4, 0.0)), present=(False, True)) == {"near_2m": [True], "approaching": [False]}
    assert pair(((0.0, 0.0), (1.2, 0.0)), ((2.4, 0.0), (2.4, 0.0))) == {"near_2m": [True], "approaching": [True]}


def test_only_other_members_of_the_same_window() -> None:
    """A member of another window where a neighbour would be, and a target alone in its window (its
    own row at distance 0): no subset; two targets side by side in one window: both near."""
    rows = [
        (0, MOVING, (True, True), True),
        (1, ((3.2, 0.5), (3.0, 0.5)), (True, True), False),  # would approach the target of window 0
        (1, ((0.1, 0.0), (0.5, 0.0)), (True, True), False),
        (7, STANDING, (True, True), True),
        (3, STANDING, (True, True), True),
        (3, ((1.0, 1.0), (1.0, 1.0)), (True, True), True),
    ]
    assert subsets_of(rows) == {"near_2m": [False, False, True, True], "approaching": [False, False, False, False]}


def test_window_pairs_lists_every_other_member_once() -> None:
    members = WindowMembers(np.array([0, 3, 4]), np.array([5, 5, 2, 5, 2]))
    target, member = window_pairs(members)
    assert sorted(zip(target.tolist(), member.tolist(), strict=True)) == [(0, 1), (0, 3), (1, 0), (1, 1), (2, 2)]


def test_closest_approach_by_hand() -> None:
    offsets = np.array([[3.0, 0.5], [10.0, 0.0], [2.0, 0.0], [1.0, 1.0]])
    velocities = np.array([[-1.5, 0.0], [-1.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    # t* = 4.5 / 2.25 = 2 s -> |(0, 0.5)|; t* = 10 s clamped to 4.8 s -> 10 - 4.8; moving apart: t* = 0; standing: |r|
    np.testing.assert_allclose(closest_approach(offsets, velocities, HORIZON_S), [0.5, 5.2, 2.0, np.sqrt(2.0)])


def test_the_report_lists_every_subset() -> None:
    assert set(SUBSETS) == set(pair(((1.3, 0.0), (0.9, 0.0))))


def test_a_subset_scores_the_metrics_of_its_rows() -> None:
    rng = np.random.default_rng(0)
    truth = rng.normal(size=(5, 3, 2))
    single, samples = truth + rng.normal(size=truth.shape), truth[:, None] + rng.normal(size=(5, 4, 3, 2))
    hits = {"collision_rate": np.array([True, False, False, True, False]), "collision_rate_group": np.ones((5, 4), bool)}
    hits["collision_rate_group"][0, :3] = False
    rows = np.array([True, True, False, False, True])
    scores = scores_with_subsets(truth, single, samples, hits, {"near_2m": rows, "approaching": np.zeros(5, bool)})
    near = scores["subsets"]["near_2m"]
    assert near["targets"] == 3 and scores["targets"] == 5
    assert near["collision_rate"] == pytest.approx(1 / 3) and scores["collision_rate"] == pytest.approx(2 / 5)
    assert near["collision_rate_group"] == pytest.approx(9 / 12) and scores["collision_rate_group"] == pytest.approx(17 / 20)
    assert near["ADE"] == pytest.approx(metrics.ade(single[rows], truth[rows]), abs=1e-6)
    assert near["FDE"] == pytest.approx(metrics.fde(single[rows], truth[rows]), abs=1e-6)
    assert near["minADE_4"] == pytest.approx(metrics.min_ade(samples[rows], truth[rows]), abs=1e-6)
    assert near["minFDE_4"] == pytest.approx(metrics.min_fde(samples[rows], truth[rows]), abs=1e-6)
    assert near["kde_nll"] == pytest.approx(kde_nll(samples[rows], truth[rows]), abs=1e-6)
    assert set(near) == set(scores) - {"subsets"}
    assert scores["subsets"]["approaching"] == {"targets": 0}
