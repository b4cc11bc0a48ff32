"""The trained networks of a fold, turned into fields and rolled out into world-coordinate futures.

Methods (``METHODS``): ``pf`` is the fine-tuned full model (stage ``finetune``); ``pf_inertial`` and
``pf_no_social`` are fine-tuned models of their own (O = O_X and F = 0; F = 0); ``pf_stagewise`` is
the stage-wise trained model before fine-tuning; ``pf_switch_inertial`` and ``pf_switch_no_social``
are evaluation-time switches on the fine-tuned full model (no retraining).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from potential_field.geometry.frames import cell_to_world_matrices, transform_points
from potential_field.models.build import MODES, NETWORKS, Owner, checkpoint_owner, load_network
from potential_field.models.motion import FusedMotion, MotionField, fuse_motion
from potential_field.models.speed import SpeedDistribution
from potential_field.optional_keys import optional
from potential_field.prediction.rollout import Fields, rollout
from potential_field.prediction.samplers import SamplerNoise, draw_samples

STAGEWISE = "stagewise"
TUNED = ("motion", "speed", "social", MODES)  # the networks a fine-tuned checkpoint may hold (net.<name>.*)


@dataclass(frozen=True)
class Method:
    """A potential-field method: which trained model (``stagewise`` or a fine-tuned variant), and
    whether O fuses the environment field and the social force is added."""

    model: str
    environment: bool
    social: bool


METHODS: dict[str, Method] = {
    "pf": Method("full", environment=True, social=True),
    "pf_inertial": Method("inertial", environment=False, social=False),
    "pf_no_social": Method("no_social", environment=True, social=False),
    "pf_stagewise": Method(STAGEWISE, environment=True, social=True),
    "pf_switch_inertial": Method("full", environment=False, social=False),
    "pf_switch_no_social": Method("full", environment=True, social=False),
}
FULL = {"environment": True, "social": True}  # the switches of the full model, for callers that want its fields


def finetuned_path(models_dir: Path, variant: str) -> Path:
    """Where stage ``finetune`` writes a fold's fine-tuned ``variant``."""
    return models_dir / "finetuned" / f"{variant}.ckpt"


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
    unit_directions: bool = False  # model.motion.unit_directions: the rollout's direction reads at unit length

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.precision!r}")
        for net in self.nets.values():  # oneDNN's CPU convolutions run about twice as fast on NHWC
            fold_batch_norms(net.eval()).to(memory_format=torch.channels_last)
        self._run = torch.compile(self._fields, dynamic=False, options={"freezing": True}) if self.compiled else self._fields

    @classmethod
    def load(
        cls, models_dir: Path, model_cfg: Mapping[str, Any], geometry_hw: tuple[int, int], obs_len: int, pred_len: int,
        precision: str = "fp32", compiled: bool = False, model: str = "full", owner: Owner | None = None,
    ) -> FoldNetworks:  # fmt: skip
        """The fold's stage-wise networks, with the tuned ones of ``model`` (a fine-tuned variant) in
        place of theirs unless ``model`` is ``stagewise``, and its learned modes, which it must hold when
        ``model.modes.count`` > 0. Every checkpoint must be of ``owner``, the (benchmark, fold) asked for
        (None: the one ``env.ckpt`` names)."""
        owner = checkpoint_owner(models_dir / "env.ckpt") if owner is None else owner
        nets = {name: load_network(models_dir / f"{name}.ckpt", name, model_cfg, geometry_hw, obs_len, pred_len, owner=owner) for name in NETWORKS}
        if model != STAGEWISE:
            path = finetuned_path(models_dir, model)
            learns_modes = int(model_cfg[MODES]["count"]) > 0  # then the tuned checkpoint must hold them: no silent fallback
            for name in TUNED:
                tuned = load_network(path, name, model_cfg, geometry_hw, obs_len, pred_len, prefix=f"net.{name}.",
                                     required=name == MODES and learns_modes, variant=model, owner=owner)  # fmt: skip
                if tuned is not None:
                    nets[name] = tuned
        return cls(nets, precision, compiled, bool(optional(model_cfg["motion"], "model.motion", "unit_directions")))

    @torch.inference_mode()
    def fields(self, batch: Mapping[str, torch.Tensor], environment: bool, social: bool) -> Fields:
        """Direction, speed and force fields of a batch (images in [0, 1]), float32 whatever the precision."""
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.precision == "bf16"):
            fields = self._run(channels_last(batch), environment, social)
        return fields.map(torch.Tensor.float)

    @torch.inference_mode()
    def potentials(self, batch: Mapping[str, torch.Tensor]) -> Potentials:
        """P̂_X = φ(past) and P̂_I = κ(image) of a batch: the same for every model of the fold (κ and φ
        are never fine-tuned, ``TUNED``), so evaluation computes them once for all its methods."""
        nhwc = channels_last(batch)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.precision == "bf16"):
            return Potentials(self.nets["inertial"](nhwc["past_cells"]), self.nets["env"](nhwc["image"]))

    @torch.inference_mode()
    def switched_fields(self, batch: Mapping[str, torch.Tensor], switches: Sequence[tuple[bool, bool]], potentials: Potentials) -> list[Fields]:
        """The fields of one batch under each (environment, social) pair of ``switches``, every network
        run once for all of them (eager); each equals ``fields(batch, *switch)`` bit for bit."""
        environment, social = any(e for e, _ in switches), any(s for _, s in switches)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.precision == "bf16"):
            parts = self._parts(channels_last(batch), environment, social, potentials)
            return [self._assemble(parts, *switch).map(torch.Tensor.float) for switch in switches]

    def _fields(self, batch: Mapping[str, torch.Tensor], environment: bool, social: bool) -> Fields:
        return self._assemble(self._parts(batch, environment, social), environment, social)

    def _parts(self, batch: Mapping[str, torch.Tensor], environment: bool, social: bool, potentials: Potentials | None = None) -> _Parts:
        """Every network output the switches need: O_X, and O_I with χ's fusion, the speed, the force,
        and the learned modes where the model has them."""
        motion = self.nets["motion"]
        inertial_field = self.nets["inertial"](batch["past_cells"]) if potentials is None else potentials.inertial
        o_x = motion["zeta_x"](inertial_field)
        o_i = fused = env_field = None
        if environment:
            env_field = self.nets["env"](batch["image"]) if potentials is None else potentials.environment
            o_i = motion["zeta_i"](env_field)
            fused = motion["chi"](o_x, o_i)
        speed = self.nets["speed"](inertial_field, batch["past_cells"], batch.get("observed_features"))
        modes = self.nets[MODES](inertial_field, env_field, batch["past_cells"]) if MODES in self.nets else None
        return _Parts(o_x, o_i, fused, speed, self.nets["social"](batch) if social else None, modes)

    def _assemble(self, parts: _Parts, environment: bool, social: bool) -> Fields:
        o_x, o_i, fused, speed, force, modes = parts
        components = None
        if environment:
            components = (torch.cat([o_x.direction, o_i.direction], dim=1), torch.cat([o_x.angle_var, o_i.angle_var], dim=1), fused.weight)
        else:
            fused = fuse_motion(o_x, o_x, torch.ones_like(o_x.angle_var))  # Y = 1: O = O_X
        return Fields(fused.direction, fused.angle_var, speed.mean, speed.var, force if social else None, components, modes=modes,
                      unit_directions=self.unit_directions)  # fmt: skip


class Potentials(NamedTuple):
    """κ's and φ's fields of a batch, (N, 1, H, W) each."""

    inertial: torch.Tensor
    environment: torch.Tensor


class _Parts(NamedTuple):
    o_x: MotionField
    o_i: MotionField | None
    fused: FusedMotion | None
    speed: SpeedDistribution
    force: torch.Tensor | None
    modes: torch.Tensor | None


def channels_last(batch: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A batch with its images and maps in channels-last memory (oneDNN's faster convolutions)."""
    return {key: value.contiguous(memory_format=torch.channels_last) if value.ndim == 4 else value for key, value in batch.items()}


def to_world(cells: np.ndarray, world_to_cell: np.ndarray) -> np.ndarray:
    """Agent-frame cells (N, ..., 2) back to world meters with each agent's inverse transform."""
    return transform_points(cell_to_world_matrices(world_to_cell), cells)


def predict_fields(
    fields: Fields, start: torch.Tensor, k: int, samplers: Mapping[str, Mapping[str, Any]], noises: Mapping[str, SamplerNoise],
) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]]]:  # fmt: skip
    """The single prediction (N, T, 2) from ``start`` (N, 2) through ``fields`` and, per ``samplers``
    entry (name -> ``conf/sampler`` config, drawn from ``noises[name]``: ``draw_noise``'s rows of
    these agents), K futures and density draws (N, K, T, 2), in agent-frame cells. The one rollout
    of ``evaluate`` and ``predict``."""
    single = rollout(fields, start).numpy().astype(np.float64)
    drawn = {}
    for name, cfg in samplers.items():
        samples = draw_samples(fields, start, k, cfg, noises[name])
        drawn[name] = (samples.futures.numpy().astype(np.float64), samples.density.numpy().astype(np.float64))
    return single, drawn
