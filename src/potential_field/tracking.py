"""MLflow as the dashboard: one SQLite database at the repository root, reachable from DVC queue copies.

Every experiment is tagged ``mlflow.experimentKind = custom_model_development`` (model training, not a
GenAI app: the kind MLflow's experiment-type selector records). MLflow 3.18's UI itself picks its view
from the sidebar's GenAI / Model training switch, so the links the dashboard prints also select the
model-training side (see evaluation/dashboard.py). Evaluation runs carry a content hash of their
metrics, so runs logged from the committed ``metrics/`` files and runs the ``evaluate`` stage logged
agree on what is already in the dashboard.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

DVC_TEMP_MARKER = f"{os.sep}.dvc{os.sep}tmp{os.sep}exps{os.sep}"
KIND_TAG, MODEL_DEVELOPMENT = "mlflow.experimentKind", "custom_model_development"
EVALUATE_EXPERIMENT = "evaluate"
HASH_TAG = "metrics_sha256"


def repository_root(cwd: Path | None = None) -> Path:
    """The repository a stage runs for, also when DVC runs it in a queued copy under ``.dvc/tmp/exps``."""
    here = (cwd or Path.cwd()).resolve()
    text = str(here)
    if DVC_TEMP_MARKER in text:
        return Path(text.split(DVC_TEMP_MARKER, 1)[0])
    return here


def tracking_uri() -> str:
    """``$MLFLOW_TRACKING_URI`` if set, else an absolute ``sqlite:///<repo>/mlflow.db``."""
    return os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{repository_root() / 'mlflow.db'}"


def flatten(params: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested config -> ``{"a.b.c": value}`` for MLflow params."""
    flat: dict[str, Any] = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def run_tags(**tags: str) -> dict[str, str]:
    """Tags for a run, plus the DVC experiment name when DVC runs the stage inside an experiment."""
    experiment = os.environ.get("DVC_EXP_NAME")
    return {**tags, **({"dvc_exp": experiment} if experiment else {})}


def use_experiment(name: str) -> str:
    """Make ``name`` the active experiment (created if missing), tagged as model development; its id."""
    import mlflow  # slow import, only for stages that log
    from mlflow.exceptions import MlflowException

    mlflow.set_tracking_uri(tracking_uri())
    experiment = mlflow.set_experiment(name)
    # MLflow 3.18 returns without making the experiment active when another process created it a moment
    # before (set_experiment's RESOURCE_ALREADY_EXISTS path): the runs would go to the default experiment.
    # Setting it by id always activates it.
    mlflow.set_experiment(experiment_id=experiment.experiment_id)
    if KIND_TAG not in experiment.tags:
        client = mlflow.MlflowClient()
        try:
            client.set_experiment_tag(experiment.experiment_id, KIND_TAG, MODEL_DEVELOPMENT)
        except MlflowException:  # another process creating the experiment at the same time may have tagged it first
            if KIND_TAG not in client.get_experiment(experiment.experiment_id).tags:
                raise
    return experiment.experiment_id


def tag_all_experiments() -> list[str]:
    """Tag every experiment of the database that has no kind yet (e.g. ``train``, which Lightning's
    logger creates); a kind someone set is kept. Returns the names tagged now."""
    import mlflow

    mlflow.set_tracking_uri(tracking_uri())
    client = mlflow.MlflowClient()
    untagged = [e for e in mlflow.search_experiments() if KIND_TAG not in e.tags]
    for experiment in untagged:
        client.set_experiment_tag(experiment.experiment_id, KIND_TAG, MODEL_DEVELOPMENT)
    return [e.name for e in untagged]


def evaluation_metrics(values: Mapping[str, Any], split: str = "test") -> dict[str, float]:
    """One method's metrics as the ``evaluate`` runs log them: ``test/<key>``, and an interaction
    subset's ``test/<subset>/<key>`` (``values["subsets"]``); ``@`` as ``_at_`` (MLflow names).
    ``split`` names the prefix: ``val`` for the sweeps' validation scores."""
    named = {"": {key: value for key, value in values.items() if key != "subsets"},
             **{f"{subset}/": metrics for subset, metrics in values.get("subsets", {}).items()}}  # fmt: skip
    return {f"{split}/{prefix}{key.replace('@', '_at_')}": float(value) for prefix, metrics in named.items() for key, value in metrics.items()}


def metrics_hash(benchmark: str, fold: str, method: str, metrics: Mapping[str, float]) -> str:
    """SHA-256 of one evaluation (which fold and method, and its logged ``test/...`` metrics as floats):
    the same for the stage's values, the JSON it wrote, and the metrics an MLflow run holds."""
    content = {"benchmark": benchmark, "fold": fold, "method": method, "metrics": {k: float(v) for k, v in metrics.items()}}
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def log_finished_run(client: Any, experiment_id: str, run_name: str, tags: Mapping[str, str], metrics: Mapping[str, float], content_hash: str) -> str:
    """One finished ``evaluate`` run of ``metrics``; returns its id. The metrics and the content hash go
    in one batch: a run killed before it has no hash and does not count as present."""
    from mlflow.entities import Metric, RunTag

    run = client.create_run(experiment_id, run_name=run_name, tags=dict(tags))
    now = int(time.time() * 1000)
    client.log_batch(run.info.run_id, metrics=[Metric(key, value, now, 0) for key, value in metrics.items()], tags=[RunTag(HASH_TAG, content_hash)])
    client.set_terminated(run.info.run_id)
    return run.info.run_id


def log_run(
    experiment: str, run_name: str, tags: Mapping[str, str], params: Mapping[str, Any], metrics: Mapping[str, float]
) -> str:
    """Record one finished run (params, metrics, tags) and return its id."""
    import mlflow

    use_experiment(experiment)
    with mlflow.start_run(run_name=run_name, tags=run_tags(**tags)) as run:
        mlflow.log_params(flatten(params))
        mlflow.log_metrics(dict(metrics))
        return run.info.run_id


def log_artifacts(experiment: str, run_name: str, tags: Mapping[str, str], paths: list[Path], folder: str) -> str:
    """Record one run holding the given files (e.g. figures) under ``folder``; returns its id."""
    import mlflow

    use_experiment(experiment)
    with mlflow.start_run(run_name=run_name, tags=run_tags(**tags)) as run:
        for path in paths:
            mlflow.log_artifact(str(path), artifact_path=folder)
        return run.info.run_id
