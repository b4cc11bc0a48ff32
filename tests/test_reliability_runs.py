"""Reliability, slow part, on the tiny project under DVC (one ETH/UCY fold, `dvc repro report`):
determinism of every stage, a SIGKILL of each stage kind followed by a rerun, and two queued
experiments running at once (`dvc queue start -j 2`) into one MLflow database."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from omegaconf import OmegaConf

import synthetic
from conftest import REPO
from potential_field.models.build import NETWORKS

pytestmark = pytest.mark.slow

# Installed through PYTHONPATH in every process DVC starts; inert unless PF_TEST_KILL is set, and only
# in stage processes (`python -m pipeline.<stage>`). It delivers SIGKILL to the stage itself at an
# exact point, so the test is deterministic where an outside kill would race the stage:
# "before:<path>" just before the atomic rename that would publish <path> (all written, nothing
# published), "after:<path>" just after a rename onto <path> (Lightning's last.ckpt of epoch 0).
KILL_HOOK = '''
import os, shutil, signal, sys

_spec = os.environ.get("PF_TEST_KILL", "")
if _spec and any(arg.startswith("pipeline.") for arg in sys.orig_argv):
    _when, _suffix = _spec.split(":", 1)

    def _killing(rename):
        def wrapped(src, dst, *args, **kwargs):
            hit = os.fspath(dst).endswith(_suffix)
            if hit and _when == "before":
                os.kill(os.getpid(), signal.SIGKILL)
            result = rename(src, dst, *args, **kwargs)
            if hit and _when == "after":
                os.kill(os.getpid(), signal.SIGKILL)
            return result
        return wrapped

    os.replace = _killing(os.replace)
    shutil.move = _killing(shutil.move)
'''

GIT_IDENTITY = {"GIT_AUTHOR_NAME": "test", "GIT_AUTHOR_EMAIL": "test@example.com", "GIT_COMMITTER_NAME": "test", "GIT_COMMITTER_EMAIL": "test@example.com"}
TIMINGS = {"wall_seconds", "samples_per_second", "seconds", "peak_rss_mb"}  # differ between runs by nature

# Every stage `dvc repro report` runs on the tiny project: each kind once (ETH/UCY, fold eth), each network.
STAGES = ["ingest@eth_ucy", "windows@eth_ucy", "label@eth_ucy", "patches@eth_ucy", *(f"train_{net}@eth" for net in NETWORKS), "evaluate@eth", "report"]


def run(project: Path, *args: str, env: dict[str, str] | None = None, check: bool = True, timeout: int = 600) -> subprocess.CompletedProcess:
    """A command in ``project`` with this environment's bin/ first on PATH (stage commands call `python`)."""
    bin_dir = str(Path(sys.executable).parent)
    full_env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}  # the project's own mlflow.db
    full_env |= {"DVC_NO_ANALYTICS": "1", "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}", **GIT_IDENTITY, **(env or {})}
    program = str(Path(sys.executable).with_name(args[0])) if args[0] == "dvc" else args[0]
    done = subprocess.run([program, *args[1:]], cwd=project, env=full_env, capture_output=True, text=True, timeout=timeout)
    assert not check or done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done


def ran_stages(output: str) -> set[str]:
    return {line.split("'")[1] for line in output.splitlines() if line.startswith("Running stage '")}


def lock_outs(project: Path, timed: bool = False) -> dict[str, dict[str, str]]:
    """Stage -> {output path: md5} from dvc.lock; without the records holding timings unless ``timed``."""
    stages = yaml.safe_load((project / "dvc.lock").read_text())["stages"]
    keep = lambda path: timed or not path.startswith(("metrics/stages/", "metrics/train/"))  # noqa: E731
    return {s: {o["path"]: o["md5"] for o in e.get("outs", []) if keep(o["path"])} for s, e in stages.items()}


def comparable(path: Path) -> object:
    """A file's bytes, or for a JSON metrics record its content without the timing fields."""
    if path.suffix == ".json" and "metrics" in path.parts:
        return {k: v for k, v in json.loads(path.read_text()).items() if k not in TIMINGS}
    return path.read_bytes()


def assert_same_outputs(project: Path, reference: Path, stage: str) -> None:
    """Every output of ``stage`` (files, or every file of a folder) equals the reference run's."""
    outs = lock_outs(reference, timed=True)[stage]
    assert outs, stage
    for out in outs:
        ours, theirs = project / out, reference / out
        files = sorted(p.relative_to(theirs) for p in theirs.rglob("*") if p.is_file()) if theirs.is_dir() else [Path()]
        if theirs.is_dir():
            assert sorted(p.relative_to(ours) for p in ours.rglob("*") if p.is_file()) == files, out
        for relative in files:
            assert comparable(ours / relative) == comparable(theirs / relative), f"{stage}: {out}/{relative}"


def copy_project(reference: Path, target: Path) -> Path:
    """A copy of the reference project (its git history, DVC cache and MLflow database too)."""
    shutil.copytree(reference, target, symlinks=True)
    shutil.rmtree(target / ".dvc" / "tmp", ignore_errors=True)  # DVC's state and locks of the original
    return target


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory, tiny_params: dict) -> Path:
    """The tiny project as a git + DVC repository after one uninterrupted `dvc repro report`, committed."""
    project = tmp_path_factory.mktemp("reference")
    synthetic.write_raw_tree(project / "data" / "raw")
    params = json.loads(json.dumps(tiny_params))
    params["evaluations"] = {"eth": params["evaluations"]["eth"]}  # one fold: every stage kind, quickly
    OmegaConf.save(OmegaConf.create(params), project / "params.yaml")
    shutil.copy(REPO / "dvc.yaml", project / "dvc.yaml")
    for name in ("pipeline", "src"):
        shutil.copytree(REPO / name, project / name, ignore=shutil.ignore_patterns("__pycache__"))
    (project / "metrics" / "sdd").mkdir(parents=True)  # report reads metrics/sdd too; no SDD fold here
    (project / "metrics" / "sdd" / ".gitkeep").touch()
    (project / ".gitignore").write_text("/mlflow.db\n/mlruns/\n/.cache/\n__pycache__/\n")
    run(project, "git", "init", "-q")
    run(project, "dvc", "init", "-q")
    run(project, "git", "add", "-A")
    run(project, "git", "commit", "-qm", "tiny project")
    done = run(project, "dvc", "repro", "report")
    assert ran_stages(done.stdout) == set(STAGES), done.stdout[-2000:]
    run(project, "git", "add", "-A")
    run(project, "git", "commit", "-qm", "reproduced")
    return project


@pytest.fixture(scope="module")
def kill_hook(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder holding the kill hook as ``sitecustomize.py`` (for PYTHONPATH)."""
    folder = tmp_path_factory.mktemp("kill_hook")
    (folder / "sitecustomize.py").write_text(KILL_HOOK)
    return folder


# --- determinism ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rerun_project(reference: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return copy_project(reference, tmp_path_factory.mktemp("rerun") / "project")


@pytest.mark.parametrize("stage", STAGES)
def test_stage_rerun_is_byte_identical(rerun_project: Path, reference: Path, stage: str) -> None:
    """Same inputs, config and seed, a fresh process: the same bytes (Parquet, .npy tensors,
    checkpoints, reports) and the same training and evaluation metrics, timing fields aside."""
    done = run(rerun_project, "dvc", "repro", "--force", "--single-item", stage)
    assert ran_stages(done.stdout) == {stage}
    assert lock_outs(rerun_project)[stage] == lock_outs(reference)[stage]
    assert_same_outputs(rerun_project, reference, stage)


# --- interrupted runs ----------------------------------------------------------------------------

# (stage, kill point, the output a kill must not publish)
KILLS = [
    ("ingest@eth_ucy", "before:data/trajectories/eth_ucy.parquet", "data/trajectories/eth_ucy.parquet"),
    ("windows@eth_ucy", "before:data/windows/eth_ucy.parquet", "data/windows/eth_ucy.parquet"),
    ("label@eth_ucy", "before:data/fields/eth_ucy", "data/fields/eth_ucy"),
    ("patches@eth_ucy", "before:data/patches/eth_ucy", "data/patches/eth_ucy"),
    ("train_env@eth", "after:/.cache/train/eth_ucy/eth/env/last.ckpt", "models/eth_ucy/eth/env.ckpt"),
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
    nothing; the next `dvc repro` runs only that stage (training resumes from its last checkpoint and
    says so), its outputs are byte-identical to the uninterrupted run's, so every stage downstream
    stays up to date."""
    forget(killed_project, stage)
    hook = {"PYTHONPATH": str(kill_hook), "PF_TEST_KILL": kill_at}
    killed = run(killed_project, "dvc", "repro", "--no-run-cache", "--single-item", stage, env=hook, check=False)
    assert killed.returncode != 0 and ran_stages(killed.stdout) == {stage}, killed.stdout[-2000:] + killed.stderr[-2000:]
    assert not (killed_project / output).exists(), "a killed stage publishes nothing"
    assert stage not in lock_outs(killed_project), "DVC records nothing of a killed stage"
    resumed = run(killed_project, "dvc", "repro", "--no-run-cache", "report")
    assert ran_stages(resumed.stdout) == {stage}, resumed.stdout[-2000:]
    if stage.startswith("train_"):
        assert "resuming eth_ucy/eth/env from" in resumed.stdout and "last.ckpt" in resumed.stdout, resumed.stdout[-3000:]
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
