"""Training one network on one fold: Trainer, callbacks, MLflow logger, resume, metrics and timing JSON."""

from __future__ import annotations

import io
import shutil
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import lightning as L
import matplotlib.pyplot as plt
import torch
from lightning.pytorch.callbacks import Callback, EarlyStopping, ModelCheckpoint
from lightning.pytorch.loggers import MLFlowLogger
from lightning.pytorch.utilities import rank_zero_only

from potential_field.data.atomic import atomic_path, write_json
from potential_field.geometry.frames import geometry_of
from potential_field.models.build import UPSTREAM
from potential_field.tracking import flatten, run_tags, tracking_uri, use_experiment
from potential_field.training.data import FieldDataModule
from potential_field.training.modules import MODULES


class FieldPictures(Callback):
    """After each validation epoch, log the module's picture of a fixed validation sample to MLflow."""

    def __init__(self) -> None:
        self.batch: dict[str, torch.Tensor] | None = None

    def on_validation_batch_end(self, trainer, module, outputs, batch, batch_idx, dataloader_idx=0) -> None:
        if self.batch is None and batch_idx == 0:
            self.batch = {k: v[:4].detach() for k, v in batch.items()}

    def on_validation_epoch_end(self, trainer: L.Trainer, module) -> None:
        if self.batch is None or trainer.sanity_checking or not isinstance(trainer.logger, MLFlowLogger):
            return
        with torch.no_grad():
            fig = module.figure(self.batch)
        trainer.logger.experiment.log_figure(trainer.logger.run_id, fig, f"val_fields/epoch_{trainer.current_epoch:03d}.png")
        plt.close(fig)


def export_checkpoint(source: Path, target: Path) -> None:
    """The best checkpoint without trainer state (no optimizer, loops or machine paths), written atomically."""
    checkpoint = torch.load(source, map_location="cpu", weights_only=False)
    slim = {
        "state_dict": checkpoint["state_dict"],
        "hyper_parameters": dict(checkpoint["hyper_parameters"]),
        "epoch": checkpoint["epoch"],
        "global_step": checkpoint["global_step"],
    }
    buffer = io.BytesIO()  # saved to memory: the archive then has a fixed inner name, so equal weights give equal bytes
    torch.save(slim, buffer)
    with atomic_path(target) as tmp:
        tmp.write_bytes(buffer.getvalue())


def train_config(params: Mapping[str, Any], net: str) -> dict[str, Any]:
    """The flat training settings of one network: common, its own, and its profile budget."""
    train = params["train"]
    return {**train["common"], **train[net], **train["budget"][net]}


def train_network(
    *, net: str, benchmark: str, dataset: str, fold: str, params: Mapping[str, Any],
    models_dir: Path, metrics_path: Path, record_path: Path, resume_dir: Path, data_root: Path = Path("data"), logger: bool = True,
    callbacks: list[Callback] | None = None,
) -> dict[str, Any] | None:  # fmt: skip
    """Train ``net`` on ``fold`` and write ``<models_dir>/<net>.ckpt`` (best val loss), its results to
    ``metrics_path`` (a DVC metric) and its timing to ``record_path`` (a record: it differs on every run,
    so it stays out of the files ``dvc exp show`` and ``dvc metrics diff`` compare).

    Checkpoints of the current run live in ``resume_dir`` (outside DVC's outputs, which DVC deletes
    before a rerun): a killed run resumes from ``last.ckpt`` there when the stage is run again.
    ``callbacks`` are extra Lightning callbacks. Under DDP only the global-zero process writes the
    outputs and returns the results and the timing in one dict (the others return None).
    """
    cfg = train_config(params, net)
    windows = params["windows"][dataset]
    geometry = geometry_of(params["fields"][dataset])
    L.seed_everything(int(cfg["seed"]), workers=True)
    torch.set_num_threads(int(cfg["torch_threads"]))
    data = FieldDataModule(
        dataset=dataset, fold=fold, net=net, data_root=data_root, cfg=cfg,
        held_out_val=params["train"]["held_out_val"].get(dataset, []),
    )  # fmt: skip
    module = MODULES[net](
        params["model"], cfg, geometry.hw, geometry.agent_col_row,
        int(windows["obs_len"]), int(windows["pred_len"]),
        {name: str(models_dir / f"{name}.ckpt") for name in UPSTREAM[net]},
    )  # fmt: skip
    resume_dir.mkdir(parents=True, exist_ok=True)
    monitor = str(cfg["monitor"])  # the validation number that selects the checkpoint
    best = ModelCheckpoint(dirpath=resume_dir, filename="best", monitor=monitor, mode="min", save_top_k=1, enable_version_counter=False)
    last = ModelCheckpoint(dirpath=resume_dir, filename="last", save_top_k=1, enable_version_counter=False)
    if logger:
        rank_zero_only(use_experiment)("train")  # created tagged as model development (docs/mlflow.md)
    mlflow_logger = (
        MLFlowLogger(
            experiment_name="train", run_name=f"{benchmark}/{fold}/{net}", tracking_uri=tracking_uri(),
            tags=run_tags(benchmark=benchmark, fold=fold, net=net, dataset=dataset), log_model=False,
        )  # fmt: skip
        if logger
        else False
    )
    trainer = L.Trainer(
        **params["trainer"],
        max_epochs=int(cfg["max_epochs"]),
        callbacks=[
            best, last, EarlyStopping(monitor=monitor, mode="min", patience=int(cfg["early_stopping_patience"])),
            FieldPictures(), *(callbacks or []),
        ],  # fmt: skip
        logger=mlflow_logger,
        default_root_dir=resume_dir,
        log_every_n_steps=int(cfg["log_every_n_steps"]),
        enable_progress_bar=True,
        enable_model_summary=False,
    )
    if mlflow_logger:
        mlflow_logger.log_hyperparams(flatten({"train": cfg, "model": params["model"][net], "trainer": params["trainer"]}))
    resume = resume_dir / "last.ckpt"
    if resume.is_file():
        print(f"resuming {benchmark}/{fold}/{net} from {resume}")
    start = time.perf_counter()
    trainer.fit(module, datamodule=data, ckpt_path=str(resume) if resume.is_file() else None)
    wall = time.perf_counter() - start
    if not trainer.is_global_zero:
        return None
    export_checkpoint(Path(best.best_model_path), models_dir / f"{net}.ckpt")
    epochs = trainer.current_epoch
    samples = epochs * min(int(cfg["train_samples_per_epoch"]), len(data.datasets["train"]))
    metrics = {
        "monitor": monitor,
        "best_val": round(float(best.best_model_score), 6),  # the monitored number of the kept checkpoint
        "epochs": int(epochs),
        "parameters": module.parameter_count,
        "train_samples": len(data.datasets["train"]),
        "val_samples": min(int(cfg["val_samples"]), len(data.datasets["val"])),
    }
    timing = {"wall_seconds": round(wall, 1), "samples_per_second": round(samples / wall, 1)}
    if mlflow_logger:  # MLflow keeps both: its run pages are where a run's cost is looked up
        mlflow_logger.log_metrics({f"final/{k}": float(v) for k, v in {**metrics, **timing}.items() if isinstance(v, int | float)})
    write_json(metrics, metrics_path)
    write_json(timing, record_path)
    shutil.rmtree(resume_dir)
    return {**metrics, **timing}
