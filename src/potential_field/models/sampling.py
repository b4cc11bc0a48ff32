"""Bilinear reads of dense maps at sub-cell positions (the spatial-transformer read of Sec. 4.4).

Cell convention of `potential_field.fields.raster`: continuous (col, row) coordinates, cell
(r, c) centred at (c + 0.5, r + 0.5), the grid spanning [0, W) x [0, H). grid_sample with
align_corners=False puts -1 and +1 on the outer edges of the border cells, so cell coordinates
map to its normalised coordinates by the scale alone:
x_norm = 2·col / W − 1, y_norm = 2·row / H − 1.
"""

import torch
import torch.nn.functional as F


def cells_to_grid(positions_cr: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """(..., 2) (col, row) cell coordinates -> grid_sample's normalised (x, y) coordinates."""
    scale = positions_cr.new_tensor([2.0 / width, 2.0 / height])
    return positions_cr * scale - 1.0


def read_at(maps: torch.Tensor, positions_cr: torch.Tensor) -> torch.Tensor:
    """Bilinear values of maps at positions; outside the grid, the nearest border value.

    maps: (N, C, H, W) float. positions_cr: (N, P, 2) (col, row) cells, cast to maps' dtype.
    Returns (N, P, C). Between a border cell's centre and the grid edge the value is that cell's
    (padding_mode="border" clamps the sampling point to the outermost centres). Differentiable
    in both maps and positions.
    """
    if maps.ndim != 4:
        raise ValueError(f"maps must be (N, C, H, W), got {tuple(maps.shape)}")
    if positions_cr.ndim != 3 or positions_cr.shape[0] != maps.shape[0] or positions_cr.shape[2] != 2:
        raise ValueError(
            f"positions_cr must be (N, P, 2) with N = {maps.shape[0]}, got {tuple(positions_cr.shape)}"
        )
    height, width = maps.shape[-2:]
    grid = cells_to_grid(positions_cr.to(maps.dtype), height, width).unsqueeze(1)  # (N, 1, P, 2)
    values = F.grid_sample(maps, grid, mode="bilinear", padding_mode="border", align_corners=False)
    return values[:, :, 0, :].transpose(1, 2)
