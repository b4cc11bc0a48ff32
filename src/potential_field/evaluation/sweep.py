"""Hydra multirun sweeps: one MLflow parent run per sweep, a child run per job, writes serialised.

Two kinds of job: an evaluation-time ablation of the DVC-trained networks (``run_ablation_job``,
pipeline/sweep.py) and a retraining of some of a fold's networks followed by their evaluation
(``potential_field.training_sweep``, pipeline/train_sweep.py). Either runs under any Hydra launcher
(joblib, or submitit on SLURM or local subprocesses: docs/cluster.md).

SQLite allows one writer at a time, so every MLflow write of a sweep job happens under a file lock
beside the database (``<db>.lock``); parallel joblib jobs then queue instead of failing with
"database is locked" or racing the first-use schema migration. Against an ``mlflow server`` there is
no lock: the server serialises the writes (docs/cluster.md).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

from filelock import FileLock
from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from potential_field.data.atomic import write_json
from potential_field.evaluation.evaluate import evaluate_split, reported_split
from potential_field.tracking import evaluation_metrics, flatten, log_run, repository_root, tracking_uri

T = TypeVar("T")  # what one evaluation of a sweep job returns

PARENT_FILE = "mlflow_parent_run_id"
EXPERIMENT = "sweeps"


@contextmanager
def mlflow_write_lock() -> Iterator[None]:
    """Exclusive access to the MLflow database for the duration of the block. A tracking server
    (``http(s)://``) serialises its backend's writes itself, so jobs on other machines need no lock file."""
    uri = tracking_uri()
    if uri.startswith(("http://", "https://")):
        yield
        return
    target = Path(uri.removeprefix("sqlite:///")) if uri.startswith("sqlite:///") else repository_root() / "mlflow.db"
    with FileLock(str(target) + ".lock", timeout=600):
        yield


class MlflowSweepParent(Callback):
    """Creates the sweep's parent run before the jobs start and records its id in the sweep folder."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        import mlflow

        sweep_dir = Path(config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        with mlflow_write_lock():
            mlflow.set_tracking_uri(tracking_uri())
            mlflow.set_experiment(EXPERIMENT)
            with mlflow.start_run(run_name=f"sweep {sweep_dir.name}", tags={"sweep": sweep_dir.name}) as run:
                mlflow.log_param("overrides", " ".join(config.hydra.overrides.task))
        (sweep_dir / PARENT_FILE).write_text(run.info.run_id)


def job_context(cfg: DictConfig) -> tuple[dict[str, Any], Path, Path | None, str]:
    """A Hydra job's resolved params, its output folder, its sweep's folder (None outside a multirun)
    and its command-line overrides."""
    hydra_cfg = HydraConfig.get()
    sweep_dir = Path(hydra_cfg.sweep.dir) if hydra_cfg.mode.name == "MULTIRUN" else None
    return OmegaConf.to_container(cfg, resolve=True), Path(hydra_cfg.runtime.output_dir), sweep_dir, " ".join(hydra_cfg.overrides.task)


def parent_tags(sweep_dir: Path | None) -> dict[str, str]:
    """The tags that nest a job's run under its sweep's parent run (none outside a multirun)."""
    parent = (sweep_dir / PARENT_FILE).read_text().strip() if sweep_dir and (sweep_dir / PARENT_FILE).is_file() else None
    return {"mlflow.parentRunId": parent, "sweep": sweep_dir.name} if parent else {}


def job_metrics(val: Mapping[str, Any], test: Mapping[str, Any] | None) -> tuple[dict[str, float], dict[str, str]]:
    """A sweep job's MLflow metrics and tags for one method: its validation scores (``val/...``, what a
    sweep chooses on) and, only when the job was asked to report them (``report_test``), its test
    scores (``test/...``), tagged ``test_reported=true`` so that a run which shows them stands out."""
    if test is None:
        return evaluation_metrics(val, "val"), {"test_reported": "false"}
    return evaluation_metrics(val, "val") | evaluation_metrics(test, "test"), {"test_reported": "true"}


def validation_and_test(evaluate: Callable[[str], T], report_test: bool, benchmark: str, params: Mapping[str, Any]) -> tuple[T, T | None]:
    """``evaluate(split)`` on validation, and on the benchmark's test split only on request (else None)."""
    return evaluate("val"), (evaluate(reported_split(params, benchmark)) if report_test else None)


def write_job_results(output_dir: Path, val: Mapping[str, Any], test: Mapping[str, Any] | None) -> None:
    """``metrics.json`` (validation: the job's objective) and, when reported, ``test_metrics.json``."""
    write_json(val, output_dir / "metrics.json")
    if test is not None:
        write_json(test, output_dir / "test_metrics.json")


def run_ablation_job(
    params: Mapping[str, Any], fold: str, method: str, output_dir: Path, sweep_dir: Path | None, report_test: bool = False
) -> dict[str, float]:  # fmt: skip
    """Evaluate one ablation on one fold's validation files (and, with ``report_test``, its test files);
    write ``metrics.json`` (and ``test_metrics.json``) there and log a (child) MLflow run. Returns the
    validation scores: the sweep's objective never sees a test file."""
    run = params["evaluations"][fold]
    eval_params = {**params, "eval": {**params["eval"], "methods": [method]}}
    results, test = validation_and_test(
        lambda split: evaluate_split(
            benchmark=run["benchmark"], fold=fold, dataset=run["dataset"], split=split, params=eval_params, data_root=Path("data"),
            models_dir=Path("models") / run["benchmark"] / fold,
        )[method],
        report_test, run["benchmark"], params,
    )  # fmt: skip
    write_job_results(output_dir, results, test)
    metrics, split_tags = job_metrics(results, test)
    tags = {"benchmark": run["benchmark"], "fold": fold, "method": method, "switch": str(params["switch"]["name"])} | split_tags | parent_tags(sweep_dir)
    with mlflow_write_lock():
        log_run(EXPERIMENT, f"{fold}/{params['switch']['name']}", tags, flatten({"eval": eval_params["eval"]}), metrics)
    return results
