"""Slow: the data and evaluation pipeline on the bundled data, in a temporary copy, reproduces the
committed metrics/, reports/ and figures byte for byte (and dvc.lock's output hashes).

Training (about an hour at the default profile) is left out here; its determinism is tested on the
tiny project in tests/test_training.py."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from conftest import REPO
from test_pipeline_e2e import dvc

COPIED = ("dvc.yaml", "params.yaml", "pipeline", "src", "data/raw")


@pytest.mark.slow
def test_full_repro_matches_committed_results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    project = tmp_path / "project"
    for name in COPIED:
        source, target = REPO / name, project / name
        target.parent.mkdir(parents=True, exist_ok=True)
        (shutil.copytree if source.is_dir() else shutil.copy)(source, target)
    dvc(project, "init", "--no-scm", "-q")
    dvc(project, "repro", "report", "figures")
    committed = sorted(
        p.relative_to(REPO)
        for d in ("metrics", "reports", "docs/figures")
        for p in (REPO / d).rglob("*.*")
        if "stages" not in p.parts and "train" not in p.parts  # timings differ by nature; training not run
    )
    assert committed, "metrics/ and reports/ are committed"
    for relative in committed:
        assert (project / relative).read_bytes() == (REPO / relative).read_bytes(), relative
    ours, theirs = (yaml.safe_load((root / "dvc.lock").read_text())["stages"] for root in (project, REPO))
    for stage, entry in theirs.items():
        if stage.startswith("train_"):
            continue
        assert [o["md5"] for o in ours[stage].get("outs", [])] == [o["md5"] for o in entry.get("outs", [])], stage
