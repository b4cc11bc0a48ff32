"""Agent frame: round trips, heading along +u, agent placement, handedness, fallbacks, least squares."""

import numpy as np
import pytest

from potential_field.geometry.frames import (
    PatchGeometry,
    agent_world_to_cell,
    cell_to_world_matrices,
    constant_velocity_path,
    geometry_of,
    least_squares_velocity,
    least_squares_weights,
    past_heading_rad,
    transform_points,
    world_to_cell_matrices,
)

GEOMETRY = PatchGeometry(height_cells=64, width_cells=48, metres_per_cell=0.375, agent_col_row=(16.0, 32.5))


def _pasts(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 8, 2) world-meter pasts with random headings and a little noise."""
    heading = rng.uniform(-np.pi, np.pi, n)
    direction = np.stack([np.cos(heading), np.sin(heading)], -1)
    steps = direction[:, None] * rng.uniform(0.2, 0.6, (n, 7, 1)) + rng.normal(scale=0.05, size=(n, 7, 2))
    start = rng.uniform(-20, 20, (n, 1, 2))
    return np.concatenate([start, start + np.cumsum(steps, axis=1)], axis=1)


def test_hand_computed_matrix() -> None:
    # Heading +y (90°), 0.5 m per cell, agent at (10, 20): world (1, 2) + (0, 1) m -> 2 cells along +u,
    # world (1, 2) + (-1, 0) m (the heading turned +90°) -> 2 cells along +row.
    geometry = PatchGeometry(40, 40, 0.5, (10.0, 20.0))
    matrices = world_to_cell_matrices(np.array([[1.0, 2.0]]), np.array([np.pi / 2]), geometry)
    cells = transform_points(matrices, np.array([[[1.0, 2.0], [1.0, 3.0], [0.0, 2.0]]]))
    np.testing.assert_allclose(cells[0], [[10.0, 20.0], [12.0, 20.0], [10.0, 22.0]], atol=1e-12)


def test_round_trip_world_patch_world() -> None:
    rng = np.random.default_rng(0)
    pasts = _pasts(rng, 100)
    world_to_cell = agent_world_to_cell(pasts, GEOMETRY)
    points = rng.uniform(-30, 30, (100, 5, 3, 2))
    back = transform_points(cell_to_world_matrices(world_to_cell), transform_points(world_to_cell, points))
    np.testing.assert_allclose(back, points, atol=1e-6)


@pytest.mark.parametrize(("heading", "first"), [("last_step", -2), ("net_past", 0)])
def test_agent_on_configured_cell_and_past_along_plus_u(heading: str, first: int) -> None:
    geometry = PatchGeometry(64, 48, 0.375, (16.0, 32.5), heading)
    pasts = _pasts(np.random.default_rng(1), 100)
    cells = transform_points(agent_world_to_cell(pasts, geometry), pasts)
    np.testing.assert_allclose(cells[:, -1], np.broadcast_to(geometry.agent_col_row, (100, 2)), atol=1e-9)
    motion = cells[:, -1] - cells[:, first]  # the last step, or the whole past
    np.testing.assert_allclose(motion[:, 1], 0.0, atol=1e-9)
    assert np.all(motion[:, 0] > 0)
    # Scale: cells = meters / metres_per_cell.
    np.testing.assert_allclose(
        motion[:, 0], np.linalg.norm(pasts[:, -1] - pasts[:, first], axis=1) / geometry.metres_per_cell
    )


def test_proper_rotation_no_reflection() -> None:
    pasts = _pasts(np.random.default_rng(2), 20)
    assert np.all(np.linalg.det(agent_world_to_cell(pasts, GEOMETRY)[:, :2, :2]) > 0)


def test_centred_geometry() -> None:
    assert PatchGeometry.centred(64, 32, 0.4).agent_col_row == (16.0, 32.0)


def test_heading_fallbacks() -> None:
    pasts = np.zeros((3, 4, 2))
    pasts[0] = [[0, 0], [0, 1], [0, 0], [0, 0]]  # returns to its start: last long step is -y
    pasts[1] = [[0, 0], [1, 1], [1, 1], [1, 1]]  # stops: net motion, and the last long step
    for heading in ("last_step", "net_past"):  # pasts[2] stands still: +x
        np.testing.assert_allclose(past_heading_rad(pasts, heading=heading), [-np.pi / 2, np.pi / 4, 0.0], atol=1e-12)
        np.testing.assert_allclose(past_heading_rad(np.zeros((1, 1, 2)), heading=heading), [0.0])


def test_heading_last_step_vs_net_past() -> None:
    turning = np.array([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0]]])  # +x twice, then +y
    np.testing.assert_allclose(past_heading_rad(turning, heading="last_step"), [np.pi / 2])
    np.testing.assert_allclose(past_heading_rad(turning, heading="net_past"), [np.arctan2(1.0, 2.0)])
    # In the last-step frame the last observed step points exactly along +u.
    frame = agent_world_to_cell(turning, GEOMETRY)
    last_step = np.diff(transform_points(frame, turning[:, -2:]), axis=1)[0, 0]
    np.testing.assert_allclose(last_step / np.linalg.norm(last_step), [1.0, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="heading"):
        past_heading_rad(turning, heading="first_step")
    with pytest.raises(ValueError, match="heading"):
        PatchGeometry(8, 8, 0.5, (4.0, 4.0), "sideways")


def test_least_squares_velocity_hand_values() -> None:
    np.testing.assert_array_equal(least_squares_weights(2), [-1.0, 1.0])  # exactly the last step
    np.testing.assert_allclose(least_squares_weights(3), [-0.5, 0.0, 0.5])
    np.testing.assert_allclose(least_squares_weights(4), [-0.3, -0.1, 0.1, 0.3])  # (i - 1.5) / 5
    turning = np.array([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0]]])  # +x twice, then +y
    np.testing.assert_array_equal(least_squares_velocity(turning, 2), [[0.0, 1.0]])
    np.testing.assert_allclose(least_squares_velocity(turning, 3), [[0.5, 0.5]])  # (p3 - p1) / 2
    np.testing.assert_allclose(least_squares_velocity(turning, 4), [[0.7, 0.3]])  # -0.1 + 0.2 + 0.6, 0.3
    np.testing.assert_allclose(past_heading_rad(turning, heading="least_squares", heading_steps=3), [np.pi / 4])
    np.testing.assert_allclose(past_heading_rad(turning, heading="least_squares", heading_steps=4), [np.arctan2(0.3, 0.7)])
    with pytest.raises(ValueError, match="heading_steps"):
        past_heading_rad(turning, heading="least_squares", heading_steps=5)
    with pytest.raises(ValueError, match=">= 2 positions"):
        least_squares_weights(1)


def test_least_squares_heading_with_two_steps_is_the_last_step() -> None:
    """k = 2 gives today's frames bit for bit; a least-squares velocity too short falls back to the last long step."""
    pasts = _pasts(np.random.default_rng(3), 50)
    np.testing.assert_array_equal(past_heading_rad(pasts, heading="least_squares", heading_steps=2), past_heading_rad(pasts))
    geometry = PatchGeometry(64, 48, 0.375, (16.0, 32.5), "least_squares", 2)
    np.testing.assert_array_equal(agent_world_to_cell(pasts, geometry), agent_world_to_cell(pasts, GEOMETRY))
    back_and_forth = np.array([[[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]]])  # k = 3: velocity 0 -> the last step, -y
    np.testing.assert_allclose(past_heading_rad(back_and_forth, heading="least_squares", heading_steps=3), [-np.pi / 2])
    config = {"height_cells": 8, "width_cells": 8, "metres_per_cell": 0.5, "agent_col": 4.0, "agent_row": 4.0,
              "heading": "least_squares", "heading_steps": 3}  # fmt: skip
    assert geometry_of({"geometry": config}).heading_steps == 3
    with pytest.raises(ValueError, match="heading_steps"):
        PatchGeometry(8, 8, 0.5, (4.0, 4.0), "least_squares", 1)


def test_bad_inputs() -> None:
    with pytest.raises(ValueError):
        world_to_cell_matrices(np.zeros((2, 2)), np.zeros(3), GEOMETRY)
    with pytest.raises(ValueError):
        transform_points(np.eye(3)[None], np.zeros((2, 4, 2)))


def test_constant_velocity_path_by_hand() -> None:
    """p + s·v for s = first..first + steps - 1, over any leading axes (here 1 agent x 2 candidates)."""
    position, velocity = np.array([[1.0, 2.0]]), np.array([[[0.5, -1.0], [0.0, 2.0]]])
    path = constant_velocity_path(position[:, None], velocity, 3)
    assert path.shape == (1, 2, 3, 2)
    np.testing.assert_array_equal(path[0, 0], [[1.5, 1.0], [2.0, 0.0], [2.5, -1.0]])
    np.testing.assert_array_equal(path[0, 1], [[1.0, 4.0], [1.0, 6.0], [1.0, 8.0]])
    np.testing.assert_array_equal(constant_velocity_path(position, velocity[:, 0], 2, first=0)[0], [[1.0, 2.0], [1.5, 1.0]])
