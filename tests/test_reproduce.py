"""Slow: the data pipeline on the bundled data (ingest -> windows -> label -> patches -> figures), in a
temporary copy, reproduces the committed field figures byte for byte and dvc.lock's output hashes.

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


@pytest.mark.slow
def test_data_pipeline_reproduces_committed_outputs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    project = tmp_path / "project"
    for name in COPIED:
        source, target = REPO / name, project / name
        target.parent.mkdir(parents=True, exist_ok=True)
        (shutil.copytree if source.is_dir() else shutil.copy)(source, target)
    dvc(project, "init", "--no-scm", "-q")
    dvc(project, "repro", "figures")
    committed = sorted(p.relative_to(REPO) for p in (REPO / "docs/figures/fields").glob("*.png"))
    assert committed, "the field figures are committed"
    for relative in committed:
        assert (project / relative).read_bytes() == (REPO / relative).read_bytes(), relative
    ours, theirs = (yaml.safe_load((root / "dvc.lock").read_text())["stages"] for root in (project, REPO))
    for stage, entry in theirs.items():
        if stage not in ours:  # downstream of training: not run here
            continue
        hashes = lambda lock: {o["path"]: o["md5"] for o in lock.get("outs", []) if not o["path"].startswith("records/")}  # noqa: E731
        assert hashes(ours[stage]) == hashes(entry), stage  # per-stage timing records differ by nature
