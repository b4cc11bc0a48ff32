"""Reliability, slow part, on copies of the tiny DVC project (one ETH/UCY fold): a SIGKILL of each
stage kind followed by a rerun, and two queued experiments running at once (`dvc queue start -j 2`)
into one MLflow database."""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path

import pytest
import yaml

from tiny_dvc import assert_same_outputs, copy_project, kill_hook, lock_outs, ran_stages, reference, run  # noqa: F401 (fixtures)

pytestmark = pytest.mark.slow


# --- interrupted runs ----------------------------------------------------------------------------

# (stage, kill point, the output a kill must not publish)
KILLS = [
    ("ingest@eth_ucy", "before:data/trajectories/eth_ucy.parquet", "data/trajectories/eth_ucy.parquet"),
    ("windows@eth_ucy", "before:data/windows/eth_ucy.parquet", "data/windows/eth_ucy.parquet"),
    ("label@eth_ucy", "before:data/fields/eth_ucy", "data/fields/eth_ucy"),
    ("patches@eth_ucy", "before:data/patches/eth_ucy", "data/patches/eth_ucy"),
    ("train@eth", "after:/.cache/train/eth_ucy/eth/motion/last.ckpt", "models/eth_ucy/eth/motion.ckpt"),  # the fold's third network
    ("evaluate@eth", "before:metrics/eth_ucy/eth.json", "metrics/eth_ucy/eth.json"),
    ("report", "before:reports/eth_ucy.json", "reports/eth_ucy.json"),
]


def forget(project: Path, stage: str) -> None:
    """Drop ``stage`` from dvc.lock, as if it had never completed: DVC must run it (with
    ``--no-run-cache``), where it would otherwise restore the locked outputs from its cache."""
    lock = yaml.safe_load((project / "dvc.lock").read_text())
    del lock["stages"][stage]
    (project / "dvc.lock").write_text(yaml.safe_dump(lock, sort_keys=False))


@pytest.fixture(scope="module")
def killed_project(reference: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return copy_project(reference, tmp_path_factory.mktemp("killed") / "project")


@pytest.mark.parametrize(("stage", "kill_at", "output"), KILLS, ids=[k[0] for k in KILLS])
def test_killed_stage_reruns_to_identical_outputs(
    killed_project: Path, reference: Path, kill_hook: Path, stage: str, kill_at: str, output: str
) -> None:
    """SIGKILL partway through a stage's first run: nothing half-written is published and DVC records
    nothing; the next `dvc repro` runs only that stage (a fold's training trains its finished networks
    again and resumes the one in progress from its last checkpoint, and says so), its outputs are
    byte-identical to the uninterrupted run's, so every stage downstream stays up to date."""
    forget(killed_project, stage)
    hook = {"PYTHONPATH": str(kill_hook), "PF_TEST_KILL": kill_at}
    killed = run(killed_project, "dvc", "repro", "--no-run-cache", "--single-item", stage, env=hook, check=False)
    assert killed.returncode != 0 and ran_stages(killed.stdout) == {stage}, killed.stdout[-2000:] + killed.stderr[-2000:]
    assert not (killed_project / output).exists(), "a killed stage publishes nothing"
    assert stage not in lock_outs(killed_project), "DVC records nothing of a killed stage"
    resumed = run(killed_project, "dvc", "repro", "--no-run-cache", "report")
    assert ran_stages(resumed.stdout) == {stage}, resumed.stdout[-2000:]
    if stage.startswith("train@"):
        assert "resuming eth_ucy/eth/motion from" in resumed.stdout and "last.ckpt" in resumed.stdout, resumed.stdout[-3000:]
    else:
        target = killed_project / output
        assert list(target.parent.glob(f".{target.name}.*.tmp")) == [], "the killed run's temporary is gone"
    assert lock_outs(killed_project) == lock_outs(reference)
    assert_same_outputs(killed_project, reference, stage)


# --- concurrent experiments ----------------------------------------------------------------------


def test_two_queued_experiments_run_at_once_into_one_mlflow_database(reference: Path, tmp_path: Path) -> None:
    """`dvc exp run --queue` twice, `dvc queue start -j 2`: both succeed, each has its MLflow runs
    (tagged with its experiment name, with its params and metrics), and the database is intact."""
    import mlflow

    project = copy_project(reference, tmp_path / "project")
    sigmas = {"sigma-10": 10.0, "sigma-40": 40.0}
    for name, sigma in sigmas.items():
        run(project, "dvc", "exp", "run", "--queue", "-n", name, "-S", f"eval.cvm_s.heading_sigma_deg={sigma}", "report")
    run(project, "dvc", "queue", "start", "-j", "2")
    deadline = time.monotonic() + 540
    while time.monotonic() < deadline:
        status = run(project, "dvc", "queue", "status").stdout
        if not any(word in status for word in ("Queued", "Running")):
            break
        time.sleep(3)
    assert status.count("Success") == 2, status + run(project, "dvc", "queue", "logs", "sigma-10", check=False).stdout[-2000:]
    mlflow.set_tracking_uri(f"sqlite:///{project / 'mlflow.db'}")
    runs = mlflow.search_runs(experiment_names=["evaluate"])
    for name, sigma in sigmas.items():
        mine = runs[runs["tags.dvc_exp"] == name]
        assert set(mine["tags.method"]) >= {"linear", "cvm", "cvm_s", "pf"}, name
        assert (mine["params.eval.cvm_s.heading_sigma_deg"] == str(sigma)).all(), name
        assert mine["metrics.test/minADE_20"].notna().any() and mine["metrics.test/ADE"].notna().any(), name
    shown = json.loads(run(project, "dvc", "exp", "show", "--json").stdout)
    assert json.dumps(shown).count('"sigma-') >= 2
    with sqlite3.connect(project / "mlflow.db") as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
