"""Stanford Drone Dataset: the TrajNet split (meters = pixels x Ratio) and the raw box annotations."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import yaml

from potential_field.config import is_finite_number, read_yaml
from potential_field.data.checks import check_image, check_tracks
from potential_field.data.limits import check_float32, check_positions, check_speeds, check_world_bound
from potential_field.data.scene_checks import SceneLimits, check_share_in_image, check_spread, scene_limits
from potential_field.data.schema import concat_sorted, trajectory_table
from potential_field.data.text_table import TextTable, numbered_lines, read_text_table
from potential_field.errors import InputError
from potential_field.paths import glob_files, read_text

RAW_COLUMNS = ("track_id", "xmin", "ymin", "xmax", "ymax", "frame", "lost", "occluded", "generated", "label")
_VIDEO_NAME = re.compile(r"^(?P<scene>[A-Za-z]+)_(?P<video>\d+)$")
RATIO_COLUMNS = ("File", "Version", "Ratio")  # of TrajNet's H_SDD.txt: the image, the measurement's version, meters per pixel
SCALES_LAYOUT = "scene -> video -> {scale: meters per pixel}"  # of OpenTraj's estimated_scales.yaml


def read_ratios(path: Path, version: str) -> dict[str, float]:
    """Meters per pixel of each video (``gates_2`` -> Ratio) from TrajNet's ``H_SDD.txt`` table."""
    columns, rows = read_tab_table(path, RATIO_COLUMNS)
    name_at, version_at, ratio_at = (columns[name] for name in RATIO_COLUMNS)
    ratios: dict[str, float] = {}
    for line, tokens in rows:
        if tokens[version_at] != version:
            continue
        name = tokens[name_at].removesuffix(".jpg")
        try:
            ratio = float(tokens[ratio_at])
        except ValueError:
            raise InputError(path, f"Ratio {tokens[ratio_at]!r} is not a number", line) from None
        if not np.isfinite(ratio) or ratio <= 0:
            raise InputError(path, f"Ratio {tokens[ratio_at]} must be a positive number", line)
        ratios[name] = ratio
    if not ratios:
        raise InputError(path, f"no rows of version {version!r}")
    return ratios


def read_estimated_scales(path: Path) -> dict[str, float]:
    """Meters per pixel of every video (``hyang_13`` -> scale) from OpenTraj's ``estimated_scales.yaml``.

    It agrees with TrajNet's Ratio where both exist and also covers hyang 13/14, which H_SDD.txt lacks
    (their scale is marked uncertain there). An entry of another shape, or a scale that is not a
    positive number (a boolean is not one), is an error naming its line.
    """
    document = read_yaml(path)
    if not isinstance(document.root, yaml.MappingNode):
        raise InputError(path, f"scales file must map {SCALES_LAYOUT}")
    scales: dict[str, float] = {}
    for scene, videos in document.entries(document.root):
        if _is_null(videos):
            continue
        if not isinstance(videos, yaml.MappingNode):
            raise InputError(path, f"{scene}: must map videos to {{scale: ...}} ({SCALES_LAYOUT}), found {_kind(videos)}",
                             document.line(videos.start_mark.index))  # fmt: skip
        for video, entry in document.entries(videos):
            scale = dict(document.entries(entry)).get("scale") if isinstance(entry, yaml.MappingNode) else None
            if scale is None:
                raise InputError(path, f"{scene}/{video}: must be {{scale: ...}}, found {_kind(entry)}",
                                 document.line(entry.start_mark.index))  # fmt: skip
            value = document.value(scale)
            if not is_finite_number(value) or value <= 0:
                raise InputError(path, f"{scene}/{video}: scale must be a positive number, found {value!r}",
                                 document.line(scale.start_mark.index))  # fmt: skip
            scales[f"{scene}_{str(video).removeprefix('video')}"] = float(value)
    return scales


def _is_null(node: yaml.Node) -> bool:
    return isinstance(node, yaml.ScalarNode) and node.tag == "tag:yaml.org,2002:null"


def _kind(node: yaml.Node) -> str:
    """What a YAML node is, in words: a list, a mapping, or a scalar's text."""
    if isinstance(node, yaml.ScalarNode):
        return repr(node.value)
    return "a list" if isinstance(node, yaml.SequenceNode) else "a mapping without scale"


def read_tab_table(path: Path, required: Sequence[str]) -> tuple[dict[str, int], list[tuple[int, list[str]]]]:
    """A tab-separated table with a header line naming at least the ``required`` columns: each column's
    index, and the rows as (line number, tokens), each as wide as the header."""
    lines = numbered_lines(read_text(path))
    first = next(lines)[1]
    header = first.split("\t")
    if not set(required) <= set(header):
        raise InputError(path, f"expected a tab-separated header naming the columns {', '.join(required)}, found {first[:60]!r}", 1)
    rows = []
    for number, content in lines:
        if not content.strip():
            continue
        tokens = content.split("\t")
        if len(tokens) != len(header):
            raise InputError(path, f"expected {len(header)} tab-separated columns, found {len(tokens)}", number)
        rows.append((number, tokens))
    return {name: header.index(name) for name in required}, rows


def video_image(root: Path, cfg: Mapping[str, Any], video_name: str, path: Path, limits: SceneLimits) -> tuple[Path, tuple[int, int]]:
    """Reference image of a video named ``<scene>_<N>`` and its (height, width); checked (`check_image`)."""
    match = _VIDEO_NAME.match(video_name)
    if match is None:
        raise InputError(path, f"file name {video_name!r} is not <scene>_<video number>")
    image = root / cfg["image"].format(scene=match["scene"], video=match["video"])
    return image, check_image(image, limits)


def ingest_sdd_trajnet(cfg: Mapping[str, Any]) -> pa.Table:
    """TrajNet files (``frame id x y``, meters = px * Ratio) -> table with u, v = x, y / Ratio."""
    root = Path(cfg["root"])
    ratios = read_ratios(root / cfg["ratio_file"], cfg["ratio_version"])
    limits = scene_limits(cfg, "sdd_trajnet")
    tables = []
    for split in cfg["splits"]:
        files = sorted((root / cfg["split_dir"] / split).glob("*.txt"))
        if not files:
            raise InputError(root / cfg["split_dir"] / split, "no split files (*.txt) found")
        for path in files:
            video = path.stem
            image, size = video_image(root, cfg, video, path, limits)
            if video not in ratios:
                raise InputError(path, f"video {video!r} has no Ratio in {cfg['ratio_file']}")
            table = read_text_table(path, ncols=4)
            frame = table.integer(0, "frame")
            agent_id = table.integer(1, "agent id")
            xy = np.stack([table.numeric(2, "x"), table.numeric(3, "y")], axis=1)
            check_tracks(table, frame, agent_id, int(cfg["frames_per_step"]))
            check_segments(table, frame, agent_id, int(cfg["frames_per_step"]), int(cfg["segment_steps"]))
            seconds_per_frame = float(cfg["seconds_per_step"]) / int(cfg["frames_per_step"])
            check_positions(path, table.line, frame, agent_id, xy, seconds_per_frame, cfg["limits"], "data.sdd_trajnet.limits")
            uv = xy / ratios[video]  # pixels = m / Ratio
            check_float32(path, table.line, uv, ("u", "v"), "px")  # the windows store float32
            check_share_in_image(uv, size, limits, root / cfg["ratio_file"], path, image)
            check_spread(uv, xy, size, root / cfg["ratio_file"], path, image)
            tables.append(
                trajectory_table(
                    dataset="sdd_trajnet",
                    scene=video,
                    source_file=f"{split}/{path.name}",
                    frame=frame,
                    t=frame / int(cfg["frames_per_step"]) * float(cfg["seconds_per_step"]),
                    agent_id=agent_id,
                    xy=xy,
                    uv=uv,
                    agent_type=str(cfg["agent_type"]),
                )
            )
    return concat_sorted(tables)


def check_segments(table: TextTable, frame: np.ndarray, agent_id: np.ndarray, frames_per_step: int, steps: int) -> None:
    """TrajNet ids are single segments: ``steps`` rows on consecutive frames (checked after check_tracks)."""
    agents, first_row, counts = np.unique(agent_id, return_index=True, return_counts=True)
    span = np.zeros(len(agents), dtype=np.int64)
    np.maximum.at(span, np.searchsorted(agents, agent_id), frame)
    span -= frame[first_row]
    bad = (counts != steps) | (span != (steps - 1) * frames_per_step)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            table.path,
            f"agent {agents[i]} has {counts[i]} rows over {span[i] // frames_per_step + 1} steps; "
            f"a TrajNet segment is {steps} consecutive steps",
            int(table.line[first_row[i]]),
        )


def split_by_video(videos: list[str], test_fraction: float, val_fraction: float, seed: int) -> dict[str, list[str]]:
    """Seeded random split of whole videos: the paper's 4:1 train/test SDD protocol, and a share of
    the training videos held out as ``val`` for model selection (never the test videos)."""
    order = np.random.default_rng(seed).permutation(len(videos))
    n_test = int(round(test_fraction * len(videos)))
    n_val = int(round(val_fraction * (len(videos) - n_test)))
    test = {videos[i] for i in order[:n_test]}
    val = {videos[i] for i in order[n_test : n_test + n_val]}
    return {
        "train": sorted(v for v in videos if v not in test | val),
        "val": sorted(val),
        "test": sorted(test),
    }


def read_raw_annotations(path: Path, cfg: Mapping[str, Any], metres_per_px: float) -> dict[str, np.ndarray]:
    """Box annotations at 30 fps -> box centres (px) of visible rows on every ``frames_per_step``-th frame.

    ``cfg``: the ``data.sdd_raw`` config. Every box corner lies within the world bound (in meters,
    ``metres_per_px`` the video's scale); the rows kept move at most ``max_speed_mps`` between them.
    """
    frames_per_step, limits = int(cfg["frames_per_step"]), cfg["limits"]
    table = read_text_table(path, ncols=len(RAW_COLUMNS))
    track = table.integer(0, "track_id")
    box = np.stack([table.numeric(i, RAW_COLUMNS[i]) for i in range(1, 5)], axis=1)
    frame = table.integer(5, "frame")
    lost = table.integer(6, "lost")
    label = np.char.strip(table.columns[9], '"')
    inverted = (box[:, 2] < box[:, 0]) | (box[:, 3] < box[:, 1])
    if inverted.any():
        bad = int(np.flatnonzero(inverted)[0])
        raise InputError(path, "box has xmax < xmin or ymax < ymin", int(table.line[bad]))
    if not np.isin(lost, (0, 1)).all():
        bad = int(np.flatnonzero(~np.isin(lost, (0, 1)))[0])
        raise InputError(path, f"lost flag must be 0 or 1, found {lost[bad]}", int(table.line[bad]))
    check_tracks(table, frame, track, 1)
    bound = float(limits["world_bound_m"])
    check_world_bound(path, table.line, box, RAW_COLUMNS[1:5], bound, "data.sdd_raw.limits.world_bound_m", metres_per_px)
    check_float32(path, table.line, box, RAW_COLUMNS[1:5], "px")  # bounded in meters, but a tiny scale
    keep = (lost == 0) & (frame % frames_per_step == 0)
    centre = np.stack([(box[:, 0] + box[:, 2]) / 2, (box[:, 1] + box[:, 3]) / 2], axis=1)
    seconds_per_frame = float(cfg["seconds_per_step"]) / frames_per_step
    check_speeds(path, table.line[keep], frame[keep], track[keep], centre[keep] * metres_per_px, seconds_per_frame,
                 float(limits["max_speed_mps"]), "data.sdd_raw.limits")  # fmt: skip
    return {"frame": frame[keep], "agent_id": track[keep], "uv": centre[keep], "agent_type": label[keep]}


def ingest_sdd_raw(cfg: Mapping[str, Any]) -> pa.Table:
    """The raw annotation files present (``raw/<scene>/video<N>/annotations.txt``), meters = px * scale."""
    root = Path(cfg["root"])
    ratios = read_estimated_scales(root / cfg["scales_file"])
    files = glob_files(root, cfg["annotations_glob"])
    if not files:
        raise InputError(root, f"no annotation files match {cfg['annotations_glob']!r}")
    stride = int(cfg["frames_per_step"])
    limits = scene_limits(cfg, "sdd_raw")
    tables = []
    for path in files:
        video = f"{path.parent.parent.name}_{path.parent.name.removeprefix('video')}"
        image, size = video_image(root, cfg, video, path, limits)
        if video not in ratios:
            raise InputError(path, f"video {video!r} has no scale in {cfg['scales_file']}")
        rows = read_raw_annotations(path, cfg, ratios[video])
        check_share_in_image(rows["uv"], size, limits, path, path, image)  # box centres are the image's pixels
        check_spread(rows["uv"], rows["uv"] * ratios[video], size, root / cfg["scales_file"], path, image)
        tables.append(
            trajectory_table(
                dataset="sdd_raw",
                scene=video,
                source_file=str(path.relative_to(root)),
                frame=rows["frame"],
                t=rows["frame"] / stride * float(cfg["seconds_per_step"]),
                agent_id=rows["agent_id"],
                xy=rows["uv"] * ratios[video],
                uv=rows["uv"],
                agent_type=rows["agent_type"].astype(object),
            )
        )
    return concat_sorted(tables)
