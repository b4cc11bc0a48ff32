"""The data pipeline on the bundled data (ingest -> windows -> label -> neighbours -> patches -> figures,
every dataset), in a temporary copy, reproduces the committed field figures byte for byte and dvc.lock's
output hashes (slow); the set of those stages is asserted, so a renamed or dropped stage fails instead of
being skipped.

Training (about an hour at the default profile) and what depends on it are left out here; their
determinism is tested on the tiny project (tests/test_training.py, tests/test_pipeline_e2e.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from conftest import REPO
from test_pipeline_e2e import dvc

COPIED = ("dvc.yaml", "params.yaml", "pipeline", "src", "data/raw")
PER_DATASET_STAGES = {"ingest", "windows", "label", "neighbours", "patches"}  # before training, one per dataset


def project_copy(tmp_path: Path) -> Path:
    """A DVC project in ``tmp_path`` holding the repository's pipeline, code, params and raw data."""
    project = tmp_path / "project"
    for name in COPIED:
        source, target = REPO / name, project / name
        target.parent.mkdir(parents=True, exist_ok=True)
        (shutil.copytree if source.is_dir() else shutil.copy)(source, target)
    dvc(project, "init", "--no-scm", "-q")
    return project


def data_stages() -> set[str]:
    """dvc.yaml's stages over ``${datasets}``, one per dataset of params.yaml, and ``figures``."""
    stages = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    per_dataset = {name for name, stage in stages.items() if stage.get("foreach") == "${datasets}"}
    assert per_dataset == PER_DATASET_STAGES, f"dvc.yaml's per-dataset stages are {sorted(per_dataset)}"
    assert "figures" in stages
    datasets = yaml.safe_load((REPO / "params.yaml").read_text())["datasets"]
    return {f"{name}@{dataset}" for name in per_dataset for dataset in datasets} | {"figures"}


def output_hashes(lock_entry: dict) -> dict[str, str]:
    """A stage's output hashes; the per-stage timing records (records/) differ by nature."""
    return {o["path"]: o["md5"] for o in lock_entry.get("outs", []) if not o["path"].startswith("records/")}


def test_the_committed_lock_holds_every_data_stage() -> None:
    locked = yaml.safe_load((REPO / "dvc.lock").read_text())["stages"]
    expected = data_stages()
    assert len(expected) == 5 * 3 + 1  # three built-in datasets
    assert expected <= set(locked), sorted(expected - set(locked))
    assert all(output_hashes(locked[stage]) for stage in expected)


@pytest.mark.slow
def test_data_pipeline_reproduces_committed_outputs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    project = project_copy(tmp_path)
    expected = data_stages()
    dvc(project, "repro", *sorted(expected))  # every data stage, neighbours too (figures does not need it)
    committed = sorted(p.relative_to(REPO) for p in (REPO / "docs/figures/fields").glob("*.png"))
    assert committed, "the field figures are committed"
    for relative in committed:
        assert (project / relative).read_bytes() == (REPO / relative).read_bytes(), relative
    ours, theirs = (yaml.safe_load((root / "dvc.lock").read_text())["stages"] for root in (project, REPO))
    assert set(ours) == expected, sorted(set(ours) ^ expected)
    for stage in sorted(expected):
        assert output_hashes(ours[stage]), stage
        assert output_hashes(ours[stage]) == output_hashes(theirs[stage]), stage
