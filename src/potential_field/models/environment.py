"""κ: the environmental potential field P̂_I = κ(I) from an agent-frame scene patch (Sec. 3.2)."""

from typing import Literal

import torch
import torch.nn.functional as F
from torch import nn

from potential_field.models.blocks import Norm, UNet

INSTANCE_EPS = 1e-3  # variance floor: a nearly blank patch keeps its faint variations faint (std 0.03 of [0, 1])


def standardise_patches(image: torch.Tensor) -> torch.Tensor:
    """Each channel of each patch minus its mean over the pixels, over sqrt(its biased variance + eps)."""
    return F.instance_norm(image, eps=INSTANCE_EPS)


class EnvironmentNet(nn.Module):
    """U-Net from an RGB patch to a potential field bounded by tanh (labels are in [-1, 1]).

    forward: image (N, in_channels, H, W) float in [0, 1] -> field (N, 1, H, W) in (-1, 1).
    H and W must be divisible by stem_stride * 2**depth (16 with the defaults).
    input_norm "instance" standardises each channel of each patch over its pixels before the U-Net
    (``standardise_patches``), so the field cannot depend on a camera's brightness
    and contrast: tried for κ on an unseen camera, not adopted (docs/experiments.md).
    """

    def __init__(
        self,
        in_channels: int = 3,
        base_width: int = 8,
        depth: int = 3,
        max_width: int | None = None,
        stem_stride: int = 2,
        norm: Norm = "batch",
        input_norm: Literal["none", "instance"] = "none",
    ) -> None:
        super().__init__()
        self.input_norm = input_norm
        self.unet = UNet(in_channels, 1, base_width, depth, max_width, stem_stride, norm)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        if self.input_norm == "instance":
            image = standardise_patches(image)
        return torch.tanh(self.unet(image))
