"""End-to-end fine-tuning (stage ``finetune@<fold>``): ζ_I, ζ_X, χ, ψ and ρ tuned together through
the differentiable rollout, from their stage-wise weights, on the single prediction's ADE + FDE in
meters plus a best-of-K term, with the stage-wise losses kept as regularisers.

The environment and inertial networks κ and φ stay frozen: their fields are the interpretable
potentials the others read, and their own stage-wise losses need targets (the environment set's
pieces) that the rollout batches do not carry. The stage-wise direction, speed and force losses
stay in the loss (``train.finetune.stagewise_weight``), so the tuned fields keep their meaning.

Variants (``ablation.variants``), each a model of its own, trained by the same rules:
``full`` (every tuned network), ``no_social`` (everything but ρ: F = 0) and ``inertial`` (ζ_X and
ψ only: O = O_X, no environment, F = 0).

With ``model.modes.count`` M > 0, every variant also trains the learned modes μ (``models.modes``,
fresh: no stage-wise training) winner-takes-all: each mode is rolled out through the variant's fields
(detached: the modes move, not the fields), and only the mode with the lowest ADE + FDE (m) gets an
agent's loss, weighted by ``train.finetune.modes_weight``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import torch
from matplotlib.figure import Figure
from torch import nn

from potential_field.models import losses
from potential_field.models.build import MODES, build_network, load_network
from potential_field.models.motion import fuse_motion
from potential_field.models.summary import count_parameters
from potential_field.prediction.rollout import Fields, rollout, rollouts, sample_noise, sample_rollouts
from potential_field.prediction.samplers import profile_steps
from potential_field.training.modules import (
    NetworkModule, direction_target_steps, displacement_errors_m, field_panels, non_social_displacement,
)  # fmt: skip


@dataclass(frozen=True)
class Variant:
    """What a fine-tuned model uses: the tuned networks, and whether O fuses O_I and F is added."""

    tuned: tuple[str, ...]
    environment: bool
    social: bool


VARIANTS: dict[str, Variant] = {
    "full": Variant(("motion", "speed", "social"), environment=True, social=True),
    "inertial": Variant(("motion", "speed"), environment=False, social=False),  # of motion, only ζ_X is read
    "no_social": Variant(("motion", "speed"), environment=True, social=False),
}
FROZEN = ("env", "inertial")


def modes_wta_m(fields: Fields, start_cr: torch.Tensor, future_cr: torch.Tensor, metres_per_cell: float) -> torch.Tensor:
    """Winner-takes-all loss of the learned modes: each of the M modes (``fields.modes``, (N, M, 4))
    rolled out through the detached fields from start (N, 2); per agent the lowest ADE + FDE (m)
    against the truth (N, T, 2) of its modes, averaged over the agents."""
    modes = fields.modes
    n, m = modes.shape[:2]
    per_step = profile_steps(modes, fields.speed_mean.shape[1])
    detached = replace(fields.map(torch.Tensor.detach), modes=None)
    paths = rollouts(detached, start_cr[:, None].expand(n, m, 2), per_step.heading, per_step.speed)  # (N, M, T, 2)
    distance = (paths - future_cr[:, None]).norm(dim=-1) * metres_per_cell
    return (distance.mean(dim=2) + distance[..., -1]).min(dim=1).values.mean()


class FinetuneModule(NetworkModule):
    """One variant's tuned networks (``self.net``, a module dict) over the frozen κ and φ (``self.upstream``)."""

    def __init__(
        self,
        model_cfg: Mapping[str, Any],
        train_cfg: Mapping[str, Any],
        geometry_hw: tuple[int, int],
        agent_cr: tuple[float, float],
        obs_len: int,
        pred_len: int,
        upstream_paths: Mapping[str, str] | None = None,
        metres_per_cell: float = 1.0,
        variant: str = "full",
    ) -> None:
        if variant not in VARIANTS:
            raise ValueError(f"unknown variant {variant!r} (known: {', '.join(VARIANTS)})")
        self.variant = VARIANTS[variant]
        super().__init__(model_cfg, train_cfg, geometry_hw, agent_cr, obs_len, pred_len, upstream_paths, metres_per_cell)

    def build_networks(
        self, model_cfg: Mapping[str, Any], geometry_hw: tuple[int, int], obs_len: int, pred_len: int, upstream_paths: Mapping[str, str],
    ) -> tuple[nn.Module, dict[str, nn.Module]]:  # fmt: skip
        """The variant's tuned networks and the frozen κ and φ, all from their stage-wise checkpoints
        (the frozen ones loaded first), and fresh learned modes when ``model.modes.count`` > 0."""
        load = lambda name: load_network(Path(upstream_paths[name]), name, model_cfg, geometry_hw, obs_len, pred_len)  # noqa: E731
        frozen = {name: load(name) for name in FROZEN}
        tuned = nn.ModuleDict({name: load(name) for name in self.variant.tuned})
        if int(model_cfg[MODES]["count"]) > 0:
            tuned[MODES] = build_network(MODES, model_cfg, geometry_hw, obs_len, pred_len)
        return tuned, frozen

    @property
    def parameter_count(self) -> int:
        return count_parameters(self.net, trainable_only=True)

    def train(self, mode: bool = True) -> FinetuneModule:
        """Every network stays in eval mode: batch norms keep the stage-wise running statistics, so
        a tuned network computes in training what it computes at test time (no batch statistics of
        64 samples shifting the fields the other networks were trained on)."""
        super().train(False)
        self.training = mode  # what the loss reads: the step-seeded sampling noise in training
        return self

    def fields(self, batch: dict[str, torch.Tensor]) -> tuple[Fields, tuple]:
        """The variant's rollout fields and the motion fields its direction NLLs are taken on."""
        with torch.no_grad():
            inertial_field = self.inertial_field(batch)
            env_field = self.dropped_environment_field(batch) if self.variant.environment else None
        motion = self.net["motion"]
        o_x = motion["zeta_x"](inertial_field)
        if self.variant.environment:
            o_i = motion["zeta_i"](env_field)
            fused = motion["chi"](o_x, o_i)
            directions = (o_i, o_x, fused)
        else:
            fused = fuse_motion(o_x, o_x, torch.ones_like(o_x.angle_var))  # Y = 1: O = O_X
            directions = (o_x,)
        speed = self.net["speed"](inertial_field, batch["past_cells"], batch.get("observed_features"))
        force = self.net["social"](batch) if self.variant.social else None
        modes = self.net[MODES](inertial_field, env_field, batch["past_cells"]) if MODES in self.net else None
        return Fields(fused.direction, fused.angle_var, speed.mean, speed.var, force, modes=modes, unit_directions=self.unit_directions), (directions, fused, speed, force)

    def loss_and_metrics(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """ADE + FDE (m) of the single prediction, + k_sample_weight · minADE_K (m) of K samples,
        + stagewise_weight · (direction NLLs + speed NLL [+ the force's teacher-forced fit])."""
        cfg = self.train_cfg
        fields, (directions, fused, speed, force) = self.fields(batch)
        start, future, mpc = batch["past_cells"][:, -1], batch["future_cells"], float(self.hparams.metres_per_cell)
        single = displacement_errors_m(rollout(fields, start), future, mpc)
        k = int(cfg["k_samples"])
        # Seeded by the step (and fixed in validation), not the global RNG: a resumed run draws the same noise.
        step = 0 if not self.training else self.global_step + 1
        generator = torch.Generator().manual_seed(int(cfg["seed"]) * 100_003 + step)
        noise = sample_noise(len(start), k, generator).to(start.device)
        samples = sample_rollouts(fields, start, k, None, noise)  # (N, K, T, 2)
        best = displacement_errors_m(samples, future[:, None], mpc)
        min_ade, min_fde = best["min_ade_m"], best["min_fde_m"]
        moving = direction_target_steps(batch, cfg, mpc)
        nll_args = (batch["step_start_cells"], batch["step_direction"], moving, float(cfg["nll_beta"]))
        stagewise = sum(losses.direction_nll(d.direction, d.angle_var, *nll_args) for d in directions)
        stagewise = stagewise + losses.speed_nll(speed.mean, speed.var, batch["step_speed_cells"], beta=float(cfg["nll_beta"]))
        if force is not None:
            residual = future - batch["step_start_cells"] - non_social_displacement(fused, speed.mean, batch["step_start_cells"], self.unit_directions)
            stagewise = stagewise + losses.social_loss(force, batch["step_start_cells"], residual.detach(), float(cfg["smoothness_weight"]))
        ade_fde = single["ade_m"] + single["fde_m"]
        loss = ade_fde + float(cfg["k_sample_weight"]) * min_ade + float(cfg["stagewise_weight"]) * stagewise
        metrics = {**single, "ade_fde_m": ade_fde, f"min_ade_{k}_m": min_ade, f"min_fde_{k}_m": min_fde, "stagewise": stagewise}
        if fields.modes is not None:
            metrics["modes_wta_m"] = modes_wta_m(fields, start, future, mpc)
            loss = loss + float(cfg["modes_weight"]) * metrics["modes_wta_m"]
        return loss, metrics

    def loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.loss_and_metrics(batch)[0]

    def monitored_value(self, batch: dict[str, torch.Tensor], monitor: str) -> torch.Tensor:
        """``val/ade_fde_m`` from the single prediction alone: the same number as `loss_and_metrics`' (the
        same fields and rollout; the K samples and the modes draw from their own generators), without
        the 40 rollouts of the samples and modes, which the final choice of a checkpoint does not read."""
        if monitor != "val/ade_fde_m":
            return super().monitored_value(batch, monitor)
        fields, _ = self.fields(batch)
        single = displacement_errors_m(rollout(fields, batch["past_cells"][:, -1]), batch["future_cells"], float(self.hparams.metres_per_cell))
        return single["ade_m"] + single["fde_m"]

    def figure(self, batch: dict[str, torch.Tensor]) -> Figure:
        """The first validation agent's tuned direction angle, its spread and, if any, the force."""
        fields, _ = self.fields({k: v[:1] for k, v in batch.items()})
        panels = [("angle O", torch.atan2(fields.direction[0, 1], fields.direction[0, 0]), (-math.pi, math.pi)),
                  ("sigma O (rad)", fields.angle_var[0, 0].sqrt(), (0, 1.5))]  # fmt: skip
        if fields.force is not None:
            panels.append(("|F| of the first steps (cells/step)", fields.force[0, :2].norm(dim=0), (0, 1)))
        return field_panels(panels, f"fine-tuned fields ({self.hparams.variant})")
