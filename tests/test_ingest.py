"""Ingest: parsing, units, fold definitions, and every bad-input case -> one clear error, no output."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import synthetic
from pipeline import ingest as ingest_stage
from potential_field.config import run_stage
from potential_field.data.schema import TRAJECTORY_SCHEMA

ETH_TEST = Path("data/raw/eth_ucy/sgan_splits/eth/test/biwi_eth.txt")
HOTEL_H = Path("data/raw/eth_ucy/hotel/H_img2world_uv.txt")
ETH_IMAGE = Path("data/raw/eth_ucy/eth/reference.png")
TRAJNET = Path("data/raw/sdd/trajnet_split/train/gates_2.txt")
RAW_SDD = Path("data/raw/sdd/raw/gates/video2/annotations.txt")


def run_ingest(dataset: str) -> None:
    run_stage(ingest_stage.main, ["--dataset", dataset])


def test_eth_ucy_rows_units_and_folds(tiny_project: Path) -> None:
    run_ingest("eth_ucy")
    table = pq.read_table("data/trajectories/eth_ucy.parquet")
    assert table.schema.equals(TRAJECTORY_SCHEMA)
    rows = table.to_pandas()
    # Each distinct split file once: 2 test files + 2 train + 2 val.
    assert sorted(rows.source_file.unique()) == [
        "biwi_eth.txt", "biwi_eth_train.txt", "biwi_eth_val.txt",
        "biwi_hotel.txt", "biwi_hotel_train.txt", "biwi_hotel_val.txt",
    ]  # fmt: skip
    assert set(rows.scene) == {"eth", "hotel"}
    first = rows[(rows.source_file == "biwi_eth.txt")].iloc[0]
    assert first.frame == 780 and first.t == pytest.approx(780 / 10 * 0.4)
    # World (x, y) back to pixels through inv(H): 0.1 m per pixel, origin at pixel (256, 256).
    np.testing.assert_allclose(rows.u, rows.x / 0.1 + synthetic.ORIGIN_PX, atol=1e-9)
    np.testing.assert_allclose(rows.v, rows.y / 0.1 + synthetic.ORIGIN_PX, atol=1e-9)
    keys = list(zip(rows.source_file, rows.frame, rows.agent_id))
    assert keys == sorted(keys), "rows are sorted (deterministic bytes)"
    folds = json.loads(Path("data/trajectories/eth_ucy_splits.json").read_text())
    assert folds["eth"] == {"train": ["biwi_hotel_train.txt"], "val": ["biwi_hotel_val.txt"], "test": ["biwi_eth.txt"]}


def test_ingest_is_byte_deterministic(tiny_project: Path) -> None:
    run_ingest("eth_ucy")
    first = Path("data/trajectories/eth_ucy.parquet").read_bytes()
    run_ingest("eth_ucy")
    assert Path("data/trajectories/eth_ucy.parquet").read_bytes() == first


def test_sdd_trajnet_pixels_from_ratio(tiny_project: Path) -> None:
    run_ingest("sdd_trajnet")
    rows = pq.read_table("data/trajectories/sdd_trajnet.parquet").to_pandas()
    video = rows[rows.scene == "gates_2"]
    np.testing.assert_allclose(video.u, video.x / synthetic.RATIOS["gates_2"])
    assert set(rows.agent_type) == {"Pedestrian"}
    splits = json.loads(Path("data/trajectories/sdd_trajnet_splits.json").read_text())
    assert splits == {"trajnet": {"train": ["train/gates_2.txt", "train/gates_4.txt"], "test": ["test/quad_0.txt"]}}


def test_sdd_raw_box_centres_every_12th_frame(tiny_project: Path) -> None:
    run_ingest("sdd_raw")
    rows = pq.read_table("data/trajectories/sdd_raw.parquet").to_pandas()
    video = rows[rows.scene == "gates_2"]
    # Frames 0..47 at 30 fps -> 0, 12, 24, 36; track 0 is lost on 24..35, so its frame 24 is dropped.
    assert sorted(video[video.agent_id == 0].frame) == [0, 12, 36]
    assert sorted(video[video.agent_id == 1].frame) == [0, 12, 24, 36]
    car = video[(video.agent_id == 2) & (video.frame == 12)].iloc[0]
    assert (car.u, car.v) == (100 + 20 + 12 + 10, 200 + 24 + 20)  # centre of the box
    assert car.x == pytest.approx(car.u * synthetic.RATIOS["gates_2"])
    short = video[video.agent_id < 3]
    assert dict(zip(short.agent_id, short.agent_type)) == {0: "Pedestrian", 1: "Biker", 2: "Car"}
    assert car.t == pytest.approx(0.4)


def _replace_line(path: Path, index: int, text: str) -> None:
    lines = path.read_text().splitlines(keepends=True)
    lines[index] = text
    path.write_text("".join(lines))


def _append(path: Path, text: str) -> None:
    path.write_text(path.read_text() + text)


def _differing_copy() -> None:
    """The same split-file name in two folds with different content."""
    original = Path("data/raw/eth_ucy/sgan_splits/eth/train/biwi_hotel_train.txt")
    Path("data/raw/eth_ucy/sgan_splits/hotel/train/biwi_hotel_train.txt").write_text(original.read_text() + "9990.0\t77.0\t1.0\t1.0\n")


# (case id, dataset, corruption, expected message fragment, expected location)
BAD_INPUTS = [
    ("short_line", "eth_ucy", lambda: _replace_line(ETH_TEST, 2, "800.0\t1.0\t9.5\n"), "expected 4 columns", f"{ETH_TEST}:3"),
    ("extra_column", "eth_ucy", lambda: _replace_line(ETH_TEST, 1, "790.0\t1.0\t9.5\t3.7\t1\n"), "expected 4 columns", f"{ETH_TEST}:2"),
    ("non_numeric", "eth_ucy", lambda: _replace_line(ETH_TEST, 4, "820.0\t1.0\tabc\t3.7\n"), "non-numeric x", f"{ETH_TEST}:5"),
    ("nan", "eth_ucy", lambda: _replace_line(ETH_TEST, 3, "810.0\t1.0\tnan\t3.7\n"), "NaN/inf", f"{ETH_TEST}:4"),
    ("inf", "eth_ucy", lambda: _replace_line(ETH_TEST, 3, "810.0\t1.0\t1.0\tinf\n"), "NaN/inf", f"{ETH_TEST}:4"),
    ("duplicate", "eth_ucy", lambda: _append(ETH_TEST, "780.0\t1.0\t0.1\t0.2\n"), "duplicate row for frame 780, agent 1", str(ETH_TEST)),
    ("off_grid_frame", "eth_ucy", lambda: _append(ETH_TEST, "1785.0\t1.0\t0.1\t0.2\n"), "breaks the file's sampling", str(ETH_TEST)),
    ("frames_out_of_order", "eth_ucy", lambda: _append(ETH_TEST, "770.0\t1.0\t0.1\t0.2\n"), "out of order", str(ETH_TEST)),
    ("fractional_agent", "eth_ucy", lambda: _replace_line(ETH_TEST, 0, "780.0\t1.5\t1.0\t1.0\n"), "not an integer", f"{ETH_TEST}:1"),
    ("empty_file", "eth_ucy", lambda: ETH_TEST.write_text("\n\n"), "no data rows", str(ETH_TEST)),
    ("not_utf8", "eth_ucy", lambda: ETH_TEST.write_bytes(b"780.0\t1.0\t1.0\t1.0\n\xff\xfe\n"), "not UTF-8", f"{ETH_TEST}:2"),
    ("missing_image", "eth_ucy", lambda: ETH_IMAGE.unlink(), "scene image is missing", str(ETH_IMAGE)),
    ("corrupt_image", "eth_ucy", lambda: ETH_IMAGE.write_bytes(b"\x89PNG\r\n\x1a\nbroken"), "cannot be decoded", str(ETH_IMAGE)),
    ("singular_homography", "eth_ucy", lambda: synthetic.write_homography(HOTEL_H, np.ones((3, 3))), "singular", str(HOTEL_H)),
    ("homography_not_3x3", "eth_ucy", lambda: synthetic.write_homography(HOTEL_H, np.eye(2)), "must be 3x3", str(HOTEL_H)),
    ("homography_missing", "eth_ucy", lambda: HOTEL_H.unlink(), "homography file is missing", str(HOTEL_H)),
    ("unknown_scene_prefix", "eth_ucy", lambda: ETH_TEST.rename(ETH_TEST.with_name("mystery.txt")), "no configured scene prefix", "mystery.txt"),
    ("fold_copies_differ", "eth_ucy", _differing_copy, "differs from", "hotel/train/biwi_hotel_train.txt"),
    ("trajnet_short_segment", "sdd_trajnet", lambda: _replace_line(TRAJNET, 0, ""), "a TrajNet segment is 20 consecutive steps", str(TRAJNET)),
    ("trajnet_missing_ratio", "sdd_trajnet", lambda: Path("data/raw/sdd/H_SDD.txt").write_text(Path("data/raw/sdd/H_SDD.txt").read_text().replace("gates_2.jpg", "gates_9.jpg")), "has no Ratio", str(TRAJNET)),
    ("sdd_missing_image", "sdd_trajnet", lambda: Path("data/raw/sdd/raw/quad/video0/reference.jpg").unlink(), "scene image is missing", "quad/video0/reference.jpg"),
    ("raw_inverted_box", "sdd_raw", lambda: _replace_line(RAW_SDD, 5, '0 130 200 120 240 5 0 0 0 "Pedestrian"\n'), "xmax < xmin", f"{RAW_SDD}:6"),
    ("raw_bad_lost_flag", "sdd_raw", lambda: _replace_line(RAW_SDD, 5, '0 105 210 125 250 5 7 0 0 "Pedestrian"\n'), "lost flag", f"{RAW_SDD}:6"),
    ("raw_wrong_columns", "sdd_raw", lambda: _replace_line(RAW_SDD, 7, "0 105 210 125 250 7 0 0\n"), "expected 10 columns", f"{RAW_SDD}:8"),
]


@pytest.mark.parametrize(("dataset", "corrupt", "message", "where"), [c[1:] for c in BAD_INPUTS], ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_fails_clearly(tiny_project: Path, capsys, dataset, corrupt, message, where) -> None:
    corrupt()
    with pytest.raises(SystemExit) as exit_info:
        run_ingest(dataset)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    assert message in err and where in err, err
    produced = list(Path("data/trajectories").glob("*")) if Path("data/trajectories").exists() else []
    assert produced == [], f"no output on error, found {produced}"
