"""Reliability, fast part: bad input everywhere a user gives it, and a full disk. Each case: one
``error: <where>: <message>`` line naming the file (and line) or the config key, exit code 2, and no
output written. The raw-data cases of ingest live in tests/test_ingest.py (test_bad_input_fails_clearly),
the first predict cases in tests/test_predict.py (test_predict_bad_input); RELIABILITY.md lists all."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import synthetic
from conftest import REPO
from pipeline import compose, evaluate, figures, ingest, label, report, train, windows
from potential_field.cli import main as cli_main
from potential_field.config import run_stage
from potential_field.data import atomic


ETH_TEST = Path("data/raw/eth_ucy/sgan_splits/eth/test/biwi_eth.txt")


def fails_with(capsys: pytest.CaptureFixture, call: Callable[[], None], message: str, where: str) -> str:
    """``call`` exits with code 2, and its last stderr line (after any progress bars or library logs)
    is the only ``error:`` line, holding ``where`` and ``message``."""
    with pytest.raises(SystemExit) as exit_info:
        call()
    assert exit_info.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in lines if line.startswith("error: ")]
    assert len(errors) == 1 and lines[-1] == errors[0], lines
    assert errors[0].startswith(f"error: {where}") and message in errors[0], errors[0]
    return errors[0]


def no_files_under(*folders: str) -> None:
    found = [p for folder in folders if Path(folder).exists() for p in Path(folder).rglob("*")]
    assert found == [], f"no output (and no temporary) on error, found {found}"


# --- raw data files (ingest): the cases tests/test_ingest.py does not already have ---------------


def _step_change() -> None:
    """From the middle on, the file is sampled every 6 frames instead of every 10."""
    lines = ETH_TEST.read_text().splitlines(keepends=True)
    middle = len(lines) // 2
    first = float(lines[middle].split("\t")[0])
    rows = [line.split("\t") for line in lines[middle:]]
    shifted = [f"{first + (float(r[0]) - first) * 0.6:.1f}\t" + "\t".join(r[1:]) for r in rows]
    ETH_TEST.write_text("".join(lines[:middle] + shifted))


def _first_off_grid_line() -> int:
    lines = ETH_TEST.read_text().splitlines()
    first = float(lines[0].split("\t")[0])
    return next(i for i, line in enumerate(lines, 1) if (float(line.split("\t")[0]) - first) % 10)


RAW_CASES = [
    # (id, corruption, message, line: None or a callable giving it after the corruption)
    ("sampling_step_changes_mid_file", _step_change, "breaks the file's sampling of every 10 frames", _first_off_grid_line),
    ("truncated_file", lambda: ETH_TEST.write_text(ETH_TEST.read_text()[:-9]), "expected 4 columns, found 3", lambda: len(ETH_TEST.read_text().splitlines())),
    ("zero_bytes", lambda: ETH_TEST.write_bytes(b""), "file has no data rows", None),
]


@pytest.mark.parametrize(("corrupt", "message", "line"), [c[1:] for c in RAW_CASES], ids=[c[0] for c in RAW_CASES])
def test_raw_file_errors(tiny_project: Path, capsys, corrupt, message, line) -> None:
    corrupt()
    where = f"{ETH_TEST}:{line()}:" if line else f"{ETH_TEST}:"
    fails_with(capsys, lambda: run_stage(ingest.main, ["--dataset", "eth_ucy"]), message, where)
    no_files_under("data/trajectories")


# --- predict on the user's own tracks, scene image and homography --------------------------------


@pytest.fixture
def user_tracks(tiny_project: Path) -> Path:
    """4 agents x 12 steps at 10 frames per step in ``tracks.csv`` (no trained networks: every input
    is checked before the networks load)."""
    rows = synthetic.walkers(4, 12, 0, 10, seed=7)
    pd.DataFrame(rows, columns=["frame", "agent_id", "x", "y"]).to_csv("tracks.csv", index=False)
    synthetic.write_image(Path("mine/scene.png"))
    synthetic.write_homography(Path("mine/H.txt"))
    return tiny_project / "tracks.csv"


def _lines() -> list[str]:
    return Path("tracks.csv").read_text().splitlines(keepends=True)


def _write_lines(lines: list[str]) -> None:
    Path("tracks.csv").write_text("".join(lines))


def _shift_tail(frames: int) -> None:
    """Rows from line 30 on are shifted by ``frames``: the sampling step changes mid-file."""
    table = pd.read_csv("tracks.csv")
    table.loc[28:, "frame"] += frames
    table.to_csv("tracks.csv", index=False)


OWN_SCENE = ["--image", "mine/scene.png", "--homography", "mine/H.txt"]
PREDICT_CASES = [
    # (id, corruption, extra arguments, message, where)
    ("duplicate_row", lambda: _write_lines(_lines() + [_lines()[3]]), [], "duplicate row for frame", "tracks.csv:50:"),
    ("extra_field", lambda: _write_lines(_lines()[:5] + ["40,2,1.0,2.0,9\n"] + _lines()[5:]), [], "expected 4 columns, found 5", "tracks.csv:6:"),
    ("truncated_line", lambda: _write_lines(_lines()[:-1] + [_lines()[-1][:6]]), [], "expected 4 columns, found 3", "tracks.csv:49:"),
    ("inf", lambda: _write_lines(_lines()[:7] + ["60,1,inf,2.0\n"] + _lines()[8:]), [], "x 'inf' is not a finite number", "tracks.csv:8:"),
    ("header_only", lambda: _write_lines(_lines()[:1]), [], "tracks file has no data rows", "tracks.csv:"),
    ("zero_bytes", lambda: Path("tracks.csv").write_bytes(b""), [], "tracks file has no data rows", "tracks.csv:"),
    ("not_utf8", lambda: Path("tracks.csv").write_bytes("".join(_lines()[:3]).encode() + b"\xff,1,2,3\n"), [], "not UTF-8 text", "tracks.csv:4:"),
    ("sampling_step_changes_mid_file", lambda: _shift_tail(5), [], "is off the grid of 10 frames per step", "tracks.csv:2:"),
    ("image_missing", lambda: Path("mine/scene.png").unlink(), OWN_SCENE, "scene image is missing", "mine/scene.png:"),
    ("image_corrupt", lambda: Path("mine/scene.png").write_bytes(b"\x89PNG\r\n\x1a\nbroken"), OWN_SCENE, "scene image cannot be decoded", "mine/scene.png:"),
    ("scene_image_missing", lambda: Path("data/raw/eth_ucy/eth/reference.png").unlink(), ["--scene", "eth"], "scene image is missing", "data/raw/eth_ucy/eth/reference.png:"),
    ("homography_singular", lambda: synthetic.write_homography(Path("mine/H.txt"), np.ones((3, 3))), OWN_SCENE, "singular", "mine/H.txt:"),
    ("homography_not_3x3", lambda: synthetic.write_homography(Path("mine/H.txt"), np.eye(4)), OWN_SCENE, "must be 3x3, found shape 4x4", "mine/H.txt:"),
    ("homography_not_numeric", lambda: Path("mine/H.txt").write_text("1 0 0\n0 one 0\n0 0 1\n"), OWN_SCENE, "homography is not numeric", "mine/H.txt:"),
    ("image_without_homography", lambda: None, ["--image", "mine/scene.png"], "give both your scene image and its homography", "--image/--homography:"),
    ("no_samples", lambda: None, ["--scene", "eth", "--k", "0"], "needs at least one sample, got 0", "--k:"),
    ("k_not_a_multiple_of_the_modes", lambda: None, ["--scene", "eth", "--k", "5"],
     "the modes sampler draws K in multiples of the model's 20 learned modes (model.modes.count), got 5; choose another sampler of samplers for this K (--sampler)", "--k:"),
    ("unknown_sampler", lambda: None, ["--scene", "eth", "--sampler", "best"], "unknown sampler 'best' (known: iid, qmc, qmc_narrow, mixture, endpoint, modes)", "--sampler:"),
    ("fold_not_trained", lambda: None, ["--scene", "eth"], "checkpoint of the env network is missing (written by stage train@eth; rerun it: dvc repro train@eth)", "models/eth_ucy/eth/env.ckpt:"),
]


@pytest.mark.parametrize(("corrupt", "extra", "message", "where"), [c[1:] for c in PREDICT_CASES], ids=[c[0] for c in PREDICT_CASES])
def test_predict_input_errors(user_tracks: Path, capsys, corrupt, extra, message, where) -> None:
    corrupt()
    scene = [] if {"--scene", "--image"} & set(extra) else ["--scene", "eth"]
    args = ["predict", "--tracks", "tracks.csv", "--out", "out/pred.parquet", *scene, *extra]
    fails_with(capsys, lambda: cli_main(args), message, where)
    no_files_under("out")


def test_predict_console_script_exits_2(user_tracks: Path) -> None:
    """The installed command itself (not only its main): one line on stderr, exit code 2."""
    _write_lines(_lines()[:1])
    done = subprocess.run(
        [str(Path(sys.executable).with_name("potential-field")), "predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "pred.parquet"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2 and done.stderr.strip() == "error: tracks.csv: tracks file has no data rows", done.stderr
    assert not Path("pred.parquet").exists()


# --- configuration: overrides, params.yaml, names of folds ---------------------------------------


@pytest.fixture
def conf_project(tiny_project: Path) -> Path:
    """The tiny project with the repository's conf/ beside params.yaml (so stages check value types)."""
    shutil.copytree(REPO / "conf", tiny_project / "conf")
    return tiny_project


def _set_param(dotted: str, value: object) -> None:
    params = yaml.safe_load(Path("params.yaml").read_text())
    *parents, leaf = dotted.split(".")
    node = params
    for part in parents:
        node = node[part]
    if value is None:
        del node[leaf]
    else:
        node[leaf] = value
    Path("params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))


CONFIG_CASES = [
    # (id, change to params.yaml or None, entry point + arguments, message, where)
    ("compose_unknown_key", None, (compose.main, ["unknown.key=1"]), "Could not override 'unknown.key'", "conf:"),
    ("compose_misspelt_nested_key", None, (compose.main, ["eval.cvm_s.heading_sigma=10"]), "Could not override 'eval.cvm_s.heading_sigma'", "conf:"),
    ("compose_wrong_type", None, (compose.main, ["eval.k_samples=abc"]), "eval.k_samples: must be a valid integer, found 'abc'", "conf:"),
    ("compose_unknown_group_option", None, (compose.main, ["trainer=tpu"]), "Could not find 'trainer/tpu'", "conf:"),
    ("compose_unknown_sampler", None, (compose.main, ["sampler=best"]), "Could not find 'sampler/best'", "conf:"),
    ("compose_foreign_sampler_key", None, (compose.main, ["+sampler.candidates=100"]), "sampler.candidates: not a key of the modes sampler (its keys: spread)", "conf:"),
    ("compose_sampler_key_missing", None, (compose.main, ["~samplers.mixture.component_share"]), "samplers.mixture.component_share: the mixture sampler needs it", "conf:"),
    ("compose_smoothed_k_above_obs", None, (compose.main, ["+model.speed.smoothed_speed_steps=[2,9]"]), "model.speed.smoothed_speed_steps: [2, 9] has a k above windows.eth_ucy.obs_len (8)", "conf:"),
    ("compose_smoothed_k_twice", None, (compose.main, ["+model.speed.smoothed_speed_steps=[2,2]"]), "model.speed.smoothed_speed_steps: lists a k twice: [2, 2]", "conf:"),
    ("compose_too_few_candidates", None, (compose.main, ["samplers.endpoint.candidates=5"]), "samplers.endpoint.candidates: 5 is below eval.k_samples (20)", "conf:"),
    ("compose_sampler_force_missing", None, (compose.main, ["~samplers.qmc.social_force"]), "samplers.qmc.social_force: missing key", "conf:"),
    ("compose_sampler_force_not_bool", None, (compose.main, ["samplers.qmc.social_force=maybe"]), "samplers.qmc.social_force: must be a valid boolean, found 'maybe'", "conf:"),
    ("compose_endpoint_temperature", None, (compose.main, ["samplers.endpoint.temperature=0"]), "samplers.endpoint.temperature: must be greater than 0, found 0", "conf:"),
    ("compose_qmc_temperature_missing", None, (compose.main, ["~samplers.qmc.temperature"]), "samplers.qmc.temperature: the qmc sampler needs it", "conf:"),
    ("compose_calibrated_not_compared", None, (compose.main, ["calibrated_sampler=best"]), "calibrated_sampler: 'best' is not a key of samplers (iid, qmc, qmc_narrow, mixture, endpoint, modes)", "conf:"),
    ("compose_modes_without_modes", None, (compose.main, ["model.modes.count=0"]), "sampler: the modes sampler needs model.modes.count > 0 dividing eval.k_samples (20), found 0", "conf:"),
    ("compose_compared_modes_without_modes", None, (compose.main, ["model.modes.count=0", "sampler=qmc_narrow"]),
     "samplers.modes: the modes sampler needs model.modes.count > 0 dividing eval.k_samples (20), found 0", "conf:"),
    ("compose_modes_not_dividing_k", None, (compose.main, ["model.modes.count=3"]), "dividing eval.k_samples (20), found 3", "conf:"),
    ("compose_profile_scale", None, (compose.main, ["sampler=profile", "sampler.turn_scale=11"]), "sampler.turn_scale: must be less than or equal to 10, found 11", "conf:"),
    ("stage_wrong_type", ("data.eth_ucy.frames_per_step", "ten"), (ingest.main, ["--dataset", "eth_ucy"]),
     "data.eth_ucy.frames_per_step: must be a valid integer, found 'ten'", "params.yaml:"),
    ("stage_wrong_type_bool", ("trainer.deterministic", "yes please"), (windows.main, ["--dataset", "eth_ucy"]),
     "trainer.deterministic: must be a valid boolean", "params.yaml:"),
    ("stage_missing_key", ("eval.k_samples", None), (report.main, []), "eval.k_samples: missing key", "params.yaml:"),
    ("unknown_fold", None, (train.main, ["--net", "env", "--fold", "mars"]), "missing key 'evaluations.mars'", "params.yaml:"),
]  # fmt: skip


@pytest.mark.parametrize(("change", "entry", "message", "where"), [c[1:] for c in CONFIG_CASES], ids=[c[0] for c in CONFIG_CASES])
def test_config_errors(conf_project: Path, capsys, change, entry, message, where) -> None:
    if change:
        _set_param(*change)
    before = Path("params.yaml").read_bytes()
    main, argv = entry
    fails_with(capsys, lambda: run_stage(main, argv), message, where)
    assert Path("params.yaml").read_bytes() == before, "params.yaml is left as it was"
    no_files_under("data/trajectories", "data/windows", "reports", "models", "metrics")


def test_dvc_exp_run_rejects_an_unknown_key(conf_project: Path) -> None:
    """`dvc exp run -S unknown.key=1` (Hydra composition on): DVC's own error names the key, nothing runs."""
    env = {**os.environ, "DVC_NO_ANALYTICS": "1", "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@t"}
    Path("dvc.yaml").write_text("stages:\n  echo:\n    cmd: echo ran > ran.txt\n    params:\n      - eval.k_samples\n    outs:\n      - ran.txt\n")
    dvc = str(Path(sys.executable).with_name("dvc"))
    for command in (["git", "init", "-q"], [dvc, "init", "-q"], [dvc, "config", "hydra.enabled", "True"], ["git", "add", "-A"], ["git", "commit", "-qm", "init"]):
        subprocess.run(command, check=True, env=env, capture_output=True)
    before = Path("params.yaml").read_bytes()
    done = subprocess.run([dvc, "exp", "run", "-S", "unknown.key=1"], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode != 0
    assert "Could not override 'unknown.key'" in (done.stderr + done.stdout).splitlines()[0], done.stderr
    assert Path("params.yaml").read_bytes() == before and not Path("ran.txt").exists()


# --- configurations that produce nothing ---------------------------------------------------------

NO_WINDOW_CASES = [
    # (id, key of params.yaml, value, message)
    ("frames_per_step_halved", "data.eth_ucy.frames_per_step", 5,
     "windows.eth_ucy: no window of obs_len + pred_len = 20 consecutive steps of data.eth_ucy.frames_per_step = 5 frames with "
     "min_agents = 2 targets present throughout, starting at a multiple of stride = 1 (the longest track spans 1 step); lower these values"),
    ("pred_len_beyond_the_tracks", "windows.eth_ucy.pred_len", 50,
     "no window of obs_len + pred_len = 58 consecutive steps of data.eth_ucy.frames_per_step = 10 frames with min_agents = 2 targets "
     "present throughout, starting at a multiple of stride = 1 (the longest track spans 40 steps)"),
    ("min_agents_beyond_the_crowd", "windows.eth_ucy.min_agents", 7, "with min_agents = 7 targets present throughout"),
]  # fmt: skip


@pytest.mark.parametrize(("key", "value", "message"), [c[1:] for c in NO_WINDOW_CASES], ids=[c[0] for c in NO_WINDOW_CASES])
def test_a_config_that_gives_no_window_stops_the_windows_stage(tiny_project: Path, capsys, key: str, value: int, message: str) -> None:
    """Used to write an empty windows table with exit code 0 (and every later stage worked on nothing)."""
    _set_param(key, value)
    run_stage(ingest.main, ["--dataset", "eth_ucy"])
    capsys.readouterr()
    fails_with(capsys, lambda: run_stage(windows.main, ["--dataset", "eth_ucy"]), message, "params.yaml: windows.eth_ucy: no window")
    no_files_under("data/windows")


def test_a_fold_whose_test_files_hold_no_target_stops_evaluate_naming_the_keys(tiny_project: Path, capsys) -> None:
    """The eth fold's test recording is shorter than obs_len + pred_len (20 steps); the other files still give windows."""
    synthetic.write_eth_file(ETH_TEST, synthetic.walkers(6, 15, 780, 10, seed=1))
    for stage in (ingest, windows):
        run_stage(stage.main, ["--dataset", "eth_ucy"])
    capsys.readouterr()
    fails_with(capsys, lambda: run_stage(evaluate.main, ["--benchmark", "eth_ucy", "--fold", "eth", "--dataset", "eth_ucy"]),
               "no target in the files ['biwi_eth.txt'] (a target is present for windows.eth_ucy.obs_len + pred_len consecutive steps of "
               "data.eth_ucy.frames_per_step frames; scene windows also start every windows.eth_ucy.stride steps and need "
               "windows.eth_ucy.min_agents targets of windows.eth_ucy.target_types)", "data/windows/eth_ucy.parquet:")  # fmt: skip
    no_files_under("metrics")


# --- a full disk ----------------------------------------------------------------------------------


def _disk_fills_up(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every write into an atomic temporary fails with ENOSPC after writing a few bytes."""

    def full(path: object) -> None:
        with open(path, "wb") as partial:  # type: ignore[arg-type]
            partial.write(b"PAR1")  # what a write leaves before the disk fills up
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    write_bytes = Path.write_bytes
    monkeypatch.setattr(atomic.pq, "write_table", lambda table, path, **_: full(path))
    monkeypatch.setattr(Path, "write_bytes", lambda self, data: full(self) if self.name.endswith(".tmp") else write_bytes(self, data))


DISK_CASES = [
    # (id, stages run first, stage that hits the full disk, its output)
    ("ingest_file", [], (ingest.main, ["--dataset", "eth_ucy"]), "data/trajectories/eth_ucy.parquet"),
    ("label_directory", [ingest, windows], (label.main, ["--dataset", "eth_ucy"]), "data/fields/eth_ucy"),
    ("train_checkpoint", "tensors", (train.main, ["--net", "inertial", "--fold", "eth"]), "models/eth_ucy/eth/inertial.ckpt"),
]


@pytest.mark.parametrize(("before", "entry", "output"), [c[1:] for c in DISK_CASES], ids=[c[0] for c in DISK_CASES])
def test_disk_full_is_one_clear_error(request, tiny_project: Path, monkeypatch, capsys, before, entry, output) -> None:
    if before == "tensors":
        request.getfixturevalue("tensors")
    else:
        for stage in before:
            run_stage(stage.main, ["--dataset", "eth_ucy"])
    capsys.readouterr()
    _disk_fills_up(monkeypatch)
    main, argv = entry
    fails_with(capsys, lambda: run_stage(main, argv), "cannot write output: no space left on device", f"{output}:")
    target = Path(output)
    assert not target.exists(), "no partial output"
    assert list(target.parent.glob(f".{target.name}.*")) == [], "no temporary left behind"


def test_disk_full_for_memory_mapped_shards_is_one_clear_error(tiny_project: Path, monkeypatch, capsys) -> None:
    """The label shards are memory-mapped: their blocks are claimed up front (no SIGBUS mid-write)."""
    for stage in (ingest, windows):
        run_stage(stage.main, ["--dataset", "eth_ucy"])
    capsys.readouterr()

    def no_room(fd: int, offset: int, length: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "posix_fallocate", no_room)
    fails_with(capsys, lambda: run_stage(label.main, ["--dataset", "eth_ucy"]), "cannot write output: no space left on device", "data/fields/eth_ucy:")
    assert not Path("data/fields/eth_ucy").exists()
    assert list(Path("data/fields").glob(".eth_ucy.*")) == [], "no temporary left behind"


# --- outputs that cannot be written (a read-only folder for an unprivileged user: tests/test_input_paths.py) ---

def _folder_at(path: Path) -> None:
    path.mkdir(parents=True)


def _file_at(path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("not the output\n")


def _unwritable_folder_at(path: Path) -> None:
    """The output's folder is sysfs, where no new file can be made, even by root (who writes a 0555 folder)."""
    path.parent.parent.mkdir(parents=True, exist_ok=True)
    path.parent.symlink_to("/sys")


WRITE_CASES = [
    # (id, stages run first, what is in the output's way, the stage, its output, message)
    ("trajectories_folder_not_writable", [], _unwritable_folder_at, (ingest.main, ["--dataset", "eth_ucy"]),
     "data/trajectories/eth_ucy.parquet", "cannot write output here: permission denied"),
    ("trajectories_path_is_a_folder", [], _folder_at, (ingest.main, ["--dataset", "eth_ucy"]),
     "data/trajectories/eth_ucy.parquet", "cannot write output here: is a directory"),
    ("fields_path_is_a_file", [ingest, windows], _file_at, (label.main, ["--dataset", "eth_ucy"]),
     "data/fields/eth_ucy", "cannot write output here: not a directory"),
    ("figure_path_is_a_folder", "tensors", _folder_at, (figures.main, []),
     "docs/figures/fields/a_environment.png", "cannot write output here: is a directory"),
]  # fmt: skip


@pytest.mark.parametrize(("before", "obstacle", "entry", "output", "message"), [c[1:] for c in WRITE_CASES], ids=[c[0] for c in WRITE_CASES])
def test_an_output_that_cannot_be_written_is_one_clear_error(request, tiny_project: Path, capsys, before, obstacle, entry, output, message) -> None:
    """Used to be an IsADirectoryError / NotADirectoryError traceback, after all the stage's work."""
    if before == "tensors":
        request.getfixturevalue("tensors")
    else:
        for stage in before:
            run_stage(stage.main, ["--dataset", "eth_ucy"])
    target = Path(output)
    obstacle(target)
    capsys.readouterr()
    main, argv = entry
    fails_with(capsys, lambda: run_stage(main, argv), message, f"{output}:")
    assert target.is_dir() == (message.endswith("is a directory")), "what was in the way is left as it was"
    assert list(target.parent.glob(f".{target.name}.*")) == [], "no temporary left behind"


def test_ingest_writes_none_of_its_outputs_when_one_cannot_be_written(tiny_project: Path, capsys) -> None:
    """Before: the trajectories were written, then the rows' hashes failed on the folder in their way."""
    rows = Path("data/trajectories/eth_ucy_rows.parquet")
    rows.mkdir(parents=True)
    fails_with(capsys, lambda: run_stage(ingest.main, ["--dataset", "eth_ucy"]), "cannot write output here: is a directory", f"{rows}:")
    assert not Path("data/trajectories/eth_ucy.parquet").exists() and rows.is_dir()
    assert list(rows.parent.glob(".*.tmp")) == [], "no temporary left behind"


def test_a_killed_writers_temporary_is_removed_by_the_next_write(tmp_path: Path) -> None:
    """SIGKILL skips the clean-up; the next write of the same output removes what was left."""
    target = tmp_path / "out" / "table.parquet"
    stale_file = target.parent / f".{target.name}.abc123.tmp"
    stale_dir = target.parent / ".fields.xyz.tmp"
    other = target.parent / ".other.parquet.abc.tmp"
    for path in (stale_file, other):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"half")
    (stale_dir / "shard").mkdir(parents=True)
    atomic.write_text("done\n", target)
    with atomic.atomic_directory(target.parent / "fields") as folder:
        (folder / "a.npy").write_bytes(b"x")
    assert not stale_file.exists() and not stale_dir.exists() and other.exists(), "only the same output's temporaries"
    assert target.read_text() == "done\n" and (target.parent / "fields" / "a.npy").is_file()
