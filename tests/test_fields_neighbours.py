"""The neighbours stage's states: nearest first within r, agent-frame cells and cells per step, observed data only."""

import numpy as np
import pytest

from potential_field.fields.neighbours import neighbour_states
from potential_field.fields.targets import observe_targets


def _frame(origin: tuple[float, float], metres_per_cell: float = 0.5) -> np.ndarray:
    """World -> cells: scale 1 / metres_per_cell, the target's point at cell (10, 20), no rotation."""
    s = 1.0 / metres_per_cell
    return np.array([[s, 0.0, 10.0 - s * origin[0]], [0.0, s, 20.0 - s * origin[1]], [0.0, 0.0, 1.0]])


def test_states_of_hand_made_neighbours() -> None:
    # Window 0: target at (0, 0); neighbours at 3 m (moving +1 m/step in y), 1 m (seen at the last step only),
    # 6 m (beyond r = 5) and one absent at the last step. Window 1: a member 0.5 m away in world terms (other window).
    last = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 1.0], [6.0, 0.0], [0.5, 0.0], [0.5, 0.0]])
    before = last - np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    xy = np.stack([before, last], axis=1)
    present = np.array([[True, True], [True, True], [False, True], [True, True], [True, False], [True, True]])
    window = np.array([0, 0, 0, 0, 0, 1])
    is_target = np.array([True, False, False, False, False, False])
    states, occupied = neighbour_states(observe_targets(xy, present, window, is_target, _frame((0.0, 0.0))[None], 5.0), max_neighbours=3)
    assert occupied.tolist() == [[True, True, False]]
    # nearest first: the 1 m neighbour (velocity 0: absent at the step before), then the 3 m one
    np.testing.assert_allclose(states[0, 0], [10.0, 22.0, 0.0, 0.0])
    np.testing.assert_allclose(states[0, 1], [16.0, 20.0, 0.0, 2.0])  # 1 m/step = 2 cells/step
    np.testing.assert_array_equal(states[0, 2], 0.0)


def test_only_the_nearest_are_kept_and_ties_keep_member_order() -> None:
    last = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -2.0]])
    xy = np.stack([last, last], axis=1)
    present = np.ones((5, 2), bool)
    states, occupied = neighbour_states(observe_targets(xy, present, np.zeros(5, int), np.eye(5, dtype=bool)[0], _frame((0.0, 0.0), 1.0)[None], 5.0), 3)
    assert occupied.all()
    np.testing.assert_allclose(states[0, :, :2], [[10.0, 21.0], [9.0, 20.0], [12.0, 20.0]])  # 1 m (member 2), 1 m (member 3), 2 m (member 1)


def test_bad_arguments_raise() -> None:
    xy, present = np.zeros((2, 2, 2)), np.ones((2, 2), bool)
    with pytest.raises(ValueError, match="max_neighbours"):
        neighbour_states(observe_targets(xy, present, np.zeros(2, int), np.array([True, False]), np.eye(3)[None], 5.0), 0)
    with pytest.raises(ValueError, match="world_to_cell"):
        observe_targets(xy, present, np.zeros(2, int), np.array([True, True]), np.eye(3)[None], 5.0)
    with pytest.raises(ValueError, match="t_obs >= 2"):
        observe_targets(xy[:, :1], present[:, :1], np.zeros(2, int), np.array([True, False]), np.eye(3)[None], 5.0)
    with pytest.raises(ValueError, match="present at every observed step"):
        observe_targets(xy, np.array([[False, True], [True, True]]), np.zeros(2, int), np.array([True, False]), np.eye(3)[None], 5.0)
