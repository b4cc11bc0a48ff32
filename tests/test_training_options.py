"""The optional training settings: weight averaging (``ema_decay``), the cosine learning rate
(``lr_schedule``), per-epoch validation on a subset with the final choice on all val samples
(``val_epoch_samples``, ``final_candidates``) and environment dropout (``env_dropout``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import lightning as L
import torch
from torch import nn

from potential_field.training.modules import environment_dropout
from potential_field.training.run import ExponentialAveraging, train_network


def train(params: dict, net: str, root: Path, callbacks: list[L.Callback] | None = None) -> dict:
    return train_network(
        net=net, benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=params, models_dir=root / "eth",
        metrics_path=root / f"{net}.json", record_path=None, resume_dir=Path(".cache") / root.name / net, logger=False,
        callbacks=callbacks,
    )  # fmt: skip


def with_common(params: dict, **settings: object) -> dict:
    changed = json.loads(json.dumps(params))
    changed["train"]["common"].update(settings)
    return changed


class OneWeight(L.LightningModule):
    """loss = w: plain SGD at rate 0.1 lowers w by exactly 0.1 a step; ``frozen`` never trains."""

    def __init__(self) -> None:
        super().__init__()
        self.w = nn.Parameter(torch.tensor([1.0]))
        self.frozen = nn.Parameter(torch.tensor([0.1]), requires_grad=False)

    def training_step(self, batch: torch.Tensor, batch_idx: int) -> torch.Tensor:
        return self.w.sum() + 0 * batch.sum()

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.SGD([self.w], lr=0.1)


def test_the_average_is_the_hand_computed_ema_and_a_frozen_weight_stays_exact() -> None:
    module = OneWeight()
    trainer = L.Trainer(max_steps=3, accelerator="cpu", logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, callbacks=[ExponentialAveraging(decay=0.5)])  # fmt: skip
    trainer.fit(module, train_dataloaders=torch.utils.data.DataLoader(torch.zeros(8, 1), batch_size=1))
    # w after the steps: 0.9, 0.8, 0.7. The first update copies (0.9); then 0.5·0.9 + 0.5·0.8 = 0.85;
    # then 0.5·0.85 + 0.5·0.7 = 0.775, which training's end copies into the module.
    assert math.isclose(module.w.item(), 0.775, rel_tol=1e-6)
    assert module.frozen.item() == torch.tensor(0.1).item()  # bit-exact: lerp of equal values


def test_averaged_networks_keep_their_frozen_upstream_bit_exact_and_differ_from_raw_ones(trained_fold: dict) -> None:
    """The motion network's exported checkpoint carries its frozen κ and φ: under averaging they are
    still the trained ones, bit for bit, while ζ's weights are the average (not the raw run's)."""
    models = Path("models/eth_ucy/eth")
    averaged = with_common(trained_fold, ema_decay=0.9)
    train_network(
        net="motion", benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=averaged, models_dir=models,
        metrics_path=None, record_path=None, resume_dir=Path(".cache/avg/motion"), logger=False,
    )  # fmt: skip
    exported = torch.load(models / "motion.ckpt", weights_only=False)["state_dict"]
    env = torch.load(models / "env.ckpt", weights_only=False)["state_dict"]
    upstream = {k.removeprefix("upstream.env."): v for k, v in exported.items() if k.startswith("upstream.env.")}
    own = {k.removeprefix("net."): v for k, v in env.items() if k.startswith("net.")}
    assert upstream.keys() == own.keys() and all(torch.equal(upstream[k], own[k]) for k in own)
    raw_metrics = train(trained_fold, "inertial", Path("raw"))
    avg_metrics = train(averaged, "inertial", Path("avg"))
    assert raw_metrics["history"] != avg_metrics["history"]


class LearningRates(L.Callback):
    def __init__(self) -> None:
        self.rates: list[float] = []

    def on_train_batch_start(self, trainer: L.Trainer, module: L.LightningModule, batch, batch_idx: int) -> None:
        self.rates.append(trainer.optimizers[0].param_groups[0]["lr"])


def test_the_cosine_schedule_anneals_per_step_from_lr_towards_zero(tensors: dict) -> None:
    seen = LearningRates()
    cosine = with_common(tensors, lr_schedule="cosine")
    train(cosine, "inertial", Path("cosine"), callbacks=[seen])
    lr, steps = cosine["train"]["common"]["lr"], len(seen.rates)  # 2 epochs of 32 samples in batches of the tiny batch size
    assert steps >= 2
    expected = [lr * (1 + math.cos(math.pi * t / steps)) / 2 for t in range(steps)]
    assert all(math.isclose(a, b, rel_tol=1e-9) for a, b in zip(seen.rates, expected, strict=True))
    constant = LearningRates()
    train(tensors, "inertial", Path("constant"), callbacks=[constant])
    assert constant.rates == [lr] * steps


def test_epochs_ranked_on_a_subset_and_the_final_choice_on_all_val_samples(tensors: dict) -> None:
    """Validation does not change training, so each candidate's final score is the number a run that
    validates every epoch on all val samples logs for that epoch, and the kept network is that run's."""
    full = train(tensors, "inertial", Path("full"))
    subset = train(with_common(tensors, val_epoch_samples=4, final_candidates=2), "inertial", Path("subset"))
    monitor = full["monitor"]
    assert subset["val_epoch_samples"] < subset["val_samples"] == full["val_samples"]
    assert subset["final_scores"] == {str(e["epoch"]): e[monitor] for e in full["history"]}
    assert subset["best_epoch"] == full["best_epoch"] and subset["best_val"] == full["best_val"]
    assert all(a[monitor] != b[monitor] for a, b in zip(subset["history"], full["history"], strict=True))  # the subset's numbers
    kept = torch.load(Path("subset/eth/inertial.ckpt"), weights_only=False)["state_dict"]
    reference = torch.load(Path("full/eth/inertial.ckpt"), weights_only=False)["state_dict"]
    assert kept.keys() == reference.keys() and all(torch.equal(kept[k], reference[k]) for k in kept)
    assert not any(Path(".cache/subset").rglob("*.ckpt")), "every candidate removed with the resume state"


def test_environment_dropout_swaps_a_seeded_share_of_the_fields_for_their_batch_neighbours() -> None:
    fields = torch.arange(4.0)[:, None, None, None].expand(4, 1, 2, 2).clone()  # sample i's field is all i
    assert environment_dropout(fields, 0.0, seed=0, step=5) is fields
    assert torch.equal(environment_dropout(fields, 1.0, seed=0, step=5)[:, 0, 0, 0], torch.tensor([3.0, 0.0, 1.0, 2.0]))
    many = torch.arange(4000.0)[:, None, None, None]
    dropped = environment_dropout(many, 0.25, seed=0, step=5)
    swapped = dropped[:, 0, 0, 0] != many[:, 0, 0, 0]
    assert torch.equal(dropped[swapped, 0, 0, 0], (many[:, 0, 0, 0] - 1).remainder(4000)[swapped])
    assert 0.22 < swapped.float().mean() < 0.28
    assert torch.equal(environment_dropout(many, 0.25, seed=0, step=5), dropped)  # the same step draws the same swaps
    assert not torch.equal(environment_dropout(many, 0.25, seed=0, step=6), dropped)
