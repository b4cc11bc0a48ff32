"""The whole DAG (training included) with DVC on the tiny config in a temporary copy: repro, no-op
repro, and a change to an evaluation-only param reruns only evaluate and report."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

from conftest import REPO
from potential_field.models.build import NETWORKS


def dvc(project: Path, *args: str) -> str:
    bin_dir = str(Path(sys.executable).parent)  # stage commands call `python`: this environment's
    env = {**os.environ, "DVC_NO_ANALYTICS": "1", "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        [str(Path(sys.executable).with_name("dvc")), *args],
        cwd=project, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout + done.stderr


def ran_stages(output: str) -> set[str]:
    return {line.split("'")[1] for line in output.splitlines() if line.startswith("Running stage '")}


def test_dvc_repro_on_tiny_config(tiny_project: Path) -> None:
    for name in ("dvc.yaml", "pipeline", "src"):
        source = REPO / name
        (shutil.copytree if source.is_dir() else shutil.copy)(source, tiny_project / name)
    dvc(tiny_project, "init", "--no-scm", "-q")
    first = dvc(tiny_project, "repro")
    trainings = {f"train_{net}@{fold}" for net in NETWORKS for fold in ("eth", "trajnet", "paper")}
    per_dataset = {f"{stage}@{d}" for stage in ("ingest", "windows", "label", "patches") for d in ("eth_ucy", "sdd_trajnet", "sdd_raw")}
    assert ran_stages(first) == {
        *per_dataset, "figures", "evaluate@eth", "evaluate@trajnet", "evaluate@paper", "report",
        "prediction_figures@eth_long", *trainings,
    }  # fmt: skip
    report = json.loads((tiny_project / "reports/eth_ucy.json").read_text())
    assert set(report) == {"linear", "cvm", "cvm_s", "pf", "pf_no_social", "pf_inertial_env", "pf_inertial"}
    assert set(report["cvm"]) == {"eth"}  # one ETH/UCY fold in the tiny config: no five-scene mean
    assert report["cvm"]["eth"]["targets"] > 0 and report["cvm"]["eth"]["ADE"] > 0
    assert "minADE_20" in report["cvm_s"]["eth"] and "ADE" not in report["cvm_s"]["eth"]
    assert json.loads((tiny_project / "metrics/sdd/trajnet.json").read_text())["linear"]["targets"] == 6
    assert sorted(p.name for p in (tiny_project / "docs/figures/fields").glob("*.png")) == [
        "a_environment.png", "b_inertial.png", "b_inertial_sdd.png", "c_neighbours.png",
    ]  # fmt: skip
    assert (tiny_project / "models/sdd/trajnet/social.ckpt").is_file()
    paper = json.loads((tiny_project / "metrics/sdd/paper.json").read_text())  # SDD under the paper's protocol
    assert {"ADE@1s", "FDE@4s", "minADE_20@2s", "minFDE_20@3s"} <= set(paper["pf"])
    assert paper["pf"]["FDE@4s"] == paper["pf"]["FDE"]  # 4 s is the last of the 10 predicted steps
    assert "### Single prediction" in (tiny_project / "reports/sdd.md").read_text()
    assert (tiny_project / "docs/figures/predictions/eth_long.png").stat().st_size > 10_000
    assert "Data and pipelines are up to date" in dvc(tiny_project, "repro")

    params = yaml.safe_load((tiny_project / "params.yaml").read_text())
    params["eval"]["cvm_s"]["heading_sigma_deg"] = 10.0
    (tiny_project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    assert ran_stages(dvc(tiny_project, "repro")) == {"evaluate@eth", "evaluate@trajnet", "evaluate@paper", "report"}
