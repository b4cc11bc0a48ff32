"""ρ: the social force field F from what the neighbours were observed doing (paper Sec. 4.3, DESIGN A6).

The paper's ρ reads only B, a signed sum of the neighbours' potentials: B = 0 is empty space, the
middle of a neighbour's track, or a +1 and a −1 cancelling. Our ρ reads channels drawn from the
observed data (``SOCIAL_INPUTS``): B, the neighbours' mask, where the neighbours are and how they
move, where constant velocity takes them, and the target's own velocity. Its force is indexed by
time (``force_groups`` maps, one per group of predicted steps) and is exactly 0 for a target
without a neighbour within r: a mask, not a learned bias.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from torch import nn

from potential_field.models.blocks import Norm, UNet

# Input channel families: name -> channels (``occupancy`` has one per future step).
SOCIAL_INPUTS = ("field", "mask", "velocity", "occupancy", "own_velocity")
BATCH_KEYS = ("neighbour_field", "neighbour_visited", "neighbour_states", "neighbour_present", "past_cells")


def input_channels(inputs: Sequence[str], future_steps: Sequence[int]) -> int:
    """Channels of the input families ``inputs``: occupancy one per future step, velocities two."""
    sizes = {"field": 1, "mask": 1, "velocity": 2, "occupancy": len(future_steps), "own_velocity": 2}
    return sum(sizes[name] for name in inputs)


def splat(positions: torch.Tensor, weights: torch.Tensor, hw: tuple[int, int], sigma_cells: float) -> torch.Tensor:
    """Σ_m weights[n, m, c] · exp(−‖x − p_nm‖² / 2σ²) on the grid's cell centres (c + 0.5, r + 0.5).

    positions: (N, M, 2) (col, row) cells; weights: (N, M, C) (0 for empty slots). Returns (N, C, H, W).
    The Gaussian is separable, so a neighbour costs H + W exponentials, not H·W, and the sum over
    the slots is one batched matrix product: (weight ⊗ row profile)ᵀ @ column profile.
    """
    height, width = hw
    count, slots, channels = weights.shape
    cols = torch.arange(width, dtype=positions.dtype, device=positions.device) + 0.5
    rows = torch.arange(height, dtype=positions.dtype, device=positions.device) + 0.5
    scale = -0.5 / sigma_cells**2
    along_col = torch.exp(scale * (cols - positions[..., 0:1]) ** 2)  # (N, M, W)
    along_row = torch.exp(scale * (rows - positions[..., 1:2]) ** 2)  # (N, M, H)
    weighted_rows = (weights[..., None] * along_row[:, :, None, :]).reshape(count, slots, channels * height)
    return torch.bmm(weighted_rows.transpose(1, 2), along_col).reshape(count, channels, height, width)


def social_channels(
    inputs: Mapping[str, torch.Tensor], families: Sequence[str], future_steps: Sequence[int], sigma_cells: float
) -> torch.Tensor:
    """The input channels (N, C, H, W) of ``families`` from a batch's ``BATCH_KEYS`` tensors.

    neighbour_field, neighbour_visited: (N, 1, H, W); neighbour_states: (N, M, 4) agent-frame cells and
    cells per step (``fields.neighbours.STATE_COLUMNS``); neighbour_present: (N, M); past_cells: (N, t_obs, 2).
    Only the tensors the families draw from are read.
    occupancy at step s splats each neighbour at its constant-velocity position p + s·v.
    """
    field = inputs["neighbour_field"]
    hw = (field.shape[-2], field.shape[-1])
    if {"velocity", "occupancy"} & set(families):
        # The slots after the last one that any target fills are empty everywhere (they are filled
        # nearest first): dropping them leaves every sum as it is and skips most of the work.
        # An exported graph (torch.export: no data-dependent sizes) keeps every slot; the sums are the same.
        filled = None if torch.compiler.is_exporting() else torch.nonzero(inputs["neighbour_present"].any(dim=0)).flatten()
        occupied = inputs["neighbour_present"].shape[1] if filled is None else int(filled[-1]) + 1 if len(filled) else 0
        states = inputs["neighbour_states"][:, :occupied].to(field.dtype)
        present = inputs["neighbour_present"][:, :occupied].to(field.dtype)[..., None]  # (N, M', 1)
        position, velocity = states[..., :2], states[..., 2:]
    channels = []
    for family in families:
        if family == "field":
            channels.append(field)
        elif family == "mask":
            channels.append(inputs["neighbour_visited"].to(field.dtype))
        elif family == "velocity":
            channels.append(splat(position, velocity * present, hw, sigma_cells))
        elif family == "occupancy":  # one splat per future step s, batched as N·S scenes of M' slots
            moved = torch.stack([position + step * velocity for step in future_steps], dim=1)  # (N, S, M', 2)
            steps = len(future_steps)
            weights = present[:, None].expand(-1, steps, -1, -1)  # (N, S, M', 1)
            occupancy = splat(moved.flatten(0, 1), weights.flatten(0, 1), hw, sigma_cells)  # (N·S, 1, H, W)
            channels.append(occupancy.reshape(field.shape[0], steps, *hw))
        elif family == "own_velocity":
            past = inputs["past_cells"].to(field.dtype)
            own = past[:, -1] - past[:, -2]  # (N, 2) cells per step
            channels.append(own[:, :, None, None].expand(-1, -1, *hw))
        else:
            raise ValueError(f"unknown social input {family!r} (known: {', '.join(SOCIAL_INPUTS)})")
    return torch.cat(channels, dim=1)


class SocialNet(nn.Module):
    """U-Net from the social input channels to ``force_groups`` force maps (col, row) in cells per step.

    Group g holds the force of the predicted steps τ with ⌊τ·G / T⌋ = g (G = 1: one static force, the
    paper's). The 1x1 head starts at zero, so F = 0 before training. max_force_cells bounds the output
    softly, F = m·tanh(raw / m); None leaves it unbounded. The force of a target without neighbours
    (no present slot) is multiplied by 0.
    forward: the ``BATCH_KEYS`` tensors -> force (N, 2G, H, W).
    """

    def __init__(
        self,
        pred_len: int,
        inputs: Sequence[str] = ("field",),
        future_steps: Sequence[int] = (3, 6, 12),
        sigma_cells: float = 1.0,
        force_groups: int = 1,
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
        if not 1 <= force_groups <= pred_len:
            raise ValueError(f"force_groups must be in 1..{pred_len}, got {force_groups}")
        if not inputs or any(name not in SOCIAL_INPUTS for name in inputs):
            raise ValueError(f"inputs must be some of {SOCIAL_INPUTS}, got {inputs}")
        self.inputs, self.future_steps, self.sigma_cells = tuple(inputs), tuple(future_steps), float(sigma_cells)
        self.force_groups, self.pred_len = force_groups, pred_len
        self.max_force_cells = max_force_cells
        self.unet = UNet(input_channels(inputs, future_steps), 2 * force_groups, base_width, depth, max_width, stem_stride, norm)
        nn.init.zeros_(self.unet.head.weight)
        nn.init.zeros_(self.unet.head.bias)

    def channels(self, inputs: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """The network's input channels (N, C, H, W) of a batch."""
        return social_channels(inputs, self.inputs, self.future_steps, self.sigma_cells)

    def forward(self, inputs: Mapping[str, torch.Tensor]) -> torch.Tensor:
        raw = self.unet(self.channels(inputs))
        if self.max_force_cells is not None:
            raw = self.max_force_cells * torch.tanh(raw / self.max_force_cells)
        has_neighbour = inputs["neighbour_present"].any(dim=1).to(raw.dtype)
        return raw * has_neighbour[:, None, None, None]

