"""ψ: the future speed S = ψ(P̂_X), a Gaussian per future step, from the inertial field (Sec. 4.2)."""

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from potential_field.models.blocks import MLP, Norm, UNetEncoder


class SpeedDistribution(NamedTuple):
    """mean (N, T_pred) cells per step, >= 0; var (N, T_pred) (cells per step)², > 0."""

    mean: torch.Tensor
    var: torch.Tensor


class SpeedNet(nn.Module):
    """Conv encoder (the U-Net encoder), adaptive average pool, MLP head to 2·T_pred numbers.

    mean = softplus(raw) (speeds are >= 0), var = softplus(raw) + min_variance. The pool keeps a
    pooled_size x pooled_size layout: where along +u the field falls off carries the speed.
    forward: field (N, in_channels, H, W) -> SpeedDistribution over pred_len steps.
    """

    def __init__(
        self,
        pred_len: int = 12,
        in_channels: int = 1,
        base_width: int = 8,
        depth: int = 3,
        max_width: int | None = None,
        stem_stride: int = 2,
        pooled_size: int = 4,
        hidden: tuple[int, ...] = (64,),
        min_variance: float = 1e-3,
        norm: Norm = "batch",
    ) -> None:
        super().__init__()
        if pred_len < 1:
            raise ValueError(f"pred_len must be >= 1, got {pred_len}")
        if min_variance <= 0:
            raise ValueError(f"min_variance must be > 0, got {min_variance}")
        self.pred_len = pred_len
        self.min_variance = min_variance
        self.encoder = UNetEncoder(in_channels, base_width, depth, max_width, stem_stride, norm)
        self.pool = nn.AdaptiveAvgPool2d(pooled_size)
        self.head = MLP(self.encoder.widths[-1] * pooled_size**2, hidden, 2 * pred_len)

    def forward(self, field: torch.Tensor) -> SpeedDistribution:
        deepest = self.encoder(field)[-1]
        raw = self.head(self.pool(deepest).flatten(1))
        mean_raw, var_raw = raw.split(self.pred_len, dim=1)
        return SpeedDistribution(F.softplus(mean_raw), F.softplus(var_raw) + self.min_variance)
