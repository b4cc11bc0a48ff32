"""Stages label and patches: shards aligned with their index, masks round-trip, selections and caps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from pipeline import ingest, label, patches, windows
from potential_field.config import load_params, run_stage, section
from potential_field.data.scenes import scene_view
from potential_field.fields.label import _chunks, label_source, labelling_pool
from potential_field.fields.observed import column_names
from potential_field.fields.store import load_array, pack_mask, unpack_mask
from potential_field.geometry.frames import geometry_of
from potential_field.patches.stage import cap_per_patch, padded_tracks, training_files
from potential_field.data.schema import trajectory_table, concat_sorted


def run(stage, dataset: str) -> None:
    run_stage(stage.main, ["--dataset", dataset])


def test_mask_packing_round_trip() -> None:
    mask = np.random.default_rng(0).random((3, 64, 61)) < 0.3
    packed = pack_mask(mask)
    assert packed.dtype == np.uint8 and packed.shape == (3, 64, 8)
    np.testing.assert_array_equal(unpack_mask(packed, 61), mask)


def test_cap_per_patch_keeps_at_most_limit_each_seeded() -> None:
    patch = np.array([0, 0, 0, 0, 1, 2, 2, 2])
    kept = cap_per_patch(patch, 2, seed=0)
    assert np.bincount(patch[kept]).tolist() == [2, 1, 2]
    assert (np.diff(kept) > 0).all()
    np.testing.assert_array_equal(kept, cap_per_patch(patch, 2, seed=0))


def test_padded_tracks_on_the_frame_grid() -> None:
    xy = np.array([[0.0, 0], [1, 0], [2, 0], [5, 5], [6, 5]])
    rows = concat_sorted([trajectory_table(
        dataset="d", scene="s", source_file="f", frame=np.array([10, 20, 40, 20, 30]), t=np.zeros(5),
        agent_id=np.array([1, 1, 1, 2, 2]), xy=xy, uv=xy, agent_type="Pedestrian",
    )])  # fmt: skip
    track_xy, present, agents, first = padded_tracks(rows, 10)
    assert agents.tolist() == [1, 2] and first.tolist() == [10, 20]
    np.testing.assert_array_equal(present, [[True, True, False, True], [True, True, False, False]])
    np.testing.assert_array_equal(track_xy[0, 3], [2, 0])  # frame 40 is step 3 of agent 1's track


def test_label_and_patches_shards_align_with_index(tiny_project: Path) -> None:
    for dataset in ("eth_ucy", "sdd_trajnet"):
        run(ingest, dataset)
        run(windows, dataset)
        run(label, dataset)
        run(patches, dataset)
    index = pq.read_table("data/fields/eth_ucy/index.parquet").to_pandas()
    windows_table = pq.read_table("data/windows/eth_ucy.parquet", columns=["source_file", "window_id", "agent_id", "is_target"]).to_pandas()
    targets = windows_table[windows_table.is_target].reset_index(drop=True)
    assert index[["source_file", "window_id", "agent_id"]].equals(targets[["source_file", "window_id", "agent_id"]])
    geometry = geometry_of(section(load_params(), "fields.eth_ucy"))
    h, w = geometry.hw
    for shard, rows in index.groupby("shard"):
        folder = Path("data/fields/eth_ucy") / shard
        field = load_array(folder, "inertial_field")
        assert field.dtype == np.float16 and len(field) == len(rows) == rows.offset.max() + 1
        visited = unpack_mask(load_array(folder, "inertial_visited"), w)
        assert visited.any(axis=(1, 2)).all(), "every target's own sample is inside its patch"
        assert np.abs(field[visited]).max() <= 1.0 and (field[~visited] == 0).all()
        past = load_array(folder, "past_cells")
        np.testing.assert_allclose(past[:, -1], np.broadcast_to(geometry.agent_col_row, past[:, -1].shape), atol=1e-4)  # agent cell
        assert (past[:, -1, 0] - past[:, 0, 0] >= 0).all(), "past motion along +u"
        observed = dict(zip(column_names(8), load_array(folder, "observed_features").T, strict=True))  # every target's
        np.testing.assert_array_equal(observed["neighbour_count"], rows.sort_values("offset").neighbour_count)
        np.testing.assert_allclose(observed["step_speed_7"], np.linalg.norm(past[:, -1] - past[:, -2], axis=1), atol=1e-4)
        image = load_array(Path("data/patches/eth_ucy/targets") / shard, "image")
        assert image.shape == (len(rows), h, w, 3) and image.dtype == np.uint8
    env = pq.read_table("data/patches/eth_ucy/environment.parquet").to_pandas()
    assert len(env) > 0 and set(env.source_file) <= {"biwi_eth_train.txt", "biwi_eth_val.txt", "biwi_hotel_train.txt", "biwi_hotel_val.txt"}
    assert env.groupby(["source_file", "patch"]).size().max() <= 4  # max_pieces_per_patch


def test_training_files_are_train_and_val_of_any_fold(tmp_path: Path) -> None:
    path = tmp_path / "splits.json"
    path.write_text('{"a": {"train": ["x"], "val": ["y"], "test": ["z"]}, "b": {"train": ["z"], "val": [], "test": ["x"]}}')
    assert training_files(path) == ["x", "y", "z"]


def test_sdd_scene_view_is_the_ratio_scaling(tiny_project: Path, tiny_params: dict) -> None:
    image, matrix = scene_view("sdd_trajnet", tiny_params["data"]["sdd_trajnet"], "test/quad_0.txt", "quad_0")
    assert image.name == "reference.jpg" and image.parent.name == "video0"
    np.testing.assert_allclose(matrix, np.diag([0.0430147, 0.0430147, 1.0]))
    image, matrix = scene_view("sdd_raw", tiny_params["data"]["sdd_raw"], "raw/gates/video4/annotations.txt", "gates_4")
    assert image.parent.name == "video4"
    np.testing.assert_allclose(matrix, np.diag([0.04412268, 0.04412268, 1.0]))  # the video's estimated scale
    with pytest.raises(ValueError, match="no scene views"):
        scene_view("kitti", {"root": "."}, "x", "y")


def test_parallel_chunked_labelling_equals_one_serial_chunk(tiny_project: Path) -> None:
    """The stage's split into chunks, each written by a worker process into its rows of the shard,
    changes nothing, bit for bit."""
    run(ingest, "eth_ucy")
    run(windows, "eth_ucy")
    params = load_params()
    cfg = section(params, "fields.eth_ucy")
    obs, pred = int(section(params, "windows.eth_ucy.obs_len")), int(section(params, "windows.eth_ucy.pred_len"))
    table = pq.read_table("data/windows/eth_ucy.parquet")
    rows = table.filter(pc.equal(table["source_file"], table["source_file"][0]))
    geometry = geometry_of(cfg)
    seconds = float(section(params, "data.eth_ucy.seconds_per_step"))
    serial = label_source(rows, geometry, cfg | {"chunk_targets": 10**9}, obs, pred, Path("serial"), None, seconds_per_step=seconds)
    with labelling_pool(2) as pool:
        parallel = label_source(rows, geometry, cfg | {"chunk_targets": 5}, obs, pred, Path("parallel"), pool, seconds_per_step=seconds)
    assert serial.num_rows > 15 and parallel.drop_columns("shard").equals(serial.drop_columns("shard"))
    names = sorted(p.name for p in Path("serial").iterdir())
    assert names == sorted(p.name for p in Path("parallel").iterdir()) and len(names) == 13
    for name in names:
        assert (Path("parallel") / name).read_bytes() == (Path("serial") / name).read_bytes(), name


def test_chunks_cover_whole_windows_in_a_multiple_of_the_workers() -> None:
    window_index = np.repeat(np.arange(9), 3)  # 9 windows of 3 members, 2 targets each
    is_target = np.tile([True, True, False], 9)
    chunks = _chunks(window_index, is_target, chunk_targets=8, workers=2)
    assert len(chunks) == 4  # 18 targets: at most 8 per chunk -> 3, rounded up to a multiple of 2
    np.testing.assert_array_equal(np.concatenate(chunks), np.arange(27))
    assert all(window_index[c[0]] != window_index[c[0] - 1] for c in chunks[1:]), "chunks start at window starts"
    assert sorted(int(is_target[c].sum()) for c in chunks) == [4, 4, 4, 6]
