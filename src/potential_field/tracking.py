"""MLflow as the dashboard: one SQLite database at the repository root, reachable from DVC queue copies."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

DVC_TEMP_MARKER = f"{os.sep}.dvc{os.sep}tmp{os.sep}exps{os.sep}"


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


def log_run(
    experiment: str, run_name: str, tags: Mapping[str, str], params: Mapping[str, Any], metrics: Mapping[str, float]
) -> str:
    """Record one finished run (params, metrics, tags) and return its id."""
    import mlflow  # slow import, only for stages that log

    mlflow.set_tracking_uri(tracking_uri())
    mlflow.set_experiment(experiment)
    with mlflow.start_run(run_name=run_name, tags=run_tags(**tags)) as run:
        mlflow.log_params(flatten(params))
        mlflow.log_metrics(dict(metrics))
        return run.info.run_id


def log_artifacts(experiment: str, run_name: str, tags: Mapping[str, str], paths: list[Path], folder: str) -> str:
    """Record one run holding the given files (e.g. figures) under ``folder``; returns its id."""
    import mlflow

    mlflow.set_tracking_uri(tracking_uri())
    mlflow.set_experiment(experiment)
    with mlflow.start_run(run_name=run_name, tags=run_tags(**tags)) as run:
        for path in paths:
            mlflow.log_artifact(str(path), artifact_path=folder)
        return run.info.run_id
