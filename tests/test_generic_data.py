"""Generic datasets: dataset.yaml, CSV/Parquet tracks resampled onto the 0.4 s grid, the Zara example,
and every bad input -> one InputError naming the file (and line), nothing written."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml

from potential_field.data.generic import ingest_generic, read_dataset_yaml, resample_tracks
from potential_field.data.generic_example import write_example
from potential_field.data.ingest import ingest
from potential_field.data.scenes import scene_view
from potential_field.data.schema import TARGET_TYPES_KEY, TRAJECTORY_SCHEMA
from potential_field.data.sdd import split_by_video
from potential_field.errors import InputError
from potential_field.windows.stage import make_windows

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "data/raw/zara_generic"
NAME = "mine"
BASE_SPEC = {
    "frames_per_step": 1,
    "seconds_per_step": 0.04,
    "units": "meters",
    "image": "scene.png",
    "homography": "H.txt",
    "splits": {"train": ["b"], "val": ["c"], "test": ["a"]},
}
H_METERS = np.diag([0.1, 0.1, 1.0])  # a 64 x 64 px image covers 6.4 m x 6.4 m


def config(root: Path, **limits: float) -> dict:
    """The ``data.<name>`` section of a generic dataset at ``root``."""
    return {
        "format": "generic",
        "root": str(root),
        "frames_per_step": 1,
        "seconds_per_step": 0.4,
        "limits": {"world_bound_m": 10000.0, "max_speed_mps": 15.0} | limits,
        "scene_checks": {"min_share_in_image": 0.9, "min_image_px": 32},
        "regenerate_splits": False,
    }


def csv_text(rows: list[tuple], header: str = "frame,agent_id,x,y") -> str:
    return header + "\n" + "".join(",".join(map(str, row)) + "\n" for row in rows)


def two_agents() -> list[tuple]:
    """Agent 1 on frames 100..120, x = 1 + 0.05 f', y = 2 + 0.001 f'^2 (f' = frame - 100); agent 2 on
    frames 103..108 and 112..130 (a gap over frame 110), x = 3 + 0.02 f', y = 4; sorted by frame."""
    rows = [(100 + f, 1, round(1 + 0.05 * f, 10), round(2 + 0.001 * f * f, 10)) for f in range(21)]
    rows += [(100 + f, 2, round(3 + 0.02 * f, 10), 4.0) for f in (*range(3, 9), *range(12, 31))]
    return sorted(rows)


def one_agent() -> list[tuple]:
    return [(f, 7, round(1 + 0.04 * f, 10), 3.0) for f in range(21)]


def write_dataset(root: Path, spec: dict | None = None, tracks: dict[str, str] | None = None, homography: np.ndarray = H_METERS) -> Path:
    """A dataset folder: dataset.yaml, and per recording its tracks.csv, a 64 x 64 image and H."""
    root.mkdir(parents=True)
    (root / "dataset.yaml").write_text(yaml.safe_dump(BASE_SPEC if spec is None else spec, sort_keys=False))
    tracks = tracks or {"a": csv_text(two_agents()), "b": csv_text(one_agent()), "c": csv_text(one_agent())}
    for recording, text in tracks.items():
        folder = root / recording
        folder.mkdir()
        (folder / "tracks.csv").write_text(text)
        cv2.imwrite(str(folder / "scene.png"), np.full((64, 64, 3), 128, np.uint8))
        np.savetxt(folder / "H.txt", homography)
    return root


def rows_of(table: pa.Table, scene: str) -> list[tuple]:
    frame = table.filter(pa.compute.equal(table["scene"], scene)).to_pylist()
    return [(r["frame"], r["agent_id"], pytest.approx(r["x"], abs=1e-12), pytest.approx(r["y"], abs=1e-12)) for r in frame]


def test_25_fps_rows_resample_to_the_grid_without_bridging_a_gap(tmp_path: Path) -> None:
    table, splits, target_types = ingest_generic(NAME, config(write_dataset(tmp_path / "ds")))
    assert table.schema.equals(TRAJECTORY_SCHEMA)
    assert splits == {NAME: {"train": ["b/tracks.csv"], "val": ["c/tracks.csv"], "test": ["a/tracks.csv"]}}
    assert target_types is None
    # Grid 0.4 s = 10 frames from the recording's first frame (100). Agent 2's frame 110 lies in its gap (108 -> 112).
    assert rows_of(table, "a") == [
        (0, 1, 1.0, 2.0),
        (1, 1, 1.5, 2.1),
        (2, 1, 2.0, 2.4),
        (2, 2, 3.4, 4.0),
        (3, 2, 3.6, 4.0),
    ]
    a = table.filter(pa.compute.equal(table["scene"], "a"))
    assert a["t"].to_pylist() == pytest.approx([0.0, 0.4, 0.8, 0.8, 1.2])
    assert set(a["agent_type"].to_pylist()) == {"Pedestrian"}  # no agent_type column: the default
    assert a["source_file"][0].as_py() == "a/tracks.csv" and a["dataset"][0].as_py() == NAME
    np.testing.assert_allclose(a["u"].to_numpy(), a["x"].to_numpy() / 0.1)  # u, v through inv(H)


def test_an_off_grid_rate_is_interpolated_between_rows(tmp_path: Path) -> None:
    # 4 rows a second (0.25 s): the 0.4 s grid falls at steps 0, 1.6, 3.2 and 4.8 of x = 1 + 0.1 s^2.
    spec = BASE_SPEC | {"seconds_per_step": 0.25}
    steps = [(s, 1, 1 + 0.1 * s * s, 2.0) for s in range(6)]
    root = write_dataset(tmp_path / "ds", spec, {"a": csv_text(steps), "b": csv_text(one_agent()), "c": csv_text(one_agent())})
    table, _, _ = ingest_generic(NAME, config(root))
    assert rows_of(table, "a") == [(0, 1, 1.0, 2.0), (1, 1, 1.28, 2.0), (2, 1, 2.04, 2.0), (3, 1, 3.32, 2.0)]


def reference_resample(step: np.ndarray, xy: np.ndarray, grid_steps: float) -> dict[int, np.ndarray]:
    """One agent, the slow way: np.interp at each grid point, unless it falls inside a gap."""
    points = {}
    for k in range(int(np.ceil(step[0] / grid_steps - 1e-6)), int(np.floor(step[-1] / grid_steps + 1e-6)) + 1):
        at = k * grid_steps
        j = int(np.searchsorted(step, at + 1e-6, side="right")) - 1
        if abs(at - step[j]) <= 1e-6 or step[j + 1] - step[j] == 1:
            points[k] = np.array([np.interp(at, step, xy[:, 0]), np.interp(at, step, xy[:, 1])])
    return points


@pytest.mark.parametrize("grid_steps", [10.000000000000002, 2.5, 1.6, 0.4, 3.0])
def test_resampling_matches_a_per_agent_interp(grid_steps: float) -> None:
    rng = np.random.default_rng(7)
    steps, agents, xy = [], [], []
    for agent in range(6):
        kept = np.flatnonzero(rng.random(60) < 0.8) + int(rng.integers(0, 9))  # tracks with gaps
        steps.append(kept)
        agents.append(np.full(len(kept), agent))
        xy.append(rng.normal(size=(len(kept), 2)))
    step, agent_id, points = np.concatenate(steps), np.concatenate(agents), np.concatenate(xy)
    shuffle = rng.permutation(len(step))
    k, got_agent, got_xy, _ = resample_tracks(step[shuffle], agent_id[shuffle], points[shuffle], np.full(len(step), "P", object), grid_steps)
    for agent in range(6):
        expected = reference_resample(steps[agent], xy[agent], grid_steps)
        mine = got_agent == agent
        assert k[mine].tolist() == sorted(expected)
        np.testing.assert_allclose(got_xy[mine], np.array([expected[i] for i in sorted(expected)]), rtol=0, atol=1e-12)


def test_rows_on_the_grid_are_kept_as_they_are(tmp_path: Path) -> None:
    spec = BASE_SPEC | {"frames_per_step": 10, "seconds_per_step": 0.4}
    rows = [(30, 1, 1.123456789, 2.0), (40, 1, 1.2, 2.1), (50, 1, 1.3, 2.3), (70, 1, 1.5, 2.2)]  # 50 -> 70: a gap, kept
    root = write_dataset(tmp_path / "ds", spec, {"a": csv_text(rows), "b": csv_text(rows), "c": csv_text(rows)})
    table, _, _ = ingest_generic(NAME, config(root))
    assert [(r["frame"], r["x"]) for r in table.filter(pa.compute.equal(table["scene"], "a")).to_pylist()] == [
        (0, 1.123456789), (1, 1.2), (2, 1.3), (4, 1.5)
    ]  # fmt: skip


def test_pixel_units_go_through_the_homography(tmp_path: Path) -> None:
    spec = BASE_SPEC | {"units": "pixels"}
    px = [(f, 1, 20 + f, 40) for f in range(21)]  # meters = 0.05 px
    root = write_dataset(tmp_path / "ds", spec, {r: csv_text(px) for r in "abc"}, homography=np.diag([0.05, 0.05, 1.0]))
    table, _, _ = ingest_generic(NAME, config(root))
    a = table.filter(pa.compute.equal(table["scene"], "a"))
    np.testing.assert_allclose(a["x"].to_numpy(), [1.0, 1.5, 2.0])
    np.testing.assert_allclose(a["y"].to_numpy(), [2.0, 2.0, 2.0])
    np.testing.assert_allclose(a["u"].to_numpy(), [20, 30, 40])
    np.testing.assert_allclose(a["v"].to_numpy(), [40, 40, 40])


def test_parquet_tracks_with_agent_types_and_a_seeded_split(tmp_path: Path) -> None:
    spec = {k: v for k, v in BASE_SPEC.items() if k != "splits"} | {
        "split": {"test_fraction": 0.34, "val_fraction": 0.5, "seed": 3}, "target_types": ["Pedestrian"]
    }  # fmt: skip
    root = write_dataset(tmp_path / "ds", spec)
    for shift, recording in enumerate("abc"):
        (root / recording / "tracks.csv").unlink()
        rows = [(f, a, x, y + 0.5 * shift) for f, a, x, y in two_agents()]  # three walks: a test recording must be new (overlap.py)
        pq.write_table(
            pa.table({
                "frame": pa.array([r[0] for r in rows], pa.int32()),
                "agent_id": [r[1] for r in rows],
                "x": [r[2] for r in rows],
                "y": [r[3] for r in rows],
                "agent_type": ["Biker" if r[1] == 2 else "Pedestrian" for r in rows],
            }),
            root / recording / "tracks.parquet",
        )  # fmt: skip
    out = tmp_path / "out"
    ingest(NAME, config(root), out)
    table = pq.read_table(out / f"{NAME}.parquet")
    assert json.loads(table.schema.metadata[TARGET_TYPES_KEY]) == ["Pedestrian"]
    expected = split_by_video(["a", "b", "c"], 0.34, 0.5, 3)
    assert json.loads((out / f"{NAME}_splits.json").read_text()) == {
        NAME: {split: [f"{r}/tracks.parquet" for r in names] for split, names in expected.items()}
    }
    assert dict(zip(table["agent_id"].to_pylist(), table["agent_type"].to_pylist(), strict=True)) == {1: "Pedestrian", 2: "Biker"}
    # The windows stage takes the stored target types when its params give none: the biker is never a target.
    counts = make_windows(out / f"{NAME}.parquet", {"protocol": "scene", "obs_len": 1, "pred_len": 1, "stride": 1, "min_agents": 1},
                          config(root), tmp_path / "windows.parquet")  # fmt: skip
    windows = pq.read_table(tmp_path / "windows.parquet")
    assert counts["targets"] > 0
    assert set(windows.filter(windows["is_target"])["agent_id"].to_pylist()) == {1}


def test_scene_view_of_a_generic_recording(tmp_path: Path) -> None:
    root = write_dataset(tmp_path / "ds")
    image, homography = scene_view(NAME, config(root), "a/tracks.csv", "a")
    assert image == root / "a" / "scene.png"
    np.testing.assert_allclose(homography, H_METERS)


def test_read_dataset_yaml_fields(tmp_path: Path) -> None:
    spec = read_dataset_yaml(write_dataset(tmp_path / "ds"))
    assert (spec.frames_per_step, spec.seconds_per_step, spec.units, spec.image, spec.homography) == (1, 0.04, "meters", "scene.png", "H.txt")
    assert spec.splits == {"train": ("b",), "val": ("c",), "test": ("a",)} and spec.split is None and spec.target_types is None


def sgan_rows(recording: str) -> np.ndarray:
    """(R, 4) frame step from the file's first frame, agent, x, y of an SGAN Zara file, sorted by (step, agent)."""
    rows = np.loadtxt(REPO / f"data/raw/eth_ucy/sgan_splits/raw/all_data/crowds_{recording}.txt")
    rows[:, 0] = (rows[:, 0] - rows[:, 0].min()) / 10
    return rows[np.lexsort((rows[:, 1], rows[:, 0]))]


def test_the_example_reads_back_as_the_sgan_zara_rows() -> None:
    table, splits, target_types = ingest_generic("zara_generic", config(EXAMPLE))
    assert splits == {"zara_generic": {"train": ["zara02/tracks.parquet"], "val": ["zara03/tracks.parquet"], "test": ["zara01/tracks.csv"]}}
    assert target_types == ["Pedestrian"]
    for recording in ("zara01", "zara02", "zara03"):
        rows = table.filter(pa.compute.equal(table["scene"], recording))
        expected = sgan_rows(recording)
        np.testing.assert_array_equal(rows["frame"].to_numpy(), expected[:, 0])
        np.testing.assert_array_equal(rows["agent_id"].to_numpy(), expected[:, 1])
        np.testing.assert_allclose(np.stack([rows["x"].to_numpy(), rows["y"].to_numpy()], 1), expected[:, 2:], rtol=0, atol=1e-5)
        np.testing.assert_allclose(rows["t"].to_numpy(), expected[:, 0] * 0.4)


def test_the_example_writer_reproduces_the_committed_folder(tmp_path: Path) -> None:
    out = tmp_path / "zara_generic"
    write_example(out, REPO / "data/raw/eth_ucy")
    committed = sorted(p.relative_to(EXAMPLE) for p in EXAMPLE.rglob("*") if p.is_file() and p.name != "README.md")
    assert sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file()) == committed
    for path in committed:
        if path.suffix == ".parquet":
            assert pq.read_table(out / path).equals(pq.read_table(EXAMPLE / path)), path
        else:
            assert (out / path).read_bytes() == (EXAMPLE / path).read_bytes(), path


# Each bad input: (change to the fixture, file relative to the dataset root, line or None, the message).
def _spec(**changes: object) -> Callable[[Path], None]:
    def change(root: Path) -> None:
        spec = {k: v for k, v in (BASE_SPEC | changes).items() if v is not None}
        (root / "dataset.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))

    return change


def _tracks(recording: str, text: str) -> Callable[[Path], None]:
    return lambda root: (root / recording / "tracks.csv").write_text(text)


def _replace(recording: str, old: str, new: str) -> Callable[[Path], None]:
    def change(root: Path) -> None:
        path = root / recording / "tracks.csv"
        text = path.read_text()
        assert old in text
        path.write_text(text.replace(old, new, 1))

    return change


def _parquet(recording: str, table: pa.Table) -> Callable[[Path], None]:
    def change(root: Path) -> None:
        (root / recording / "tracks.csv").unlink()
        pq.write_table(table, root / recording / "tracks.parquet")

    return change


def _unlink(path: str) -> Callable[[Path], None]:
    return lambda root: (root / path).unlink()


def _extra_recording(root: Path) -> None:
    (root / "d").mkdir()
    (root / "d" / "tracks.csv").write_text(csv_text(one_agent()))


def _both_track_files(root: Path) -> None:
    pq.write_table(pa.table({"frame": [0], "agent_id": [1], "x": [1.0], "y": [1.0]}), root / "a" / "tracks.parquet")


def _types(root: Path) -> None:
    (root / "b" / "tracks.csv").write_text(csv_text([(*r, "Biker") for r in one_agent()], "frame,agent_id,x,y,agent_type"))


LIMIT = "data.mine.limits"
SHARE = "(at least 90% required: data.mine.scene_checks.min_share_in_image)"
NEED = "(need frame, agent_id, x, y; optional agent_type)"
YAML = "dataset.yaml"
REPEATED = "column x appears 2 times; give each of frame, agent_id, x, y (and agent_type) once"
BAD_INPUT = {
    "missing_column": (_tracks("a", "frame,agent_id,x\n0,1,1.0\n"), "a/tracks.csv", None, f"missing columns y {NEED}"),
    "repeated_column": (_tracks("a", "frame,agent_id,x,y,x\n0,1,1.0,2.0,9.0\n"), "a/tracks.csv", None, REPEATED),  # the second x was dropped unread
    "non_numeric": (_replace("a", "101,1,1.05,", "101,1,abc,"), "a/tracks.csv", 3, "non-numeric x 'abc'"),
    "nan": (_replace("a", "101,1,1.05,", "101,1,nan,"), "a/tracks.csv", 3, "x is nan (NaN/inf not allowed)"),
    "inf": (_replace("a", ",2.001\n", ",inf\n"), "a/tracks.csv", 3, "y is inf (NaN/inf not allowed)"),
    "fractional_frame": (_replace("a", "101,1,", "101.5,1,"), "a/tracks.csv", 3, "frame '101.5' is not an integer"),
    "short_row": (_replace("a", "101,1,1.05,2.001", "101,1,1.05"), "a/tracks.csv", 3, "expected 4 columns, found 3"),
    "header_only": (_tracks("a", "frame,agent_id,x,y\n"), "a/tracks.csv", None, "tracks file has no data rows"),
    "parquet_wrong_type": (
        _parquet("b", pa.table({"frame": [0, 1], "agent_id": [7, 7], "x": ["1.0", "1.1"], "y": [3.0, 3.0]})),
        "b/tracks.parquet", None, "column x has type string, need a number type",
    ),
    "parquet_float_frame": (
        _parquet("b", pa.table({"frame": [0.0, 1.0], "agent_id": [7, 7], "x": [1.0, 1.1], "y": [3.0, 3.0]})),
        "b/tracks.parquet", None, "column frame has type double, need an integer type",
    ),
    "parquet_null": (
        _parquet("b", pa.table({"frame": [0, 1], "agent_id": [7, 7], "x": [1.0, 1.1], "y": pa.array([3.0, None])})),
        "b/tracks.parquet", None, "column y has a null value (row 2)",
    ),
    "parquet_nan": (
        _parquet("b", pa.table({"frame": [0, 1], "agent_id": [7, 7], "x": [1.0, float("nan")], "y": [3.0, 3.0]})),
        "b/tracks.parquet", None, "x is nan (NaN/inf not allowed) (row 2)",
    ),
    "parquet_missing_column": (
        _parquet("b", pa.table({"frame": [0, 1], "agent_id": [7, 7], "y": [3.0, 3.0]})),
        "b/tracks.parquet", None, f"missing columns x {NEED}",
    ),
    "parquet_repeated_column": (
        _parquet("b", pa.table([[0, 1], [7, 7], [1.0, 1.1], [3.0, 3.0], [9.0, 9.0]], names=["frame", "agent_id", "x", "y", "x"])),
        "b/tracks.parquet", None, REPEATED,  # Arrow's read stopped on "Multiple matches for FieldRef.Name(x)", naming no column
    ),
    "parquet_duplicate": (
        _parquet("b", pa.table({"frame": [0, 0], "agent_id": [7, 7], "x": [1.0, 1.1], "y": [3.0, 3.0]})),
        "b/tracks.parquet", None, "duplicate row for frame 0, agent 7",
    ),
    "duplicate": (lambda root: open(root / "a/tracks.csv", "a").write("105,2,3.1,4.0\n"), "a/tracks.csv", 48, "duplicate row for frame 105, agent 2"),
    "frames_out_of_order": (lambda root: open(root / "a/tracks.csv", "a").write("99,1,1.0,2.0\n"), "a/tracks.csv", 48,
                            "frames out of order for agent 1 (frame 99)"),  # fmt: skip
    "off_rate_frame": (_spec(frames_per_step=2), "b/tracks.csv", 3, "frame 1 breaks the file's sampling of every 2 frames"),  # train is read first
    "missing_image": (_unlink("a/scene.png"), "a/scene.png", None, "scene image is missing"),
    "missing_homography": (_unlink("a/H.txt"), "a/H.txt", None, "homography file is missing"),
    "homography_off_by_10": (
        lambda root: np.savetxt(root / "a/H.txt", np.diag([0.01, 0.01, 1.0])),
        "a/H.txt", None, "only 0% of {root}/a/tracks.csv's points map into {root}/a/scene.png " + SHARE,
    ),
    "no_tracks_file": (_unlink("c/tracks.csv"), "c", None, "recording has no tracks file (tracks.csv or tracks.parquet)"),
    "both_tracks_files": (_both_track_files, "a", None, "recording has both tracks.csv and tracks.parquet; keep one"),
    "split_names_a_missing_recording": (
        _spec(splits={"train": ["b"], "val": ["c"], "test": ["a", "zara09"]}), YAML, 6,
        "split test names recording 'zara09', which has no folder in {root}",
    ),
    "recording_in_two_splits": (_spec(splits={"train": ["b"], "val": ["c", "a"], "test": ["a"]}), YAML, 6,
                                "recording 'a' is in split val and in split test"),  # fmt: skip
    "recording_in_no_split": (_extra_recording, YAML, 6, "recording 'd' is in no split (each recording folder must be in train, val or test)"),
    "empty_val_split": (_spec(splits={"train": ["b", "c"], "val": [], "test": ["a"]}), YAML, 6,
                        "key 'splits' val must be a non-empty list of recording folder names, found []"),  # fmt: skip
    "seeded_split_without_val": (
        _spec(splits=None, split={"test_fraction": 0.2, "val_fraction": 0.15, "seed": 0}), YAML, 6,
        "split gives no val recording out of 3; change the fractions (or list splits)",
    ),
    "splits_and_split": (_spec(split={"test_fraction": 0.2, "val_fraction": 0.5, "seed": 0}), YAML, 13,
                         "give exactly one of 'splits' (recordings per split) and 'split' (a seeded split)"),  # fmt: skip
    "unknown_key": (_spec(fps=25), YAML, 13, "key 'fps' is unknown (known: frames_per_step, seconds_per_step, units, image, homography, "
                    "splits, split, target_types)"),  # fmt: skip
    "missing_key": (_spec(image=None), YAML, None, "missing key 'image'"),
    "wrong_type": (_spec(frames_per_step="1"), YAML, 1, "key 'frames_per_step' must be an integer >= 1, found '1'"),
    "unknown_units": (_spec(units="feet"), YAML, 3, "key 'units' must be one of meters, pixels, found 'feet'"),
    "image_with_a_folder": (_spec(image="../scene.png"), YAML, 4,
                            "key 'image' must be a file name (of each recording folder's scene image), found '../scene.png'"),  # fmt: skip
    "target_types_match_no_agent": (
        _spec(target_types=["Car"]), YAML, 13,
        "target_types [Car] leaves no target: no agent of these types in the dataset (types present: Pedestrian)",
    ),
    "target_types_match_none_in_test": (
        lambda root: (_types(root), _spec(target_types=["Biker"])(root)), YAML, 13,
        "target_types [Biker] leaves no target in the test split (a/tracks.csv)",
    ),
    "world_bound": (_replace("a", "101,1,1.05,", "101,1,20000.0,"), "a/tracks.csv", 3,
                    f"x 20000.0 m is outside the world bound of ±10000 m ({LIMIT}.world_bound_m)"),  # fmt: skip
    "too_fast": (_replace("a", "110,1,1.5,", "110,1,4.5,"), "a/tracks.csv", 18,
                 f"agent 1 moves 3.1 m in 0.04 s since line 17 (76.3 m/s), faster than {LIMIT}.max_speed_mps = 15"),  # fmt: skip
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD_INPUT))
def test_bad_input_fails_clearly(case: str, tmp_path: Path) -> None:
    change, source, line, message = BAD_INPUT[case]
    root = write_dataset(tmp_path / "ds")
    change(root)
    out = tmp_path / "out"
    with pytest.raises(InputError) as error:
        ingest(NAME, config(root), out)
    expected = f"{root / source}:{line}" if line is not None else f"{root / source}"
    assert str(error.value) == f"{expected}: {message.format(root=root)}"
    assert not out.exists() or not any(out.iterdir())
