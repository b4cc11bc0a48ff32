"""The whole DAG (training included) with DVC on the tiny config in a temporary copy, ETH/UCY fold:
repro, no-op repro, and a change to an evaluation-only param reruns only evaluate and report.
The SDD folds run the same way in tests/test_pipeline_e2e_sdd.py (a file of its own, so that
`make test`'s two pytest processes run both at once)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import yaml

from potential_field.models.build import NETWORKS
from tiny_dvc import ran_stages, write_dvc_project


def dvc(project: Path, *args: str) -> str:
    bin_dir = str(Path(sys.executable).parent)  # stage commands call `python`: this environment's
    env = {**os.environ, "DVC_NO_ANALYTICS": "1", "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        [str(Path(sys.executable).with_name("dvc")), *args],
        cwd=project, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout + done.stderr


def dvc_project(project: Path, tiny_params: dict, evaluations: list[str]) -> None:
    """The tiny project in ``project`` as a DVC repository (no git), training only ``evaluations``."""
    write_dvc_project(project, tiny_params, evaluations)
    dvc(project, "init", "--no-scm", "-q")


def test_dvc_repro_on_tiny_config(tiny_project: Path, tiny_params: dict) -> None:
    dvc_project(tiny_project, tiny_params, ["eth"])
    first = dvc(tiny_project, "repro")
    per_dataset = {f"{stage}@{d}" for stage in ("ingest", "windows", "label", "patches") for d in ("eth_ucy", "sdd_trajnet", "sdd_raw")}
    assert ran_stages(first) == {
        *per_dataset, "figures", "evaluate@eth", "report", "prediction_figures@eth_long", *(f"train_{net}@eth" for net in NETWORKS),
    }  # fmt: skip
    report = json.loads((tiny_project / "reports/eth_ucy.json").read_text())
    assert set(report) == {"linear", "cvm", "cvm_s", "pf", "pf_no_social", "pf_inertial_env", "pf_inertial"}
    assert set(report["cvm"]) == {"eth"}  # one ETH/UCY fold in the tiny config: no five-scene mean
    assert report["cvm"]["eth"]["targets"] > 0 and report["cvm"]["eth"]["ADE"] > 0
    assert "minADE_20" in report["cvm_s"]["eth"] and "ADE" not in report["cvm_s"]["eth"]
    assert sorted(p.name for p in (tiny_project / "docs/figures/fields").glob("*.png")) == [
        "a_environment.png", "b_inertial.png", "b_inertial_sdd.png", "c_neighbours.png",
    ]  # fmt: skip
    assert (tiny_project / "docs/figures/predictions/eth_long.png").stat().st_size > 10_000
    assert "Data and pipelines are up to date" in dvc(tiny_project, "repro")

    params = yaml.safe_load((tiny_project / "params.yaml").read_text())
    params["eval"]["cvm_s"]["heading_sigma_deg"] = 10.0
    (tiny_project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    assert ran_stages(dvc(tiny_project, "repro")) == {"evaluate@eth", "report"}
