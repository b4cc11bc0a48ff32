"""φ: the inertial field P̂_X = φ(X_past) of the whole sample from the observed past (Sec. 3.3)."""

import torch
from torch import nn

from potential_field.models.blocks import MLP, Norm, UpConvNormAct


class InertialNet(nn.Module):
    """MLP on the observed track, then a transposed-conv decoder to a tanh-bounded field.

    Input features per step: the position relative to the patch centre divided by half the patch
    size (so the grid spans [-1, 1]; the net does not assume where the agent sits), and the step
    displacements divided by step_scale_cells (a walking step of about 0.5 m is about 0.7 cell on the
    default 32 x 32 grid of 0.75 m cells, conf/fields/default.yaml).
    The MLP output is reshaped to (start_channels, H / 2**n_up, W / 2**n_up) and doubled n_up
    times by UpConvNormAct, halving the channels down to min_width, then a 3x3 conv to one channel.

    forward: past_cr (N, obs_len, 2) float, agent-frame (col, row) cells -> field (N, 1, H, W)
    in (-1, 1).
    """

    def __init__(
        self,
        obs_len: int = 8,
        height: int = 64,
        width: int = 64,
        hidden: tuple[int, ...] = (128,),
        start_channels: int = 32,
        n_up: int = 4,
        min_width: int = 8,
        step_scale_cells: float = 1.0,
        norm: Norm = "batch",
    ) -> None:
        super().__init__()
        if obs_len < 2:
            raise ValueError(f"obs_len must be >= 2 (displacements need two steps), got {obs_len}")
        if height % 2**n_up or width % 2**n_up:
            raise ValueError(f"patch {height}x{width} is not divisible by 2**n_up = {2**n_up}")
        self.obs_len = obs_len
        self.start_shape = (start_channels, height // 2**n_up, width // 2**n_up)
        self.step_scale_cells = step_scale_cells
        half_size_cr = torch.tensor([width / 2.0, height / 2.0])
        self.register_buffer("half_size_cr", half_size_cr, persistent=False)
        in_features = 2 * obs_len + 2 * (obs_len - 1)
        self.mlp = nn.Sequential(
            MLP(in_features, hidden, start_channels * self.start_shape[1] * self.start_shape[2]),
            nn.ReLU(inplace=True),
        )
        layers: list[nn.Module] = []
        channels = start_channels
        for _ in range(n_up):
            out_channels = max(channels // 2, min_width)
            layers.append(UpConvNormAct(channels, out_channels, norm))
            channels = out_channels
        layers.append(nn.Conv2d(channels, 1, 3, padding=1))
        self.decoder = nn.Sequential(*layers)

    def forward(self, past_cr: torch.Tensor) -> torch.Tensor:
        if past_cr.ndim != 3 or past_cr.shape[1:] != (self.obs_len, 2):
            raise ValueError(f"past_cr must be (N, {self.obs_len}, 2), got {tuple(past_cr.shape)}")
        positions = past_cr / self.half_size_cr - 1.0
        steps = past_cr.diff(dim=1) / self.step_scale_cells
        features = torch.cat([positions.flatten(1), steps.flatten(1)], dim=1)
        start = self.mlp(features).view(-1, *self.start_shape)
        return torch.tanh(self.decoder(start))
