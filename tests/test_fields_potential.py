"""Eq. 7 potential labels: hand-computed values, invariants, stationary and masked cases."""

import numpy as np
import pytest

from potential_field.fields import potential_values, potential_values_batch


def _random_walks(rng: np.random.Generator, n: int, t: int) -> np.ndarray:
    """(n, t, 2) random walks with steps of 0.1 .. 1 m in random directions."""
    angle = rng.uniform(0, 2 * np.pi, (n, t - 1))
    length = rng.uniform(0.1, 1.0, (n, t - 1))
    steps = np.stack([np.cos(angle), np.sin(angle)], -1) * length[..., None]
    start = rng.normal(scale=5.0, size=(n, 1, 2))
    return np.concatenate([start, start + np.cumsum(steps, axis=1)], axis=1)


def test_two_unequal_segments_hand_computed() -> None:
    # d = 1, 2: Σd² = 5, p = [1, (4 - 1) / 5, -1].
    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    np.testing.assert_allclose(potential_values(points), [1.0, 0.6, -1.0], atol=1e-12)


def test_three_segments_hand_computed() -> None:
    # d = 1, 1, 2: Σd² = 6, p_2 = (1 + 4 - 1) / 6 = 2/3, p_3 = (4 - 2) / 6 = 1/3.
    points = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 2.0], [2.0, 2.0]])
    np.testing.assert_allclose(potential_values(points), [1.0, 2 / 3, 1 / 3, -1.0], atol=1e-12)


def test_uniform_speed_is_linear_in_arc_length() -> None:
    angle = np.linspace(0, np.pi, 11)
    arc = np.stack([np.cos(angle), np.sin(angle)], -1) * 3.0  # equal chords on a circle
    np.testing.assert_allclose(potential_values(arc), np.linspace(1, -1, 11), atol=1e-12)


def test_random_properties_and_invariance() -> None:
    rng = np.random.default_rng(0)
    walks = _random_walks(rng, 50, 20)
    p = potential_values_batch(walks)
    np.testing.assert_allclose(p[:, 0], 1.0)
    np.testing.assert_allclose(p[:, -1], -1.0)
    assert np.all(np.diff(p, axis=1) < 0)

    theta = 0.7
    rotation = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    moved = 3.5 * walks @ rotation.T + np.array([10.0, -4.0])
    np.testing.assert_allclose(potential_values_batch(moved), p, atol=1e-12)


def test_zero_length_segment_keeps_potential() -> None:
    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    np.testing.assert_allclose(potential_values(points), [1.0, 0.0, 0.0, -1.0], atol=1e-12)


def test_stationary_is_linear_in_index() -> None:
    still = np.full((5, 2), 3.0)
    np.testing.assert_allclose(potential_values(still), [1.0, 0.5, 0.0, -0.5, -1.0])
    np.testing.assert_array_equal(potential_values(np.zeros((1, 2))), [0.0])


def test_batch_equals_per_trajectory() -> None:
    walks = _random_walks(np.random.default_rng(1), 7, 9)
    walks[3] = walks[3, :1]  # one stationary row
    batch = potential_values_batch(walks)
    for walk, row in zip(walks, batch):
        np.testing.assert_allclose(row, potential_values(walk), atol=1e-12)


def test_masked_equals_potentials_of_the_valid_run() -> None:
    rng = np.random.default_rng(2)
    walks = _random_walks(rng, 4, 10)
    valid = np.zeros((4, 10), bool)
    valid[0] = True
    valid[1, 3:] = True  # enters the window
    valid[2, :6] = True  # leaves it
    valid[3, 4] = True  # a single point
    walks[~valid] = np.nan
    p = potential_values_batch(walks, valid)
    assert np.isfinite(p).all()
    np.testing.assert_array_equal(p[~valid], 0.0)
    np.testing.assert_allclose(p[1, 3:], potential_values(walks[1, 3:]), atol=1e-12)
    np.testing.assert_allclose(p[2, :6], potential_values(walks[2, :6]), atol=1e-12)
    assert p[3, 4] == 0.0


def test_masked_rejects_gaps_and_nan() -> None:
    points = np.zeros((1, 4, 2))
    with pytest.raises(ValueError, match="contiguous"):
        potential_values_batch(points, np.array([[True, False, True, True]]))
    points[0, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        potential_values_batch(points)
    with pytest.raises(ValueError):
        potential_values(np.zeros((3, 3)))
