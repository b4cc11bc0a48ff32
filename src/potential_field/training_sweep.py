"""A Hydra multirun job that retrains some of a fold's networks and evaluates them (pipeline/train_sweep.py),
logged as a child run of its sweep's MLflow parent (``evaluation.sweep``). It sits above both training
and evaluation, which it chains."""

from __future__ import annotations

import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from potential_field.data.atomic import write_json
from potential_field.errors import InputError
from potential_field.evaluation.evaluate import evaluate_split
from potential_field.evaluation.sweep import EXPERIMENT, job_metrics, mlflow_write_lock, parent_tags, validation_and_test, write_job_results
from potential_field.models.build import NETWORKS
from potential_field.tracking import flatten, log_run
from potential_field.training.run import train_network

TRAINABLE = (*NETWORKS, "finetune")  # the training order: each network after the ones it reads


def run_training_job(
    params: Mapping[str, Any], fold: str, nets: Sequence[str], methods: Sequence[str], overrides: str, output_dir: Path,
    sweep_dir: Path | None, report_test: bool = False,
) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Retrain ``nets`` of ``fold`` under this job's config, then evaluate ``methods`` with them on the
    fold's validation files (the ones training selects its checkpoints on), and with ``report_test``
    also on its test files. Returns the validation scores: a sweep's objective never sees a test file.

    The job's networks live in ``<output_dir>/models``: a copy of the fold's DVC-trained checkpoints
    (``models/<benchmark>/<fold>``, where present), the ``nets`` among them replaced in training order
    (``finetune`` tunes every variant of ``ablation.variants``), so ``models/`` itself is never written.
    Writes ``metrics.json`` (validation, per method), ``test_metrics.json`` (only with ``report_test``)
    and ``training.json`` (each trained network's best validation number) there, and logs one (child)
    MLflow run per method with them (``val/...``, ``test/...``: ``sweep.job_metrics``), tagged with ``overrides``.
    """
    unknown = sorted(set(nets) - set(TRAINABLE))
    if unknown:
        raise InputError("train_sweep.nets", f"unknown network(s) {', '.join(unknown)} (known: {', '.join(TRAINABLE)})")
    run = params["evaluations"][fold]
    models_dir = output_dir / "models"
    source = Path("models") / run["benchmark"] / fold
    if source.is_dir():
        shutil.copytree(source, models_dir, dirs_exist_ok=True)
    training: dict[str, float] = {}
    for net in (name for name in TRAINABLE if name in nets):
        for variant in params["ablation"]["variants"] if net == "finetune" else [None]:
            name = net if variant is None else f"{net}-{variant}"
            result = train_network(
                net=net, variant=variant, benchmark=run["benchmark"], dataset=run["dataset"], fold=fold, params=params,
                models_dir=models_dir, metrics_path=None, record_path=None, resume_dir=output_dir / ".cache" / name, logger=False,
            )  # fmt: skip
            training[f"train/{name}/best_val"] = float(result["best_val"])
    results, test = validation_and_test(
        lambda split: evaluate_split(
            benchmark=run["benchmark"], fold=fold, dataset=run["dataset"], split=split, params=params, data_root=Path("data"),
            models_dir=models_dir, methods=list(methods),
        ),
        report_test, run["benchmark"], params,
    )  # fmt: skip
    write_json(training, output_dir / "training.json")
    write_job_results(output_dir, results, test)
    job_params = flatten({"train": params["train"], "model": params["model"], "trainer": params["trainer"]}) | {"train_sweep.nets": ",".join(nets)}
    for method, values in results.items():
        metrics, split_tags = job_metrics(values, None if test is None else test[method])
        tags = {"benchmark": run["benchmark"], "fold": fold, "method": method, "overrides": overrides} | split_tags | parent_tags(sweep_dir)
        with mlflow_write_lock():
            log_run(EXPERIMENT, f"{fold}/{method} {overrides}", tags, job_params, metrics | training)
    return results
