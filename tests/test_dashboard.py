"""The dashboard: every experiment opens on the runs table, and the committed metrics become ``evaluate``
runs exactly once, whether the stage logged them or the dashboard did."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import mlflow
import numpy as np
import pytest
from conftest import compose_params
from omegaconf import OmegaConf

from potential_field.errors import InputError
from potential_field.evaluation import dashboard, evaluate
from potential_field.tracking import HASH_TAG, KIND_TAG, MODEL_DEVELOPMENT, log_artifacts, log_run, metrics_hash

EVALUATIONS = {"zara1": {"benchmark": "eth_ucy", "dataset": "eth_ucy"}, "paper": {"benchmark": "sdd", "dataset": "sdd_raw"}}
ZARA1 = {
    "cvm": {"ADE": 0.431317, "FDE": 0.960418, "collision_rate": 0.075899, "targets": 2253},
    "pf": {"ADE": 0.425218, "FDE": 0.94481, "minADE_20": 0.349408, "targets": 2253,
           "subsets": {"near_2m": {"ADE": 0.43, "targets": 1867}, "approaching": {"targets": 0}}},
}
PAPER = {"pf": {"ADE": 2.744957, "ADE@1s": 0.796424, "kde_nll": 4.280635, "targets": 1417}}


@pytest.fixture(scope="module")
def empty_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An MLflow database with its tables created, copied by each test (creating one takes seconds)."""
    db = tmp_path_factory.mktemp("mlflow") / "empty.db"
    mlflow.MlflowClient(f"sqlite:///{db}").search_experiments()
    return db


@pytest.fixture
def project(tmp_path: Path, empty_db: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A repository with two committed metrics files and its own MLflow database (also the fluent API's
    URI, which the project's code sets for the process); cwd is set."""
    shutil.copy(empty_db, tmp_path / "mlflow.db")
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    monkeypatch.chdir(tmp_path)
    for path, content in {"metrics/eth_ucy/zara1.json": ZARA1, "metrics/sdd/paper.json": PAPER}.items():
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text(json.dumps(content, indent=2))
    yield tmp_path
    mlflow.set_tracking_uri(None)  # later tests do not inherit this database


def evaluate_runs() -> list[mlflow.entities.Run]:
    return mlflow.search_runs(experiment_names=["evaluate"], output_format="list")


def test_committed_metrics_become_runs_once(project: Path) -> None:
    """One run per fold and method, named and tagged as the stage's runs, with every metric; a second
    call logs nothing."""
    subprocess.run(["git", "init", "-q"], cwd=project, check=True)
    subprocess.run(["git", "add", "metrics"], cwd=project, check=True)
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "m"], cwd=project, check=True)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=project, capture_output=True, text=True).stdout.strip()
    (project / "metrics/sdd/paper.json").write_text(json.dumps(PAPER))  # same numbers, other bytes: dirty

    assert len(dashboard.log_committed_metrics(project, {"evaluations": EVALUATIONS})) == 3
    runs = {run.info.run_name: run for run in evaluate_runs()}
    assert set(runs) == {"eth_ucy/zara1/cvm", "eth_ucy/zara1/pf", "sdd/paper/pf"}
    cvm = runs["eth_ucy/zara1/cvm"]
    assert cvm.data.metrics == {"test/ADE": 0.431317, "test/FDE": 0.960418, "test/collision_rate": 0.075899, "test/targets": 2253.0}
    assert cvm.info.status == "FINISHED"
    assert {k: cvm.data.tags[k] for k in ("benchmark", "fold", "method", "dataset", "source", "git_commit", "metrics_file")} == {
        "benchmark": "eth_ucy", "fold": "zara1", "method": "cvm", "dataset": "eth_ucy", "source": "committed_metrics",
        "git_commit": commit, "metrics_file": "metrics/eth_ucy/zara1.json",
    }  # fmt: skip
    assert cvm.data.tags[HASH_TAG] == metrics_hash("eth_ucy", "zara1", "cvm", cvm.data.metrics)
    assert runs["eth_ucy/zara1/pf"].data.metrics == {
        "test/ADE": 0.425218, "test/FDE": 0.94481, "test/minADE_20": 0.349408, "test/targets": 2253.0,
        "test/near_2m/ADE": 0.43, "test/near_2m/targets": 1867.0, "test/approaching/targets": 0.0,
    }  # fmt: skip
    paper = runs["sdd/paper/pf"]
    assert paper.data.metrics["test/ADE_at_1s"] == 0.796424 and paper.data.tags["git_commit"] == f"{commit}+dirty"

    assert dashboard.log_committed_metrics(project, {"evaluations": EVALUATIONS}) == []
    assert len(evaluate_runs()) == 3


def test_changed_metrics_are_logged_again(project: Path) -> None:
    """New numbers in a committed file are a new evaluation: only the changed method gets a run."""
    dashboard.log_committed_metrics(project, {"evaluations": EVALUATIONS})
    changed = {**ZARA1, "pf": {**ZARA1["pf"], "ADE": 0.4}}
    (project / "metrics/eth_ucy/zara1.json").write_text(json.dumps(changed))
    assert len(dashboard.log_committed_metrics(project, {"evaluations": EVALUATIONS})) == 1
    ades = sorted(run.data.metrics["test/ADE"] for run in evaluate_runs() if run.info.run_name == "eth_ucy/zara1/pf")
    assert ades == [0.4, 0.425218]
    assert all(run.data.tags["git_commit"] == "unknown" for run in evaluate_runs())  # not a git repository


def test_the_stage_runs_count_as_present(project: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The evaluate stage's runs (numpy numbers, before the JSON round trip) carry the same hash: the
    dashboard then logs only what the stage did not."""
    numpy_results = {m: {k: np.float64(v) if isinstance(v, float) else v for k, v in values.items()} for m, values in ZARA1.items()}
    monkeypatch.setattr(evaluate, "evaluate_split", lambda **kwargs: numpy_results)
    params = {"eval": {"benchmarks": {"eth_ucy": {"split": "test"}}}, "windows": {"eth_ucy": {"obs_len": 8}}}
    evaluate.evaluate_stage(benchmark="eth_ucy", fold="zara1", dataset="eth_ucy", params=params, data_root=project,
                            models_dir=project, out_path=project / "metrics/eth_ucy/zara1.json")  # fmt: skip
    assert len(evaluate_runs()) == 2
    assert [run.info.run_name for run in map(mlflow.get_run, dashboard.log_committed_metrics(project, {"evaluations": EVALUATIONS}))] == ["sdd/paper/pf"]


def test_runs_logged_before_the_hash_tag_count_as_present(project: Path) -> None:
    """An evaluate run without the tag (logged by an older version) is matched by its tags and metrics."""
    log_run("evaluate", "eth_ucy/zara1/cvm", {"benchmark": "eth_ucy", "fold": "zara1", "method": "cvm"}, {},
            {f"test/{k}": v for k, v in ZARA1["cvm"].items()})  # fmt: skip
    logged = dashboard.log_committed_metrics(project, {"evaluations": EVALUATIONS})
    assert sorted(mlflow.get_run(run_id).info.run_name for run_id in logged) == ["eth_ucy/zara1/pf", "sdd/paper/pf"]


def test_an_unfinished_run_does_not_count(project: Path) -> None:
    """A run that was killed while logging (still RUNNING) is not a logged evaluation."""
    record = dashboard.committed_records(project, {"evaluations": EVALUATIONS})[0]
    client = mlflow.MlflowClient()
    experiment = client.create_experiment("evaluate")
    client.create_run(experiment, run_name=record.run_name, tags={**record.tags, HASH_TAG: record.content_hash})
    assert len(dashboard.log_committed_metrics(project, {"evaluations": EVALUATIONS})) == 3


def test_every_experiment_opens_on_the_runs_table(project: Path) -> None:
    """New experiments (log_run, log_artifacts) and existing untagged ones (Lightning's ``train``) get the
    model-development kind; a kind someone chose is kept."""
    client = mlflow.MlflowClient()
    client.create_experiment("train")
    client.create_experiment("traces", tags={KIND_TAG: "genai_development"})
    log_run("sweeps", "eth/full", {}, {}, {"test/ADE": 1.0})
    (project / "figure.png").write_bytes(b"png")
    log_artifacts("figures", "fields", {}, [project / "figure.png"], "fields")
    dashboard.log_committed_metrics(project, {"evaluations": EVALUATIONS})
    kinds = {e.name: e.tags.get(KIND_TAG) for e in mlflow.search_experiments()}
    assert kinds == {"Default": MODEL_DEVELOPMENT, "train": MODEL_DEVELOPMENT, "traces": "genai_development",
                     "sweeps": MODEL_DEVELOPMENT, "figures": MODEL_DEVELOPMENT, "evaluate": MODEL_DEVELOPMENT}  # fmt: skip


PAPER_STAGE = "(written by stage evaluate@paper; rerun it: dvc repro evaluate@paper)"  # read through paths.read_stage_json


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, f"metrics/sdd/paper.json: missing: restore it from git or run its `evaluate` stage {PAPER_STAGE}"),
        ('{\n  "pf": {"ADE": 1.0,}\n}', f"metrics/sdd/paper.json:2: not valid JSON (Expecting property name enclosed in double quotes) {PAPER_STAGE}"),
        ('{"pf": {"ADE": "1.0"}}', 'metrics/sdd/paper.json: pf.ADE: expected a number, got "1.0"'),
        ('{"pf": {"ADE": true}}', "metrics/sdd/paper.json: pf.ADE: expected a number, got true"),
        ('{"pf": []}', "metrics/sdd/paper.json: pf: expected a non-empty object {metric: number}"),
        ('{"pf": {"ADE": 1.0, "subsets": {"near_2m": {"ADE": null}}}}', "metrics/sdd/paper.json: pf.subsets.near_2m.ADE: expected a number, got null"),
        ('{"pf": {"ADE": 1.0, "subsets": [1]}}', "metrics/sdd/paper.json: pf.subsets: expected an object {subset: {metric: number}}"),
        ('{"pf": {"ADE": 1.0, "subsets": {"near_2m": {}}}}', "metrics/sdd/paper.json: pf.subsets.near_2m: expected a non-empty object {metric: number}"),
        ("{}", "metrics/sdd/paper.json: expected a non-empty object {method: {metric: number}}"),
    ],
)  # fmt: skip
def test_a_bad_metrics_file_is_one_error_and_logs_nothing(project: Path, content: str | None, message: str) -> None:
    """The file is named (with its line), and the good file before it is not logged either."""
    path = project / "metrics/sdd/paper.json"
    if content is None:
        path.unlink()
    else:
        path.write_text(content)
    with pytest.raises(InputError) as error:
        dashboard.log_committed_metrics(project, {"evaluations": EVALUATIONS})
    assert str(error.value) == message
    assert mlflow.get_experiment_by_name("evaluate") is None


@pytest.mark.parametrize("argv", [["--port", "0"], ["--port", "65536"], ["--port", "web"]])
def test_a_bad_port_is_refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        dashboard.main(argv)
    assert exit_.value.code == 2 and "error: argument --port: expected a port number 1-65535" in capsys.readouterr().err


def test_the_command_reports_a_bad_file_in_one_line(project: Path) -> None:
    """``python -m``: the project's params.yaml names the folds; the first missing file is the one error line."""
    OmegaConf.save(OmegaConf.create(compose_params()), project / "params.yaml")
    done = subprocess.run([sys.executable, "-m", "potential_field.evaluation.dashboard"], capture_output=True, text=True)
    assert done.returncode == 2
    last = done.stderr.strip().splitlines()[-1]
    assert last == "error: metrics/eth_ucy/eth.json: missing: restore it from git or run its `evaluate` stage (written by stage evaluate@eth; rerun it: dvc repro evaluate@eth)"


def test_serve_logs_the_committed_metrics_then_starts_the_ui(project: Path, monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    """``make dashboard``: the repository's committed metrics (7 folds x 9 methods, and pf per sampler) are logged, then
    ``mlflow ui`` replaces the process on 127.0.0.1 and the given port, on this database; the printed
    link opens the evaluate runs table on the model-training side."""
    from conftest import REPO

    shutil.rmtree(project / "metrics")
    shutil.copytree(REPO / "metrics", project / "metrics")
    OmegaConf.save(OmegaConf.create(compose_params()), project / "params.yaml")
    started: list[list[str]] = []
    monkeypatch.setattr(dashboard.os, "execv", lambda path, argv: started.append(argv))
    dashboard.main(["--serve", "--port", "5123"])
    committed = sum(len(json.loads(f.read_text())) for f in (REPO / "metrics").glob("*/*.json") if f.parent.name not in ("train", "transfer"))
    assert len(evaluate_runs()) == committed >= 7 * 9
    uri = f"sqlite:///{project / 'mlflow.db'}"
    assert started == [[sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri, "--host", "127.0.0.1", "--port", "5123"]]
    experiment_id = mlflow.get_experiment_by_name("evaluate").experiment_id
    assert f"open http://127.0.0.1:5123/#/experiments/{experiment_id}/runs?workflowType=machine_learning" in capsys.readouterr().out


def test_committed_figures_become_runs_once(project: Path) -> None:
    """One `figures` run per picture folder the figure stages write (their pictures as artifacts); again:
    nothing; a changed picture: a new run of its folder only; a folder without pictures: no run."""
    for name in ("fields/a_environment.png", "fields/b_inertial.png", "training/eth.png"):
        (project / "docs/figures" / name).parent.mkdir(parents=True, exist_ok=True)
        (project / "docs/figures" / name).write_bytes(name.encode())
    first = [mlflow.get_run(run_id) for run_id in dashboard.log_committed_figures(project)]
    assert [run.info.run_name for run in first] == ["fields", "training"]
    assert all(run.info.status == "FINISHED" and run.data.tags["source"] == "committed_figures" for run in first)
    artifacts = mlflow.MlflowClient().list_artifacts(first[0].info.run_id, "fields")
    assert sorted(Path(a.path).name for a in artifacts) == ["a_environment.png", "b_inertial.png"]
    assert dashboard.log_committed_figures(project) == []
    (project / "docs/figures/training/eth.png").write_bytes(b"redrawn")
    assert [mlflow.get_run(run_id).info.run_name for run_id in dashboard.log_committed_figures(project)] == ["training"]
