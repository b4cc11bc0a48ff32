"""Where anybody walks: the cells of agent-frame patches that any trajectory of a scene file passes.

The ground truth of walkability (stage ``fields_report``). A cell counts as walked when its centre
lies within w/2 of some track's polyline (the label raster's visited rule, ``fields.raster``). Instead
of rasterising every (patch, track) pair, the tracks are drawn once on a fine world grid (spacing
``metres_per_cell / OVERSAMPLE``): every segment sampled densely, the marked grid points dilated by a
disk of radius w/2 (``cv2.dilate``), and each patch cell then reads the grid point under its centre.
The rule holds to within one grid spacing.
"""

from __future__ import annotations

import cv2
import numpy as np

from potential_field.geometry.frames import cell_to_world_matrices, transform_points

OVERSAMPLE = 4  # world grid points per patch cell and axis
MAX_SAMPLES_PER_SEGMENT = 4096  # a segment longer than this many half grid spacings is sampled this often


def walked_grid(xy_world: np.ndarray, present: np.ndarray, spacing_m: float, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A scene's walked area on a world grid: (G_y, G_x) bool and its origin (x, y) meters.

    xy_world: (S, L, 2) tracks, present: (S, L) bool. Consecutive present points are joined; a present
    point with no present neighbour marks its disk alone.
    """
    xy_world, present = np.asarray(xy_world, dtype=np.float64), np.asarray(present, dtype=bool)
    if xy_world.ndim != 3 or xy_world.shape[2] != 2 or present.shape != xy_world.shape[:2]:
        raise ValueError(f"need xy_world (S, L, 2) and present (S, L); got {xy_world.shape}, {present.shape}")
    if not present.any():
        raise ValueError("no present track point to mark")
    joined = present[:, 1:] & present[:, :-1]
    starts, ends = xy_world[:, :-1][joined], xy_world[:, 1:][joined]
    counts = np.minimum(np.ceil(np.linalg.norm(ends - starts, axis=1) / (spacing_m / 2)).astype(np.int64), MAX_SAMPLES_PER_SEGMENT) + 1
    segment = np.repeat(np.arange(len(starts)), counts)
    fraction = (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)) / np.maximum(np.repeat(counts, counts) - 1, 1)
    points = np.concatenate([starts[segment] + fraction[:, None] * (ends - starts)[segment], xy_world[present]])
    margin = radius_m + 2 * spacing_m
    origin = points.min(axis=0) - margin
    index = np.floor((points - origin) / spacing_m).astype(np.int64)
    shape = index.max(axis=0)[::-1] + 1 + int(np.ceil(margin / spacing_m))
    grid = np.zeros(shape, np.uint8)
    grid[index[:, 1], index[:, 0]] = 1
    size = 2 * int(np.ceil(radius_m / spacing_m)) + 1
    grid = cv2.dilate(grid, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
    return grid.astype(bool), origin


def walked_cells(
    xy_world: np.ndarray, present: np.ndarray, world_to_cell: np.ndarray, hw: tuple[int, int], width_cells: float, metres_per_cell: float
) -> np.ndarray:  # fmt: skip
    """(P, H, W) bool: the cells of each patch (``world_to_cell`` (P, 3, 3)) within w/2 of a track."""
    spacing = metres_per_cell / OVERSAMPLE
    grid, origin = walked_grid(xy_world, present, spacing, width_cells * metres_per_cell / 2)
    rows, cols = np.mgrid[: hw[0], : hw[1]] + 0.5
    centres = np.broadcast_to(np.stack([cols, rows], axis=-1).reshape(1, -1, 2), (len(world_to_cell), hw[0] * hw[1], 2))
    world = transform_points(cell_to_world_matrices(np.asarray(world_to_cell, dtype=np.float64)), centres)
    index = np.floor((world - origin) / spacing).astype(np.int64)
    inside = (index[..., 0] >= 0) & (index[..., 0] < grid.shape[1]) & (index[..., 1] >= 0) & (index[..., 1] < grid.shape[0])
    walked = np.zeros(inside.shape, bool)
    walked[inside] = grid[index[..., 1][inside], index[..., 0][inside]]
    return walked.reshape(len(world_to_cell), *hw)
