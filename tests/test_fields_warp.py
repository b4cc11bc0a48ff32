"""Patch warp: pixel-centre convention, painted dots at known cells, perspective, border."""

import cv2
import numpy as np

from potential_field.geometry.frames import PatchGeometry, transform_points, world_to_cell_matrices
from potential_field.patches.warp import cell_to_image_matrices, warp_patches


def _image_to_world(u_v: np.ndarray, image_to_world: np.ndarray) -> np.ndarray:
    """(K, 2) pixels -> (K, 2) world meters."""
    return transform_points(image_to_world[None], u_v[None])[0]


def _brightest(channel: np.ndarray, rows: slice, cols: slice) -> tuple[int, int]:
    """(row, col) of the brightest cell of channel[rows, cols], in channel indices."""
    window = channel[rows, cols]
    r, c = np.unravel_index(np.argmax(window), window.shape)
    return int(r) + rows.start, int(c) + cols.start


def test_axis_aligned_patch_is_an_exact_crop_with_border() -> None:
    # 0.1 m per pixel and per cell, no rotation: cell (r, c) centre samples pixel (20 + c, 10 + r)
    # exactly, so any half-pixel slip would blur the copy.
    image = np.random.default_rng(0).integers(0, 256, (40, 50, 3), dtype=np.uint8)
    image_to_world = np.array([[0.1, 0.0, 3.0], [0.0, 0.1, -2.0], [0.0, 0.0, 1.0]])
    geometry = PatchGeometry.centred(16, 16, 0.1)
    origins = np.array([[5.75, -0.25], [5.75 + 2.5, -0.25]])  # the second runs off the right edge
    world_to_cell = world_to_cell_matrices(origins, np.zeros(2), geometry)
    patches = warp_patches(image, image_to_world, world_to_cell, (16, 16), border_value=7)
    np.testing.assert_array_equal(patches[0], image[10:26, 20:36])
    np.testing.assert_array_equal(patches[1][:, :5], image[10:26, 45:50])
    assert np.all(patches[1][:, 6:] == 7)


def test_dots_land_on_expected_cells_under_rotation_and_reflection() -> None:
    # y = -0.05 v + 10 mirrors the image's row axis into a y-up world; 1 pixel = 1 cell.
    image_to_world = np.array([[0.05, 0.0, 1.0], [0.0, -0.05, 10.0], [0.0, 0.0, 1.0]])
    geometry = PatchGeometry(32, 48, metres_per_cell=0.05, agent_col_row=(10.5, 12.5))
    heading = np.arctan2(0.6, 0.8)  # 1 m ahead and 0.5 m left are whole pixels
    ahead = np.array([np.cos(heading), np.sin(heading)])
    left = np.array([-np.sin(heading), np.cos(heading)])  # heading turned +90°: +row
    agent_px = np.array([60.0, 70.0])
    origin = _image_to_world(agent_px[None], image_to_world)[0]
    dots_world = np.stack([origin, origin + 1.0 * ahead, origin + 0.5 * left])
    dots_px = transform_points(np.linalg.inv(image_to_world)[None], dots_world[None])[0]
    image = np.zeros((120, 140, 3), np.uint8)
    for u, v in np.rint(dots_px).astype(int):
        image[v, u] = 255
    np.testing.assert_allclose(dots_px, np.rint(dots_px), atol=1e-9)  # dots sit on pixel centres

    world_to_cell = world_to_cell_matrices(origin[None], np.array([heading]), geometry)
    patch = warp_patches(image, image_to_world, world_to_cell, (32, 48))[0]
    # The agent's cell samples its dot's pixel centre exactly.
    assert patch[12, 10, 0] == 255
    assert _brightest(patch[..., 0], rows=slice(8, 17), cols=slice(26, 35)) == (12, 30)  # 20 cells along +u
    assert _brightest(patch[..., 0], rows=slice(18, 27), cols=slice(6, 15)) == (22, 10)  # 10 cells along +row


def test_perspective_homography_dot_centroid() -> None:
    image_to_world = np.array([[0.04, 0.01, 1.0], [0.004, 0.06, 2.0], [0.0008, 0.0015, 1.0]])
    image = np.zeros((200, 240, 3), np.uint8)
    dot_px = np.array([150.0, 120.0])
    cv2.circle(image, (150, 120), 3, (255, 255, 255), thickness=-1)
    dot_world = _image_to_world(dot_px[None], image_to_world)[0]
    # Local scale near the dot, so 1 cell is about 1 pixel there.
    step_world = _image_to_world(dot_px[None] + [1.0, 0.0], image_to_world)[0] - dot_world
    geometry = PatchGeometry.centred(40, 40, float(np.linalg.norm(step_world)))
    heading = np.array([2.0])
    origin = dot_world - 8 * geometry.metres_per_cell * np.array([np.cos(2.0), np.sin(2.0)])
    world_to_cell = world_to_cell_matrices(origin[None], heading, geometry)
    expected_cr = transform_points(world_to_cell, dot_world[None, None])[0, 0]
    np.testing.assert_allclose(expected_cr, [28.0, 20.0], atol=1e-9)

    # The composed homography maps the cell back onto the dot's pixel.
    np.testing.assert_allclose(
        transform_points(cell_to_image_matrices(image_to_world, world_to_cell), expected_cr[None, None]),
        dot_px[None, None], atol=1e-9,
    )
    patch = warp_patches(image, image_to_world, world_to_cell, (40, 40))[0, ..., 0].astype(float)
    rows, cols = np.mgrid[0:40, 0:40]
    centroid_cr = np.array([(patch * (cols + 0.5)).sum(), (patch * (rows + 0.5)).sum()]) / patch.sum()
    np.testing.assert_allclose(centroid_cr, expected_cr, atol=0.25)
