"""Input paths that are not readable regular files (issue 17, class 3): one line, exit code 2, no hang.

Every input (raw split files, annotations, H_SDD.txt, estimated_scales.yaml, scene images,
homographies, params.yaml, predict's --tracks/--image/--homography and the checkpoints it loads)
goes through `potential_field.paths.readable_file` before anything opens it. A FIFO would block
its reader forever, so every case runs under an alarm. The permission cases run the stage as an
unprivileged user (``setpriv``), since root reads any file whatever its mode.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

import synthetic
from conftest import REPO, write_tiny_project
from pipeline import ingest as ingest_stage
from potential_field.cli import main as cli_main
from potential_field.config import run_stage
from potential_field.errors import InputError, OutputError
from potential_field.evaluation.report import write_reports
from potential_field.paths import glob_files, readable_file
from test_reliability import OWN_SCENE, fails_with, no_files_under, user_tracks  # noqa: F401 (a fixture)


def _replace(path: Path, kind: str) -> None:
    """``path`` (a file, or nothing) becomes a ``kind``: directory, dangling link, FIFO or device."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    if kind == "directory":
        path.mkdir()
        (path / "inside.txt").write_text("a folder named like the file\n")
    elif kind == "dangling_link":
        path.symlink_to(path.with_name(path.name + ".gone"))
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "device":
        path.symlink_to("/dev/zero")  # endless zeros: reading it to the end never ends
    else:
        raise ValueError(kind)


KINDS = {
    "directory": "is a directory, not a file",
    "dangling_link": "is a dangling symbolic link",
    "fifo": "is a named pipe (FIFO), not a regular file",
    "device": "is a character device, not a regular file",
}


# --- the helper itself ----------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_readable_file_names_what_the_path_is(tmp_path: Path, deadline: None, kind: str) -> None:
    path = tmp_path / "input.txt"
    _replace(path, kind)
    with pytest.raises(InputError) as error:
        readable_file(path)
    assert str(error.value).startswith(f"{path}: {KINDS[kind]}"), str(error.value)


def test_readable_file_accepts_a_file_and_a_link_to_one(tmp_path: Path) -> None:
    (tmp_path / "real.txt").write_text("x\n")
    (tmp_path / "link.txt").symlink_to("real.txt")
    assert readable_file(tmp_path / "real.txt") == tmp_path / "real.txt"
    assert readable_file(tmp_path / "link.txt") == tmp_path / "link.txt"


def test_readable_file_other_cases(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"tracks file is missing$"):
        readable_file(tmp_path / "nothing.csv", "tracks file is missing")
    (tmp_path / "loop").symlink_to("loop")
    with pytest.raises(InputError, match=r"is a symbolic link loop$"):
        readable_file(tmp_path / "loop")
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match=r"a folder in its path is a file"):
        readable_file(tmp_path / "file" / "below.txt")


def test_glob_keeps_dangling_links(tmp_path: Path) -> None:
    """Path.glob drops a dangling link whose name the pattern spells out; the data must not lose it."""
    (tmp_path / "a" / "video1").mkdir(parents=True)
    (tmp_path / "a" / "video1" / "annotations.txt").symlink_to("gone.txt")
    assert list(tmp_path.glob("*/video*/annotations.txt")) == []
    assert glob_files(tmp_path, "*/video*/annotations.txt") == [tmp_path / "a" / "video1" / "annotations.txt"]


# --- every input of the stages and of predict -----------------------------------------------------

INGEST_INPUTS = [
    # (role, dataset, path)
    ("eth_split_file", "eth_ucy", "data/raw/eth_ucy/sgan_splits/eth/test/biwi_eth.txt"),
    ("eth_image", "eth_ucy", "data/raw/eth_ucy/eth/reference.png"),
    ("eth_homography", "eth_ucy", "data/raw/eth_ucy/hotel/H_img2world_uv.txt"),
    ("params_yaml", "eth_ucy", "params.yaml"),
    ("trajnet_split_file", "sdd_trajnet", "data/raw/sdd/trajnet_split/train/gates_2.txt"),
    ("h_sdd", "sdd_trajnet", "data/raw/sdd/H_SDD.txt"),
    ("sdd_image", "sdd_trajnet", "data/raw/sdd/raw/quad/video0/reference.jpg"),
    ("raw_annotations", "sdd_raw", "data/raw/sdd/raw/gates/video2/annotations.txt"),
    ("estimated_scales", "sdd_raw", "data/raw/sdd/estimated_scales.yaml"),
]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("dataset", "path"), [i[1:] for i in INGEST_INPUTS], ids=[i[0] for i in INGEST_INPUTS])
def test_ingest_input_not_a_readable_file(tiny_project: Path, capsys, deadline: None, dataset: str, path: str, kind: str) -> None:
    _replace(Path(path), kind)
    fails_with(capsys, lambda: run_stage(ingest_stage.main, ["--dataset", dataset]), KINDS[kind], f"{path}:")
    no_files_under("data/trajectories")


PREDICT_INPUTS = [
    # (role, path, extra arguments)
    ("tracks", "tracks.csv", ["--scene", "eth"]),
    ("own_image", "mine/scene.png", OWN_SCENE),
    ("own_homography", "mine/H.txt", OWN_SCENE),
    ("scene_image", "data/raw/eth_ucy/eth/reference.png", ["--scene", "eth"]),
    ("checkpoint", "models/eth_ucy/eth/env.ckpt", ["--scene", "eth"]),
]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("path", "extra"), [i[1:] for i in PREDICT_INPUTS], ids=[i[0] for i in PREDICT_INPUTS])
def test_predict_input_not_a_readable_file(user_tracks: Path, capsys, deadline: None, path: str, extra: list[str], kind: str) -> None:  # noqa: F811
    _replace(Path(path), kind)
    args = ["predict", "--tracks", "tracks.csv", "--out", "out/pred.parquet", *extra]
    fails_with(capsys, lambda: cli_main(args), KINDS[kind], f"{path}:")
    no_files_under("out")


# --- permissions, as a user root's override does not apply to --------------------------------------

NOBODY = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]


def _as_unprivileged(command: list[str], cwd: Path) -> subprocess.CompletedProcess:
    prefix = NOBODY if os.geteuid() == 0 else []
    env = os.environ | {"PYTHONPATH": str(REPO), "PYTHONDONTWRITEBYTECODE": "1", "HOME": str(cwd), "MLFLOW_TRACKING_URI": f"sqlite:///{cwd}/mlflow.db"}
    return subprocess.run(prefix + command, cwd=cwd, env=env, capture_output=True, text=True, timeout=180)


@pytest.fixture
def open_project(tiny_params: dict) -> Iterator[Path]:
    """A tiny project every user can read and write (outside pytest's private tmp folders)."""
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("running as root and setpriv is not installed: cannot drop root's read override")
        probe = subprocess.run([*NOBODY, sys.executable, "-c", "import potential_field.paths, pipeline.ingest"],
                               capture_output=True, text=True, timeout=120, env=os.environ | {"PYTHONPATH": str(REPO)})  # fmt: skip
        if probe.returncode != 0:
            pytest.skip(f"uid 65534 cannot run this interpreter and project ({probe.stderr.strip()[-200:]})")
    root = Path(tempfile.mkdtemp(prefix="pf-permissions-"))
    try:
        write_tiny_project(root, tiny_params)
        rows = synthetic.walkers(4, 12, 0, 10, seed=7)
        (root / "tracks.csv").write_text("frame,agent_id,x,y\n" + "".join(f"{f},{a},{x},{y}\n" for f, a, x, y in rows))
        for folder in [root, *(p for p in root.rglob("*") if p.is_dir())]:
            folder.chmod(0o777)
        for file in (p for p in root.rglob("*") if p.is_file()):
            file.chmod(0o644)
        yield root
    finally:
        shutil.rmtree(root, ignore_errors=True)


def test_a_read_only_output_folder_is_one_error(open_project: Path) -> None:
    """A read-only ``data/trajectories/`` (as a user root's override does not apply to): ingest's first
    output cannot be made, one line naming it; used to be a PermissionError traceback."""
    folder = open_project / "data" / "trajectories"
    folder.mkdir()
    folder.chmod(0o555)
    done = _as_unprivileged([sys.executable, "-m", "pipeline.ingest", "--dataset", "eth_ucy"], open_project)
    assert done.returncode == 2, (done.returncode, done.stderr[-2000:])
    assert done.stderr.strip().splitlines()[-1] == "error: data/trajectories/eth_ucy.parquet: cannot write output here: permission denied", done.stderr[-2000:]
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("blocked", ["eth_ucy.md", "transfer.json"], ids=["second_output", "last_output"])
def test_the_reports_are_written_all_or_none(tmp_path: Path, blocked: str) -> None:
    """A folder at one of the report stage's outputs (issue 37's third hostile trial): `reports/eth_ucy.json` was
    written, then the stage failed on `reports/eth_ucy.md`; now every temporary is made before any is renamed."""
    reports = tmp_path / "reports"
    (reports / blocked).mkdir(parents=True)
    contents = {name: ({"scores": 1}, f"# {name}\n") for name in ("eth_ucy", "sdd", "transfer")}
    with pytest.raises(OutputError, match=rf"^{reports / blocked}: cannot write output here: is a directory$"):
        write_reports(contents, reports)
    assert [path.name for path in reports.iterdir()] == [blocked], "no report written, no temporary left"
    (reports / blocked).rmdir()
    write_reports(contents, reports)
    assert (reports / "sdd.json").read_text() == '{\n  "scores": 1\n}\n' and (reports / "sdd.md").read_text() == "# sdd\n"


PERMISSION_CASES = [
    # (role, path made unreadable, command)
    ("eth_split_file", "data/raw/eth_ucy/sgan_splits/eth/test/biwi_eth.txt", ["-m", "pipeline.ingest", "--dataset", "eth_ucy"]),
    ("eth_image", "data/raw/eth_ucy/eth/reference.png", ["-m", "pipeline.ingest", "--dataset", "eth_ucy"]),
    ("params_yaml", "params.yaml", ["-m", "pipeline.ingest", "--dataset", "eth_ucy"]),
    ("raw_annotations", "data/raw/sdd/raw/gates/video2/annotations.txt", ["-m", "pipeline.ingest", "--dataset", "sdd_raw"]),
    ("predict_tracks", "tracks.csv", ["-m", "potential_field.cli", "predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "out/p.parquet"]),
]


@pytest.mark.parametrize(("path", "command"), [c[1:] for c in PERMISSION_CASES], ids=[c[0] for c in PERMISSION_CASES])
def test_input_without_read_permission(open_project: Path, path: str, command: list[str]) -> None:
    (open_project / path).chmod(0o200)  # write-only: exists, is a regular file, cannot be read
    done = _as_unprivileged([sys.executable, *command], open_project)
    assert done.returncode == 2, (done.returncode, done.stderr[-2000:])
    assert done.stderr.strip().splitlines()[-1] == f"error: {path}: cannot be read (permission denied)", done.stderr[-2000:]
    assert not (open_project / "data" / "trajectories").exists() and not (open_project / "out").exists()
