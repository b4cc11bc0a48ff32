"""ζ: motion (direction) fields from potential fields, and χ: their per-cell fusion (paper Sec. 4.1).

Directions are unit (col, row) vectors per cell, O ∈ R^{2×H×W}. Their uncertainty is the
variance σ² of the direction *angle* in rad², per cell: the true heading is modelled as
angle(O) + ε·σ with ε ~ N(0, 1), so the sampling of DESIGN §4 (A7, "direction angle noise
ε_j·σ_O(x)") reads σ = sqrt(angle_var) directly, and the loss is a Gaussian NLL of the wrapped
angle between predicted and true direction (`potential_field.models.losses.direction_nll`).
"""

from typing import Literal, NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

from potential_field.models.blocks import Norm, UNet

# Below this norm a raw direction vector is undefined; it is returned scaled by 1/eps.
DIRECTION_EPS = 1e-12


class MotionField(NamedTuple):
    """direction (N, 2, H, W) unit (col, row) vectors; angle_var (N, 1, H, W) rad², > 0."""

    direction: torch.Tensor
    angle_var: torch.Tensor


class FusedMotion(NamedTuple):
    """The fused field O (unit), its angle variance (rad²) and the weight Y ∈ [0, 1] of O_X."""

    direction: torch.Tensor
    angle_var: torch.Tensor
    weight: torch.Tensor


def unit_vectors(vectors: torch.Tensor, dim: int = 1, eps: float = DIRECTION_EPS) -> torch.Tensor:
    """vectors / max(‖vectors‖, eps) along dim: F.normalize's result, with a finite gradient at 0.

    Written out because F.normalize's norm over a size-2 channel dim of an (N, 2, H, W) tensor
    is ~25x slower on CPU than this sum of two squares.
    """
    squared_norm = vectors.square().sum(dim=dim, keepdim=True)
    return vectors / squared_norm.clamp_min(eps * eps).sqrt()


def signed_angle(from_dir: torch.Tensor, to_dir: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """Angle (rad, in [-π, π]) that turns from_dir onto to_dir; vectors of any nonzero length.

    from_dir, to_dir: broadcastable (..., 2, ...) with the (col, row) pair along `dim`.
    atan2(cross, dot) is the wrapped difference of the two headings without computing either.
    """
    a_col, a_row = from_dir.unbind(dim)
    b_col, b_row = to_dir.unbind(dim)
    return torch.atan2(a_col * b_row - a_row * b_col, a_col * b_col + a_row * b_row)


Heading = Literal["vector", "angle"]


class MotionNet(nn.Module):
    """ζ: U-Net from a potential field to a unit direction field and its angle variance.

    ``heading="vector"``: three output channels, a raw 2-vector normalised to unit length and a raw
    variance. ``heading="angle"``: two, the direction's angle from +u (the agent frame's observed
    heading: direction (cos a, sin a)) and the raw variance, with the 1x1 head zero-initialised, so an
    untrained ζ points every cell straight ahead: the constant-velocity heading, which training then
    bends only where the data says so. The variance is softplus(raw) + min_variance (rad²). Used
    twice: ζ_I on P̂_I and ζ_X on P̂_X.
    forward: field (N, in_channels, H, W) -> MotionField.
    """

    def __init__(
        self,
        in_channels: int = 1,
        base_width: int = 8,
        depth: int = 3,
        max_width: int | None = None,
        stem_stride: int = 2,
        min_variance: float = 1e-3,
        norm: Norm = "batch",
        heading: Heading = "vector",
    ) -> None:
        super().__init__()
        if min_variance <= 0:
            raise ValueError(f"min_variance must be > 0, got {min_variance}")
        if heading not in ("vector", "angle"):
            raise ValueError(f"heading must be 'vector' or 'angle', got {heading!r}")
        self.min_variance, self.heading = min_variance, heading
        self.unet = UNet(in_channels, 3 if heading == "vector" else 2, base_width, depth, max_width, stem_stride, norm)
        if heading == "angle":
            nn.init.zeros_(self.unet.head.weight)
            nn.init.zeros_(self.unet.head.bias)

    def forward(self, field: torch.Tensor) -> MotionField:
        raw = self.unet(field)
        if self.heading == "vector":
            direction = unit_vectors(raw[:, :2])
        else:
            angle = raw[:, :1]
            direction = torch.cat([torch.cos(angle), torch.sin(angle)], dim=1)
        angle_var = F.softplus(raw[:, -1:]) + self.min_variance
        return MotionField(direction, angle_var)


def fuse_motion(
    inertial: MotionField, environment: MotionField, weight: torch.Tensor
) -> FusedMotion:
    """O = normalise(Y·O_X + (1 − Y)·O_I), with a moment-matched angle variance.

    weight: Y (N, 1, H, W) in [0, 1], the share of the inertial field O_X.
    Variance: the two directions are treated as a two-component mixture over the angle,
    σ² = Y·σ²_X + (1 − Y)·σ²_I + Y·(1 − Y)·Δ², Δ the wrapped angle between O_X and O_I
    (the law of total variance): where the two fields disagree the fused direction is less
    certain, instead of two confident but contradicting fields averaging to a confident compromise.
    The mean is the normalised vector sum, which lies at the mixture's mean angle for Y ∈ {0, ½, 1}
    and close to it in between.
    At Y = 0.5 with exactly opposite directions the sum is zero and its direction undefined.
    Also the fixed-weight ablations: Y = 1 gives O_X (inertial only), Y = 0 gives O_I.
    """
    o_x, var_x = inertial
    o_i, var_i = environment
    direction = unit_vectors(weight * o_x + (1.0 - weight) * o_i)
    gap = signed_angle(o_x, o_i, dim=1).unsqueeze(1)
    angle_var = weight * var_x + (1.0 - weight) * var_i + weight * (1.0 - weight) * gap.square()
    return FusedMotion(direction, angle_var, weight)


class FusionNet(nn.Module):
    """χ: per-cell weight Y = sigmoid(net(O_X, O_I, log σ²_X, log σ²_I, O_X·O_I)) ∈ [0, 1].

    A 3x3 conv (context of the neighbouring cells) then 1x1 convs, no normalisation (the inputs
    are unit vectors, log-variances and a cosine, already of order 1).
    forward: (inertial O_X field, environment O_I field) -> FusedMotion via `fuse_motion`.
    """

    def __init__(self, hidden: int = 8, n_hidden_layers: int = 2) -> None:
        super().__init__()
        if n_hidden_layers < 1:
            raise ValueError(f"n_hidden_layers must be >= 1, got {n_hidden_layers}")
        layers: list[nn.Module] = [nn.Conv2d(7, hidden, 3, padding=1), nn.ReLU(inplace=True)]
        for _ in range(n_hidden_layers - 1):
            layers += [nn.Conv2d(hidden, hidden, 1), nn.ReLU(inplace=True)]
        layers.append(nn.Conv2d(hidden, 1, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, inertial: MotionField, environment: MotionField) -> FusedMotion:
        cosine = (inertial.direction * environment.direction).sum(dim=1, keepdim=True)
        features = torch.cat(
            [
                inertial.direction,
                environment.direction,
                inertial.angle_var.log(),
                environment.angle_var.log(),
                cosine,
            ],
            dim=1,
        )
        weight = torch.sigmoid(self.net(features))
        return fuse_motion(inertial, environment, weight)
