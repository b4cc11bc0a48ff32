"""Committed split files never change silently (issue 17, class 7): a split that ingest would write
differently stops it with what changed, unless ``data.<dataset>.regenerate_splits`` asks for it; DVC
keeps the committed file while ingest runs (``persist: true``), so the comparison sees it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml

import synthetic
from pipeline import ingest as ingest_stage
from potential_field.config import run_stage
from potential_field.data.split_guard import guard_split_file, split_changes
from potential_field.errors import InputError
from test_reliability import fails_with
from tiny_dvc import ran_stages, run, write_dvc_project

SDD_RAW_SPLITS = Path("data/trajectories/sdd_raw_splits.json")
ETH_SPLITS = Path("data/trajectories/eth_ucy_splits.json")
NEW_VIDEO = "raw/little/video0/annotations.txt"
HINT = "set data.sdd_raw.regenerate_splits: true to rewrite it"


def add_sdd_video(sdd: Path) -> None:
    """A fourth raw SDD video (little_0): its annotations, image and scale. Its arrival reshuffles the
    seeded 3-video split."""
    synthetic.write_sdd_annotations(sdd / NEW_VIDEO, seed=9)
    synthetic.write_image(sdd / "raw/little/video0/reference.jpg", synthetic.SDD_IMAGE_PX)
    with (sdd / "estimated_scales.yaml").open("a") as scales:
        scales.write("little:\n   video0:\n      scale: 0.03\n      certainty: 1.0\n")


def set_param(project: Path, dotted: str, value: object) -> None:
    params = yaml.safe_load((project / "params.yaml").read_text())
    *parents, leaf = dotted.split(".")
    node = params
    for part in parents:
        node = node[part]
    node[leaf] = value
    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))


def ingest(dataset: str) -> None:
    run_stage(ingest_stage.main, ["--dataset", dataset])


# --- what changed, in words ----------------------------------------------------------------------


def test_changes_name_the_fold_split_and_files() -> None:
    old = {"a": {"train": ["x", "y"], "test": ["z"]}, "b": {"test": ["q"]}, "gone": {"test": ["g"]}}
    new = {"a": {"train": ["y", "w"], "test": ["z"], "val": ["v"]}, "b": {"test": ["q"]}, "fresh": {"test": ["f"]}}
    assert split_changes(old, new) == [
        "a/train gains w and loses x",
        "a/val is new (v)",
        "fold 'fresh' is new",
        "fold 'gone' would be removed",
    ]
    assert split_changes(new, new) == []
    assert split_changes({"a": {"test": ["z", "y"]}}, {"a": {"test": ["y", "z"]}}) == ["a/test is reordered"]
    assert split_changes({"a": {"test": ["z"]}}, {"a": {}}) == ["a/test would be removed"]
    assert split_changes({"a": []}, {"a": {"test": ["z"]}}) == ["fold 'a' is not a mapping of splits in the committed file"]


def test_long_lists_are_cut() -> None:
    files = [f"f{i:02d}" for i in range(12)]
    assert split_changes({"p": {"test": []}}, {"p": {"test": files}}) == ["p/test gains f00, f01, f02, f03, f04 and 7 more"]


@pytest.mark.parametrize(
    ("committed", "message"),
    [
        ("{not json", "cannot compare with the committed split file"),
        ("[1, 2]", "the committed split file is not a mapping of folds"),
        ('{"p": {"test": ["b"]}}', "the committed split would change: p/test gains a and loses b"),
    ],
)
def test_guard_stops_unless_asked(tmp_path: Path, committed: str, message: str) -> None:
    path = tmp_path / "s_splits.json"
    path.write_text(committed)
    with pytest.raises(InputError, match=rf"^{path}: {message}.*; set data.s.regenerate_splits: true to rewrite it"):
        guard_split_file(path, {"p": {"test": ["a"]}}, False, "data.s.regenerate_splits")
    guard_split_file(path, {"p": {"test": ["a"]}}, True, "data.s.regenerate_splits")  # asked for: may be written
    assert path.read_text() == committed  # the guard itself never writes


def test_guard_passes_a_missing_or_equal_file(tmp_path: Path) -> None:
    path = tmp_path / "s_splits.json"
    guard_split_file(path, {"p": {"test": ["a"]}}, False, "k")
    path.write_text(json.dumps({"p": {"test": ["a"]}}))
    guard_split_file(path, {"p": {"test": ["a"]}}, False, "k")


def test_guard_rejects_a_split_path_that_is_not_a_file(tmp_path: Path) -> None:
    (tmp_path / "folder").mkdir()
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    for name in ("folder", "dangling"):
        with pytest.raises(InputError, match="split file is not a regular file"):
            guard_split_file(tmp_path / name, {}, True, "k")


# --- ingest --------------------------------------------------------------------------------------


def test_reshuffled_sdd_split_stops_ingest(tiny_project: Path, capsys) -> None:
    ingest("sdd_raw")
    committed, table = SDD_RAW_SPLITS.read_bytes(), Path("data/trajectories/sdd_raw.parquet").read_bytes()
    ingest("sdd_raw")  # the same data: the same split, passes
    add_sdd_video(Path("data/raw/sdd"))
    error = fails_with(capsys, lambda: ingest("sdd_raw"), "the committed split would change: paper/", f"{SDD_RAW_SPLITS}:")
    assert NEW_VIDEO in error and error.endswith(f"{HINT} (committed results used the old one)")
    assert SDD_RAW_SPLITS.read_bytes() == committed  # nothing written: neither the split nor the table
    assert Path("data/trajectories/sdd_raw.parquet").read_bytes() == table
    set_param(tiny_project, "data.sdd_raw.regenerate_splits", True)
    ingest("sdd_raw")
    assert NEW_VIDEO in sum(json.loads(SDD_RAW_SPLITS.read_text())["paper"].values(), [])


def test_a_new_fold_file_stops_ingest(tiny_project: Path, capsys) -> None:
    ingest("eth_ucy")
    train = Path("data/raw/eth_ucy/sgan_splits/eth/train")
    shutil.copy(train / "biwi_hotel_train.txt", train / "biwi_hotel_extra_train.txt")
    fails_with(capsys, lambda: ingest("eth_ucy"), "the committed split would change: eth/train gains biwi_hotel_extra_train.txt;", f"{ETH_SPLITS}:")


def test_a_missing_split_file_is_written(tiny_project: Path) -> None:
    ingest("sdd_trajnet")
    Path("data/trajectories/sdd_trajnet_splits.json").unlink()
    ingest("sdd_trajnet")
    assert json.loads(Path("data/trajectories/sdd_trajnet_splits.json").read_text())["trajnet"]["test"] == ["test/quad_0.txt"]


# --- DVC: the committed file survives until ingest has compared it --------------------------------


def test_dvc_keeps_the_committed_split_while_ingest_runs(tiny_project: Path, tiny_params: dict) -> None:
    """(a) changed data, same split: ingest reruns and passes; (b) a new video: ingest stops and the split
    file is as committed; (c) with regenerate_splits it is rewritten."""
    write_dvc_project(tiny_project, tiny_params, ["eth"])
    run(tiny_project, "dvc", "init", "--no-scm", "-q")
    assert ran_stages(run(tiny_project, "dvc", "repro", "ingest@sdd_raw").stdout) == {"ingest@sdd_raw"}
    committed = SDD_RAW_SPLITS.read_bytes()

    annotations = Path("data/raw/sdd/raw/gates/video2/annotations.txt")
    annotations.write_text(annotations.read_text().replace('"Car"', '"Cart"'))  # (a) same videos
    assert ran_stages(run(tiny_project, "dvc", "repro", "ingest@sdd_raw").stdout) == {"ingest@sdd_raw"}
    assert SDD_RAW_SPLITS.read_bytes() == committed

    add_sdd_video(Path("data/raw/sdd"))  # (b)
    done = run(tiny_project, "dvc", "repro", "ingest@sdd_raw", check=False)
    assert done.returncode != 0 and "error: data/trajectories/sdd_raw_splits.json: the committed split would change" in done.stderr
    assert SDD_RAW_SPLITS.read_bytes() == committed

    set_param(tiny_project, "data.sdd_raw.regenerate_splits", True)  # (c)
    run(tiny_project, "dvc", "repro", "ingest@sdd_raw")
    assert SDD_RAW_SPLITS.read_bytes() != committed and NEW_VIDEO in SDD_RAW_SPLITS.read_text()
