"""The MLflow dashboard complete without rerunning the evaluations: the committed metrics as ``evaluate`` runs.

On a fresh clone ``dvc repro`` skips every ``evaluate`` stage (its committed ``metrics/<benchmark>/<fold>.json``
is current), so the database holds the training runs and no evaluation. This logs each fold's committed
metrics, one run per method, named and tagged as the stage names them (``<benchmark>/<fold>/<method>``;
benchmark, fold, method, dataset), plus the commit the file comes from and the metrics' content hash.
A finished run with the same hash, logged here or by the stage itself, counts as present, so a second
call logs nothing. Every file is read and checked before the first run is written. The committed field
measures (``reports/fields.json``) go onto each fold's ``pf`` run as ``fields/...`` metrics, as stage
``fields_report`` logs them. The figure stages' pictures (``docs/figures/{fields,training,predictions}``)
become one ``figures`` run per folder, once per content (the figure stages log nothing). Then every fold whose networks are trained is registered as an MLflow
model, ``models:/potential-field-<fold>/<version>`` (``prediction/mlflow_model.py``; a new version only
when its checkpoints or config changed).

    python -m potential_field.evaluation.dashboard            # log what is missing
    python -m potential_field.evaluation.dashboard --serve    # then start `mlflow ui` on 127.0.0.1
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from potential_field.config import PARAMS_FILE, load_params, run_stage
from potential_field.errors import InputError
from potential_field.paths import read_stage_json
from potential_field.tracking import (
    EVALUATE_EXPERIMENT, HASH_TAG, evaluation_metrics, log_artifacts, log_finished_run, metrics_hash, repository_root,
    tag_all_experiments, tracking_uri, use_experiment,
)  # fmt: skip

SOURCE = "committed_metrics"  # tags.source of the runs logged here (the stage's runs have none)
FIELDS_REPORT = "reports/fields.json"  # stage fields_report's measures, added to the folds' pf runs
# The figure stages' pictures (figures, training_curves, prediction_figures, social_figure), logged here
# rather than by the stages, so that MLflow is no part of those stages' code: docs/figures/<folder>/*.png.
FIGURES_EXPERIMENT, FIGURE_FOLDERS, FIGURES_HASH_TAG = "figures", ("fields", "training", "predictions"), "figures_sha256"


@dataclass(frozen=True)
class EvaluationRecord:
    """One method's committed metrics on one fold, as an ``evaluate`` run logs them."""

    benchmark: str
    fold: str
    method: str
    dataset: str
    metrics: dict[str, float]  # test/<key>, test/<subset>/<key>
    path: str  # the metrics file, relative to the repository
    commit: str  # the last commit that changed it ("+dirty": the working copy differs; "unknown": no git)

    @property
    def content_hash(self) -> str:
        return metrics_hash(self.benchmark, self.fold, self.method, self.metrics)

    @property
    def run_name(self) -> str:
        return f"{self.benchmark}/{self.fold}/{self.method}"

    @property
    def tags(self) -> dict[str, str]:
        return {
            "benchmark": self.benchmark, "fold": self.fold, "method": self.method, "dataset": self.dataset,
            "source": SOURCE, "git_commit": self.commit, "metrics_file": self.path,
        }  # fmt: skip


def check_numbers(path: str, where: str, values: Any) -> None:
    """``values`` is a non-empty ``{metric: number}`` object, or an InputError naming ``where`` in ``path``."""
    if not isinstance(values, dict) or not values:
        raise InputError(path, f"{where}: expected a non-empty object {{metric: number}}")
    for key, value in values.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(path, f"{where}.{key}: expected a number, got {json.dumps(value)}")


def read_committed_json(root: Path, path: str, missing: str = "is missing") -> dict[str, Any]:
    """The JSON mapping a stage wrote at ``root / path`` (`read_stage_json`: a readable regular file of UTF-8
    JSON, one object, bounded nesting), its errors naming ``path`` as the repository has it."""
    try:
        return read_stage_json(root / path, missing)
    except InputError as exc:
        raise InputError(path, exc.reason, exc.line) from None


def read_metrics(root: Path, path: str) -> dict[str, dict[str, Any]]:
    """``{method: {metric: number, "subsets": {subset: {metric: number}}}}`` of an ``evaluate`` output
    (``subsets`` optional), or an InputError naming the file (as ``path``, relative to the repository)."""
    data = read_committed_json(root, path, "missing: restore it from git or run its `evaluate` stage")
    if not data:
        raise InputError(path, "expected a non-empty object {method: {metric: number}}")
    for method, values in data.items():
        check_numbers(path, method, {key: value for key, value in values.items() if key != "subsets"} if isinstance(values, dict) else values)
        subsets = values.get("subsets", {})
        if not isinstance(subsets, dict):
            raise InputError(path, f"{method}.subsets: expected an object {{subset: {{metric: number}}}}")
        for subset, subset_values in subsets.items():
            check_numbers(path, f"{method}.subsets.{subset}", subset_values)
    return data


def git_commit(root: Path, path: str) -> str:
    """The last commit that changed ``path``; ``+dirty`` when the working copy differs from it, ``unknown``
    where git or the history is missing (an export without ``.git``) or the file is not committed."""

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", *args, "--", path], cwd=root, capture_output=True, text=True, check=False)
        except OSError:
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("log", "-1", "--format=%H")
    if not commit:
        return "unknown"
    return commit + ("+dirty" if git("status", "--porcelain") else "")


def committed_records(root: Path, params: Mapping[str, Any]) -> list[EvaluationRecord]:
    """Every method of every evaluation in ``params["evaluations"]`` (the ``evaluate`` stages), read from
    ``metrics/<benchmark>/<fold>.json`` under ``root``."""
    records = []
    for fold, spec in params["evaluations"].items():
        path = f"metrics/{spec['benchmark']}/{fold}.json"
        commit = git_commit(root, path)
        for method, values in read_metrics(root, path).items():
            metrics = evaluation_metrics(values)
            records.append(EvaluationRecord(spec["benchmark"], fold, method, spec["dataset"], metrics, path, commit))
    return records


def present_hashes(experiment_id: str) -> set[str]:
    """Content hashes of the experiment's finished runs: the tag, or for a run logged before the tag
    existed, the hash of its tags and ``test/`` metrics."""
    import mlflow

    hashes = set()
    for run in mlflow.search_runs([experiment_id], filter_string="attributes.status = 'FINISHED'", output_format="list"):
        tags = run.data.tags
        if HASH_TAG in tags:
            hashes.add(tags[HASH_TAG])
        elif {"benchmark", "fold", "method"} <= tags.keys():
            metrics = {key: value for key, value in run.data.metrics.items() if key.startswith("test/")}
            hashes.add(metrics_hash(tags["benchmark"], tags["fold"], tags["method"], metrics))
    return hashes


def log_committed_metrics(root: Path, params: Mapping[str, Any]) -> list[str]:
    """Log every committed evaluation the ``evaluate`` experiment does not hold yet, and tag every
    experiment of the database as model development. Returns the ids of the new runs."""
    from mlflow import MlflowClient

    records = committed_records(root, params)  # all read and checked before anything is written
    experiment_id = use_experiment(EVALUATE_EXPERIMENT)
    tag_all_experiments()
    client = MlflowClient(tracking_uri())
    present = present_hashes(experiment_id)
    logged = []
    for record in records:
        if record.content_hash in present:
            continue
        logged.append(log_finished_run(client, experiment_id, record.run_name, record.tags, record.metrics, record.content_hash))
        present.add(record.content_hash)
    log_committed_field_measures(root, params, records)
    return logged


def log_committed_field_measures(root: Path, params: Mapping[str, Any], records: list[EvaluationRecord]) -> list[str]:
    """The committed ``reports/fields.json`` (stage ``fields_report``) as ``fields/...`` metrics of each
    fold's ``pf`` run (of ``records``, the committed evaluations), where that run has none yet; nothing
    without the file. Returns the runs' ids."""
    from potential_field.evaluation.fields_tables import log_field_metrics, scalar_metrics

    if not (root / FIELDS_REPORT).exists():
        return []
    report = read_committed_json(root, FIELDS_REPORT)
    for benchmark, folds in report.items():
        if not isinstance(folds, dict):
            raise InputError(FIELDS_REPORT, f"{benchmark} is {json.dumps(folds)[:40]}, not a mapping of folds to their field measures "
                             "(written by stage fields_report; rerun it: dvc repro fields_report)")  # fmt: skip
    ids = []
    for record in records:
        measures = report.get(record.benchmark, {}).get(record.fold)
        if record.method == "pf" and isinstance(measures, dict):
            ids.append(log_field_metrics(record.benchmark, record.fold, record.dataset, record.metrics, scalar_metrics(measures), only_missing=True))
    return ids


def figures_hash(root: Path, files: list[Path]) -> str:
    """SHA-256 of the pictures' names (relative to ``root``) and bytes."""
    digest = hashlib.sha256()
    for path in files:
        digest.update(str(path.relative_to(root)).encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def log_committed_figures(root: Path) -> list[str]:
    """Each folder of ``FIGURE_FOLDERS`` (``docs/figures/<folder>/*.png`` under ``root``) as one run of the
    ``figures`` experiment holding its pictures, named after the folder and tagged ``source``,
    ``git_commit`` and a hash of the pictures; a finished run with that hash counts as present (a run
    killed while logging is still RUNNING). A folder without pictures is skipped. Returns the new runs' ids."""
    import mlflow

    experiment_id = use_experiment(FIGURES_EXPERIMENT)
    logged = []
    for folder in FIGURE_FOLDERS:
        files = sorted((root / "docs" / "figures" / folder).glob("*.png"))
        if not files:
            continue
        content = figures_hash(root, files)
        found = mlflow.search_runs([experiment_id], filter_string=f"tags.{FIGURES_HASH_TAG} = '{content}' and attributes.status = 'FINISHED'",
                                   max_results=1, output_format="list")  # fmt: skip
        if found:
            continue
        tags = {"source": "committed_figures", "git_commit": git_commit(root, f"docs/figures/{folder}"), FIGURES_HASH_TAG: content}
        logged.append(log_artifacts(FIGURES_EXPERIMENT, folder, tags, files, folder))
    return logged


def runs_table_url(port: int, experiment_id: str) -> str:
    """The experiment's runs table. MLflow 3.18's UI picks its view from the sidebar's GenAI / Model
    training switch (GenAI until a user flips it), not from the experiment's kind tag; the
    ``workflowType`` parameter selects the model-training side for this link."""
    return f"http://127.0.0.1:{port}/#/experiments/{experiment_id}/runs?workflowType=machine_learning"


def port(text: str) -> int:
    """A TCP port number for ``--port``."""
    value = int(text) if text.isdigit() else -1
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port number 1-65535, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> None:
    from potential_field.prediction.mlflow_model import register_folds  # MLflow and torch: slow imports

    parser = argparse.ArgumentParser(description="Log the committed metrics/ into MLflow's `evaluate` experiment "
                                     "(what is missing only); optionally start the UI.")  # fmt: skip
    parser.add_argument("--serve", action="store_true", help="then run `mlflow ui` on 127.0.0.1 (until Ctrl-C)")
    parser.add_argument("--port", type=port, default=5000, help="the UI's port (default 5000)")
    args = parser.parse_args(argv)
    root = repository_root()
    params = load_params(root / PARAMS_FILE)
    logged = log_committed_metrics(root, params)
    uri = tracking_uri()
    print(f"dashboard: {len(logged)} evaluate run(s) logged from metrics/ into {uri}")
    print(f"dashboard: {len(log_committed_figures(root))} figures run(s) logged from docs/figures/")
    register_folds(params, root / "models")  # each trained fold as a registered model (a changed one only)
    if args.serve:
        print(f"dashboard: open {runs_table_url(args.port, use_experiment(EVALUATE_EXPERIMENT))}", flush=True)
        command = [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri, "--host", "127.0.0.1", "--port", str(args.port)]
        os.execv(sys.executable, command)


if __name__ == "__main__":
    run_stage(main)
