"""Building blocks shared by the networks: conv-norm-act layers, an MLP and a small U-Net.

Every image-like tensor is (N, C, H, W) on the agent-frame cell grid. Normalisation defaults to
BatchNorm: a per-sample norm (GroupNorm, InstanceNorm) after a bias-free conv makes a network
blind to its input's overall scale (how many neighbours sum into B, a faint vs. a confident
field), which the speed, social and variance outputs depend on. "group" stays available.
"""

from collections.abc import Sequence
from math import gcd
from typing import Literal

import torch
from torch import nn

Norm = Literal["group", "batch", "none"]


def norm_layer(kind: Norm, channels: int, groups: int = 4) -> nn.Module:
    """A normalisation over `channels`; GroupNorm uses gcd(groups, channels) groups."""
    if kind == "group":
        return nn.GroupNorm(gcd(groups, channels), channels)
    if kind == "batch":
        return nn.BatchNorm2d(channels)
    if kind == "none":
        return nn.Identity()
    raise ValueError(f"unknown norm {kind!r}; expected 'group', 'batch' or 'none'")


class ConvNormAct(nn.Sequential):
    """Conv2d (padding keeps the size at stride 1, halves it at stride 2) -> norm -> ReLU."""

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int = 3,
        stride: int = 1,
        norm: Norm = "batch",
        norm_groups: int = 4,
    ) -> None:
        super().__init__(
            nn.Conv2d(
                in_channels,
                out_channels,
                kernel_size,
                stride=stride,
                padding=kernel_size // 2,
                bias=norm == "none",  # a norm's shift makes the conv bias redundant
            ),
            norm_layer(norm, out_channels, norm_groups),
            nn.ReLU(inplace=True),
        )


class UpConvNormAct(nn.Sequential):
    """ConvTranspose2d(kernel 4, stride 2, padding 1), which doubles H and W exactly -> norm -> ReLU."""

    def __init__(
        self, in_channels: int, out_channels: int, norm: Norm = "batch", norm_groups: int = 4
    ) -> None:
        super().__init__(
            nn.ConvTranspose2d(
                in_channels, out_channels, 4, stride=2, padding=1, bias=norm == "none"
            ),
            norm_layer(norm, out_channels, norm_groups),
            nn.ReLU(inplace=True),
        )


class DoubleConv(nn.Sequential):
    """Two 3x3 ConvNormAct at stride 1: the body of every U-Net level."""

    def __init__(
        self, in_channels: int, out_channels: int, norm: Norm = "batch", norm_groups: int = 4
    ) -> None:
        super().__init__(
            ConvNormAct(in_channels, out_channels, norm=norm, norm_groups=norm_groups),
            ConvNormAct(out_channels, out_channels, norm=norm, norm_groups=norm_groups),
        )


class MLP(nn.Sequential):
    """Linear -> ReLU for each hidden size, then a last Linear (no activation)."""

    def __init__(
        self, in_features: int, hidden_features: Sequence[int], out_features: int
    ) -> None:
        layers: list[nn.Module] = []
        width = in_features
        for hidden in hidden_features:
            layers += [nn.Linear(width, hidden), nn.ReLU(inplace=True)]
            width = hidden
        layers.append(nn.Linear(width, out_features))
        super().__init__(*layers)


def level_widths(base_width: int, depth: int, max_width: int | None = None) -> list[int]:
    """Channel widths of levels 0..depth: base_width * 2**level, capped at max_width."""
    if base_width < 1 or depth < 0:
        raise ValueError(f"need base_width >= 1 and depth >= 0, got {base_width}, {depth}")
    widths = [base_width * 2**level for level in range(depth + 1)]
    return widths if max_width is None else [min(w, max_width) for w in widths]


class UNetEncoder(nn.Module):
    """Stem, then `depth` times (2x2 max-pool, DoubleConv); returns the features of every level.

    The stem is a 3x3 ConvNormAct at `stem_stride` followed by a 3x3 ConvNormAct: stem_stride=2
    runs the whole U-Net at half resolution (4x fewer operations; the fields are smooth at the
    scale of a cell), stem_stride=1 is the classic full-resolution U-Net.
    Input (N, in_channels, H, W) with H, W divisible by stem_stride * 2**depth; output: a list of
    depth + 1 tensors, level l being (N, widths[l], H / (stem_stride * 2**l), W / (...)).
    """

    def __init__(
        self,
        in_channels: int,
        base_width: int = 8,
        depth: int = 3,
        max_width: int | None = None,
        stem_stride: int = 1,
        norm: Norm = "batch",
        norm_groups: int = 4,
    ) -> None:
        super().__init__()
        if stem_stride not in (1, 2):
            raise ValueError(f"stem_stride must be 1 or 2, got {stem_stride}")
        self.widths = level_widths(base_width, depth, max_width)
        self.reduction = stem_stride * 2**depth
        self.stem = nn.Sequential(
            ConvNormAct(
                in_channels, self.widths[0], stride=stem_stride, norm=norm, norm_groups=norm_groups
            ),
            ConvNormAct(self.widths[0], self.widths[0], norm=norm, norm_groups=norm_groups),
        )
        self.downs = nn.ModuleList(
            nn.Sequential(nn.MaxPool2d(2), DoubleConv(w_in, w_out, norm, norm_groups))
            for w_in, w_out in zip(self.widths[:-1], self.widths[1:], strict=True)
        )

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        height, width = x.shape[-2:]
        if height % self.reduction or width % self.reduction:
            raise ValueError(
                f"input {height}x{width} is not divisible by {self.reduction} "
                "(stem_stride * 2**depth)"
            )
        features = [self.stem(x)]
        for down in self.downs:
            features.append(down(features[-1]))
        return features


class UNet(nn.Module):
    """A small U-Net: UNetEncoder, then per level (2x2 transposed conv, concat skip, DoubleConv).

    (N, in_channels, H, W) -> (N, out_channels, H, W), raw (no output activation). With
    stem_stride=2 the last decoder level is at H/2 x W/2 and a bilinear upsampling (after the
    1x1 head, so on out_channels only) brings it back to H x W.
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        base_width: int = 8,
        depth: int = 3,
        max_width: int | None = None,
        stem_stride: int = 1,
        norm: Norm = "batch",
        norm_groups: int = 4,
    ) -> None:
        super().__init__()
        self.encoder = UNetEncoder(
            in_channels, base_width, depth, max_width, stem_stride, norm, norm_groups
        )
        widths = self.encoder.widths
        self.ups = nn.ModuleList(
            nn.ConvTranspose2d(w_deep, w_skip, 2, stride=2)
            for w_skip, w_deep in zip(widths[:-1], widths[1:], strict=True)
        )
        self.merges = nn.ModuleList(
            DoubleConv(2 * w_skip, w_skip, norm, norm_groups) for w_skip in widths[:-1]
        )
        self.head = nn.Conv2d(widths[0], out_channels, 1)
        self.upsample = (
            nn.Upsample(scale_factor=stem_stride, mode="bilinear", align_corners=False)
            if stem_stride > 1
            else nn.Identity()
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        features = self.encoder(x)
        y = features[-1]
        # Decode from the deepest level up; ups/merges are indexed by the skip level.
        for level in reversed(range(len(self.ups))):
            y = self.merges[level](torch.cat([features[level], self.ups[level](y)], dim=1))
        return self.upsample(self.head(y))
