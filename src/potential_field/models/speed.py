"""ψ: the future speed S = ψ(P̂_X), a Gaussian per future step, from the inertial field (Sec. 4.2).

The mean is predicted relative to the last observed step's speed: leave-one-scene-out, the test
scene's walking speeds differ from the training scenes' (univ's crowds walk slower), and a speed
regressed from the training scenes alone drifts towards their typical speed, where the observed
speed does not (zara1 / univ folds' validation files, 32 x 32 fields: single ADE 0.463 -> 0.454 m
and 0.379 -> 0.362 m).
"""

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

    mean = softplus(raw + softplus⁻¹(v_last)) (speeds are >= 0; with relative_to_last_speed, a raw
    output of 0 keeps the last observed step's speed v_last, the constant-velocity speed; without,
    softplus(raw)), var = softplus(raw) + min_variance. The pool keeps a pooled_size x pooled_size
    layout: where along +u the field falls off carries the speed.
    forward: field (N, in_channels, H, W), past_cr (N, T_obs, 2) agent-frame cells ->
    SpeedDistribution over pred_len steps.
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
        relative_to_last_speed: bool = True,
    ) -> None:
        super().__init__()
        if pred_len < 1:
            raise ValueError(f"pred_len must be >= 1, got {pred_len}")
        if min_variance <= 0:
            raise ValueError(f"min_variance must be > 0, got {min_variance}")
        self.pred_len = pred_len
        self.min_variance = min_variance
        self.relative_to_last_speed = relative_to_last_speed
        self.encoder = UNetEncoder(in_channels, base_width, depth, max_width, stem_stride, norm)
        self.pool = nn.AdaptiveAvgPool2d(pooled_size)
        self.head = MLP(self.encoder.widths[-1] * pooled_size**2, hidden, 2 * pred_len)

    def forward(self, field: torch.Tensor, past_cr: torch.Tensor) -> SpeedDistribution:
        deepest = self.encoder(field)[-1]
        raw = self.head(self.pool(deepest).flatten(1))
        mean_raw, var_raw = raw.split(self.pred_len, dim=1)
        if self.relative_to_last_speed:
            mean_raw = mean_raw + inverse_softplus(last_step_speed(past_cr))[:, None]
        return SpeedDistribution(F.softplus(mean_raw), F.softplus(var_raw) + self.min_variance)


def last_step_speed(past_cr: torch.Tensor) -> torch.Tensor:
    """Length of the last observed step, cells per step: (N, T_obs, 2) -> (N,)."""
    return (past_cr[:, -1] - past_cr[:, -2]).norm(dim=-1)


def inverse_softplus(speed: torch.Tensor, floor: float = 1e-4) -> torch.Tensor:
    """x with softplus(x) = max(speed, floor): log(expm1(s)), written stably as s + log(-expm1(-s))."""
    s = speed.clamp_min(floor)
    return s + torch.log(-torch.expm1(-s))
