"""End-to-end fine-tuning on the tiny trained fold: what each variant tunes and stores, that it
reloads in place of the stage-wise networks, that it is deterministic and that it resumes."""

from __future__ import annotations

import json
from pathlib import Path

import lightning as L
import pytest
import torch

from potential_field.geometry.frames import geometry_of
from potential_field.models.modes import ModesNet
from potential_field.prediction.predictor import METHODS, STAGEWISE, FoldNetworks, finetuned_path
from potential_field.prediction.rollout import Fields
from potential_field.training.finetune import VARIANTS, modes_wta_m
from potential_field.training.run import train_config, train_network

MODELS = Path("models/eth_ucy/eth")


def load(params: dict, model: str) -> FoldNetworks:
    return FoldNetworks.load(MODELS, params["model"], geometry_of(params["fields"]["eth_ucy"]).hw, 8, 12, model=model)


def test_each_variant_stores_only_what_it_tunes(trained_fold: dict) -> None:
    for variant, spec in VARIANTS.items():
        state = torch.load(finetuned_path(MODELS, variant), weights_only=True)["state_dict"]
        assert {key.split(".")[1] for key in state} == {*spec.tuned, "modes"}, variant  # model.modes.count 20: every variant learns its modes
    assert {m.model for m in METHODS.values()} == {STAGEWISE, *VARIANTS}


def test_finetuned_networks_replace_the_stagewise_ones(trained_fold: dict) -> None:
    stagewise, full, inertial = (load(trained_fold, m) for m in (STAGEWISE, "full", "inertial"))
    same = lambda a, b: all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values()))  # noqa: E731
    assert same(full.nets["env"], stagewise.nets["env"]) and same(full.nets["inertial"], stagewise.nets["inertial"])  # frozen
    assert not same(full.nets["speed"], stagewise.nets["speed"]) and not same(full.nets["social"], stagewise.nets["social"])
    assert same(inertial.nets["social"], stagewise.nets["social"])  # the inertial variant has no force of its own
    assert not same(inertial.nets["motion"]["zeta_x"], stagewise.nets["motion"]["zeta_x"])
    assert same(inertial.nets["motion"]["zeta_i"], stagewise.nets["motion"]["zeta_i"])  # never read: no gradient


def test_finetuning_is_deterministic_and_keeps_a_history(trained_fold: dict) -> None:
    runs = []
    for name in ("a", "b"):
        target = Path(name)
        target.mkdir()
        for ckpt in MODELS.glob("*.ckpt"):
            (target / ckpt.name).write_bytes(ckpt.read_bytes())
        runs.append(train_network(net="finetune", variant="no_social", benchmark="eth_ucy", dataset="eth_ucy", fold="eth",
                                  params=json.loads(json.dumps(trained_fold)), models_dir=target, metrics_path=None, record_path=None,
                                  resume_dir=Path(".cache") / name, logger=False))  # fmt: skip
    assert finetuned_path(Path("a"), "no_social").read_bytes() == finetuned_path(Path("b"), "no_social").read_bytes()
    first, second = ({k: v for k, v in r.items() if k not in ("wall_seconds", "validation_seconds", "samples_per_second")} for r in runs)
    assert first == second and first["monitor"] == "val/ade_fde_m"
    for entry in first["history"]:
        assert entry["val/ade_fde_m"] == round(entry["val/ade_m"] + entry["val/fde_m"], 6) or abs(entry["val/ade_fde_m"] - entry["val/ade_m"] - entry["val/fde_m"]) < 1e-5
        assert entry["val/min_ade_20_m"] <= entry["val/ade_m"] + 1e-6


class Interrupt(L.Callback):
    """Stops a run as the second epoch starts, as a kill would (epoch 0's last.ckpt is written)."""

    def on_train_epoch_start(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        if trainer.current_epoch == 1:
            raise RuntimeError("interrupted")


def test_interrupted_finetuning_resumes_to_the_uninterrupted_model(trained_fold: dict) -> None:
    """The step-seeded sampling noise and the epoch history survive a resume: same checkpoint, same history."""
    def finetune(name: str, callbacks: list | None = None) -> dict:
        return train_network(net="finetune", variant="full", benchmark="eth_ucy", dataset="eth_ucy", fold="eth",
                             params=json.loads(json.dumps(trained_fold)), models_dir=Path(name), metrics_path=None, record_path=None,
                             resume_dir=Path(".cache") / f"resume-{name}", logger=False, callbacks=callbacks)  # fmt: skip

    for name in ("whole", "cut"):
        Path(name).mkdir()
        for ckpt in MODELS.glob("*.ckpt"):
            (Path(name) / ckpt.name).write_bytes(ckpt.read_bytes())
    whole = finetune("whole")
    with pytest.raises(RuntimeError, match="interrupted"):
        finetune("cut", [Interrupt()])
    assert not finetuned_path(Path("cut"), "full").exists()
    resumed = finetune("cut")
    assert resumed["history"] == whole["history"]
    assert finetuned_path(Path("cut"), "full").read_bytes() == finetuned_path(Path("whole"), "full").read_bytes()


def test_interrupted_finetuning_with_a_changed_rate_starts_afresh(trained_fold: dict, capsys) -> None:
    """Kill, change the fine-tuning learning rate, rerun: not resumed, and equal to a clean run at the new rate."""
    changed = json.loads(json.dumps(trained_fold))
    changed["train"]["finetune"]["lr"] = float(train_config(trained_fold, "finetune")["lr"]) * 3

    def finetune(params: dict, name: str, callbacks: list | None = None) -> dict:
        return train_network(net="finetune", variant="full", benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=params,
                             models_dir=Path(name), metrics_path=None, record_path=None, resume_dir=Path(".cache") / f"resume-{name}",
                             logger=False, callbacks=callbacks)  # fmt: skip

    for name in ("clean", "cut"):
        Path(name).mkdir()
        for ckpt in MODELS.glob("*.ckpt"):
            (Path(name) / ckpt.name).write_bytes(ckpt.read_bytes())
    with pytest.raises(RuntimeError, match="interrupted"):
        finetune(trained_fold, "cut", [Interrupt()])
    capsys.readouterr()
    rerun = finetune(changed, "cut")
    assert "not resuming eth_ucy/eth/finetune/full: its config or input changed since the checkpoint" in capsys.readouterr().out
    clean = finetune(changed, "clean")
    assert rerun["history"] == clean["history"]
    assert finetuned_path(Path("cut"), "full").read_bytes() == finetuned_path(Path("clean"), "full").read_bytes()


def test_the_final_choice_scores_the_single_prediction_as_the_epochs_full_validation_does(trained_fold: dict) -> None:
    """The final choice computes val/ade_fde_m alone (no samples, no modes: `FinetuneModule.monitored_value`).
    With each epoch ranked on every val target, each candidate's final score is the number its epoch logged
    from the whole validation step, to the digit."""
    params = json.loads(json.dumps(trained_fold))
    params["train"]["common"].update(val_epoch_samples=10**6, final_candidates=3)  # every val target, every epoch
    Path("choice").mkdir()
    for ckpt in MODELS.glob("*.ckpt"):
        (Path("choice") / ckpt.name).write_bytes(ckpt.read_bytes())
    result = train_network(net="finetune", variant="full", benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=params,
                           models_dir=Path("choice"), metrics_path=None, record_path=None, resume_dir=Path(".cache") / "choice", logger=False)  # fmt: skip
    logged = {str(entry["epoch"]): entry["val/ade_fde_m"] for entry in result["history"]}
    assert result["final_scores"] and all(score == logged[epoch] for epoch, score in result["final_scores"].items())
    assert result["val_epoch_samples"] == result["val_samples"]


def test_learned_modes_train_winner_takes_all_and_sample(trained_fold: dict) -> None:
    """model.modes.count 4: fine-tuning logs the modes' loss and stores μ beside the tuned networks, the
    modes move from their start (zero weights, Sobol bias: four distinct modes), and the fold loads them."""
    params = json.loads(json.dumps(trained_fold))
    params["model"]["modes"]["count"] = 4
    Path("modes").mkdir()
    for ckpt in MODELS.glob("*.ckpt"):
        (Path("modes") / ckpt.name).write_bytes(ckpt.read_bytes())
    result = train_network(net="finetune", variant="full", benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=params,
                           models_dir=Path("modes"), metrics_path=None, record_path=None, resume_dir=Path(".cache") / "modes", logger=False)  # fmt: skip
    assert all("val/modes_wta_m" in entry for entry in result["history"])
    state = torch.load(finetuned_path(Path("modes"), "full"), weights_only=True)["state_dict"]
    assert {key.split(".")[1] for key in state} == {"motion", "speed", "social", "modes"}
    networks = FoldNetworks.load(Path("modes"), params["model"], geometry_of(params["fields"]["eth_ucy"]).hw, 8, 12)
    assert networks.nets["modes"].head[-1].out_features == 4 * 4 and load(trained_fold, "full").nets["modes"].head[-1].out_features == 20 * 4
    assert networks.nets["modes"].head[-1].weight.abs().sum() > 0  # trained: the zero start moved
    torch.manual_seed(0)
    fresh = ModesNet(count=4)
    batch = {"past_cells": torch.randn(3, 8, 2).cumsum(dim=1), "image": torch.rand(3, 3, 32, 32)}
    field = torch.randn(3, 1, 32, 32)
    start = fresh(field, None, batch["past_cells"])
    assert start.shape == (3, 4, 4) and torch.equal(start[0], start[1])  # zero weights: the Sobol bias for every agent
    assert len({tuple(mode.tolist()) for mode in start[0]}) == 4  # four distinct modes


def test_the_modes_loss_takes_the_nearest_mode() -> None:
    # O along +col, speed 1 cell per step, sd 0.2 rad and 0.1 cells: mode 0 = (0, 0, 0, 0) walks straight
    # at speed 1; mode 1 = (0, 10, 0, 0) at speed 2. The truth is mode 1's path: the loss is 0; a truth
    # half-way between (speed 1.5) is 0.5 cells per step off either: ADE mean(0.5 * (tau + 1)) + FDE 0.5 * T.
    steps, h = 4, 16
    direction = torch.tensor([1.0, 0.0]).view(1, 2, 1, 1).expand(1, 2, h, h)
    modes = torch.tensor([[[0.0, 0.0, 0.0, 0.0], [0.0, 10.0, 0.0, 0.0]]], requires_grad=True)
    fields = Fields(direction, torch.full((1, 1, h, h), 0.04), torch.ones(1, steps), torch.full((1, steps), 0.01), modes=modes)
    start = torch.full((1, 2), 4.0)
    along = lambda speed: torch.stack([4.0 + speed * torch.arange(1, steps + 1.0), torch.full((steps,), 4.0)], dim=1)[None]  # noqa: E731
    torch.testing.assert_close(modes_wta_m(fields, start, along(2.0), 1.0), torch.tensor(0.0))
    between = modes_wta_m(fields, start, along(1.5), 0.5)
    torch.testing.assert_close(between, torch.tensor(0.5 * (0.5 * 2.5 + 0.5 * steps)))
    between.backward()
    assert modes.grad is not None and modes.grad.abs().sum() > 0
