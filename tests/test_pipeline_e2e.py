"""The whole DAG (training included) with DVC on the tiny config in a temporary copy, ETH/UCY fold:
repro, no-op repro, DVC's metrics hold results only (timings are records), and a change to an
evaluation-only param reruns only evaluate and report.
The SDD folds run the same way in tests/test_pipeline_e2e_sdd.py (a file of its own, so that
`make test`'s two pytest processes run both at once)."""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import yaml

from potential_field.models.build import NETWORKS
from tiny_dvc import TIMINGS, ran_stages, write_dvc_project


def dvc_run(project: Path, *args: str) -> subprocess.CompletedProcess:
    """A successful `dvc` command in ``project``."""
    bin_dir = str(Path(sys.executable).parent)  # stage commands call `python`: this environment's
    env = {**os.environ, "DVC_NO_ANALYTICS": "1", "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}
    done = subprocess.run(
        [str(Path(sys.executable).with_name("dvc")), *args],
        cwd=project, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    return done


def dvc(project: Path, *args: str) -> str:
    """A successful `dvc` command's output (stdout and stderr)."""
    done = dvc_run(project, *args)
    return done.stdout + done.stderr


def dvc_project(project: Path, tiny_params: dict, evaluations: list[str]) -> None:
    """The tiny project in ``project`` as a DVC repository (no git), training only ``evaluations``."""
    write_dvc_project(project, tiny_params, evaluations)
    dvc(project, "init", "--no-scm", "-q")


def metric_keys(tree: object) -> set[str]:
    """Every key at any depth of ``dvc metrics show --json``'s answer (files, metrics, nested groups)."""
    if isinstance(tree, dict):
        return set(tree) | {key for value in tree.values() for key in metric_keys(value)}
    return set()


def assert_metrics_are_results(project: Path) -> None:
    """DVC's metrics (what `dvc exp show` and `dvc metrics diff` compare) hold no timing or memory; the
    stages' cost and the trainings' timing are kept as records beside them."""
    shown = json.loads(dvc_run(project, "metrics", "show", "--json").stdout)
    keys = metric_keys(shown)
    assert not keys & TIMINGS, sorted(keys & TIMINGS)
    assert "metrics/train/eth/env.json" in keys and "best_val" in keys and "ADE" in keys
    assert not any(key.startswith("records/") for key in keys)
    assert {"seconds", "peak_rss_mb", "rows"} <= set(json.loads((project / "records/stages/label-eth_ucy.json").read_text()))
    for net in NETWORKS:
        assert set(json.loads((project / f"records/train/eth/{net}.json").read_text())) == {"wall_seconds", "samples_per_second"}


def test_dvc_repro_on_tiny_config(tiny_project: Path, tiny_params: dict) -> None:
    dvc_project(tiny_project, tiny_params, ["eth"])
    first = dvc(tiny_project, "repro")
    per_dataset = {f"{stage}@{d}" for stage in ("ingest", "windows", "label", "neighbours", "patches") for d in ("eth_ucy", "sdd_trajnet", "sdd_raw")}
    assert ran_stages(first) == {
        *per_dataset, "figures", "evaluate@eth", "report", "prediction_figures@eth_long", *(f"train_{net}@eth" for net in NETWORKS),
        "finetune@eth", "training_curves", "social_figure", "fields_report",
    }  # fmt: skip
    report = json.loads((tiny_project / "reports/eth_ucy.json").read_text())
    methods = {"linear", "cvm", "cvm_s", "pf", "pf_stagewise", "pf_inertial", "pf_no_social", "pf_switch_inertial", "pf_switch_no_social"}
    assert set(report) == methods | {f"pf:{name}" for name in tiny_params["samplers"]}  # pf with each compared sampler
    assert set(report["cvm"]) == {"eth"}  # one ETH/UCY fold in the tiny config: no five-scene mean
    assert report["cvm"]["eth"]["targets"] > 0 and report["cvm"]["eth"]["ADE"] > 0
    assert "minADE_20" in report["cvm_s"]["eth"] and "ADE" not in report["cvm_s"]["eth"]
    assert set(report["pf"]["eth"]["subsets"]) == {"near_2m", "approaching"}
    fields = json.loads((tiny_project / "reports/fields.json").read_text())
    assert set(fields) == {"eth_ucy"} and fields["eth_ucy"]["eth"]["targets"] == report["cvm"]["eth"]["targets"]
    assert len(list((tiny_project / "docs/figures/fields_metrics").glob("*.png"))) == 6
    assert sorted(p.name for p in (tiny_project / "docs/figures/fields").glob("*.png")) == [
        "a_environment.png", "b_inertial.png", "b_inertial_sdd.png", "c_neighbours.png",
    ]  # fmt: skip
    for picture in ("eth_long.png", "eth_long_finetuning.png", "social_eth.png"):  # pf, and the same agent before/after fine-tuning
        assert (tiny_project / "docs/figures/predictions" / picture).stat().st_size > 10_000
    assert_metrics_are_results(tiny_project)
    with sqlite3.connect(tiny_project / "mlflow.db") as db:  # every experiment the stages created opens as model training
        kinds = dict(db.execute("SELECT e.name, t.value FROM experiments e LEFT JOIN experiment_tags t "
                                "ON t.experiment_id = e.experiment_id AND t.key = 'mlflow.experimentKind'").fetchall())  # fmt: skip
    assert {"train", "evaluate", "figures"} <= set(kinds)
    assert {kinds[name] for name in ("train", "evaluate", "figures")} == {"custom_model_development"}
    assert "Data and pipelines are up to date" in dvc(tiny_project, "repro")

    params = yaml.safe_load((tiny_project / "params.yaml").read_text())
    params["eval"]["cvm_s"]["heading_sigma_deg"] = 10.0
    (tiny_project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    assert ran_stages(dvc(tiny_project, "repro")) == {"evaluate@eth", "report", "fields_report"}  # its measures go onto the new pf run
