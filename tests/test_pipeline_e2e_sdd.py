"""Slow: the SDD half of the whole-DAG test (tests/test_pipeline_e2e.py, in the fast suite): the TrajNet
split and the paper's protocol, trained and evaluated with DVC on the tiny config up to the report. Only
the `full` model is fine-tuned here (`ablation=full`); the ETH/UCY half trains and reports all three
variants. The fast suite covers SDD without training an SDD fold: its readers (tests/test_ingest.py),
the paper protocol (tests/test_evaluation.py), an evaluation of SDD's paper split (tests/test_transfer.py),
and the fast whole-DAG test, which ingests, windows, labels and patches every built-in dataset."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from test_pipeline_e2e import dvc, dvc_project
from tiny_dvc import ran_stages


@pytest.mark.slow
def test_dvc_repro_of_the_sdd_folds_on_tiny_config(tiny_project: Path, tiny_params: dict) -> None:
    params = {**tiny_params, "ablation": {"name": "full", "variants": ["full"]}}
    dvc_project(tiny_project, params, ["trajnet", "paper"])
    done = dvc(tiny_project, "repro", "report")
    per_dataset = {f"{stage}@{d}" for stage in ("ingest", "windows", "label", "neighbours", "patches") for d in ("sdd_trajnet", "sdd_raw")}
    assert ran_stages(done) == {*per_dataset, "train@trajnet", "train@paper", "finetune@trajnet", "finetune@paper", "evaluate@trajnet", "evaluate@paper", "report"}
    assert json.loads((tiny_project / "metrics/sdd/trajnet.json").read_text())["linear"]["targets"] == 6
    assert (tiny_project / "models/sdd/trajnet/social.ckpt").is_file()
    paper = json.loads((tiny_project / "metrics/sdd/paper.json").read_text())  # SDD under the paper's protocol
    assert {"ADE@1s", "FDE@4s", "minADE_20@2s", "minFDE_20@3s"} <= set(paper["pf"])
    assert paper["pf"]["FDE@4s"] == paper["pf"]["FDE"]  # 4 s is the last of the 10 predicted steps
    assert "### Single prediction" in (tiny_project / "reports/sdd.md").read_text()
    assert "pf_no_social" not in paper and "pf_inertial" not in paper and "pf_switch_no_social" in paper  # no variant of its own
