"""Networks from their config blocks (``model.<net>``) and from training checkpoints."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import nn

from potential_field.errors import InputError
from potential_field.models.environment import EnvironmentNet
from potential_field.models.inertial import InertialNet
from potential_field.models.modes import ModesNet
from potential_field.models.motion import FusionNet, MotionNet
from potential_field.models.social import SocialNet
from potential_field.models.speed import SpeedNet
from potential_field.paths import readable_file

NETWORKS = ("env", "inertial", "motion", "speed", "social")
MODES = "modes"  # μ, the learned modes: trained by fine-tuning only (model.modes.count > 0), never stage-wise
# Each network is trained on the outputs of these frozen, already trained networks (DESIGN §4).
UPSTREAM: dict[str, tuple[str, ...]] = {
    "env": (),
    "inertial": (),
    "motion": ("env", "inertial"),
    "speed": ("inertial",),
    "social": ("env", "inertial", "motion", "speed"),
}


def _kwargs(cfg: Mapping[str, Any]) -> dict[str, Any]:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in cfg.items()}


def build_network(name: str, model_cfg: Mapping[str, Any], geometry_hw: tuple[int, int], obs_len: int, pred_len: int) -> nn.Module:
    """A fresh network ``name`` of ``NETWORKS`` or ``MODES`` (motion is the module dict of zeta_I, zeta_X and chi)."""
    cfg = model_cfg[name]
    if name == "env":
        return EnvironmentNet(**_kwargs(cfg))
    if name == "inertial":
        return InertialNet(obs_len=obs_len, height=geometry_hw[0], width=geometry_hw[1], **_kwargs(cfg))
    if name == "motion":
        return nn.ModuleDict(
            {
                "zeta_i": MotionNet(**_kwargs(cfg["zeta"])),
                "zeta_x": MotionNet(**_kwargs(cfg["zeta"])),
                "chi": FusionNet(**_kwargs(cfg["chi"])),
            }
        )
    if name == "speed":
        return SpeedNet(pred_len=pred_len, obs_len=obs_len, grid_hw=geometry_hw, **_kwargs(cfg))
    if name == "social":  # max_neighbours sizes the stored states (stage neighbours), not the network
        return SocialNet(pred_len=pred_len, **{k: v for k, v in _kwargs(cfg).items() if k != "max_neighbours"})
    if name == MODES:
        return ModesNet(obs_len=obs_len, **_kwargs(cfg))
    raise InputError("--net", f"unknown network {name!r} (known: {', '.join(NETWORKS)})")


def load_network(
    path: Path, name: str, model_cfg: Mapping[str, Any], geometry_hw: tuple[int, int], obs_len: int, pred_len: int,
    prefix: str = "net.", required: bool = True,
) -> nn.Module | None:  # fmt: skip
    """The trained network ``name`` from a Lightning checkpoint (its weights named ``<prefix>*``), in
    eval mode. ``required=False``: None when the checkpoint holds no such weights (a fine-tuned
    variant that did not tune ``name``)."""
    readable_file(path, f"checkpoint of the {name} network is missing (train it first)")
    state = torch.load(path, map_location="cpu", weights_only=True)["state_dict"]
    weights = {k.removeprefix(prefix): v for k, v in state.items() if k.startswith(prefix)}
    if not weights and not required:
        return None
    network = build_network(name, model_cfg, geometry_hw, obs_len, pred_len)
    network.load_state_dict(weights)
    return network.eval()
