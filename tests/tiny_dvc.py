"""The tiny project as a git + DVC repository after one uninterrupted `dvc repro report` (one ETH/UCY
fold, the fine-tuned `full` model only), and the helpers the slow reliability tests
(tests/test_reliability_*.py) use on copies of it. The reference is built once per test session, also
across `make test-slow`'s pytest processes: the first to ask builds it under a file lock in their shared
temporary folder, the others wait for it and then read it."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from filelock import FileLock
from omegaconf import OmegaConf

import synthetic
from conftest import REPO
from potential_field.models.build import NETWORKS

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
TIMINGS = {"wall_seconds", "validation_seconds", "samples_per_second", "seconds", "peak_rss_mb"}  # differ between runs by nature: records/ only

# Every stage `dvc repro report` runs on the tiny project: each kind once (ETH/UCY, fold eth: its five
# networks in one stage, fine-tuning one variant: the e2e test, tests/test_pipeline_e2e.py, trains and
# reports all three).
STAGES = ["ingest@eth_ucy", "windows@eth_ucy", "label@eth_ucy", "neighbours@eth_ucy", "patches@eth_ucy", "train@eth", "finetune@eth",
          "evaluate@eth", "report"]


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


def lock_outs(project: Path) -> dict[str, dict[str, str]]:
    """Stage -> {output path: md5} from dvc.lock."""
    stages = yaml.safe_load((project / "dvc.lock").read_text())["stages"]
    return {s: {o["path"]: o["md5"] for o in e.get("outs", [])} for s, e in stages.items()}


def stage_records(stage: str) -> list[str]:
    """The cost records ``stage`` writes beside its outputs (records/: no DVC outputs, so not in dvc.lock)."""
    kind, _, item = stage.partition("@")
    if kind in ("label", "neighbours", "patches"):
        return [f"records/stages/{kind}-{item}.json"]
    if kind == "train":
        return [f"records/train/{item}/{net}.json" for net in NETWORKS]
    return [f"records/train/{item}/finetune.json"] if kind == "finetune" else []


def without_timings(record: object) -> object:
    """A JSON record without its timing fields, at any depth (fine-tuning records one per variant)."""
    if isinstance(record, dict):
        return {k: without_timings(v) for k, v in record.items() if k not in TIMINGS}
    return record


def comparable(path: Path) -> object:
    """A file's bytes, or for a JSON record its content without the timing fields."""
    if path.suffix == ".json" and "records" in path.parts:
        return without_timings(json.loads(path.read_text()))
    return path.read_bytes()


def assert_same_outputs(project: Path, reference: Path, stage: str) -> None:
    """Every output of ``stage`` (files, or every file of a folder) and its records equal the reference run's."""
    outs = [*lock_outs(reference)[stage], *stage_records(stage)]
    assert outs, stage
    for out in outs:
        ours, theirs = project / out, reference / out
        files = sorted(p.relative_to(theirs) for p in theirs.rglob("*") if p.is_file()) if theirs.is_dir() else [Path()]
        if theirs.is_dir():
            assert sorted(p.relative_to(ours) for p in ours.rglob("*") if p.is_file()) == files, out
        for relative in files:
            assert comparable(ours / relative) == comparable(theirs / relative), f"{stage}: {out}/{relative}"


def write_dvc_project(project: Path, tiny_params: dict, evaluations: list[str]) -> None:
    """The tiny config training only ``evaluations``, ``dvc.yaml`` and the code in ``project`` (its
    ``data/raw`` aside), and both metrics folders the report reads, with or without folds (a
    ``.gitkeep`` keeps an empty one in git)."""
    params = json.loads(json.dumps(tiny_params))
    params["evaluations"] = {key: params["evaluations"][key] for key in evaluations}
    examples = params["figures"]["predictions"]["examples"]  # the schema: an example's fold is one of evaluations
    params["figures"]["predictions"]["examples"] = {name: e for name, e in examples.items() if e["fold"] in evaluations}
    pairs = params["transfer"]["pairs"]  # and a transfer pair's two folds
    params["transfer"]["pairs"] = {name: p for name, p in pairs.items() if p["train"] in evaluations and p["test"] in evaluations}
    OmegaConf.save(OmegaConf.create(params), project / "params.yaml")
    shutil.copy(REPO / "dvc.yaml", project / "dvc.yaml")
    for name in ("pipeline", "src"):
        shutil.copytree(REPO / name, project / name, ignore=shutil.ignore_patterns("__pycache__"))
    for benchmark in ("eth_ucy", "sdd"):
        (project / "metrics" / benchmark).mkdir(parents=True, exist_ok=True)
        (project / "metrics" / benchmark / ".gitkeep").touch()


def copy_project(reference: Path, target: Path) -> Path:
    """A copy of the reference project (its git history, DVC cache and MLflow database too)."""
    shutil.copytree(reference, target, symlinks=True)
    shutil.rmtree(target / ".dvc" / "tmp", ignore_errors=True)  # DVC's state and locks of the original
    return target


def build_reference(project: Path, tiny_params: dict) -> None:
    """The tiny project in ``project`` as a git + DVC repository after one `dvc repro report`, committed."""
    synthetic.write_raw_tree(project / "data" / "raw")
    params = {**tiny_params, "ablation": {"name": "full", "variants": ["full"]}}
    write_dvc_project(project, params, ["eth"])  # one fold: every stage kind, quickly
    (project / ".gitignore").write_text("/mlflow.db\n/mlruns/\n/.cache/\n__pycache__/\n")
    run(project, "git", "init", "-q")
    run(project, "dvc", "init", "-q")
    run(project, "git", "add", "-A")
    run(project, "git", "commit", "-qm", "tiny project")
    done = run(project, "dvc", "repro", "report")
    assert ran_stages(done.stdout) == set(STAGES), done.stdout[-2000:]
    run(project, "git", "add", "-A")
    run(project, "git", "commit", "-qm", "reproduced")


@pytest.fixture(scope="session")
def reference(tmp_path_factory: pytest.TempPathFactory, tiny_params: dict, worker_id: str) -> Path:
    """The reference project, built once per session (``build_reference``); tests read it or copy it."""
    base = tmp_path_factory.getbasetemp()
    shared = base if worker_id == "master" else base.parent  # pytest-xdist's workers share the parent
    project, built = shared / "reference", shared / "reference.built"
    with FileLock(str(shared / "reference.lock")):
        if not built.is_file():
            shutil.rmtree(project, ignore_errors=True)  # a build that failed part-way
            project.mkdir()
            build_reference(project, tiny_params)
            built.touch()
    return project


@pytest.fixture(scope="module")
def kill_hook(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder holding the kill hook as ``sitecustomize.py`` (for PYTHONPATH)."""
    folder = tmp_path_factory.mktemp("kill_hook")
    (folder / "sitecustomize.py").write_text(KILL_HOOK)
    return folder
