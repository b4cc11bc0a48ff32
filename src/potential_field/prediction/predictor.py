"""The trained networks of a fold, turned into fields and rolled out into world-coordinate futures.

Ablations are evaluation-time switches on the same trained networks (no retraining):
``pf`` (fused motion + social force), ``pf_no_social`` and ``pf_inertial_env`` (fused motion,
F = 0), ``pf_inertial`` (inertial motion only: Y = 1, F = 0).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from potential_field.geometry.frames import cell_to_world_matrices, transform_points
from potential_field.models.build import NETWORKS, load_network
from potential_field.models.motion import fuse_motion
from potential_field.prediction.rollout import Fields, rollout, sample_rollouts

ABLATIONS: dict[str, dict[str, bool]] = {
    "pf": {"environment": True, "social": True},
    "pf_no_social": {"environment": True, "social": False},
    "pf_inertial_env": {"environment": True, "social": False},
    "pf_inertial": {"environment": False, "social": False},
}


PRECISIONS = ("fp32", "bf16")


def fold_batch_norms(module: nn.Module) -> nn.Module:
    """Fold every eval-mode BatchNorm2d that directly follows a (transposed) convolution in an
    ``nn.Sequential`` into that convolution (``torch.nn.utils.fusion.fuse_conv_bn_eval``), in place.

    The same function with one operation fewer per layer: equal to the unfolded network within
    float rounding (about 1e-5 cells on the rollout), and about 10 % faster for a scene of 20 agents.
    """
    for child in module.children():
        if isinstance(child, nn.Sequential):
            for i in range(len(child) - 1):
                conv, norm = child[i], child[i + 1]
                if isinstance(conv, (nn.Conv2d, nn.ConvTranspose2d)) and isinstance(norm, nn.BatchNorm2d):
                    if norm.training or conv.training:
                        raise ValueError("fold_batch_norms needs modules in eval mode")
                    child[i] = fuse_conv_bn_eval(conv, norm, transpose=isinstance(conv, nn.ConvTranspose2d))
                    child[i + 1] = nn.Identity()
        fold_batch_norms(child)
    return module


@dataclass
class FoldNetworks:
    """The five trained networks of one fold, in eval mode, batch norms folded into the convolutions
    (``fold_batch_norms``), in channels-last memory format.

    ``precision``: ``fp32`` (evaluation, the reported numbers) or ``bf16`` (CPU autocast: convolutions
    and matrix products in bfloat16, several times faster on CPUs with AMX/AVX-512 BF16, at a small
    cost in accuracy that ``benchmarks/bench_predict.py`` measures). The rollout is always float32.
    ``compiled``: run the five networks as one ``torch.compile`` graph (Inductor, weights frozen:
    batch norms folded into the convolutions, element-wise ops fused). The first call of each
    batch size and ablation compiles (tens of seconds); later calls are several times faster on
    large batches. Equal to eager within float rounding; evaluation runs eager.
    """

    nets: dict[str, nn.Module]
    precision: str = "fp32"
    compiled: bool = False

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.precision!r}")
        for net in self.nets.values():  # oneDNN's CPU convolutions run about twice as fast on NHWC
            fold_batch_norms(net.eval()).to(memory_format=torch.channels_last)
        self._run = torch.compile(self._fields, dynamic=False, options={"freezing": True}) if self.compiled else self._fields

    @classmethod
    def load(
        cls, models_dir: Path, model_cfg: Mapping[str, Any], geometry_hw: tuple[int, int], obs_len: int, pred_len: int,
        precision: str = "fp32", compiled: bool = False,
    ) -> FoldNetworks:  # fmt: skip
        nets = {name: load_network(models_dir / f"{name}.ckpt", name, model_cfg, geometry_hw, obs_len, pred_len) for name in NETWORKS}
        return cls(nets, precision, compiled)

    @torch.inference_mode()
    def fields(self, batch: Mapping[str, torch.Tensor], environment: bool, social: bool) -> Fields:
        """Direction, speed and force fields of a batch (images in [0, 1]), float32 whatever the precision."""
        nhwc = {key: value.contiguous(memory_format=torch.channels_last) if value.ndim == 4 else value for key, value in batch.items()}
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.precision == "bf16"):
            fields = self._run(nhwc, environment, social)
        return fields.map(torch.Tensor.float)

    def _fields(self, batch: Mapping[str, torch.Tensor], environment: bool, social: bool) -> Fields:
        motion = self.nets["motion"]
        inertial_field = self.nets["inertial"](batch["past_cells"])
        o_x = motion["zeta_x"](inertial_field)
        if environment:
            o_i = motion["zeta_i"](self.nets["env"](batch["image"]))
            fused = motion["chi"](o_x, o_i)
        else:
            fused = fuse_motion(o_x, o_x, torch.ones_like(o_x.angle_var))  # Y = 1: O = O_X
        speed = self.nets["speed"](inertial_field, batch["past_cells"])
        force = self.nets["social"](batch["neighbour_field"]) if social else None
        return Fields(fused.direction, fused.angle_var, speed.mean, speed.var, force)


def to_world(cells: np.ndarray, world_to_cell: np.ndarray) -> np.ndarray:
    """Agent-frame cells (N, ..., 2) back to world meters with each agent's inverse transform."""
    return transform_points(cell_to_world_matrices(world_to_cell), cells)


def predict_batch(
    networks: FoldNetworks, batch: Mapping[str, torch.Tensor], method: str, k: int, generator: torch.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Single (N, T, 2) and K-sample (N, K, T, 2) futures in agent-frame cells."""
    fields = networks.fields(batch, **ABLATIONS[method])
    start = batch["past_cells"][:, -1]
    single = rollout(fields, start)
    samples = sample_rollouts(fields, start, k, generator)
    return single.numpy().astype(np.float64), samples.numpy().astype(np.float64)
