"""Per-target arrays: neighbour selection, neighbours' field B, inertial field, future motion."""

import numpy as np
import pytest

from potential_field.fields.potential import potential_values, potential_values_batch
from potential_field.fields.raster import rasterize_potentials
from potential_field.fields.targets import neighbour_pairs, target_samples
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell, transform_points

GEOMETRY = PatchGeometry.centred(32, 32, 0.375)
OBS, TOTAL, RADIUS = 8, 20, 2.0


def _line(start: tuple[float, float], step: tuple[float, float]) -> np.ndarray:
    """(TOTAL, 2) straight walk, world meters."""
    return np.asarray(start) + np.arange(TOTAL)[:, None] * np.asarray(step)


def _windows() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Members A, B, C, D, G in window 5, E and F in window 2 (listed interleaved)."""
    a = _line((0.0, -2.8), (0.0, 0.4))  # target, at (0, 0) at step 7, walking +y
    b = _line((2.0, -2.8), (0.0, 0.4))  # target, exactly r from A at step 7
    e = _line((0.0, -2.8), (0.0, 0.4))  # target in another window, same place as A
    f = _line((1.0, 0.0), (0.0, 0.0))  # E's neighbour, standing still; not A's (other window)
    c = _line((-1.0, 0.0), (0.1, 0.0))  # enters at step 3
    d = _line((5.0, 0.0), (0.0, 0.1))  # too far from A and B
    g = _line((0.5, 0.5), (0.05, 0.05))  # gap at step 3: only steps 4..7 are its observed track
    xy = np.stack([a, e, b, f, c, d, g])
    present = np.ones((7, TOTAL), bool)
    present[4, :3] = False
    present[6, 3] = False
    xy[~present] = np.nan
    window = np.array([5, 2, 5, 2, 5, 5, 5])
    is_target = np.array([True, True, True, False, False, False, False])
    return xy, present, window, is_target


def test_neighbour_radius_and_window_selection() -> None:
    xy, present, window, is_target = _windows()
    target, member = neighbour_pairs(xy[:, OBS - 1], present[:, OBS - 1], window, is_target, RADIUS)
    pairs = set(zip(target.tolist(), member.tolist()))
    # A: B (at exactly r), C, G; E: F only; B: A and G (C is 2.3 m away, D 3.1 m).
    assert pairs == {(0, 2), (0, 4), (0, 6), (1, 3), (2, 0), (2, 6)}


def test_neighbour_field_is_the_sum_of_neighbour_fields() -> None:
    xy, present, window, is_target = _windows()
    samples = target_samples(xy, present, window, is_target, GEOMETRY, 3.0, RADIUS, OBS, TOTAL)
    np.testing.assert_array_equal(samples.member_index, [0, 1, 2])
    np.testing.assert_array_equal(samples.neighbour_count, [3, 1, 2])

    frame_a = agent_world_to_cell(xy[[0], :OBS], GEOMETRY)
    expected = np.zeros((32, 32), np.float32)
    union = np.zeros((32, 32), bool)
    for member, steps in [(2, slice(0, OBS)), (4, slice(3, OBS)), (6, slice(4, OBS))]:
        track = xy[member, steps]
        field, visited = rasterize_potentials(
            transform_points(frame_a, track[None]), potential_values(track)[None],
            np.ones((1, len(track)), bool), (32, 32), 3.0,
        )
        expected += field[0]
        union |= visited[0]
    np.testing.assert_allclose(samples.neighbour_field[0], expected, atol=1e-6)
    np.testing.assert_array_equal(samples.neighbour_visited[0], union)
    assert samples.neighbour_visited[0].sum() > samples.neighbour_visited[1].sum() > 0


def test_inertial_field_and_future_motion() -> None:
    xy, present, window, is_target = _windows()
    samples = target_samples(xy, present, window, is_target, GEOMETRY, 3.0, RADIUS, OBS, TOTAL)
    frames = agent_world_to_cell(xy[[0, 1, 2], :OBS], GEOMETRY)
    cells = transform_points(frames, xy[[0, 1, 2]])
    field, visited = rasterize_potentials(
        cells, potential_values_batch(xy[[0, 1, 2]]), np.ones((3, TOTAL), bool), (32, 32), 3.0
    )
    np.testing.assert_array_equal(samples.inertial_visited, visited)
    np.testing.assert_allclose(samples.inertial_field, field)

    # A walks +y at 0.4 m per step: in its frame every future step is +u, 0.4 / 0.375 cells long.
    np.testing.assert_allclose(samples.future_cells[0], cells[0, OBS:])
    np.testing.assert_allclose(samples.future_cells[0, 0], [16.0 + 0.4 / 0.375, 16.0], atol=1e-9)
    np.testing.assert_allclose(samples.step_start_cells[0, 0], [16.0, 16.0], atol=1e-9)
    np.testing.assert_allclose(samples.step_direction[0], np.tile([1.0, 0.0], (TOTAL - OBS, 1)), atol=1e-9)
    np.testing.assert_allclose(samples.step_speed_m[0], 0.4)
    np.testing.assert_allclose(samples.step_speed_cells, samples.step_speed_m / 0.375)
    assert samples.step_moving.all()
    np.testing.assert_allclose(np.linalg.norm(samples.step_direction, axis=2), 1.0)


def test_random_future_directions_are_unit_and_stops_have_none() -> None:
    rng = np.random.default_rng(0)
    xy = np.cumsum(rng.normal(scale=0.3, size=(6, TOTAL, 2)), axis=1)
    xy[2, OBS + 2] = xy[2, OBS + 1]  # one stop in the future
    samples = target_samples(
        xy, np.ones((6, TOTAL), bool), np.array([0, 0, 0, 1, 1, 1]), np.ones(6, bool),
        GEOMETRY, 3.0, RADIUS, OBS, TOTAL,
    )
    norms = np.linalg.norm(samples.step_direction, axis=2)
    np.testing.assert_allclose(norms[samples.step_moving], 1.0)
    assert not samples.step_moving[2, 2] and norms[2, 2] == 0.0
    assert samples.step_moving.sum() == 6 * (TOTAL - OBS) - 1


def test_rejects_missing_targets_and_bad_lengths() -> None:
    xy, present, window, is_target = _windows()
    present[0, 12] = False
    with pytest.raises(ValueError, match="present"):
        target_samples(xy, present, window, is_target, GEOMETRY, 3.0, RADIUS, OBS, TOTAL)
    with pytest.raises(ValueError):
        target_samples(xy, present, window, is_target, GEOMETRY, 3.0, RADIUS, OBS, TOTAL + 1)
