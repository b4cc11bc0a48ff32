"""Observed features (ψ's explicit inputs) on a hand-made window, and their column registry."""

import numpy as np
import pytest

from potential_field.fields.observed import OBSERVED_FAMILIES, column_indices, column_names, observed_columns
from potential_field.fields.targets import neighbours_field, observe_targets, observed_features
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell

GEOMETRY = PatchGeometry(32, 32, 0.5, (12.0, 16.0))  # 2 cells per meter
RADIUS_M, STOPPED_STEP_M = 3.0, 0.2 * 0.4  # r; 0.2 m/s at 0.4 s per step


def _window() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Four observed steps of seven members: A, B, C, D, E in window 5; F, G in window 2. Targets A, B, F."""
    xy = np.array(
        [
            [[0, 0], [1, 0], [3, 0], [4, 0]],  # A: steps 1, 2, 1 m along +x
            [[8, 0], [7.5, 0], [7, 0], [6.5, 0]],  # B: 0.5 m steps along -x, towards A, 2.5 m ahead of it
            [[2, 0], [2, 0], [2, 0], [2, 0]],  # C: standing 2 m behind A
            [[0, 0], [0, 0], [0, 0], [5, 2.5]],  # D: seen at the last step only, ahead of A, 2.69 m away
            [[20, 0], [20, 0], [20, 0], [20.2, 0]],  # E: out of everyone's r, 0.2 m last step
            [[0, 0], [0, 0.1], [0, 0.2], [0, 0.25]],  # F: along +y, last step 0.05 m: stopped
            [[0, -1], [0, -1], [0, -1], [0, -1]],  # G: standing 1.25 m behind F
        ],
        dtype=float,
    )
    present = np.ones((7, 4), bool)
    present[3, :3] = False
    xy[~present] = np.nan
    window = np.array([5, 5, 5, 5, 5, 2, 2])
    is_target = np.array([True, True, False, False, False, True, False])
    return xy, present, window, is_target


def _features() -> dict[str, np.ndarray]:
    xy, present, window, is_target = _window()
    world_to_cell = agent_world_to_cell(xy[is_target], GEOMETRY)
    values = observed_features(observe_targets(xy, present, window, is_target, world_to_cell, RADIUS_M), STOPPED_STEP_M)
    assert values.dtype == np.float32 and values.shape == (3, len(column_names(4)))
    return dict(zip(column_names(4), values.T, strict=True))


def test_registry_order_and_selection() -> None:
    registry = observed_columns(8)
    assert tuple(registry) == OBSERVED_FAMILIES
    names = column_names(8)
    assert names[:7] == tuple(f"step_speed_{k}" for k in range(1, 8))
    assert names[7:] == (*(f"speed_change_{k}" for k in range(1, 7)), "stopped", "neighbour_count",
                         "ahead_distance", "ahead_closing_speed", "ahead_present", "scene_speed")  # fmt: skip
    assert column_indices(["scene_speed", "stopped"], 8) == [13, 18]  # stored order, whatever the listed order
    assert column_indices([], 8) == []
    with pytest.raises(ValueError, match="unknown observed feature families"):
        column_indices(["walking"], 8)


def test_step_speeds_changes_and_stopped() -> None:
    f = _features()
    # Cells (2 per meter): A 1, 2, 1 m; B 0.5 m each; F 0.1, 0.1, 0.05 m.
    np.testing.assert_allclose(np.stack([f["step_speed_1"], f["step_speed_2"], f["step_speed_3"]], 1),
                               [[2, 4, 2], [1, 1, 1], [0.2, 0.2, 0.1]], atol=1e-6)  # fmt: skip
    np.testing.assert_allclose(np.stack([f["speed_change_1"], f["speed_change_2"]], 1), [[2, -2], [0, 0], [0, -0.1]], atol=1e-6)
    np.testing.assert_array_equal(f["stopped"], [0, 0, 1])  # F's last 0.05 m < 0.08 m per step


def test_neighbours_and_nearest_ahead() -> None:
    f = _features()
    # A: B, C, D within 3 m (E is 16 m away; F and G are another window's). B: A, D (C is 4.5 m away). F: G.
    np.testing.assert_array_equal(f["neighbour_count"], [3, 2, 1])
    # A: B ahead at 2.5 m = 5 cells (D ahead too, at 2.69 m; C behind), closing at 1 + 0.5 m/step = 3 cells/step.
    # B (heading -x): A ahead at 5 cells, closing 3 cells/step. F: G behind, none ahead: r = 6 cells, 0, 0.
    np.testing.assert_allclose(f["ahead_distance"], [5, 5, 6], atol=1e-6)
    np.testing.assert_allclose(f["ahead_closing_speed"], [3, 3, 0], atol=1e-6)
    np.testing.assert_array_equal(f["ahead_present"], [1, 1, 0])


def test_nearest_ahead_closing_speed_is_along_the_line_of_sight() -> None:
    """A target walking +x at 1 m/step, one neighbour 3 m ahead and 4 m aside walking +y at 1 m/step:
    5 m = 10 cells; relative velocity (1, -1) m/step along (3, 4) / 5: -0.2 m/step = -0.4 cells (opening)."""
    xy = np.array([[[-1, 0], [0, 0]], [[3, 3], [3, 4]]], dtype=float)
    world_to_cell = agent_world_to_cell(xy[:1], GEOMETRY)
    values = observed_features(observe_targets(xy, np.ones((2, 2), bool), np.zeros(2, int), np.array([True, False]), world_to_cell, 6.0), 0.1)
    f = dict(zip(column_names(2), values[0], strict=True))
    assert f["neighbour_count"] == 1 and f["ahead_present"] == 1
    np.testing.assert_allclose([f["ahead_distance"], f["ahead_closing_speed"]], [10.0, -0.4], atol=1e-6)


def test_scene_speed_is_the_window_median_of_the_last_steps() -> None:
    f = _features()
    # Window 5, present at both last steps: A 1, B 0.5, C 0, E 0.2 m (D was not): median 0.35 m = 0.7 cells.
    # Window 2: F 0.05, G 0: 0.025 m = 0.05 cells.
    np.testing.assert_allclose(f["scene_speed"], [0.7, 0.7, 0.05], atol=1e-6)


def test_neighbour_count_is_the_neighbours_field_s() -> None:
    xy, present, window, is_target = _window()
    world_to_cell = agent_world_to_cell(xy[is_target], GEOMETRY)
    _, _, count = neighbours_field(observe_targets(xy, present, window, is_target, world_to_cell, RADIUS_M), GEOMETRY, 1.5)
    np.testing.assert_array_equal(_features()["neighbour_count"], count)


def test_bad_inputs() -> None:
    xy, present, window, is_target = _window()
    world_to_cell = agent_world_to_cell(xy[is_target], GEOMETRY)
    with pytest.raises(ValueError, match="world_to_cell"):
        observe_targets(xy, present, window, is_target, world_to_cell[:2], RADIUS_M)
    with pytest.raises(ValueError, match="present at every observed step"):
        observe_targets(xy, present, window, np.r_[is_target[:3], True, is_target[4:]], np.r_[world_to_cell, world_to_cell[:1]], RADIUS_M)
    with pytest.raises(ValueError, match="obs_len >= 2"):
        observed_columns(1)
