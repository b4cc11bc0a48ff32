"""The sweep jobs tune on validation: their objective is computed on the fold's validation files only,
and test scores appear only on request, logged apart (``test/...``, tagged ``test_reported``)."""

from __future__ import annotations

import json
from pathlib import Path

import mlflow
import pytest

from potential_field.errors import InputError
from potential_field.evaluation import evaluate
from potential_field.evaluation.evaluate import evaluate_split, split_files
from potential_field.evaluation.sweep import run_ablation_job
from potential_field.samples.folds import fold_files
from potential_field.training_sweep import run_training_job

SPLITS = Path("data/trajectories/eth_ucy_splits.json")


@pytest.fixture
def files_read(monkeypatch: pytest.MonkeyPatch) -> list[list[str]]:
    """The source files of every evaluation's targets, in call order."""
    read: list[list[str]] = []
    load = evaluate.load_fold_targets

    def recording(windows_path: Path, source_files: list[str], *args):
        read.append(sorted(source_files))
        return load(windows_path, source_files, *args)

    monkeypatch.setattr(evaluate, "load_fold_targets", recording)
    return read


def _scores(params: dict, split: str) -> dict:
    return evaluate_split(benchmark="eth_ucy", fold="eth", dataset="eth_ucy", split=split, params=params, data_root=Path("data"),
                          models_dir=Path("models/eth_ucy/eth"), methods=["cvm"])["cvm"]  # fmt: skip


def _sweep_runs() -> list:
    return mlflow.search_runs(experiment_names=["sweeps"], output_format="list")


def test_the_training_sweep_objective_is_the_validation_score(tensors: dict, files_read: list, tmp_path: Path) -> None:
    val_files, test_files = fold_files(SPLITS, "eth")["val"], json.loads(SPLITS.read_text())["eth"]["test"]
    assert not set(val_files) & set(test_files)
    results = run_training_job(tensors, "eth", [], ["cvm"], "lr=x", tmp_path / "job", None)
    assert files_read == [val_files]  # the job read the validation files, and no test file
    val, test = _scores(tensors, "val"), _scores(tensors, "test")
    assert results["cvm"] == val and val["ADE"] != test["ADE"]  # the objective is the validation score, which differs from test
    assert json.loads((tmp_path / "job" / "metrics.json").read_text())["cvm"] == val
    assert not (tmp_path / "job" / "test_metrics.json").exists()
    (run,) = _sweep_runs()
    assert run.data.metrics["val/ADE"] == val["ADE"] and not any(key.startswith("test/") for key in run.data.metrics)
    assert run.data.tags["test_reported"] == "false"


def test_test_scores_only_on_request_and_never_as_the_objective(tensors: dict, files_read: list, tmp_path: Path) -> None:
    val, test = _scores(tensors, "val"), _scores(tensors, "test")
    files_read.clear()
    results = run_training_job(tensors, "eth", [], ["cvm"], "", tmp_path / "job", None, report_test=True)
    assert results["cvm"] == val  # still the validation score
    assert files_read == [fold_files(SPLITS, "eth")["val"], sorted(json.loads(SPLITS.read_text())["eth"]["test"])]
    assert json.loads((tmp_path / "job" / "test_metrics.json").read_text())["cvm"] == test
    (run,) = _sweep_runs()
    assert run.data.metrics["val/ADE"] == val["ADE"] and run.data.metrics["test/ADE"] == test["ADE"]
    assert run.data.tags["test_reported"] == "true"


def test_the_ablation_sweep_objective_is_the_validation_score(tensors: dict, files_read: list, tmp_path: Path) -> None:
    params = tensors | {"switch": {"name": "cvm", "method": "cvm"}}
    results = run_ablation_job(params, "eth", "cvm", tmp_path / "job", None)
    assert files_read == [fold_files(SPLITS, "eth")["val"]]
    assert results == _scores(tensors, "val") != _scores(tensors, "test")
    (run,) = _sweep_runs()
    assert run.data.metrics["val/ADE"] == results["ADE"] and run.data.tags["test_reported"] == "false"


def test_sdd_trajnet_validates_on_its_held_out_training_videos(tensors: dict) -> None:
    """TrajNet has no validation files: ``train.held_out_val`` (the videos training selects on) is its
    validation split, as in training."""
    held_out = tensors["train"]["held_out_val"]["sdd_trajnet"]
    splits = Path("data/trajectories/sdd_trajnet_splits.json")
    assert split_files(splits, "trajnet", "val", held_out) == held_out == fold_files(splits, "trajnet", held_out)["val"]
    scores = evaluate_split(benchmark="sdd", fold="trajnet", dataset="sdd_trajnet", split="val", params=tensors, data_root=Path("data"),
                            models_dir=Path("models"), methods=["cvm"])["cvm"]  # fmt: skip
    assert scores["targets"] > 0
    with pytest.raises(InputError, match=r"fold 'trajnet' has no 'bogus' split"):
        split_files(splits, "trajnet", "bogus", held_out)


def test_the_networks_score_on_the_validation_files(trained_fold: dict, files_read: list, tmp_path: Path) -> None:
    """A potential-field method on the validation split: its labelled targets are the windows' targets there too."""
    params = trained_fold | {"switch": {"name": "full", "method": "pf_stagewise"}}
    results = run_ablation_job(params, "eth", "pf_stagewise", tmp_path / "job", None, report_test=True)
    assert files_read == [fold_files(SPLITS, "eth")["val"], sorted(json.loads(SPLITS.read_text())["eth"]["test"])]
    test = json.loads((tmp_path / "job" / "test_metrics.json").read_text())
    assert results["targets"] > 0 and results["ADE"] > 0 and results["ADE"] != test["ADE"]
