"""Dense rasterisation: hand-computed cells and a brute-force reference on random inputs."""

import numpy as np
import pytest

from potential_field.fields.raster import rasterize_potentials, rasterize_potentials_summed


def _brute_force(
    points: np.ndarray, pots: np.ndarray, valid: np.ndarray, grid_hw: tuple[int, int], width: float
) -> tuple[np.ndarray, np.ndarray]:
    """All cells x all segments in float64; nearest segment wins, ties to the earliest."""
    height, width_cells = grid_hw
    rows, cols = np.mgrid[0:height, 0:width_cells]
    centres = np.stack([cols.ravel() + 0.5, rows.ravel() + 0.5], -1)
    field = np.zeros((len(points), height * width_cells), np.float32)
    visited = np.zeros((len(points), height * width_cells), bool)
    for i in range(len(points)):
        segments = []
        for k in range(points.shape[1]):
            has_next = k + 1 < points.shape[1] and valid[i, k + 1]
            has_prev = k > 0 and valid[i, k - 1]
            if valid[i, k] and (has_next or not has_prev):
                j = k + 1 if has_next else k
                segments.append((points[i, k], points[i, j], pots[i, k], pots[i, j]))
        if not segments:
            continue
        a = np.array([s[0] for s in segments], np.float64)
        b = np.array([s[1] for s in segments], np.float64)
        ab = b - a
        ab_sq = (ab**2).sum(1)
        ap = centres[:, None] - a[None]
        t = np.clip((ap * ab).sum(2) / np.where(ab_sq > 0, ab_sq, 1.0), 0, 1)
        dist = np.linalg.norm(ap - t[..., None] * ab, axis=2)
        nearest = np.argmin(dist, axis=1)
        hit = dist[np.arange(len(centres)), nearest] <= width / 2
        pa = np.array([s[2] for s in segments])
        pb = np.array([s[3] for s in segments])
        tn = t[np.arange(len(centres)), nearest]
        value = pa[nearest] + tn * (pb[nearest] - pa[nearest])
        field[i, hit] = value[hit]
        visited[i] = hit
    return field.reshape(-1, height, width_cells), visited.reshape(-1, height, width_cells)


def _one(points: list[list[float]], pots: list[float], width: float, grid_hw=(12, 12)):
    pts = np.array([points], np.float64)
    field, visited = rasterize_potentials(
        pts, np.array([pots]), np.ones(pts.shape[:2], bool), grid_hw, width
    )
    return field[0], visited[0]


def test_cells_on_a_segment_get_interpolated_values() -> None:
    # Segment along row 3 from cell (3, 2) centre to cell (3, 6) centre, potentials 1 -> -1.
    field, visited = _one([[2.5, 3.5], [6.5, 3.5]], [1.0, -1.0], width=1.0)
    assert visited[3, 2] and field[3, 2] == pytest.approx(1.0)
    assert visited[3, 3] and field[3, 3] == pytest.approx(0.5)
    assert visited[3, 4] and field[3, 4] == pytest.approx(0.0)  # 0 is a visited value
    assert visited[3, 6] and field[3, 6] == pytest.approx(-1.0)
    assert not visited[4, 4] and field[4, 4] == 0.0  # 1 cell away > w/2 = 0.5
    assert not visited[3, 7]
    assert visited.sum() == 5


def test_width_bound_is_inclusive_and_projects_to_nearest_point() -> None:
    field, visited = _one([[2.5, 3.5], [6.5, 3.5]], [1.0, -1.0], width=2.0)
    assert visited[4, 4] and field[4, 4] == pytest.approx(0.0)  # exactly w/2 away
    assert visited[2, 3] and field[2, 3] == pytest.approx(0.5)
    assert not visited[5, 4]
    assert not visited[4, 7]  # sqrt(2) from the end point
    # Beyond the end the nearest point is the end point itself.
    assert visited[3, 7] and field[3, 7] == pytest.approx(-1.0)
    # Exactly w/2 before the start and beyond the end: the edges of the searched box are inclusive.
    assert visited[3, 1] and field[3, 1] == pytest.approx(1.0)
    assert not visited[3, 0] and not visited[3, 8]


def test_single_point_marks_a_disk() -> None:
    field, visited = _one([[5.5, 6.5]], [0.3], width=3.0)
    expected = np.zeros((12, 12), bool)
    expected[5:8, 4:7] = True  # centre offsets with dx² + dy² <= 1.5²
    np.testing.assert_array_equal(visited, expected)
    np.testing.assert_allclose(field[expected], 0.3)


def test_trajectory_outside_the_grid_is_empty() -> None:
    field, visited = _one([[-20.0, -3.0], [-5.0, -2.5], [-1.6, 30.0]], [1.0, 0.0, -1.0], width=3.0)
    assert not visited.any() and not field.any()


def _random_inputs(seed: int, n: int = 40, t: int = 12):
    rng = np.random.default_rng(seed)
    steps = rng.normal(scale=1.5, size=(n, t, 2))
    steps[: n // 4] *= 3.0  # long segments, split into several sub-segments
    points = rng.uniform(-4, 24, (n, 1, 2)) + np.cumsum(steps, axis=1)
    pots = rng.uniform(-1, 1, (n, t))
    valid = rng.random((n, t)) > 0.2  # gaps leave isolated points
    points[~valid] = np.nan
    return points, pots, valid


@pytest.mark.parametrize("seed, width", [(0, 3.0), (1, 1.0), (2, 4.5)])
def test_matches_brute_force(seed: int, width: float) -> None:
    points, pots, valid = _random_inputs(seed)
    grid_hw = (20, 24)
    field, visited = rasterize_potentials(points, pots, valid, grid_hw, width)
    ref_field, ref_visited = _brute_force(points, pots, valid, grid_hw, width)
    assert visited.sum() > 300  # the comparison covers many cells
    np.testing.assert_array_equal(visited, ref_visited)
    np.testing.assert_allclose(field, ref_field, atol=1e-5)
    assert field.dtype == np.float32 and visited.dtype == bool


def test_summed_fields_and_union_mask() -> None:
    points, pots, valid = _random_inputs(3, n=6)
    grid_hw = (20, 24)
    field, visited = rasterize_potentials(points, pots, valid, grid_hw, 3.0)
    groups = np.array([2, 0, 2, 2, 0, 0])
    summed, union = rasterize_potentials_summed(points, pots, valid, groups, 4, grid_hw, 3.0)
    np.testing.assert_allclose(summed[2], field[[0, 2, 3]].sum(0), atol=1e-6)
    np.testing.assert_allclose(summed[0], field[[1, 4, 5]].sum(0), atol=1e-6)
    np.testing.assert_array_equal(union[2], visited[[0, 2, 3]].any(0))
    assert not union[1].any() and not summed[3].any()
    with pytest.raises(ValueError, match="range"):
        rasterize_potentials_summed(points, pots, valid, groups, 2, grid_hw, 3.0)


def test_rejects_bad_shapes() -> None:
    with pytest.raises(ValueError):
        rasterize_potentials(np.zeros((2, 3)), np.zeros((2, 3)), np.ones((2, 3), bool), (4, 4), 1.0)
