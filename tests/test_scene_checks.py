"""Geometry that cannot be right (issue 17, class 6): a homography that leaves a file's tracks outside its
image or maps them across the horizon, an image too small for a patch, a truncated image. Each stops
ingest (and predict, and the patches stage's scene lookup) with one line naming the file and the limit."""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
import yaml

import synthetic
from conftest import REPO, own
from pipeline import ingest as ingest_stage
from potential_field.cli import main as cli_main
from potential_field.config import run_stage
from potential_field.data.checks import check_image, load_homography
from potential_field.data.eth_ucy import read_split_file
from potential_field.data.generic import read_csv_tracks, read_parquet_tracks, tracks_file
from potential_field.data.scene_checks import SceneLimits, check_share_in_image, check_spread, check_world_tracks
from potential_field.data.scenes import scene_view
from potential_field.data.sdd import read_estimated_scales, read_ratios, read_raw_annotations
from potential_field.data.text_table import read_text_table
from potential_field.errors import InputError
from test_reliability import fails_with, no_files_under

ETH_TEST = Path("data/raw/eth_ucy/sgan_splits/eth/test/biwi_eth.txt")
ETH_H = Path("data/raw/eth_ucy/eth/H_img2world_uv.txt")
ETH_IMAGE = Path("data/raw/eth_ucy/eth/reference.png")
H_SDD = Path("data/raw/sdd/H_SDD.txt")
TRAJNET = Path("data/raw/sdd/trajnet_split/train/gates_2.txt")
RAW_SDD = Path("data/raw/sdd/raw/gates/video2/annotations.txt")
SDD_IMAGE = Path("data/raw/sdd/raw/gates/video2/reference.jpg")
LIMITS = SceneLimits(min_share_in_image=0.9, min_image_px=32, key="data.x.scene_checks")
ETH_SHARE_KEY = "(at least 90% required: data.eth_ucy.scene_checks.min_share_in_image)"


def _homography(third_row: list[float]) -> np.ndarray:
    """The synthetic image->world map with another projective row: its horizon moves into the scene."""
    matrix = synthetic.H_IMG2WORLD.copy()
    matrix[2] = third_row
    return matrix


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])


def _set_param(dotted: str, value: object) -> None:
    params = yaml.safe_load(Path("params.yaml").read_text())
    *parents, leaf = dotted.split(".")
    node = params
    for part in parents:
        node = node[part]
    node[leaf] = value
    Path("params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))


def _scale_ratio(video: str, factor: float) -> None:
    """Multiply ``video``'s Ratio (both versions) in H_SDD.txt by ``factor``."""
    lines = H_SDD.read_text().splitlines(keepends=True)
    for i, line in enumerate(lines):
        if line.startswith(f"{video}.jpg"):
            tokens = line.rstrip("\n").split("\t")
            lines[i] = "\t".join([*tokens[:-1], str(float(tokens[-1]) * factor)]) + "\n"
    H_SDD.write_text("".join(lines))


INGEST_CASES = [
    # (id, dataset, corruption, message, where)
    ("inverted_homography", "eth_ucy", lambda: synthetic.write_homography(ETH_H, np.linalg.inv(synthetic.H_IMG2WORLD)),
     f"only 0% of {ETH_TEST}'s points map into {ETH_IMAGE} {ETH_SHARE_KEY}", f"{ETH_H}:"),
    ("scale_off_by_10", "eth_ucy", lambda: synthetic.write_homography(ETH_H, synthetic.H_IMG2WORLD * [[0.1], [0.1], [1]]),
     f"of {ETH_TEST}'s points map into {ETH_IMAGE} {ETH_SHARE_KEY}", f"{ETH_H}: only "),
    ("degenerate_homography", "eth_ucy", lambda: synthetic.write_homography(ETH_H, np.array([[0.1, 0.1, -25.6], [0.1, 0.1 + 1e-7, -25.6], [0, 0, 1]])),
     f"of {ETH_TEST}'s points map into {ETH_IMAGE} {ETH_SHARE_KEY}", f"{ETH_H}: only "),
    ("horizon_between_the_points", "eth_ucy", lambda: synthetic.write_homography(ETH_H, _homography([0.0, 0.01, 1.0])),
     f"maps {ETH_TEST}'s points across the horizon", f"{ETH_H}:"),
    ("horizon_across_the_image", "eth_ucy", lambda: synthetic.write_homography(ETH_H, _homography([0.0, -0.004, 1.0])),
     f"the horizon crosses {ETH_IMAGE} (the projective denominator changes sign over it)", f"{ETH_H}:"),
    ("image_1x1", "eth_ucy", lambda: cv2.imwrite(str(ETH_IMAGE), np.zeros((1, 1, 3), np.uint8)),
     "1x1 pixels, smaller than 32x32 (data.eth_ucy.scene_checks.min_image_px)", f"{ETH_IMAGE}:"),
    ("truncated_png", "eth_ucy", lambda: _truncate(ETH_IMAGE), "truncated image", f"{ETH_IMAGE}:"),
    ("truncated_jpeg", "sdd_trajnet", lambda: _truncate(SDD_IMAGE), "truncated image", f"{SDD_IMAGE}:"),
    ("trajnet_ratio_off_by_10", "sdd_trajnet", lambda: _scale_ratio("gates_2", 0.1),
     f"only 0% of {TRAJNET}'s points map into {SDD_IMAGE} (at least 95% required: data.sdd_trajnet.scene_checks.min_share_in_image)", f"{H_SDD}:"),
    ("raw_wrong_image", "sdd_raw", lambda: synthetic.write_image(SDD_IMAGE, 200),
     f"of its points map into {SDD_IMAGE} (at least 95% required: data.sdd_raw.scene_checks.min_share_in_image)", f"{RAW_SDD}: only "),
    ("raw_image_too_small", "sdd_raw", lambda: cv2.imwrite(str(SDD_IMAGE), np.zeros((8, 40, 3), np.uint8)),
     "40x8 pixels, smaller than 32x32 (data.sdd_raw.scene_checks.min_image_px)", f"{SDD_IMAGE}:"),
]


@pytest.mark.parametrize(("dataset", "corrupt", "message", "where"), [c[1:] for c in INGEST_CASES], ids=[c[0] for c in INGEST_CASES])
def test_ingest_rejects_wrong_geometry(tiny_project: Path, capsys, dataset, corrupt, message, where) -> None:
    corrupt()
    fails_with(capsys, lambda: run_stage(ingest_stage.main, ["--dataset", dataset]), message, where)
    no_files_under("data/trajectories")


def test_the_synthetic_scenes_pass(tiny_project: Path) -> None:
    """The tiny project's images hold their tracks, as the real ones do (every other test ingests them)."""
    for dataset in ("eth_ucy", "sdd_trajnet", "sdd_raw"):
        run_stage(ingest_stage.main, ["--dataset", dataset])


def test_the_share_is_configurable(tiny_project: Path, capsys) -> None:
    """A Ratio half the true one puts 17 % of gates_2's TrajNet pixels inside its image: below the 95 %
    limit, above a limit of 15 %. The share is the config's choice, not a constant."""
    _scale_ratio("gates_2", 0.5)
    fails_with(capsys, lambda: run_stage(ingest_stage.main, ["--dataset", "sdd_trajnet"]), f"only 17% of {TRAJNET}'s points", f"{H_SDD}:")
    _set_param("data.sdd_trajnet.scene_checks.min_share_in_image", 0.15)
    run_stage(ingest_stage.main, ["--dataset", "sdd_trajnet"])
    _set_param("data.sdd_trajnet.scene_checks.min_share_in_image", 0.18)
    fails_with(capsys, lambda: run_stage(ingest_stage.main, ["--dataset", "sdd_trajnet"]), "(at least 18% required", f"{H_SDD}:")


def test_cv2_reads_a_truncated_jpeg_silently(tmp_path: Path) -> None:
    """Why the check decodes with PIL: OpenCV returns the part of a cut-short JPEG it could read."""
    path = tmp_path / "cut.jpg"
    synthetic.write_image(path, 256)
    _truncate(path)
    assert cv2.imread(str(path)) is not None
    with pytest.raises(InputError, match="truncated image"):
        check_image(path, LIMITS)


@pytest.mark.parametrize(("height", "width", "ok"), [(32, 32, True), (32, 31, False), (31, 400, False), (2000, 33, True)])
def test_min_image_px_is_the_least_side(tmp_path: Path, height: int, width: int, ok: bool) -> None:
    path = tmp_path / "scene.png"
    cv2.imwrite(str(path), np.full((height, width, 3), 128, np.uint8))
    if ok:
        assert check_image(path, LIMITS) == (height, width)
    else:
        with pytest.raises(InputError, match=rf"^{re.escape(str(path))}: {width}x{height} pixels, smaller than 32x32 \(data.x.scene_checks.min_image_px\)$"):
            check_image(path, LIMITS)


def test_share_counts_pixels_inside_the_image_and_in_front() -> None:
    """Inside is 0 <= u < W and 0 <= v < H; a point behind the camera is outside wherever it lands."""
    uv = np.array([[0.0, 0.0], [63.999, 31.999], [10, 10], [64.0, 5], [5, 32.0], [-0.001, 5], [5, 5], [6, 6], [7, 7], [8, 8]])
    in_front = np.array([True] * 8 + [False] * 2)
    share = check_share_in_image(uv, (32, 64), SceneLimits(0.5, 1, "k"), Path("H.txt"), Path("t.txt"), Path("i.png"), in_front)
    assert share == pytest.approx(0.5)  # rows 0, 1, 2, 6, 7 inside; 3, 4, 5 outside; 8, 9 behind
    with pytest.raises(InputError, match=r"^H.txt: only 50% of t.txt's points map into i.png \(at least 50.1% required: k.min_share_in_image\)$"):
        check_share_in_image(uv, (32, 64), SceneLimits(0.501, 1, "k"), Path("H.txt"), Path("t.txt"), Path("i.png"), in_front)


def test_share_shown_rounded_down() -> None:
    """89.99 % inside against a 90 % limit reads "89.9%", never "90%"."""
    uv = np.where(np.arange(10000)[:, None] < 8999, 5.0, -5.0) * np.ones((1, 2))
    with pytest.raises(InputError, match=r"only 89.9% of its points"):
        check_share_in_image(uv, (32, 32), LIMITS, Path("t.txt"), Path("t.txt"), Path("i.png"))


def test_points_on_both_sides_of_the_horizon() -> None:
    """w = 0.01 v + 1 > 0 over a 512 px image, so the image is in front; world y = 10 m is its horizon:
    tracks reaching beyond it cross, tracks short of it pass (and map where the forward map says)."""
    matrix = _homography([0.0, 0.01, 1.0])
    near = np.array([[0.0, -5.0], [1.0, 2.0], [-3.0, 3.0]])
    share = check_world_tracks(near, matrix, Path("H.txt"), Path("i.png"), (512, 512), Path("t.txt"), SceneLimits(1.0, 1, "k"))
    assert share == 1.0
    beyond = np.vstack([near, [[0.0, 12.0]]])
    with pytest.raises(InputError, match=r"^H.txt: maps t.txt's points across the horizon: 1 of 4 lie behind the camera of i.png"):
        check_world_tracks(beyond, matrix, Path("H.txt"), Path("i.png"), (512, 512), Path("t.txt"), SceneLimits(0.0, 1, "k"))


def test_patches_scene_lookup_checks_the_image(tiny_project: Path, tiny_params: dict) -> None:
    """The patches stage warps from the image: a truncated one after ingest still stops it."""
    _truncate(ETH_IMAGE)
    with pytest.raises(InputError, match="truncated image"):
        scene_view("eth_ucy", tiny_params["data"]["eth_ucy"], "biwi_eth.txt", "eth")


# --- predict on the user's own scene: the same checks before the networks load ------------------

OWN_SCENE = ["--image", "mine/scene.png", "--homography", "mine/H.txt", "--fold", "eth"]


def _shift_tracks(metres: float) -> None:
    """Tracks in another world frame: every x moved by ``metres``."""
    table = pd.read_csv("tracks.csv")
    table["x"] += metres
    table.to_csv("tracks.csv", index=False)


@pytest.fixture
def own_scene(tiny_project: Path) -> Path:
    """4 agents x 12 steps in ``tracks.csv``, on an image and homography of the user's (no networks)."""
    pd.DataFrame(synthetic.walkers(4, 12, 0, 10, seed=7), columns=["frame", "agent_id", "x", "y"]).to_csv("tracks.csv", index=False)
    synthetic.write_image(Path("mine/scene.png"))
    synthetic.write_homography(Path("mine/H.txt"))
    return tiny_project


PREDICT_CASES = [
    ("inverted_homography", lambda: synthetic.write_homography(Path("mine/H.txt"), np.linalg.inv(synthetic.H_IMG2WORLD)), OWN_SCENE,
     f"only 0% of tracks.csv's points map into mine/scene.png {ETH_SHARE_KEY}", "mine/H.txt:"),
    ("horizon_across_the_image", lambda: synthetic.write_homography(Path("mine/H.txt"), _homography([0.0, -0.004, 1.0])), OWN_SCENE,
     "the horizon crosses mine/scene.png", "mine/H.txt:"),
    ("tracks_elsewhere_on_a_bundled_scene", lambda: _shift_tracks(100.0), ["--scene", "eth"],
     f"of tracks.csv's points map into {ETH_IMAGE} {ETH_SHARE_KEY}", f"{ETH_H}: only "),
    ("image_1x1", lambda: cv2.imwrite("mine/scene.png", np.zeros((1, 1, 3), np.uint8)), OWN_SCENE,
     "1x1 pixels, smaller than 32x32 (data.eth_ucy.scene_checks.min_image_px)", "mine/scene.png:"),
    ("truncated_image", lambda: _truncate(Path("mine/scene.png")), OWN_SCENE, "truncated image", "mine/scene.png:"),
]


@pytest.mark.parametrize(("corrupt", "extra", "message", "where"), [c[1:] for c in PREDICT_CASES], ids=[c[0] for c in PREDICT_CASES])
def test_predict_rejects_wrong_geometry(own_scene: Path, capsys, corrupt, extra, message, where) -> None:
    corrupt()  # no trained networks exist: an error about the scene proves it is checked before they load
    fails_with(capsys, lambda: cli_main(["predict", "--tracks", "tracks.csv", "--out", "out/pred.parquet", *extra]), message, where)
    no_files_under("out")


# --- the bundled data: every real file passes with margin -----------------------------------------


@pytest.mark.slow
def test_real_files_pass_with_margin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, real_params: dict) -> None:
    """Each bundled file's share inside its image (97.5 % at the least, ETH/UCY's uni_examples_val) stays
    at least 4 points above its dataset's limit (SDD: 99.9 % against 95 %), and its spread in the image
    (17.7 px per m at the least, TrajNet's hyang_3) 8 times `MIN_PX_PER_M`, so the limits reject wrong
    geometry, not real data."""
    from potential_field.data import eth_ucy, scene_checks, sdd
    from potential_field.data.ingest import ingest

    shares: dict[str, float] = {}
    for module, name, tracks_arg in ((eth_ucy, "check_world_tracks", 5), (sdd, "check_share_in_image", 4)):
        def spy(*args, _real=getattr(module, name), _tracks=tracks_arg, **kwargs):  # records each file's share
            shares[str(args[_tracks])] = share = _real(*args, **kwargs)
            return share
        monkeypatch.setattr(module, name, spy)
    spreads: dict[str, float] = {}

    def spread_spy(uv, xy, height_width, source, tracks, image, _real=scene_checks.check_spread):  # records each file's px per m
        inside = scene_checks.inside_image(uv, height_width)
        spreads[str(tracks)] = float(np.hypot(*np.ptp(uv[inside], axis=0)) / np.hypot(*np.ptp(xy[inside], axis=0)))
        _real(uv, xy, height_width, source, tracks, image)

    for module in (scene_checks, sdd):
        monkeypatch.setattr(module, "check_spread", spread_spy)
    for dataset, n_files in (("eth_ucy", 22), ("sdd_trajnet", 47), ("sdd_raw", 23), ("zara_generic", 3)):
        cfg = real_params["data"][dataset] | {"root": str(REPO / real_params["data"][dataset]["root"])}
        before, spread_before = len(shares), len(spreads)
        ingest(dataset, cfg, tmp_path)
        got = dict(list(shares.items())[before:])
        assert len(got) == (0 if dataset == "zara_generic" else n_files), dataset  # the generic reader's shares are not spied on
        assert not got or min(got.values()) >= cfg["scene_checks"]["min_share_in_image"] + 0.04, (dataset, min(got.items(), key=lambda kv: kv[1]))
        spread = dict(list(spreads.items())[spread_before:])
        assert len(spread) == n_files and min(spread.values()) >= 8 * scene_checks.MIN_PX_PER_M, (dataset, min(spread.items(), key=lambda kv: kv[1]))


# --- the squeeze (issue 37, class 6): inside the image is not enough --------------------------------
# Every bundled scene's real homography (or SDD scale) passes; its inverse, which squeezes the tracks into
# less than a pixel (univ, Zara) or puts the horizon across the image (ETH, hotel), and the identity do not.

VIEW_TEST_FILES = {"eth": "eth/test/biwi_eth.txt", "hotel": "hotel/test/biwi_hotel.txt", "univ": "univ/test/students003.txt",
                   "zara1": "zara1/test/crowds_zara01.txt", "zara2": "zara2/test/crowds_zara02.txt"}  # fmt: skip
INVERSE_REFUSED = {"eth": "the horizon crosses", "hotel": "the horizon crosses", "univ": "squeezes", "zara1": "squeezes", "zara2": "squeezes"}
GENERIC_RECORDINGS = ("zara01", "zara02", "zara03")


def _view(view: str) -> tuple[Path, Path]:
    """A bundled ETH/UCY view's image and homography file."""
    return Path(f"data/raw/eth_ucy/{view}/reference.png"), Path(f"data/raw/eth_ucy/{view}/H_img2world_uv.txt")


def _check(xy: np.ndarray, matrix: np.ndarray, image: Path, tracks: Path) -> None:
    check_world_tracks(xy, matrix, Path("H.txt"), image, check_image(REPO / image, LIMITS), tracks, LIMITS)


@pytest.mark.parametrize("view", VIEW_TEST_FILES)
def test_every_bundled_view_takes_its_homography_and_refuses_the_inverse(view: str, real_params: dict) -> None:
    image, homography_file = _view(view)
    tracks = Path("data/raw/eth_ucy/sgan_splits") / VIEW_TEST_FILES[view]
    _, _, xy, _ = read_split_file(REPO / tracks, real_params["data"]["eth_ucy"])
    matrix = load_homography(REPO / homography_file)
    _check(xy, matrix, image, tracks)
    with pytest.raises(InputError, match=INVERSE_REFUSED[view]):
        _check(xy, np.linalg.inv(matrix), image, tracks)
    with pytest.raises(InputError, match="squeezes|only .* of"):  # 1 px per m: inside the image (univ, Zara), or not (ETH, hotel)
        _check(xy, np.eye(3), image, tracks)


@pytest.mark.parametrize("recording", GENERIC_RECORDINGS)
def test_every_bundled_recording_takes_its_homography_and_refuses_the_inverse(recording: str) -> None:
    folder = Path("data/raw/zara_generic") / recording
    path = tracks_file(REPO / folder)
    xy = (read_csv_tracks(path) if path.suffix == ".csv" else read_parquet_tracks(path)).values  # meters (dataset.yaml)
    matrix = load_homography(REPO / folder / "H_img2world_uv.txt")
    _check(xy, matrix, folder / "reference.png", path)
    with pytest.raises(InputError, match=rf"^H.txt: squeezes {re.escape(str(path))}'s points into 0.\d+ px of .* \(0.022\d px per m"):
        _check(xy, np.linalg.inv(matrix), folder / "reference.png", path)


def test_sdd_scales_pass_and_their_inverses_squeeze(real_params: dict) -> None:
    """TrajNet's pixels are meters / Ratio, SDD raw's meters pixels x scale: a Ratio or scale of 25 m per pixel
    (the inverse) squeezes 90 m of a video into 4 pixels."""
    trajnet = Path("data/raw/sdd/trajnet_split/test/gates_2.txt")  # the bundled file (TRAJNET is the synthetic one)
    table = read_text_table(REPO / trajnet, 4)
    xy = np.stack([table.numeric(2, "x"), table.numeric(3, "y")], axis=1)
    size = check_image(REPO / SDD_IMAGE, LIMITS)
    ratio = read_ratios(REPO / H_SDD, "A")["gates_2"]
    check_spread(xy / ratio, xy, size, H_SDD, trajnet, SDD_IMAGE)
    with pytest.raises(InputError, match=rf"^{H_SDD}: squeezes {trajnet}'s points into"):
        check_spread(xy * ratio, xy, size, H_SDD, trajnet, SDD_IMAGE)
    scale = read_estimated_scales(REPO / "data/raw/sdd/estimated_scales.yaml")["gates_2"]
    uv = read_raw_annotations(REPO / RAW_SDD, real_params["data"]["sdd_raw"], scale)["uv"]
    check_spread(uv, uv * scale, size, Path("scales.yaml"), RAW_SDD, SDD_IMAGE)
    with pytest.raises(InputError, match=rf"^scales.yaml: squeezes {RAW_SDD}'s points into .* \(0.037\d px per m"):
        check_spread(uv, uv / scale, size, Path("scales.yaml"), RAW_SDD, SDD_IMAGE)


def _invert_homography(path: Path) -> None:
    matrix = np.loadtxt(own(path), comments="#")
    synthetic.write_homography(path, np.linalg.inv(matrix))


@pytest.mark.parametrize("view", VIEW_TEST_FILES)
def test_ingest_refuses_every_views_inverse(real_project: Path, capsys, view: str) -> None:
    image, homography_file = _view(view)
    _invert_homography(homography_file)
    fails_with(capsys, lambda: run_stage(ingest_stage.main, ["--dataset", "eth_ucy"]), INVERSE_REFUSED[view], f"{homography_file}:")
    no_files_under("data/trajectories")


@pytest.mark.parametrize("recording", GENERIC_RECORDINGS)
def test_ingest_refuses_every_recordings_inverse(real_project: Path, capsys, recording: str) -> None:
    folder = Path("data/raw/zara_generic") / recording
    _invert_homography(folder / "H_img2world_uv.txt")
    fails_with(capsys, lambda: run_stage(ingest_stage.main, ["--dataset", "zara_generic"]), f"px of {folder / 'reference.png'} for ",
               f"{folder / 'H_img2world_uv.txt'}: squeezes ")  # fmt: skip
    no_files_under("data/trajectories")


def test_ingest_refuses_an_inverted_trajnet_ratio(real_project: Path, capsys) -> None:
    """bookstore_0's Ratio, 0.038 m per pixel, given as 26 m per pixel: its tracks fall on 4 pixels of the video's image."""
    sdd = own(H_SDD)
    sdd.write_bytes(sdd.read_bytes().replace(b"\t0.038392063\r", f"\t{1 / 0.038392063}\r".encode(), 1))
    fails_with(capsys, lambda: run_stage(ingest_stage.main, ["--dataset", "sdd_trajnet"]), "trajnet_split/train/bookstore_0.txt's points into ",
               f"{H_SDD}: squeezes ")  # fmt: skip


def _observable(split_file: Path) -> pd.DataFrame:
    """A bundled split file as ``predict`` tracks, up to the frame where its first agent with 8 consecutive
    steps has them all (so an agent is fully observed)."""
    tracks = pd.read_csv(REPO / split_file, sep="\t", header=None, names=["frame", "agent_id", "x", "y"]).astype({"frame": int, "agent_id": int})
    for _, frames in tracks.groupby("agent_id", sort=False).frame:
        if len(frames) >= 8 and (np.diff(frames.to_numpy()[:8]) == 10).all():  # eight consecutive steps
            return tracks[tracks.frame <= frames.iloc[7]]
    raise AssertionError(f"{split_file}: no agent with 8 consecutive steps")


@pytest.mark.parametrize("inverted", [False, True], ids=["real", "inverse"])
@pytest.mark.parametrize("view", VIEW_TEST_FILES)
def test_predict_takes_every_views_homography_and_refuses_the_inverse(real_project: Path, capsys, view: str, inverted: bool) -> None:
    """With the real homography the geometry passes and predict goes on to the networks (none is trained
    here); with its inverse it stops first."""
    image, homography_file = _view(view)
    _observable(Path("data/raw/eth_ucy/sgan_splits") / VIEW_TEST_FILES[view]).to_csv("tracks.csv", index=False)
    if inverted:
        _invert_homography(homography_file)
    run = ["predict", "--tracks", "tracks.csv", "--image", str(image), "--homography", str(homography_file), "--fold", "eth", "--out", "out/p.csv"]
    if inverted:
        fails_with(capsys, lambda: cli_main(run), INVERSE_REFUSED[view], f"{homography_file}:")
    else:
        fails_with(capsys, lambda: cli_main(run), "checkpoint of the env network is missing", "models/eth_ucy/eth/env.ckpt:")
    no_files_under("out")
