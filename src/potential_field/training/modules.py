"""One LightningModule per network over a shared base; upstream networks are frozen inputs."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import lightning as L
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from torch import nn  # noqa: E402

from potential_field.models import losses  # noqa: E402
from potential_field.models.build import UPSTREAM, build_network, load_network  # noqa: E402
from potential_field.models.motion import FusedMotion  # noqa: E402
from potential_field.models.sampling import read_at  # noqa: E402
from potential_field.models.speed import last_step_speed  # noqa: E402
from potential_field.models.summary import count_parameters  # noqa: E402
from potential_field.optional_keys import optional  # noqa: E402
from potential_field.prediction.rollout import Fields, rollout, unit_length  # noqa: E402
from potential_field.samples.datasets import model_inputs  # noqa: E402


class NetworkModule(L.LightningModule):
    """Shared training logic: Adam on ``self.net``, frozen ``self.upstream``, train/val loss logging.

    Subclasses define ``net_name`` and ``loss(batch)``, and ``figure(batch)`` for the per-epoch
    picture of predicted vs target field on a fixed validation sample; fine-tuning, which tunes
    several trained networks at once, overrides ``build_networks``.
    """

    net_name: str = ""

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
    ) -> None:
        super().__init__()
        self.save_hyperparameters(ignore=["upstream_paths"])
        self.train_cfg = dict(train_cfg)
        self.unit_directions = bool(optional(model_cfg["motion"], "model.motion", "unit_directions"))  # as the rollout of predict reads O
        self.net, upstream = self.build_networks(model_cfg, geometry_hw, obs_len, pred_len, upstream_paths or {})
        self.upstream = nn.ModuleDict(upstream)
        self.upstream.requires_grad_(False)

    def build_networks(
        self, model_cfg: Mapping[str, Any], geometry_hw: tuple[int, int], obs_len: int, pred_len: int, upstream_paths: Mapping[str, str],
    ) -> tuple[nn.Module, dict[str, nn.Module]]:  # fmt: skip
        """The trained network (fresh) and the frozen upstream ones it reads (loaded, if paths are given)."""
        net = build_network(self.net_name, model_cfg, geometry_hw, obs_len, pred_len)
        load = lambda name: load_network(Path(upstream_paths[name]), name, model_cfg, geometry_hw, obs_len, pred_len)  # noqa: E731
        return net, {name: load(name) for name in UPSTREAM[self.net_name]} if upstream_paths else {}

    @property
    def parameter_count(self) -> int:
        return count_parameters(self.net)

    def train(self, mode: bool = True) -> NetworkModule:
        super().train(mode)
        self.upstream.eval()  # frozen, batch-norm statistics included
        return self

    def on_after_batch_transfer(self, batch: dict[str, torch.Tensor], dataloader_idx: int) -> dict[str, torch.Tensor]:
        return model_inputs(batch)

    def configure_optimizers(self) -> torch.optim.Optimizer | dict[str, Any]:
        """Adam on ``self.net``; under ``lr_schedule: cosine`` its rate annealed per step to 0 over ``max_epochs``."""
        optimizer = torch.optim.Adam(self.net.parameters(), lr=float(self.train_cfg["lr"]), weight_decay=float(self.train_cfg["weight_decay"]))
        if optional(self.train_cfg, "train.common", "lr_schedule") == "constant":
            return optimizer
        cosine = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=max(1, int(self.trainer.estimated_stepping_batches)))
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": cosine, "interval": "step"}}

    def loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        raise NotImplementedError

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        loss = self.loss(self.augment(batch))
        self.log("train/loss", loss, on_step=True, on_epoch=True, prog_bar=True, batch_size=len(next(iter(batch.values()))))
        return loss

    scored_only: str | None = None
    """Set while `potential_field.training.run.final_choice` rescores the candidate checkpoints: validation
    then computes and logs only this monitored number (e.g. ``val/ade_fde_m``), which is all the choice reads."""

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        size = len(next(iter(batch.values())))
        if self.scored_only is not None:
            self.log(self.scored_only, self.monitored_value(batch, self.scored_only), on_epoch=True, batch_size=size, sync_dist=True)
            return
        loss, metrics = self.loss_and_metrics(batch)
        # sync_dist: under DDP each rank validates its share; the logged epoch number (which selects the
        # checkpoint and stops early) is the mean over the ranks. One process: nothing to reduce.
        self.log("val/loss", loss, on_epoch=True, prog_bar=True, batch_size=size, sync_dist=True)
        for name, value in metrics.items():
            self.log(f"val/{name}", value, on_epoch=True, batch_size=size, sync_dist=True)

    def loss_and_metrics(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The loss and, from the same forward pass, the numbers besides it that validation logs
        (e.g. for ``train.<net>.monitor``); none by default."""
        return self.loss(batch), {}

    def monitored_value(self, batch: dict[str, torch.Tensor], monitor: str) -> torch.Tensor:
        """The validation number ``monitor`` (``val/loss`` or ``val/<metric>``) of ``batch``: by default
        read off `loss_and_metrics`; a module whose monitor needs less than all of it computes just that."""
        loss, metrics = self.loss_and_metrics(batch)
        return loss if monitor == "val/loss" else metrics[monitor.removeprefix("val/")]

    def augment(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Training-time augmentation (none by default)."""
        return batch

    def figure(self, batch: dict[str, torch.Tensor]) -> Figure:
        raise NotImplementedError

    # Frozen upstream estimates, as the downstream networks see them at test time.
    def environment_field(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.upstream["env"](batch["image"])

    def dropped_environment_field(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """κ's field as the motion and fine-tuning losses read it: in training, each sample's swapped for
        its batch neighbour's at ``env_dropout`` (``environment_dropout``)."""
        field = self.environment_field(batch)
        if not self.training:
            return field
        return environment_dropout(field, float(optional(self.train_cfg, "train.common", "env_dropout")), int(self.train_cfg["seed"]), self.global_step)

    def inertial_field(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.upstream["inertial"](batch["past_cells"])


def field_panels(pairs: list[tuple[str, torch.Tensor, tuple[float, float]]], title: str) -> Figure:
    fig, axes = plt.subplots(1, len(pairs), figsize=(3.2 * len(pairs), 3.2), constrained_layout=True)
    for ax, (name, image, (vmin, vmax)) in zip(axes, pairs):
        shown = ax.imshow(image.detach().cpu().float().numpy(), cmap="viridis", vmin=vmin, vmax=vmax)
        ax.set_title(name, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        fig.colorbar(shown, ax=ax, fraction=0.046)
    fig.suptitle(title, fontsize=10)
    return fig


class EnvironmentModule(NetworkModule):
    """kappa on the environment set: image patch -> field, masked loss per trajectory piece."""

    net_name = "env"

    def augment(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Rotate image, field and mask together about the agent cell by U(-j, j) degrees."""
        jitter = float(self.train_cfg["rotation_jitter_deg"])
        if jitter <= 0:
            return batch
        n, _, h, w = batch["image"].shape
        # Seeded by the step, not the global RNG, so a resumed run draws the same rotations.
        generator = torch.Generator().manual_seed(int(self.train_cfg["seed"]) * 100_003 + self.global_step)
        angle = ((torch.rand(n, generator=generator) * 2 - 1) * math.radians(jitter)).to(self.device)
        cos, sin = torch.cos(angle), torch.sin(angle)
        col, row = self.hparams.agent_cr
        centre = torch.tensor([2 * col / w - 1, 2 * row / h - 1], device=self.device)
        rotation = torch.stack([torch.stack([cos, -sin], -1), torch.stack([sin, cos], -1)], -2)  # (N, 2, 2)
        theta = torch.cat([rotation, (centre - rotation @ centre)[..., None]], dim=2)
        grid = F.affine_grid(theta, (n, 1, h, w), align_corners=False)
        rotate = lambda x, mode: F.grid_sample(x, grid, mode=mode, padding_mode="zeros", align_corners=False)  # noqa: E731
        return {
            "image": rotate(batch["image"], "bilinear"),
            "field": rotate(batch["field"], "nearest"),
            "visited": rotate(batch["visited"].float(), "nearest") > 0.5,
        }

    def loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """``piece_target: absolute`` (Eq. 7's values, `losses.masked_field_loss`) or ``relative`` (each
        piece's potential up to its offset and scale, `losses.relative_field_loss`)."""
        relative = optional(self.train_cfg, "train.env", "piece_target") == "relative"
        loss = losses.relative_field_loss if relative else losses.masked_field_loss
        return loss(self.net(batch["image"]), batch["field"], batch["visited"], float(self.train_cfg["unvisited_weight"]))

    def figure(self, batch: dict[str, torch.Tensor]) -> Figure:
        pred = self.net(batch["image"][:1])[0, 0]
        target = torch.where(batch["visited"][0, 0], batch["field"][0, 0], torch.nan)
        return field_panels([("image (gray)", batch["image"][0].mean(0), (0, 1)), ("target P_s", target, (-1, 1)), ("predicted", pred, (-1, 1))], "environment field")


class InertialModule(NetworkModule):
    """phi: observed past -> field of the full sample, masked loss."""

    net_name = "inertial"

    def loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return losses.masked_field_loss(self.net(batch["past_cells"]), batch["inertial_field"], batch["inertial_visited"], float(self.train_cfg["unvisited_weight"]))

    def figure(self, batch: dict[str, torch.Tensor]) -> Figure:
        pred = self.net(batch["past_cells"][:1])[0, 0]
        target = torch.where(batch["inertial_visited"][0, 0], batch["inertial_field"][0, 0], torch.nan)
        return field_panels([("target P_X", target, (-1, 1)), ("predicted", pred, (-1, 1))], "inertial field")


def environment_dropout(field: torch.Tensor, rate: float, seed: int, step: int) -> torch.Tensor:
    """κ's fields (N, 1, H, W) with each sample's replaced, at ``rate``, by its batch neighbour's (the
    batch rolled by one: another agent's scene and heading). On training scenes κ is in-domain, so χ
    and ζ_I would learn to trust P̂_I more than they may on an unseen scene; the swapped fields are
    environment fields as wrong as an out-of-domain κ's can be. The draw is seeded by the training
    step, so a resumed run swaps the same samples."""
    if rate == 0.0:
        return field
    generator = torch.Generator().manual_seed((seed + 1) * 1_000_003 + step)
    swapped = torch.rand(len(field), generator=generator).to(field.device) < rate
    return torch.where(swapped[:, None, None, None], field.roll(1, dims=0), field)


def motion_fields(module: NetworkModule, motion: nn.Module, batch: dict[str, torch.Tensor], dropout: bool = False) -> tuple:
    """(O_I, O_X, fused O) from the frozen env and inertial estimates; with ``dropout``, κ's fields as
    the motion loss reads them (``NetworkModule.dropped_environment_field``)."""
    env_field = module.dropped_environment_field(batch) if dropout else module.environment_field(batch)
    o_i = motion["zeta_i"](env_field)
    o_x = motion["zeta_x"](module.inertial_field(batch))
    return o_i, o_x, motion["chi"](o_x, o_i)


def direction_target_steps(batch: dict[str, torch.Tensor], train_cfg: Mapping[str, Any], metres_per_cell: float) -> torch.Tensor:
    """The future steps (N, T) bool whose direction is a training target: those with a defined direction
    (``step_moving``) and at least ``direction_min_step_m`` long (train config; absent or 0: all of them),
    since the steps of a person standing still are jitter and carry no heading to learn."""
    min_step_m = float(optional(train_cfg, "train.common", "direction_min_step_m"))
    if min_step_m == 0.0:
        return batch["step_moving"]
    return batch["step_moving"] & (batch["step_speed_cells"].float() * metres_per_cell >= min_step_m)


def displacement_errors_m(predicted_cr: torch.Tensor, future_cr: torch.Tensor, metres_per_cell: float) -> dict[str, torch.Tensor]:
    """The one torch ADE/FDE (evaluation.metrics is its numpy twin, on the same protocol), in meters,
    from agent-frame cells (a similarity: one cell is ``metres_per_cell`` meters in every direction).

    A single prediction (N, T, 2) against the truth (N, T, 2): ``ade_m`` and ``fde_m``. K samples
    (N, K, T, 2) against the truth (N, 1, T, 2): ``min_ade_m`` and ``min_fde_m``, each the minimum
    per agent over the samples, then the mean over agents. ``metres_per_cell=1`` gives cells.
    """
    distance = (predicted_cr - future_cr).norm(dim=-1) * metres_per_cell
    if distance.dim() == 2:
        return {"ade_m": distance.mean(), "fde_m": distance[:, -1].mean()}
    return {"min_ade_m": distance.mean(dim=2).min(dim=1).values.mean(), "min_fde_m": distance[..., -1].min(dim=1).values.mean()}


def straight_ahead(start_cr: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
    """Positions (N, T, 2) along +u (the agent frame's heading) from start_cr (N, 2) at speeds (N, T)."""
    travel = speed.cumsum(dim=1)
    return start_cr[:, None] + torch.stack([travel, torch.zeros_like(travel)], dim=-1)


def direction_rollout_ade(
    direction: torch.Tensor, true_speed: torch.Tensor, start_cr: torch.Tensor, future_cr: torch.Tensor, unit_directions: bool = False,
) -> torch.Tensor:  # fmt: skip
    """Mean distance (cells) from the truth (N, T, 2) of the single rollout from start_cr (N, 2) through
    a direction field (N, 2, H, W) at the true speeds (N, T): the direction part of the ADE,
    differentiable in the field."""
    fields = Fields(direction, torch.ones_like(direction[:, :1]), true_speed, torch.ones_like(true_speed), unit_directions=unit_directions)
    return displacement_errors_m(rollout(fields, start_cr), future_cr, 1.0)["ade_m"]


def along_track_ade(mean_speed: torch.Tensor, true_speed: torch.Tensor) -> torch.Tensor:
    """Mean |Σ_{k<=τ} S(k) − Σ_{k<=τ} |v_k|| over steps (cells): the speed part of the ADE. (N, T) each."""
    return (mean_speed.cumsum(dim=1) - true_speed.cumsum(dim=1)).abs().mean()


class MotionModule(NetworkModule):
    """zeta_I, zeta_X and chi: direction NLL of O_I, O_X and the fused O at the true step starts,
    plus ``train.motion.rollout_weight`` times the fused field's rollout error at the true speeds."""

    net_name = "motion"

    def loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.loss_and_metrics(batch)[0]

    def loss_and_metrics(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """nll: the summed direction NLLs; rollout_ade: mean distance (cells) of the fused field's
        rollout at the true speeds from the truth, the direction part of the single prediction's ADE
        (computed in training only when it is weighted into the loss)."""
        fields = motion_fields(self, self.net, batch, dropout=True)
        moving = direction_target_steps(batch, self.train_cfg, float(self.hparams.metres_per_cell))
        args = (batch["step_start_cells"], batch["step_direction"], moving, float(self.train_cfg["nll_beta"]))
        nll = sum(losses.direction_nll(field.direction, field.angle_var, *args) for field in fields)
        weight = float(self.train_cfg["rollout_weight"])
        if self.training and weight == 0.0:
            return nll, {}
        start = batch["past_cells"][:, -1]
        ade = direction_rollout_ade(fields[2].direction, batch["step_speed_cells"], start, batch["future_cells"], self.unit_directions)
        metrics = {"nll": nll, "rollout_ade": ade}
        if not self.training:  # the fused field at the constant observed speed: a single prediction, meters
            speed = last_step_speed(batch["past_cells"])[:, None].expand_as(batch["step_speed_cells"])
            fields = Fields(fields[2].direction, fields[2].angle_var, speed, torch.zeros_like(speed), unit_directions=self.unit_directions)
            metrics |= displacement_errors_m(rollout(fields, start), batch["future_cells"], self.hparams.metres_per_cell)
        return nll + weight * ade, metrics

    def figure(self, batch: dict[str, torch.Tensor]) -> Figure:
        first = {k: v[:1] for k, v in batch.items()}
        o_i, o_x, fused = motion_fields(self, self.net, first)
        angle = lambda d: torch.atan2(d[0, 1], d[0, 0])  # noqa: E731
        return field_panels([("angle O_I", angle(o_i.direction), (-math.pi, math.pi)), ("angle O_X", angle(o_x.direction), (-math.pi, math.pi)),
                              ("weight Y of O_X", fused.weight[0, 0], (0, 1)), ("fused sigma (rad)", fused.angle_var[0, 0].sqrt(), (0, 1.5))], "motion fields")  # fmt: skip


class SpeedModule(NetworkModule):
    """psi: speed mean and variance per future step from the frozen inertial estimate (speed NLL,
    plus ``train.speed.rollout_weight`` times the along-track error of the mean speeds)."""

    net_name = "speed"

    def loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.loss_and_metrics(batch)[0]

    def loss_and_metrics(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """nll: the speed NLL; rollout_ade: mean along-track distance (cells) between the mean
        speeds' and the true speeds' cumulative travel, the speed part of the single prediction's
        ADE (computed in training only when it is weighted into the loss). The loss is
        nll + ``train.speed.rollout_weight`` * rollout_ade."""
        speed = self.net(self.inertial_field(batch), batch["past_cells"], batch.get("observed_features"))
        nll = losses.speed_nll(speed.mean, speed.var, batch["step_speed_cells"], beta=float(self.train_cfg["nll_beta"]))
        weight = float(self.train_cfg["rollout_weight"])
        if self.training and weight == 0.0:
            return nll, {}
        ade = along_track_ade(speed.mean, batch["step_speed_cells"])
        metrics = {"nll": nll, "rollout_ade": ade}
        if not self.training:  # straight along the observed heading at the mean speeds: a single prediction, meters
            straight = straight_ahead(batch["past_cells"][:, -1], speed.mean)
            metrics |= displacement_errors_m(straight, batch["future_cells"], self.hparams.metres_per_cell)
        return nll + weight * ade, metrics

    def figure(self, batch: dict[str, torch.Tensor]) -> Figure:
        few = {k: v[:4] for k, v in batch.items()}
        speed = self.net(self.inertial_field(few), few["past_cells"], few.get("observed_features"))
        fig, ax = plt.subplots(figsize=(5, 3.2), constrained_layout=True)
        steps = torch.arange(1, speed.mean.shape[1] + 1)
        for i in range(len(speed.mean)):
            line = ax.plot(steps, batch["step_speed_cells"][i].cpu(), "o", ms=3)[0]
            mean, std = speed.mean[i].detach().cpu(), speed.var[i].detach().cpu().sqrt()
            ax.plot(steps, mean, "-", color=line.get_color())
            ax.fill_between(steps, mean - std, mean + std, color=line.get_color(), alpha=0.2)
        ax.set_xlabel("future step")
        ax.set_ylabel("speed (cells/step)")
        ax.set_title("speed: truth (dots), mean ± sigma", fontsize=9)
        return fig


def non_social_displacement(fused: FusedMotion, speed_mean: torch.Tensor, positions_cr: torch.Tensor, unit_directions: bool = False) -> torch.Tensor:
    """O(x_tau) * S(tau): the fused unit direction read at each position (scaled back to unit length
    with ``unit_directions``, as the rollout reads it) times that step's mean speed."""
    direction = read_at(fused.direction, positions_cr)
    return (unit_length(direction) if unit_directions else direction) * speed_mean[..., None]


class SocialModule(NetworkModule):
    """rho: force field from the social input channels, trained on the targets with a neighbour within r:
    ``train.social.fit_weight`` times the teacher-forced fit to the residual of the frozen non-social
    model, plus ``train.social.rollout_weight`` times the full model's rollout error (mean speeds, cells)."""

    net_name = "social"

    def frozen_motion(self, batch: dict[str, torch.Tensor]) -> tuple[FusedMotion, torch.Tensor]:
        """The frozen fused direction field and mean speeds (N, T) the force adds to."""
        with torch.no_grad():
            _, _, fused = motion_fields(self, self.upstream["motion"], batch)
            return fused, self.upstream["speed"](self.inertial_field(batch), batch["past_cells"], batch.get("observed_features")).mean

    def loss(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.loss_and_metrics(batch)[0]

    def loss_and_metrics(self, batch: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """fit: the teacher-forced residual loss L_F; rollout_ade: mean distance (cells) of the
        full single prediction (fused field, mean speeds, this force) from the truth."""
        force = self.net(batch)
        fused, speed = self.frozen_motion(batch)
        residual = batch["future_cells"] - batch["step_start_cells"] - non_social_displacement(fused, speed, batch["step_start_cells"], self.unit_directions)
        fit = losses.social_loss(force, batch["step_start_cells"], residual, float(self.train_cfg["smoothness_weight"]))
        fit_weight, weight = float(self.train_cfg["fit_weight"]), float(self.train_cfg["rollout_weight"])
        if self.training and weight == 0.0:
            return fit_weight * fit, {}
        fields = Fields(fused.direction, fused.angle_var, speed, torch.zeros_like(speed), force, unit_directions=self.unit_directions)
        predicted = rollout(fields, batch["past_cells"][:, -1])
        ade = displacement_errors_m(predicted, batch["future_cells"], 1.0)["ade_m"]
        metrics = {"fit": fit, "rollout_ade": ade, **displacement_errors_m(predicted, batch["future_cells"], self.hparams.metres_per_cell)}
        return fit_weight * fit + weight * ade, metrics

    def figure(self, batch: dict[str, torch.Tensor]) -> Figure:
        first = {k: v[:1] for k, v in batch.items()}
        force = self.net(first)[0, :2]
        return field_panels([("neighbours' field B", batch["neighbour_field"][0, 0], (-2, 2)), ("|F| of the first steps (cells/step)", force.norm(dim=0), (0, 1))], "social force field")


MODULES: dict[str, type[NetworkModule]] = {
    m.net_name: m for m in (EnvironmentModule, InertialModule, MotionModule, SpeedModule, SocialModule)
}
