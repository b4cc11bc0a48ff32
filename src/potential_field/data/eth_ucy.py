"""ETH/UCY on the Social-GAN leave-one-out split files -> trajectory table and fold definitions."""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from potential_field.data.checks import apply_homography, check_image, check_tracks, load_homography
from potential_field.data.limits import check_float32, check_positions
from potential_field.data.scene_checks import check_world_tracks, scene_limits
from potential_field.data.schema import concat_sorted, trajectory_table
from potential_field.data.text_table import read_text_table
from potential_field.errors import InputError
from potential_field.paths import readable_file

SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class View:
    """A camera view: its reference image and (height, width), and its image->world homography and file."""

    image: Path
    homography: np.ndarray
    height_width: tuple[int, int]
    homography_file: Path


def scene_of(source_file: str, scenes: Mapping[str, Any], path: Path) -> tuple[str, str]:
    """(scene, view) of a split file, from the longest configured file-name prefix that matches."""
    matches = [prefix for prefix in scenes if source_file.startswith(prefix)]
    if not matches:
        raise InputError(path, f"file name matches no configured scene prefix ({', '.join(sorted(scenes))})")
    entry = scenes[max(matches, key=len)]
    return str(entry["scene"]), str(entry["view"])


def collect_folds(splits_dir: Path, folds: list[str]) -> tuple[dict[str, dict[str, list[str]]], dict[str, Path]]:
    """Fold -> split -> sorted file names, and each distinct file name -> one path holding it.

    The SGAN release repeats each train/val file in every fold that uses it; the copies must be
    byte-identical, so each file is ingested once and a fold is just a selection of file names.
    """
    fold_files: dict[str, dict[str, list[str]]] = {}
    paths: dict[str, Path] = {}
    digests: dict[str, str] = {}
    for fold in folds:
        fold_dir = splits_dir / fold
        if not fold_dir.is_dir():
            raise InputError(fold_dir, f"split folder of fold {fold!r} is missing")
        fold_files[fold] = {}
        for split in SPLITS:
            files = sorted((fold_dir / split).glob("*.txt"))
            if not files:
                raise InputError(fold_dir / split, "no split files (*.txt) found")
            fold_files[fold][split] = [f.name for f in files]
            for file in files:
                with readable_file(file).open("rb") as stream:  # hashed in chunks, never held whole
                    digest = hashlib.file_digest(stream, "sha256").hexdigest()
                if file.name in digests and digests[file.name] != digest:
                    raise InputError(file, f"differs from {paths[file.name]}, a file of the same name")
                digests[file.name] = digest
                paths.setdefault(file.name, file)
    return fold_files, paths


def read_split_file(path: Path, cfg: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Parse ``frame agent_id x y`` rows; returns frame (R,), agent_id (R,), xy (R, 2) meters and each
    row's line (R,). ``cfg``: the ``data.eth_ucy`` config (sampling, ``limits`` on positions and speeds)."""
    table = read_text_table(path, ncols=4)
    frame = table.integer(0, "frame")
    agent_id = table.integer(1, "agent id")
    xy = np.stack([table.numeric(2, "x"), table.numeric(3, "y")], axis=1)
    frames_per_step = int(cfg["frames_per_step"])
    check_tracks(table, frame, agent_id, frames_per_step)
    seconds_per_frame = float(cfg["seconds_per_step"]) / frames_per_step
    check_positions(path, table.line, frame, agent_id, xy, seconds_per_frame, cfg["limits"], "data.eth_ucy.limits")
    return frame, agent_id, xy, table.line


def load_views(root: Path, cfg: Mapping[str, Any], views: set[str]) -> dict[str, View]:
    """Load and validate the reference image and homography of every view in use."""
    loaded = {}
    for view in sorted(views):
        image, homography_file = root / view / cfg["image"], root / view / cfg["homography"]
        size = check_image(image, scene_limits(cfg, "eth_ucy"))
        loaded[view] = View(image, load_homography(homography_file), size, homography_file)
    return loaded


def ingest_eth_ucy(cfg: Mapping[str, Any]) -> tuple[pa.Table, dict[str, dict[str, list[str]]]]:
    """All distinct split files of the configured folds as one sorted table, plus the fold definitions."""
    root = Path(cfg["root"])
    fold_files, paths = collect_folds(root / cfg["splits_dir"], list(cfg["folds"]))
    scene_view = {name: scene_of(name, cfg["scenes"], path) for name, path in paths.items()}
    views = load_views(root, cfg, {view for _, view in scene_view.values()})
    limits = scene_limits(cfg, "eth_ucy")
    tables = []
    for name, path in sorted(paths.items()):
        frame, agent_id, xy, line = read_split_file(path, cfg)
        scene, view = scene_view[name]
        seen = views[view]  # a file whose points miss the image has the wrong view or homography
        check_world_tracks(xy, seen.homography, seen.homography_file, seen.image, seen.height_width, path, limits)
        uv = apply_homography(np.linalg.inv(views[view].homography), xy)
        check_float32(path, line, uv, ("u", "v"), "px")  # the windows store float32
        tables.append(
            trajectory_table(
                dataset="eth_ucy",
                scene=scene,
                source_file=name,
                frame=frame,
                t=frame / int(cfg["frames_per_step"]) * float(cfg["seconds_per_step"]),
                agent_id=agent_id,
                xy=xy,
                uv=uv,
                agent_type="Pedestrian",
            )
        )
    return concat_sorted(tables), fold_files
