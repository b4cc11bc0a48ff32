"""Agent-frame image patches, one perspective warp per patch straight from the scene image.

Pixel convention: image pixels are (u, v) = (column, row), and integer (u, v) is the centre of
that pixel (OpenCV's convention; H_img2world is read in it). Patch cells follow the cell
convention of `potential_field.fields.raster`: cell (r, c) has its centre at continuous
(col, row) = (c + 0.5, r + 0.5). So output pixel (r, c) of a patch samples the image at
inv(H_img2world) · cell_to_world · [c + 0.5, r + 0.5, 1], bilinearly.
"""

import cv2
import numpy as np

_INDEX_TO_CELL_CENTRE = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]])


def cell_to_image_matrices(image_to_world: np.ndarray, world_to_cell: np.ndarray) -> np.ndarray:
    """Homographies from continuous patch cells (col, row) to image pixels (u, v).

    image_to_world: (3, 3), [x, y, 1] ~ H [u, v, 1] (world meters from pixels).
    world_to_cell: (N, 3, 3) world meters -> patch cells, e.g. from `geometry.frames`.
    Returns (N, 3, 3) float64 = inv(H_img2world) · inv(world_to_cell).
    """
    image_to_world = np.asarray(image_to_world, dtype=np.float64)
    world_to_cell = np.asarray(world_to_cell, dtype=np.float64)
    if image_to_world.shape != (3, 3):
        raise ValueError(f"image_to_world must be (3, 3), got {image_to_world.shape}")
    if world_to_cell.ndim != 3 or world_to_cell.shape[1:] != (3, 3):
        raise ValueError(f"world_to_cell must be (N, 3, 3), got {world_to_cell.shape}")
    return np.linalg.inv(image_to_world) @ np.linalg.inv(world_to_cell)


def warp_patches(
    image: np.ndarray,
    image_to_world: np.ndarray,
    world_to_cell: np.ndarray,
    patch_hw: tuple[int, int],
    border_value: int = 0,
) -> np.ndarray:
    """Cut one agent-frame patch per transform out of a scene image.

    image: (H_img, W_img, 3) uint8. image_to_world: (3, 3) pixels -> world meters.
    world_to_cell: (N, 3, 3) world meters -> patch cells. patch_hw: (H, W) cells.
    border_value: fill of cells that sample outside the image (all channels), default 0 (black).
    Returns (N, H, W, 3) uint8; each patch is a single cv2.warpPerspective (bilinear).
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image must be (H, W, 3) uint8, got {image.shape} {image.dtype}")
    height, width = patch_hw
    index_to_pixel = cell_to_image_matrices(image_to_world, world_to_cell) @ _INDEX_TO_CELL_CENTRE
    patches = np.empty((len(index_to_pixel), height, width, 3), dtype=np.uint8)
    for i, matrix in enumerate(index_to_pixel):
        cv2.warpPerspective(
            image, matrix, (width, height), dst=patches[i],
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_CONSTANT, borderValue=(border_value,) * 3,
        )
    return patches
