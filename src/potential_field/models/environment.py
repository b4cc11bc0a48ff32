"""κ: the environmental potential field P̂_I = κ(I) from an agent-frame scene patch (Sec. 3.2)."""

import torch
from torch import nn

from potential_field.models.blocks import Norm, UNet


class EnvironmentNet(nn.Module):
    """U-Net from an RGB patch to a potential field bounded by tanh (labels are in [-1, 1]).

    forward: image (N, in_channels, H, W) float in [0, 1] -> field (N, 1, H, W) in (-1, 1).
    H and W must be divisible by stem_stride * 2**depth (16 with the defaults).
    """

    def __init__(
        self,
        in_channels: int = 3,
        base_width: int = 8,
        depth: int = 3,
        max_width: int | None = None,
        stem_stride: int = 2,
        norm: Norm = "batch",
    ) -> None:
        super().__init__()
        self.unet = UNet(in_channels, 1, base_width, depth, max_width, stem_stride, norm)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.unet(image))
