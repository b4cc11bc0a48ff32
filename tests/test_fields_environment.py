"""Environment training set: left -> right crossings per rotation, their fields, patch centres."""

import numpy as np

from potential_field.fields.environment import environment_samples, propose_patch_centres
from potential_field.fields.potential import potential_values
from potential_field.fields.raster import rasterize_potentials
from potential_field.geometry.frames import PatchGeometry, transform_points

GEOMETRY = PatchGeometry.centred(16, 16, 0.5)  # 8 m square, centre at the anchor
L = 40


def _walk(start: np.ndarray, heading_deg: float, step_m: float = 0.5, n: int = L) -> np.ndarray:
    """(n, 2) straight walk, world meters."""
    heading = np.deg2rad(heading_deg)
    return start + np.arange(n)[:, None] * step_m * np.array([np.cos(heading), np.sin(heading)])


def _scene() -> tuple[np.ndarray, np.ndarray]:
    """Tracks around centre (0, 0): 0 crosses at 10°, 1 at 190°, 2 starts inside, 3 turns back,
    4 is far away."""
    xy = np.full((5, L, 2), np.nan)
    present = np.zeros((5, L), bool)
    forward = _walk(np.array([0.0, 0.3]), 10.0)
    xy[0] = forward - forward[20]  # through (0, 0) at step 20, outside at both ends
    xy[1] = xy[0][::-1]
    xy[2, :15] = _walk(np.array([1.0, 1.0]), 10.0, n=15)
    xy[3, :12] = _walk(np.array([-6.0, -1.0]), 0.0, n=12)  # a U-turn: in and back out on the left
    xy[3, 12:24] = _walk(np.array([-0.5, -0.6]), 180.0, n=12)
    xy[4] = _walk(np.array([40.0, 40.0]), 0.0)
    present[[0, 1, 4]] = True
    present[2, :15] = True
    present[3, :24] = True
    return xy, present


def _kept(samples) -> set[tuple[int, int]]:
    return set(zip(samples.track_index.tolist(), samples.rotation_index.tolist()))


def test_keeps_only_left_to_right_crossings() -> None:
    xy, present = _scene()
    samples = environment_samples(xy, present, np.zeros((1, 2)), GEOMETRY, 3.0)
    # Track 0 runs at 10°: within 45° of rotations 0 (0°) and 1 (45°), not 7 (315°).
    # Track 1 is track 0 reversed: rejected there, kept in rotations 4 (180°) and 5 (225°).
    assert _kept(samples) == {(0, 0), (0, 1), (1, 4), (1, 5)}
    np.testing.assert_array_equal(samples.patch_index, 0)
    assert samples.field.shape == (4, 16, 16) and samples.visited.dtype == bool


def test_without_entry_exit_a_track_starting_inside_counts() -> None:
    xy, present = _scene()
    samples = environment_samples(xy, present, np.zeros((1, 2)), GEOMETRY, 3.0, require_entry_exit=False)
    assert (2, 0) in _kept(samples) and (2, 1) in _kept(samples)
    assert not any(track in (3, 4) for track, _ in _kept(samples))


def test_u_turn_is_no_crossing_unless_any_net_motion_counts() -> None:
    xy, present = _scene()
    samples = environment_samples(xy, present, np.zeros((1, 2)), GEOMETRY, 3.0, min_net_u_fraction=0.0)
    # Its net motion is a few decimetres, which some rotations see as "left -> right".
    assert any(track == 3 for track, _ in _kept(samples))


def test_piece_field_matches_a_direct_rasterisation() -> None:
    xy, present = _scene()
    samples = environment_samples(xy, present, np.zeros((1, 2)), GEOMETRY, 3.0)
    q = int(np.flatnonzero((samples.track_index == 0) & (samples.rotation_index == 0))[0])
    cells = transform_points(samples.world_to_cell[0, 0][None], xy[0][None])[0]
    inside = (cells >= 0).all(1) & (cells[:, 0] < 16) & (cells[:, 1] < 16)
    first, last = np.flatnonzero(inside)[0] - 1, np.flatnonzero(inside)[-1] + 1
    assert (samples.first_step[q], samples.last_step[q]) == (first, last)
    piece = cells[first : last + 1]
    field, visited = rasterize_potentials(
        piece[None], potential_values(piece)[None], np.ones((1, len(piece)), bool), (16, 16), 3.0
    )
    np.testing.assert_array_equal(samples.visited[q], visited[0])
    np.testing.assert_allclose(samples.field[q], field[0], atol=1e-6)
    # The piece spans the patch: values near +1 at the left edge, near -1 at the right.
    assert np.all(samples.field[q][samples.visited[q][:, 0], 0] > 0.7)
    assert np.all(samples.field[q][samples.visited[q][:, 15], 15] < -0.7)


def test_rotation_frames_and_far_centres() -> None:
    xy, present = _scene()
    centres = np.array([[0.0, 0.0], [100.0, -100.0]])
    samples = environment_samples(xy, present, centres, GEOMETRY, 3.0)
    assert samples.world_to_cell.shape == (2, 8, 3, 3)
    np.testing.assert_array_equal(samples.patch_index, 0)  # nothing reaches the far centre
    ahead = transform_points(samples.world_to_cell[0], np.tile([[[0.0, 1.0]]], (8, 1, 1)))[:, 0]
    np.testing.assert_allclose(ahead[2], [10.0, 8.0], atol=1e-9)  # rotation 2: +u is world +y
    empty = environment_samples(xy, present, centres[1:], GEOMETRY, 3.0)
    assert empty.field.shape == (0, 16, 16) and len(empty.track_index) == 0


def test_propose_patch_centres() -> None:
    xy = np.array([[[0.2, 0.2], [0.4, 0.6], [0.5, 0.5], [3.5, 0.5], [np.nan, np.nan]]])
    present = np.array([[True, True, True, True, False]])
    np.testing.assert_allclose(propose_patch_centres(xy, present, 1.0, 3, 10, seed=0), [[0.5, 0.5]])
    np.testing.assert_allclose(
        propose_patch_centres(xy, present, 1.0, 1, 10, seed=0), [[0.5, 0.5], [3.5, 0.5]]
    )

    many = np.random.default_rng(0).uniform(0, 20, (1, 2000, 2))
    everywhere = np.ones((1, 2000), bool)
    all_centres = propose_patch_centres(many, everywhere, 1.0, 1, 1000, seed=0)
    picked = propose_patch_centres(many, everywhere, 1.0, 1, 50, seed=3)
    assert len(picked) == 50 and len(np.unique(picked, axis=0)) == 50
    assert {tuple(c) for c in picked} <= {tuple(c) for c in all_centres}
    np.testing.assert_array_equal(picked, propose_patch_centres(many, everywhere, 1.0, 1, 50, seed=3))
