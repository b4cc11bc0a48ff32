"""Training one network on one fold: Trainer, callbacks, MLflow logger, resume, metrics and timing JSON."""

from __future__ import annotations

import hashlib
import io
import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import lightning as L
import matplotlib.pyplot as plt
import torch
from lightning.pytorch.callbacks import Callback, EarlyStopping, ModelCheckpoint, WeightAveraging
from lightning.pytorch.loggers import MLFlowLogger
from lightning.pytorch.utilities import rank_zero_only
from torch.optim.swa_utils import get_ema_multi_avg_fn

from potential_field.data.atomic import atomic_path, write_json
from potential_field.geometry.frames import geometry_of
from potential_field.data.schema import SORT_KEYS, TRAJECTORY_SCHEMA
from potential_field.models.build import MODES, NETWORKS, PROVENANCE_KEYS, UPSTREAM
from potential_field.optional_keys import optional
from potential_field.paths import read_stage_table
from potential_field.samples.time_scaled import copy_settings, training_copies
from potential_field.tracking import flatten, run_tags, tracking_uri, use_experiment
from potential_field.training.data import FieldDataModule
from potential_field.training.finetune import FinetuneModule
from potential_field.training.modules import MODULES
from potential_field.training.resume import remove_resume_state, resumable_checkpoint, resume_key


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


HASHED_COLUMNS = ("source_file", "frame", "agent_id", "x", "y")  # a trajectory row as training_data_hash reads it
TIMING = ("wall_seconds", "validation_seconds", "samples_per_second")  # a run's cost: its record, never its results


class ValidationClock(Callback):
    """Seconds a fit spends in its validation loops (the sanity check included), summed: what the
    validation of every epoch costs next to the training (Lightning's ``Timer`` keeps only a stage's
    last interval, not their sum)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._started = 0.0

    def on_validation_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self._started = time.perf_counter()

    def on_validation_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.seconds += time.perf_counter() - self._started


class EpochHistory(Callback):
    """One entry per finished epoch: the epoch's mean training loss and every validation number.

    Kept in the checkpoints (``state_dict``), so a resumed run's history is the uninterrupted one's.
    """

    def __init__(self) -> None:
        self.history: list[dict[str, float | int]] = []

    def on_train_epoch_end(self, trainer: L.Trainer, module) -> None:
        logged = trainer.callback_metrics
        entry: dict[str, float | int] = {"epoch": int(trainer.current_epoch)}
        if "train/loss_epoch" in logged:
            entry["train/loss"] = round(float(logged["train/loss_epoch"]), 6)
        entry |= {name: round(float(value), 6) for name, value in sorted(logged.items()) if name.startswith("val/")}
        self.history = [e for e in self.history if e["epoch"] != entry["epoch"]] + [entry]

    def state_dict(self) -> dict[str, Any]:
        return {"history": self.history}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.history = list(state_dict["history"])


class ExponentialAveraging(WeightAveraging):
    """Lightning's weight averaging with an exponential moving average, updated after every step.

    Lightning's own ``EMAWeightAveraging`` averages element by element (``decay·a + (1 − decay)·w``),
    which moves a frozen weight by rounding; torch's multi-tensor EMA is a ``lerp``, which leaves the
    frozen upstream networks (part of the module, equal in the model and the average) bit-exact."""

    def __init__(self, decay: float) -> None:
        super().__init__(use_buffers=True, multi_avg_fn=get_ema_multi_avg_fn(decay))


def weight_averaging(cfg: Mapping[str, Any]) -> list[Callback]:
    """The averaging callback of ``ema_decay`` (none where it is absent or null)."""
    decay = optional(cfg, "train.common", "ema_decay")
    return [] if decay is None else [ExponentialAveraging(float(decay))]


def final_choice(
    candidates: Mapping[str, Any], module: L.LightningModule, data: FieldDataModule, trainer_settings: Mapping[str, Any], monitor: str
) -> tuple[Path, float, int, dict[str, float]]:  # fmt: skip
    """The candidate checkpoint (path: its score on the epochs' subset) with the lowest ``monitor`` on
    all ``val_samples``, the first epoch of ties: its path, score and epoch, and every candidate's
    score by epoch. Only the monitor is computed (`NetworkModule.scored_only`). Scored by a
    bare trainer: no averaging callback, so each checkpoint's weights (the averaged ones, if averaging)
    are validated as saved. Leaves ``module`` with the last candidate's weights."""
    scorer = L.Trainer(**trainer_settings, logger=False, enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False)
    scored: list[tuple[float, int, Path]] = []
    module.scored_only = monitor  # the choice reads the monitor alone: the other validation numbers are not computed
    try:
        for path in map(Path, candidates):
            checkpoint = torch.load(path, map_location="cpu", weights_only=True)
            module.load_state_dict(checkpoint["state_dict"])  # loaded by hand: Lightning's ckpt_path would also restore the fit's loops
            epoch = int(checkpoint["epoch"])
            result = scorer.validate(module, dataloaders=data.full_val_dataloader(), verbose=False)
            scored.append((round(float(result[0][monitor]), 6), epoch, path))
    finally:
        module.scored_only = None
    score, epoch, path = min(scored)
    return path, score, epoch, {str(epoch): value for value, epoch, _ in sorted(scored, key=lambda entry: entry[1])}


def best_epoch(history: list[dict[str, float | int]], monitor: str) -> int:
    """The first epoch with the lowest monitored value (ModelCheckpoint keeps the first of ties)."""
    scored = [(float(e[monitor]), int(e["epoch"])) for e in history if monitor in e]
    if not scored:
        raise ValueError(f"no epoch logged {monitor!r}")
    return min(scored)[1]


def training_data_hash(trajectories: Path, files: Mapping[str, list[str]]) -> str:
    """SHA-256 of the trajectory rows a fold's networks learn from: its train and val files' rows (file,
    frame, agent and position, in the table's sort order), so that a checkpoint names its data."""
    chosen = sorted({name for split in ("train", "val") for name in files[split]})
    table = read_stage_table(trajectories, TRAJECTORY_SCHEMA, columns=list(HASHED_COLUMNS), filters=[("source_file", "in", chosen)])
    table = table.sort_by(SORT_KEYS)
    digest = hashlib.sha256(json.dumps(chosen).encode())
    digest.update("\0".join(table["source_file"].to_pylist()).encode())
    for column in HASHED_COLUMNS[1:]:
        digest.update(table[column].to_numpy().tobytes())
    return digest.hexdigest()


def export_checkpoint(source: Path, target: Path, provenance: Mapping[str, str], keep_prefix: str = "") -> None:
    """The best checkpoint without trainer state (no optimizer, loops or machine paths), written atomically,
    with its ``provenance`` (`models.build.PROVENANCE_KEYS`: whose networks these are, checked by
    `models.build.load_network`); only the weights whose names start with ``keep_prefix`` (fine-tuning
    drops its frozen copies)."""
    checkpoint = torch.load(source, map_location="cpu", weights_only=True)
    slim = {
        "state_dict": {k: v for k, v in checkpoint["state_dict"].items() if k.startswith(keep_prefix)},
        "hyper_parameters": dict(checkpoint["hyper_parameters"]),
        "epoch": checkpoint["epoch"],
        "global_step": checkpoint["global_step"],
        "provenance": {key: str(provenance[key]) for key in PROVENANCE_KEYS},
    }
    buffer = io.BytesIO()  # saved to memory: the archive then has a fixed inner name, so equal weights give equal bytes
    torch.save(slim, buffer)
    with atomic_path(target) as tmp:
        tmp.write_bytes(buffer.getvalue())


def train_config(params: Mapping[str, Any], net: str) -> dict[str, Any]:
    """The flat training settings of one network (or of ``finetune``): common, its own, and its profile budget."""
    train = params["train"]
    budget = {key: value for key, value in train["budget"][net].items() if value is not None}  # a budget's patience overrides common's
    return {**train["common"], **train[net], **budget}


def upstream_of(net: str) -> tuple[str, ...]:
    """The trained networks a training run loads: its frozen inputs, or (fine-tuning) all five."""
    return NETWORKS if net == "finetune" else UPSTREAM[net]


def train_network(
    *, net: str, benchmark: str, dataset: str, fold: str, params: Mapping[str, Any],
    models_dir: Path, metrics_path: Path | None, record_path: Path | None, resume_dir: Path, data_root: Path = Path("data"),
    logger: bool = True, callbacks: list[Callback] | None = None, variant: str | None = None,
) -> dict[str, Any] | None:  # fmt: skip
    """Train ``net`` on ``fold`` and write ``<models_dir>/<net>.ckpt`` (the best monitored validation
    number; with ``val_epoch_samples``, the best on all val samples of the epochs best on that subset:
    ``final_choice``), its results to ``metrics_path`` (a DVC metric: the per-epoch ``history`` and the
    ``best_epoch`` among them) and its timing to ``record_path`` (a record: it differs on every run,
    so it stays out of the files ``dvc exp show`` and ``dvc metrics diff`` compare). Either path may
    be None (the caller writes the returned dict). ``net="finetune"`` tunes ``variant`` (a key of
    ``training.finetune.VARIANTS``) end to end from the stage-wise networks in ``models_dir`` and
    writes ``<models_dir>/finetuned/<variant>.ckpt``.

    Checkpoints of the current run live in ``resume_dir`` (outside DVC's outputs, which DVC deletes
    before a rerun): a killed run resumes from ``last.ckpt`` there when the stage is run again, if
    its config and inputs are still those of the checkpoint (``training.resume``), else starts afresh.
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
    time_scales = [float(factor) for factor in optional(cfg, "train.common", "time_scales")]
    if time_scales and net != "env":
        data.add_time_scaled(training_copies(dataset=dataset, files=data.files["train"], factors=time_scales, params=params, data_root=data_root))
    # A stage-wise network is built from, and records, its model sections without the learned modes,
    # which only fine-tuning trains: model.modes is no input of the train stages (dvc.yaml).
    model = params["model"] if net == "finetune" else {name: section for name, section in params["model"].items() if name != MODES}
    module_args = (
        model, cfg, geometry.hw, geometry.agent_col_row, int(windows["obs_len"]), int(windows["pred_len"]),
        {name: str(models_dir / f"{name}.ckpt") for name in upstream_of(net)}, geometry.metres_per_cell,
    )  # fmt: skip
    if net == "finetune":
        module: L.LightningModule = FinetuneModule(*module_args, variant=str(variant))
        target, keep = models_dir / "finetuned" / f"{variant}.ckpt", "net."
    else:
        module, target, keep = MODULES[net](*module_args), models_dir / f"{net}.ckpt", ""
    run_name = f"{benchmark}/{fold}/{net}" + (f"/{variant}" if variant else "")
    model_cfg = params["model"] if net == "finetune" else params["model"][net]
    settings = {
        "train": cfg, "model": model_cfg, "trainer": params["trainer"], "windows": windows, "fields": params["fields"][dataset],
        "variant": variant, "files": data.files,
    }  # fmt: skip
    inputs = data.input_dirs() | {f"upstream/{name}": models_dir / f"{name}.ckpt" for name in upstream_of(net)}
    if data.time_scaled_roots:  # the copies are rebuilt from these, with these settings
        settings["time_scaled"] = copy_settings(params, dataset)
        inputs["trajectories"] = data_root / "trajectories" / f"{dataset}.parquet"
    resume = resumable_checkpoint(resume_dir, resume_key(settings, inputs), run_name, writer=rank_zero_only.rank == 0)
    resume_dir.mkdir(parents=True, exist_ok=True)
    history, validation_clock = EpochHistory(), ValidationClock()
    monitor = str(cfg["monitor"])  # the validation number that selects the checkpoint
    rescored = optional(cfg, "train.common", "val_epoch_samples") is not None  # epochs ranked on a subset, the final choice on all val_samples
    best = ModelCheckpoint(
        dirpath=resume_dir, filename="best-{epoch}" if rescored else "best", monitor=monitor, mode="min",
        save_top_k=int(optional(cfg, "train.common", "final_candidates")) if rescored else 1, enable_version_counter=False,
    )  # fmt: skip
    last = ModelCheckpoint(dirpath=resume_dir, filename="last", save_top_k=1, enable_version_counter=False)
    if logger:
        rank_zero_only(use_experiment)("train")  # created tagged as model development (docs/mlflow.md)
    mlflow_logger = (
        MLFlowLogger(
            experiment_name="train", run_name=run_name,
            tracking_uri=tracking_uri(), tags=run_tags(benchmark=benchmark, fold=fold, net=net, dataset=dataset, variant=variant or ""),
            log_model=False,
        )  # fmt: skip
        if logger and rank_zero_only.rank == 0  # one logger: ranks starting at once would race a new database's setup
        else False
    )
    trainer = L.Trainer(
        **params["trainer"],
        max_epochs=int(cfg["max_epochs"]),
        callbacks=[
            best, last, EarlyStopping(monitor=monitor, mode="min", patience=int(cfg["early_stopping_patience"])),
            history, validation_clock, FieldPictures(), *weight_averaging(cfg), *(callbacks or []),
        ],  # fmt: skip
        logger=mlflow_logger,
        default_root_dir=resume_dir,
        log_every_n_steps=int(cfg["log_every_n_steps"]),
        enable_progress_bar=True,
        enable_model_summary=False,
    )
    if mlflow_logger:
        mlflow_logger.log_hyperparams(flatten({"train": cfg, "model": model_cfg, "trainer": params["trainer"]}))
    start = time.perf_counter()
    trainer.fit(module, datamodule=data, ckpt_path=None if resume is None else str(resume), weights_only=True)
    kept, kept_score, kept_epoch, final_scores = Path(best.best_model_path), float(best.best_model_score), None, None
    if rescored:  # every rank: the scorer's validation is collective under DDP
        choice_start = time.perf_counter()
        kept, kept_score, kept_epoch, final_scores = final_choice(best.best_k_models, module, data, params["trainer"], monitor)
        validation_clock.seconds += time.perf_counter() - choice_start
    wall = time.perf_counter() - start
    results: dict[str, Any] | None = None
    if trainer.is_global_zero:
        provenance = {"benchmark": benchmark, "dataset": dataset, "fold": fold, "net": net, "variant": variant or "",
                      "training_data": training_data_hash(data_root / "trajectories" / f"{dataset}.parquet", data.files)}  # fmt: skip
        export_checkpoint(kept, target, provenance, keep)
        epochs = trainer.current_epoch
        samples = epochs * min(int(cfg["train_samples_per_epoch"]), len(data.datasets["train"]))
        metrics = {
            "monitor": monitor,
            "best_val": round(kept_score, 6),  # the monitored number of the kept checkpoint (on all val_samples)
            "best_epoch": best_epoch(history.history, monitor) if kept_epoch is None else kept_epoch,
            "epochs": int(epochs),
            "parameters": module.parameter_count,
            "train_samples": len(data.datasets["train"]),
            "val_samples": len(data.full_val_dataloader().sampler),
            "history": history.history,
        }
        if final_scores is not None:  # the epochs' subset, and each candidate's score on all val_samples
            metrics |= {"val_epoch_samples": len(data.val_dataloader().sampler), "final_scores": final_scores}
        timing = {"wall_seconds": round(wall, 1), "validation_seconds": round(validation_clock.seconds, 1), "samples_per_second": round(samples / wall, 1)}
        print(f"{run_name}: {wall:.0f} s, of which validation {validation_clock.seconds:.0f} s")
        results = {**metrics, **timing}
        if mlflow_logger:  # MLflow keeps both: its run pages are where a run's cost is looked up
            mlflow_logger.log_metrics({f"final/{k}": float(v) for k, v in results.items() if isinstance(v, int | float)})
        if metrics_path is not None:
            write_json(metrics, metrics_path)
        if record_path is not None:
            write_json(timing, record_path)
        remove_resume_state(resume_dir)
    # Under DDP the other ranks wait here for rank zero's checkpoint: the fold's next network loads it
    # as a frozen input (UPSTREAM), and a rank that went on at once found it missing. One process: no-op.
    trainer.strategy.barrier("outputs written")
    return results
