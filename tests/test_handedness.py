"""One handedness for every dataset (issue 34, cause 2): a y-up world and its y-down mirror, the latter
with ``world_y: down``, give identical agent-frame tensors, and predictions that mirror back exactly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from potential_field.fields.environment import environment_samples
from potential_field.fields.targets import target_samples
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell, cell_to_world_matrices, transform_points

GEOMETRY = PatchGeometry(32, 32, 0.75, (10.0, 16.0))
MIRROR = np.array([1.0, -1.0])  # (x, y) -> (x, -y): the same scene seen with its y axis pointing down


def _scene(generator: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Three windows of three walkers each, 20 steps, passing each other (world meters, y up)."""
    start = generator.uniform(-5, 5, (9, 1, 2))
    velocity = generator.normal(0, 0.4, (9, 1, 2)) + np.array([0.4, 0.1])
    turn = np.cumsum(generator.normal(0, 0.05, (9, 20, 2)), axis=1)
    xy = start + np.arange(20)[None, :, None] * velocity + turn
    return xy, np.ones((9, 20), bool), np.repeat(np.arange(3), 3), np.tile([True, False, True], 3)


def test_the_row_of_a_y_down_world_is_the_agents_left() -> None:
    # Walking along +x; a point one metre to the walker's left is at y + 1 in a y-up world, y - 1 in a y-down one.
    past = np.stack([np.arange(8) * 0.5, np.zeros(8)], axis=-1)[None]
    left_up, left_down = np.array([[[3.5, 1.0]]]), np.array([[[3.5, -1.0]]])
    up = transform_points(agent_world_to_cell(past, GEOMETRY), left_up)
    down = transform_points(agent_world_to_cell(past * MIRROR, dataclasses.replace(GEOMETRY, world_y="down")), left_down)
    np.testing.assert_allclose(up, [[[10.0, 16.0 + 1 / 0.75]]])  # +row is the left, 1 m = 1.33 cells
    np.testing.assert_allclose(down, up)


def test_a_world_and_its_mirror_give_the_same_agent_frame_tensors_and_mirrored_predictions() -> None:
    xy, present, window, is_target = _scene(np.random.default_rng(0))
    up = target_samples(xy, present, window, is_target, GEOMETRY, 1.5, 2.0, 8, 20)
    down = target_samples(xy * MIRROR, present, window, is_target, dataclasses.replace(GEOMETRY, world_y="down"), 1.5, 2.0, 8, 20)
    for field in dataclasses.fields(up):
        a, b = getattr(up, field.name), getattr(down, field.name)
        if field.name == "world_to_cell":
            np.testing.assert_allclose(b[:, :, :2] * MIRROR[None, None, :], a[:, :, :2], atol=1e-12)  # the same map of the mirrored points
        elif isinstance(a, np.ndarray):
            np.testing.assert_allclose(b, a, atol=1e-9, err_msg=field.name)
    unmirrored = target_samples(xy * MIRROR, present, window, is_target, GEOMETRY, 1.5, 2.0, 8, 20)  # y-down read as y-up
    assert not np.allclose(unmirrored.future_cells, up.future_cells, atol=1e-3)  # the check above can fail
    # A prediction in cells (any: here the truth shifted) maps back to mirrored world points.
    predicted_cells = up.future_cells + 0.3
    back_up = transform_points(cell_to_world_matrices(up.world_to_cell), predicted_cells)
    back_down = transform_points(cell_to_world_matrices(down.world_to_cell), predicted_cells)
    np.testing.assert_allclose(back_down, back_up * MIRROR, atol=1e-9)


def test_the_environment_pieces_of_a_mirrored_scene_are_the_same() -> None:
    xy, present, _, _ = _scene(np.random.default_rng(1))
    xy = xy * 3.0  # long enough to cross a 24 m patch
    centres = np.array([[0.0, 0.0], [3.0, 1.0]])
    up = environment_samples(xy, present, centres, GEOMETRY, 1.5, n_rotations=8, require_entry_exit=False)
    down = environment_samples(xy * MIRROR, present, centres * MIRROR, dataclasses.replace(GEOMETRY, world_y="down"), 1.5, n_rotations=8,
                               require_entry_exit=False)  # fmt: skip
    # Rotation r of the y-up patch turns +u by r·45° counterclockwise; in the mirror that is rotation -r.
    assert len(up.field) == len(down.field) > 0
    order_up = np.lexsort((up.track_index, up.patch_index, up.rotation_index))
    mirrored_rotation = (-down.rotation_index) % 8
    order_down = np.lexsort((down.track_index, down.patch_index, mirrored_rotation))
    np.testing.assert_allclose(down.field[order_down], up.field[order_up], atol=1e-6)


def test_an_unknown_world_y_is_refused() -> None:
    with pytest.raises(ValueError, match="world_y must be one of"):
        dataclasses.replace(GEOMETRY, world_y="sideways")
