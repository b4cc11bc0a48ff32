"""μ: M learned modes of the future per agent (issue 35), points of the ``profile`` sampler's noise space.

A mode is four numbers per agent, (ε, ε', ω, a): the heading offset, speed offset, turn rate and speed
tilt of ``prediction.samplers.profile_noise``, in units of the fields' own standard deviations (σ_O,
σ_S). Rolled out through the fields it is a future that can be drawn (``prediction.samplers``:
sampler ``modes``). Fine-tuning trains μ winner-takes-all: only the mode nearest the truth (ADE + FDE)
gets each agent's loss (``training.finetune``), so the modes spread over the futures that really differ.

The network: the U-Net encoder over the stacked potentials (P̂_X, and P̂_I where the model fuses the
environment field, else zeros), pooled, with the observed steps (N, T_obs − 1, 2 cells), an MLP to
4·M numbers. Group norms: fine-tuning keeps every network in eval mode, where a fresh batch norm would
do nothing. The last layer starts with zero weights and its bias at M scrambled Sobol points of
N(0, I₄) drawn from torch's generator (seeded by the training), so an untrained μ is a fixed qmc
sampler and its modes start apart: identical modes would get identical gradients.
"""

from __future__ import annotations

import torch
from torch import nn

from potential_field.models.blocks import MLP, Norm, UNetEncoder

MODE_DIMENSIONS = 4  # heading offset, speed offset, turn rate, speed tilt


class ModesNet(nn.Module):
    """forward: inertial (N, 1, H, W) P̂_X, environment (N, 1, H, W) P̂_I or None, past_cr (N, T_obs, 2)
    agent-frame cells -> modes (N, count, 4)."""

    def __init__(
        self,
        count: int = 20,
        obs_len: int = 8,
        base_width: int = 8,
        depth: int = 3,
        max_width: int | None = None,
        stem_stride: int = 2,
        pooled_size: int = 2,
        hidden: tuple[int, ...] = (64,),
        norm: Norm = "group",
    ) -> None:
        super().__init__()
        if count < 1:
            raise ValueError(f"count must be >= 1, got {count}")
        if obs_len < 2:
            raise ValueError(f"obs_len must be >= 2 (the modes read the observed steps), got {obs_len}")
        self.count = count
        self.encoder = UNetEncoder(2, base_width, depth, max_width, stem_stride, norm)
        self.pool = nn.AdaptiveAvgPool2d(pooled_size)
        self.head = MLP(self.encoder.widths[-1] * pooled_size**2 + 2 * (obs_len - 1), hidden, MODE_DIMENSIONS * count)
        seed = int(torch.randint(0, 2**31 - 1, (1,)))
        points = torch.quasirandom.SobolEngine(MODE_DIMENSIONS, scramble=True, seed=seed).draw(count, dtype=torch.float64)
        nn.init.zeros_(self.head[-1].weight)
        with torch.no_grad():
            self.head[-1].bias.copy_(torch.special.ndtri(points.clamp(1e-6, 1 - 1e-6)).flatten().float())

    def forward(self, inertial: torch.Tensor, environment: torch.Tensor | None, past_cr: torch.Tensor) -> torch.Tensor:
        potentials = torch.cat([inertial, torch.zeros_like(inertial) if environment is None else environment], dim=1)
        pooled = self.pool(self.encoder(potentials)[-1]).flatten(1)
        steps = (past_cr[:, 1:] - past_cr[:, :-1]).flatten(1).to(pooled.dtype)
        return self.head(torch.cat([pooled, steps], dim=1)).view(-1, self.count, MODE_DIMENSIONS)
