"""Rollout of predicted fields into trajectories (paper Sec. 4.4): no learned parameters.

D_tau = O * S(tau) + F_tau;  x_{tau+1} = x_tau + D_tau(x_tau), every map read bilinearly at the current
sub-cell position (``models.sampling.read_at``, i.e. ``F.grid_sample``; positions that leave the
patch read the border value; with ``Fields.unit_directions`` the direction read is scaled back to
unit length). Positions are agent-frame cells (col, row). The force holds G maps
(``models.social.SocialNet``); step tau reads map floor(tau * G / T) (G = 1: one static force).

K samples (DESIGN §4, A7): per sample j one draw eps_j ~ N(0, 1) for the heading and one eps'_j for
the speed, shared over cells and steps and scaled by the local standard deviations: the direction
read at x is rotated by eps_j * sigma_O(x), and the speed of step tau is max(0, S(tau) + eps'_j *
sigma_S(tau)).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from potential_field.models.sampling import read_at


@dataclass(frozen=True)
class Fields:
    """What the rollout reads, for N agents. Angle variance in rad², speeds in cells per step."""

    direction: torch.Tensor  # (N, 2, H, W) unit (col, row)
    angle_var: torch.Tensor  # (N, 1, H, W)
    speed_mean: torch.Tensor  # (N, T)
    speed_var: torch.Tensor  # (N, T)
    force: torch.Tensor | None = None  # (N, 2G, H, W) cells per step, G maps in step order, or None (no social term)
    # The fused field's components, for samplers that draw which field drives a sample
    # (``prediction.samplers``): directions (N, 2C, H, W) and angle variances (N, C, H, W) of O_X then
    # O_I, and χ's weight Y of O_X (N, 1, H, W); None where O is a single field.
    components: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None
    # Whether each bilinear read of a direction is scaled back to unit length (model.motion.unit_directions):
    # between cells whose directions disagree the interpolated vector is shorter, which would slow the step.
    unit_directions: bool = False
    # The model's learned modes (N, M, 4), points of the profile sampler's noise space (models.modes), or None.
    modes: torch.Tensor | None = None

    def map(self, function: Callable[[torch.Tensor], torch.Tensor]) -> Fields:
        """The fields with ``function`` applied to each tensor (absent ones stay absent)."""
        apply = lambda t: None if t is None else function(t)  # noqa: E731
        components = None if self.components is None else tuple(function(t) for t in self.components)
        return Fields(apply(self.direction), apply(self.angle_var), apply(self.speed_mean), apply(self.speed_var), apply(self.force), components,
                      modes=apply(self.modes), unit_directions=self.unit_directions)  # fmt: skip


def unit_length(vectors: torch.Tensor) -> torch.Tensor:
    """Vectors (..., 2) scaled to length 1 (a zero vector stays zero)."""
    return vectors / vectors.norm(dim=-1, keepdim=True).clamp_min(1e-6)


def _rotate(vectors: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    cos, sin = torch.cos(angle), torch.sin(angle)
    return torch.stack([cos * vectors[..., 0] - sin * vectors[..., 1], sin * vectors[..., 0] + cos * vectors[..., 1]], dim=-1)


def rollout(
    fields: Fields, start_cr: torch.Tensor, heading_noise: torch.Tensor | None = None, speed_noise: torch.Tensor | None = None
) -> torch.Tensor:
    """Future positions (N, T, 2) in cells from ``start_cr`` (N, 2).

    ``heading_noise``/``speed_noise``: (N,) standard-normal draws (one per trajectory), or None for
    the mean prediction.
    """
    noise = [None if e is None else e[:, None] for e in (heading_noise, speed_noise)]
    return rollouts(fields, start_cr[:, None], *noise)[:, 0]


def sample_noise(n: int, k: int, generator: torch.Generator, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """(2, N, K) standard-normal draws: heading (row 0) and speed (row 1) noise of K samples per agent."""
    return torch.randn((2, n * k), generator=generator, dtype=dtype).reshape(2, n, k)


def sample_rollouts(
    fields: Fields, start_cr: torch.Tensor, k: int, generator: torch.Generator | None, noise: torch.Tensor | None = None
) -> torch.Tensor:
    """K sampled futures per agent: (N, K, T, 2) cells. Every sample reads its agent's maps (no copies).

    ``noise``: the (2, N, K) draws of ``sample_noise`` (e.g. a slice of one drawn for more agents,
    so that batching the agents does not change their samples); None draws them from ``generator``.
    """
    n = start_cr.shape[0]
    noise = sample_noise(n, k, generator, start_cr.dtype) if noise is None else noise
    return rollouts(fields, start_cr[:, None].expand(n, k, 2), noise[0], noise[1])


def _read_motion(fields: Fields, position: torch.Tensor, component: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Direction (N, P, 2) and angle variance (N, P) at ``position`` (N, P, 2) of the field each
    trajectory follows, ``component`` (N, P): 0 the fused field O, c > 0 ``fields.components``' c-th."""
    direction, angle_var = read_at(fields.direction, position), read_at(fields.angle_var, position)[..., 0]
    if fields.components is None:
        raise ValueError("a sample's component needs the fields' components (O_X, O_I)")
    component_direction, component_var, _ = fields.components
    n, p = component.shape
    directions = torch.cat([direction, read_at(component_direction, position)], dim=-1).reshape(n, p, -1, 2)
    variances = torch.cat([angle_var[..., None], read_at(component_var, position)], dim=-1)
    pick = component[..., None]
    return directions.gather(2, pick[..., None].expand(-1, -1, 1, 2))[:, :, 0], variances.gather(2, pick)[..., 0]


def rollouts(
    fields: Fields, start_cr: torch.Tensor, heading_noise: torch.Tensor | None, speed_noise: torch.Tensor | None,
    component: torch.Tensor | None = None,
) -> torch.Tensor:  # fmt: skip
    """P trajectories per agent through the agent's fields: start (N, P, 2), noise (N, P) -> (N, P, T, 2).

    heading_noise and speed_noise may also be (N, P, T), one draw per step; ``component`` (N, P) names the field
    each trajectory follows (``_read_motion``), None the fused field O for all.
    """
    steps = fields.speed_mean.shape[1]
    position = start_cr
    speed = fields.speed_mean[:, None, :]  # (N, 1, T)
    if speed_noise is not None:
        per_step = speed_noise[..., None] if speed_noise.ndim == 2 else speed_noise
        speed = (speed + per_step * fields.speed_var.sqrt()[:, None, :]).clamp(min=0.0)  # (N, P, T)
    out = []
    for tau in range(steps):  # a loop over the predicted steps only; agents and samples are batched
        if component is None:
            direction = read_at(fields.direction, position)  # (N, P, 2)
            if heading_noise is not None:
                sigma = read_at(fields.angle_var, position)[..., 0].sqrt()
        else:
            direction, angle_var = _read_motion(fields, position, component)
            sigma = angle_var.sqrt()
        if fields.unit_directions:
            direction = unit_length(direction)
        if heading_noise is not None:
            noise = heading_noise if heading_noise.ndim == 2 else heading_noise[..., tau]
            direction = _rotate(direction, noise * sigma)
        step = direction * speed[:, :, tau, None]
        if fields.force is not None:
            group = tau * (fields.force.shape[1] // 2) // steps
            step = step + read_at(fields.force[:, 2 * group : 2 * group + 2], position)
        position = position + step
        out.append(position)
    return torch.stack(out, dim=2)
