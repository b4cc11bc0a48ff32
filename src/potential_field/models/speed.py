"""ψ: the future speed S = ψ(P̂_X), a Gaussian per future step, from the inertial field (Sec. 4.2).

The mean is predicted relative to the last observed step's speed: leave-one-scene-out, the test
scene's walking speeds differ from the training scenes' (univ's crowds walk slower), and a speed
regressed from the training scenes alone drifts towards their typical speed, where the observed
speed does not (zara1 / univ folds' validation files, 32 x 32 fields: single ADE 0.463 -> 0.454 m
and 0.379 -> 0.362 m). The base speed may instead be the least-squares velocity's length over the
last k observed positions (``base_speed_steps``; k = 2 is the last step).

The head may also see the least-squares speeds over the last k observed positions for several k
(``smoothed_speed_steps``), so that it can learn when to smooth the observed speed (issue 34: a
constant velocity from the last 4-8 positions is 0.07 m better on hotel). φ needs no such input:
its first layer is linear in every observed position, and a least-squares velocity is linear in them.

Besides the field, the head may see explicit observed features (``features``: families of
`potential_field.fields.observed`, the stored ``observed_features`` columns), each through a fixed
transform, no statistic of the data: counts and distances (``neighbour_count``,
``ahead_distance``, cells) as log1p, speeds, speed changes and flags as they are (cells per step,
of order 1).
"""

from collections.abc import Sequence
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from potential_field.fields.observed import column_indices, column_names
from potential_field.geometry.frames import least_squares_weights
from potential_field.models.blocks import MLP, Norm, UNetEncoder

# Observed feature columns the head sees as log1p (non-negative counts and distances with a long tail).
LOG1P_COLUMNS = ("neighbour_count", "ahead_distance")


class SpeedDistribution(NamedTuple):
    """mean (N, T_pred) cells per step, >= 0; var (N, T_pred) (cells per step)², > 0."""

    mean: torch.Tensor
    var: torch.Tensor


class SpeedNet(nn.Module):
    """Conv encoder (the U-Net encoder), adaptive average pool, [observed features], MLP head to
    2·T_pred numbers.

    mean = softplus(raw + softplus⁻¹(v_base)) (speeds are >= 0; with relative_to_last_speed, a raw
    output of 0 keeps the base speed v_base, the constant-velocity speed: the length of the
    least-squares velocity over the last base_speed_steps observed positions, k = 2 the last step;
    without, softplus(raw)), var = softplus(raw) + min_variance. The pool keeps a pooled_size x
    pooled_size layout (where along +u the field falls off carries the speed), at most the deepest
    map's side: ValueError for a larger one on ``grid_hw`` (checked again on each input), whose
    extra cells would be copies. ``features``: observed feature families (``obs_len`` observed
    steps) whose columns join the pooled features; () is the field-only network.
    ``smoothed_speed_steps``: for each k, the least-squares speed over the last k observed positions
    (cells per step) joins them too. ``zero_head``: the
    head's last layer starts at zero, so an untrained ψ predicts the base speed at every step.
    forward: field (N, in_channels, H, W), past_cr (N, T_obs, 2) agent-frame cells, observed
    (N, F) the stored ``observed_features`` (all columns; needed when ``features`` is not empty) ->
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
        pooled_size: int = 2,
        hidden: tuple[int, ...] = (64,),
        min_variance: float = 1e-3,
        norm: Norm = "batch",
        relative_to_last_speed: bool = True,
        base_speed_steps: int = 2,
        features: Sequence[str] = (),
        obs_len: int = 8,
        grid_hw: tuple[int, int] | None = None,
        zero_head: bool = False,
        smoothed_speed_steps: Sequence[int] = (),
    ) -> None:
        super().__init__()
        if pred_len < 1:
            raise ValueError(f"pred_len must be >= 1, got {pred_len}")
        if min_variance <= 0:
            raise ValueError(f"min_variance must be > 0, got {min_variance}")
        if not 2 <= base_speed_steps <= obs_len:
            raise ValueError(f"base_speed_steps must be in [2, obs_len = {obs_len}], got {base_speed_steps}")
        if any(not 2 <= k <= obs_len for k in smoothed_speed_steps):
            raise ValueError(f"smoothed_speed_steps must each be in [2, obs_len = {obs_len}], got {list(smoothed_speed_steps)}")
        self.pred_len = pred_len
        self.min_variance = min_variance
        self.relative_to_last_speed = relative_to_last_speed
        self.pooled_size = pooled_size
        self.features = tuple(features)
        self.encoder = UNetEncoder(in_channels, base_width, depth, max_width, stem_stride, norm)
        if grid_hw is not None:
            self._check_pool(*grid_hw)
        names = column_names(obs_len)
        columns = column_indices(self.features, obs_len)
        self.n_observed = len(names)
        # Not in the state dict: derived from the config, so checkpoints stay the weights only.
        self.register_buffer("columns", torch.tensor(columns, dtype=torch.long), persistent=False)
        self.register_buffer("log1p_columns", torch.tensor([names[c] in LOG1P_COLUMNS for c in columns]), persistent=False)
        self.register_buffer("base_weights", torch.from_numpy(least_squares_weights(base_speed_steps)).float(), persistent=False)
        for k in smoothed_speed_steps:
            self.register_buffer(f"smoothed_weights_{k}", torch.from_numpy(least_squares_weights(k)).float(), persistent=False)
        self.smoothed_speed_steps = tuple(smoothed_speed_steps)
        self.pool = nn.AdaptiveAvgPool2d(pooled_size)
        self.head = MLP(self.encoder.widths[-1] * pooled_size**2 + len(columns) + len(self.smoothed_speed_steps), hidden, 2 * pred_len)
        if zero_head:  # raw 0: with relative_to_last_speed the mean starts at the base speed (constant velocity's)
            nn.init.zeros_(self.head[-1].weight)
            nn.init.zeros_(self.head[-1].bias)

    def _check_pool(self, height: int, width: int) -> None:
        """ValueError when pooled_size exceeds the deepest map's side for an (height, width) input."""
        side = min(height, width) // self.encoder.reduction
        if self.pooled_size > side:
            raise ValueError(
                f"pooled_size {self.pooled_size} exceeds the deepest map's side {side} for a {height} x {width} grid "
                f"(/ stem_stride * 2**depth = {self.encoder.reduction}): the pool would copy cells"
            )

    def observed_inputs(self, observed: torch.Tensor | None) -> torch.Tensor:
        """The configured columns of ``observed`` (N, F), log1p where `LOG1P_COLUMNS` says: (N, F_chosen)."""
        if observed is None:
            raise ValueError(
                f"SpeedNet uses the observed features {list(self.features)} (model.speed.features) but got none: "
                "the batch needs 'observed_features' (stage label writes them)"
            )
        if observed.ndim != 2 or observed.shape[1] != self.n_observed:
            raise ValueError(f"observed must be (N, {self.n_observed}) observed_features, got {tuple(observed.shape)}")
        chosen = observed[:, self.columns].float()
        return torch.where(self.log1p_columns, torch.log1p(chosen.clamp_min(0.0)), chosen)

    def forward(self, field: torch.Tensor, past_cr: torch.Tensor, observed: torch.Tensor | None = None) -> SpeedDistribution:
        self._check_pool(*field.shape[-2:])
        pooled = self.pool(self.encoder(field)[-1]).flatten(1)
        if len(self.features):
            pooled = torch.cat([pooled, self.observed_inputs(observed).to(pooled.dtype)], dim=1)
        if self.smoothed_speed_steps:
            smoothed = [base_speed(past_cr, getattr(self, f"smoothed_weights_{k}")) for k in self.smoothed_speed_steps]
            pooled = torch.cat([pooled, torch.stack(smoothed, dim=1).to(pooled.dtype)], dim=1)
        raw = self.head(pooled)
        mean_raw, var_raw = raw.split(self.pred_len, dim=1)
        if self.relative_to_last_speed:
            mean_raw = mean_raw + inverse_softplus(base_speed(past_cr, self.base_weights))[:, None]
        return SpeedDistribution(F.softplus(mean_raw), F.softplus(var_raw) + self.min_variance)


def last_step_speed(past_cr: torch.Tensor) -> torch.Tensor:
    """Length of the last observed step, cells per step: (N, T_obs, 2) -> (N,)."""
    return (past_cr[:, -1] - past_cr[:, -2]).norm(dim=-1)


def base_speed(past_cr: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Length of the least-squares velocity over the last k = len(weights) positions
    (`potential_field.geometry.frames.least_squares_weights`), cells per step: (N, T_obs, 2) -> (N,).
    k = 2 (weights [-1, 1]) is exactly `last_step_speed`."""
    k = len(weights)
    return (weights[:, None].to(past_cr.dtype) * past_cr[:, -k:]).sum(dim=1).norm(dim=-1)


def inverse_softplus(speed: torch.Tensor, floor: float = 1e-4) -> torch.Tensor:
    """x with softplus(x) = max(speed, floor): log(expm1(s)), written stably as s + log(-expm1(-s))."""
    s = speed.clamp_min(floor)
    return s + torch.log(-torch.expm1(-s))
