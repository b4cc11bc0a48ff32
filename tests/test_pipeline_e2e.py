"""The whole DAG (training included) with DVC on the tiny config in a temporary copy, an ETH/UCY fold and
a dataset of your own (docs/your_own_data.md: a synthetic dataset in the generic format at 25 fps,
ingested, resampled, labelled, trained on and evaluated, and crossed with the ETH/UCY fold both ways by
stage transfer@<pair>): repro, no-op repro, DVC's metrics hold results only (timings are records), and a
change to an evaluation-only param reruns only the evaluations and the reports.
The SDD folds are trained and evaluated the same way in tests/test_pipeline_e2e_sdd.py (slow)."""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import yaml

import synthetic
from potential_field.models.build import NETWORKS
from tiny_dvc import TIMINGS, ran_stages, write_dvc_project

DATASET = "mine"  # the generic dataset, and its fold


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
        assert set(json.loads((project / f"records/train/eth/{net}.json").read_text())) == {"wall_seconds", "validation_seconds", "samples_per_second"}


def with_generic_dataset(params: dict) -> dict:
    """The tiny params with the generic dataset `mine` (its own fold) and the two transfer pairs."""
    params = json.loads(json.dumps(params))
    eth = params["data"]["eth_ucy"]
    params["data"][DATASET] = {"format": "generic", "root": f"data/raw/{DATASET}", "frames_per_step": 1, "seconds_per_step": 0.4,
                               "limits": eth["limits"], "scene_checks": eth["scene_checks"], "regenerate_splits": False}  # fmt: skip
    params["datasets"] = [*params["datasets"], DATASET]
    for key in ("windows", "fields", "patches"):
        params[key][DATASET] = json.loads(json.dumps(params[key]["eth_ucy"]))
    params["evaluations"][DATASET] = {"benchmark": "generic", "dataset": DATASET}
    sides = {"eth": ("eth_ucy", "eth_ucy"), DATASET: ("generic", DATASET)}
    params["transfer"]["pairs"] = {
        f"{train}-to-{test}": {"train": train, "train_benchmark": sides[train][0], "train_dataset": sides[train][1],
                               "test": test, "test_benchmark": sides[test][0], "test_dataset": sides[test][1]}
        for train, test in (("eth", DATASET), (DATASET, "eth"))
    }  # fmt: skip
    return params


def assert_generic_dataset_and_transfers(project: Path) -> None:
    """The generic dataset's fold and both transfer pairs: its split, its report, the same baselines on the same targets."""
    assert json.loads((project / "data" / "trajectories" / f"{DATASET}_splits.json").read_text()) == {
        DATASET: {"train": ["rec_a/tracks.csv"], "val": ["rec_b/tracks.parquet"], "test": ["rec_c/tracks.csv"]}
    }
    own = json.loads((project / "metrics" / "generic" / f"{DATASET}.json").read_text())
    assert own["cvm"]["targets"] > 0 and own["pf"]["ADE"] > 0
    assert json.loads((project / "reports" / "generic.json").read_text())["cvm"][DATASET]["targets"] == own["cvm"]["targets"]
    assert f"## {DATASET}" in (project / "reports" / "generic.md").read_text()
    crossed = json.loads((project / "metrics" / "transfer" / f"eth-to-{DATASET}.json").read_text())
    for baseline in ("linear", "cvm", "cvm_s"):  # the same targets and protocol as the dataset's own evaluation
        assert crossed[baseline] == own[baseline]
    assert crossed["pf"]["ADE"] != own["pf"]["ADE"]  # other networks
    transfer = json.loads((project / "reports" / "transfer.json").read_text())
    assert list(transfer) == [f"eth-to-{DATASET}", f"{DATASET}-to-eth"]
    assert transfer[f"eth-to-{DATASET}"]["methods"]["in_domain_pf"]["ADE"] == own["pf"]["ADE"]
    assert {"pf_beats_cvm", "pf_beats_cvm_s"} <= set(transfer[f"{DATASET}-to-eth"])
    markdown = (project / "reports" / "transfer.md").read_text()
    assert f"| eth-to-{DATASET} | eth_ucy -> {DATASET} | m |" in markdown and f"| {DATASET}-to-eth | {DATASET} -> eth_ucy | m |" in markdown


def test_dvc_repro_on_tiny_config(tiny_project: Path, tiny_params: dict) -> None:
    synthetic.write_generic(tiny_project / "data" / "raw" / DATASET)
    dvc_project(tiny_project, with_generic_dataset(tiny_params), ["eth", DATASET])
    first = dvc(tiny_project, "repro")
    datasets = ("eth_ucy", "sdd_trajnet", "sdd_raw", DATASET)
    per_dataset = {f"{stage}@{d}" for stage in ("ingest", "windows", "label", "neighbours", "patches") for d in datasets}
    per_fold = {f"{stage}@{fold}" for stage in ("train", "finetune", "evaluate") for fold in ("eth", DATASET)}
    assert ran_stages(first) == {
        *per_dataset, *per_fold, "figures", "report", "prediction_figures@eth_long", "training_curves", "social_figure", "fields_report",
        f"transfer@eth-to-{DATASET}", f"transfer@{DATASET}-to-eth", "robustness",
    }  # fmt: skip
    assert_generic_dataset_and_transfers(tiny_project)
    report = json.loads((tiny_project / "reports/eth_ucy.json").read_text())
    methods = {"linear", "cvm", "cvm_s", "pf", "pf_stagewise", "pf_inertial", "pf_no_social", "pf_switch_inertial", "pf_switch_no_social"}
    assert set(report) == methods | {f"pf:{name}" for name in tiny_params["samplers"]} | {"cvm_s:iid", "cvm_s:qmc", "cvm_s:qmc_narrow"}  # pf with each compared sampler, CVM-S with those it takes
    assert set(report["cvm"]) == {"eth"}  # one ETH/UCY fold in the tiny config: no five-scene mean
    assert report["cvm"]["eth"]["targets"] > 0 and report["cvm"]["eth"]["ADE"] > 0
    assert "minADE_20" in report["cvm_s"]["eth"] and "ADE" not in report["cvm_s"]["eth"]
    assert set(report["pf"]["eth"]["subsets"]) == {"near_2m", "approaching"}
    fields = json.loads((tiny_project / "reports/fields.json").read_text())
    assert set(fields) == {"eth_ucy", "generic"} and fields["eth_ucy"]["eth"]["targets"] == report["cvm"]["eth"]["targets"]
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
    evaluations = {"evaluate@eth", f"evaluate@{DATASET}", f"transfer@eth-to-{DATASET}", f"transfer@{DATASET}-to-eth"}
    # fields_report: its measures go onto the new pf runs; robustness scores with the evaluation's settings
    assert ran_stages(dvc(tiny_project, "repro")) == {*evaluations, "report", "fields_report", "robustness"}
