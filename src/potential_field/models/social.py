"""ρ: the social force field F = ρ(B) from the neighbours' field B (paper Sec. 4.3, DESIGN A6)."""

import torch
from torch import nn

from potential_field.models.blocks import Norm, UNet


class SocialNet(nn.Module):
    """U-Net from the neighbours' field to a per-cell force, (col, row) cells per step.

    B is a sum of neighbours' fields and can exceed [-1, 1]; BatchNorm (the default) keeps its
    magnitude visible to the net. The 1x1 head starts at zero, so F = 0 before training (no
    social correction) and the first steps only fit the residual. max_force_cells bounds the
    output softly, F = m·tanh(raw / m); None leaves it unbounded.
    forward: neighbour_field (N, in_channels, H, W) -> force (N, 2, H, W).
    """

    def __init__(
        self,
        in_channels: int = 1,
        base_width: int = 8,
        depth: int = 3,
        max_width: int | None = None,
        stem_stride: int = 2,
        max_force_cells: float | None = None,
        norm: Norm = "batch",
    ) -> None:
        super().__init__()
        if max_force_cells is not None and max_force_cells <= 0:
            raise ValueError(f"max_force_cells must be > 0 or None, got {max_force_cells}")
        self.max_force_cells = max_force_cells
        self.unet = UNet(in_channels, 2, base_width, depth, max_width, stem_stride, norm)
        nn.init.zeros_(self.unet.head.weight)
        nn.init.zeros_(self.unet.head.bias)

    def forward(self, neighbour_field: torch.Tensor) -> torch.Tensor:
        raw = self.unet(neighbour_field)
        if self.max_force_cells is None:
            return raw
        return self.max_force_cells * torch.tanh(raw / self.max_force_cells)
