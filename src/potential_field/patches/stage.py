"""Stage ``patches``: agent-frame scene patches of every target, and the environment training set."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from tqdm import tqdm

from potential_field.data.atomic import atomic_directory, write_parquet
from potential_field.data.schema import TRAJECTORY_SCHEMA
from potential_field.data.scenes import scene_view
from potential_field.errors import InputError
from potential_field.fields.environment import EnvironmentSamples, environment_samples, propose_patch_centres
from potential_field.fields.store import ENVIRONMENT_INDEX, INDEX_SCHEMA, ShardWriter, load_array, pack_mask, source_key
from potential_field.geometry.frames import PatchGeometry, geometry_of
from potential_field.patches.warp import warp_patches
from potential_field.paths import read_split_file, read_stage_table


def read_image(path: Path) -> np.ndarray:
    """A scene image as (H, W, 3) uint8 RGB."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(path, "scene image cannot be decoded")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def padded_tracks(rows: pa.Table, frames_per_step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A file's tracks on its frame grid: xy (S, L, 2) meters, present (S, L), agent ids (S,), first frames (S,)."""
    frame = rows["frame"].to_numpy()
    step = (frame - frame.min()) // frames_per_step
    agents, agent = np.unique(rows["agent_id"].to_numpy(), return_inverse=True)
    first = np.full(len(agents), step.max())
    np.minimum.at(first, agent, step)
    position = step - first[agent]
    xy = np.zeros((len(agents), int(position.max()) + 1, 2))
    present = np.zeros(xy.shape[:2], dtype=bool)
    xy[agent, position] = np.stack([rows["x"].to_numpy(), rows["y"].to_numpy()], axis=1)
    present[agent, position] = True
    return xy, present, agents, frame.min() + first * frames_per_step


def target_patches(
    fields_dir: Path, index: pa.Table, dataset: str, data_cfg: Mapping[str, Any], geometry: PatchGeometry,
    cfg: Mapping[str, Any], out_dir: Path,
) -> int:  # fmt: skip
    """One image patch per labelled target, aligned row for row with the label shards."""
    shape = geometry.hw
    shards = index.group_by(["shard", "source_file", "scene"]).aggregate([("offset", "count")]).sort_by("shard").to_pylist()
    for entry in tqdm(shards, desc=f"patches {dataset}", unit="file"):
        image_path, image_to_world = scene_view(dataset, data_cfg, entry["source_file"], entry["scene"])
        image = read_image(image_path)
        world_to_cell = load_array(fields_dir / entry["shard"], "world_to_cell", entry["offset_count"])
        writer = ShardWriter(out_dir / "targets" / entry["shard"], len(world_to_cell), {"image": ((*shape, 3), np.dtype(np.uint8))})
        for start in range(0, len(world_to_cell), int(cfg["chunk_patches"])):
            chunk = np.asarray(world_to_cell[start : start + int(cfg["chunk_patches"])])
            writer.write(start, {"image": warp_patches(image, image_to_world, chunk, shape, int(cfg["border_value"]))})
        writer.close()
    return index.num_rows


def cap_per_patch(patch: np.ndarray, limit: int, seed: int) -> np.ndarray:
    """Indices of at most ``limit`` pieces per patch, drawn at random (seeded), in their original order."""
    key = np.random.default_rng(seed).random(len(patch))
    order = np.lexsort((key, patch))
    sorted_patch = patch[order]
    first = np.searchsorted(sorted_patch, sorted_patch, side="left")
    return np.sort(order[np.arange(len(order)) - first < limit])


def environment_pieces(
    xy: np.ndarray, present: np.ndarray, geometry: PatchGeometry, width_cells: float, env: Mapping[str, Any]
) -> tuple[EnvironmentSamples, np.ndarray]:  # fmt: skip
    """A file's rotated patches over its walked area and the left -> right pieces crossing them, with
    the indices of the pieces kept (at most ``max_pieces_per_patch`` a patch), by the
    ``patches.<dataset>.environment`` settings ``env``; tracks as ``padded_tracks`` gives them."""
    centres = propose_patch_centres(xy, present, float(env["centre_grid_m"]), int(env["min_points"]), int(env["max_centres"]), int(env["seed"]))
    samples = environment_samples(
        xy, present, centres, geometry, width_cells, n_rotations=int(env["rotations"]),
        max_angle_deg=float(env["max_angle_deg"]), require_entry_exit=bool(env["require_entry_exit"]),
        min_inside_points=int(env["min_inside_points"]), min_net_u_fraction=float(env["min_net_u_fraction"]),
    )  # fmt: skip
    keep = cap_per_patch(samples.patch_index * int(env["rotations"]) + samples.rotation_index, int(env["max_pieces_per_patch"]), int(env["seed"]))
    return samples, keep


def environment_set(
    trajectories: pa.Table, files: list[str], dataset: str, data_cfg: Mapping[str, Any], geometry: PatchGeometry,
    width_cells: float, cfg: Mapping[str, Any], out_dir: Path,
) -> pa.Table:  # fmt: skip
    """Rotated patches over each training file's walked area and the left -> right pieces crossing them."""
    env = cfg["environment"]
    shape = geometry.hw
    indexes = []
    for source in tqdm(files, desc=f"environment {dataset}", unit="file"):
        rows = trajectories.filter(pc.equal(trajectories["source_file"], source))
        xy, present, agents, first_frame = padded_tracks(rows, int(data_cfg["frames_per_step"]))
        samples, keep = environment_pieces(xy, present, geometry, width_cells, env)
        image_path, image_to_world = scene_view(dataset, data_cfg, source, rows["scene"][0].as_py())
        patch_matrices = samples.world_to_cell.reshape(-1, 3, 3)
        folder = out_dir / "environment" / source_key(source)
        n_pieces = len(keep)
        packed = (shape[0], (shape[1] + 7) // 8)
        images = ShardWriter(
            folder, len(patch_matrices),
            {"image": ((*shape, 3), np.dtype(np.uint8)), "world_to_cell": ((3, 3), np.dtype(np.float64))},
        )  # fmt: skip
        images.write(
            0,
            {
                "image": warp_patches(read_image(image_path), image_to_world, patch_matrices, shape, int(cfg["border_value"])),
                "world_to_cell": patch_matrices,
            },
        )
        images.close()
        pieces = ShardWriter(folder, n_pieces, {"field": (shape, np.dtype(np.float16)), "visited": (packed, np.dtype(np.uint8))})
        pieces.write(0, {"field": samples.field[keep], "visited": pack_mask(samples.visited[keep])})
        pieces.close()
        step = int(data_cfg["frames_per_step"])
        track, patch = samples.track_index[keep], samples.patch_index[keep]
        rotation = samples.rotation_index[keep]
        first = first_frame[track]
        indexes.append(
            pa.table(
                {
                    "source_file": pa.array([source] * n_pieces, pa.string()),
                    "shard": pa.array([folder.name] * n_pieces, pa.string()),
                    "offset": pa.array(np.arange(n_pieces), pa.int64()),
                    "patch": pa.array(patch * int(env["rotations"]) + rotation, pa.int64()),
                    "rotation": pa.array(rotation, pa.int32()),
                    "agent_id": pa.array(agents[track], pa.int64()),
                    "first_frame": pa.array(first + samples.first_step[keep] * step, pa.int64()),
                    "last_frame": pa.array(first + samples.last_step[keep] * step, pa.int64()),
                },
                schema=ENVIRONMENT_INDEX,
            )
        )
    return pa.concat_tables(indexes) if indexes else ENVIRONMENT_INDEX.empty_table()


def training_files(splits_path: Path) -> list[str]:
    """Files in any fold's train or val split: the scenes the environment network may learn from."""
    splits = read_split_file(splits_path)
    return sorted({f for fold in splits.values() for split in ("train", "val") for f in fold.get(split, [])})


def patch_dataset(
    *, dataset: str, fields_dir: Path, trajectories_path: Path, splits_path: Path, data_cfg: Mapping[str, Any],
    fields_cfg: Mapping[str, Any], cfg: Mapping[str, Any], out_dir: Path,
) -> dict[str, int]:  # fmt: skip
    """Target patches and the environment set of a dataset, written atomically into ``out_dir``."""
    geometry = geometry_of(fields_cfg)
    index = read_stage_table(fields_dir / "index.parquet", INDEX_SCHEMA)
    with atomic_directory(out_dir) as tmp:
        targets = target_patches(fields_dir, index, dataset, data_cfg, geometry, cfg, tmp)
        pieces = environment_set(
            read_stage_table(trajectories_path, TRAJECTORY_SCHEMA), training_files(splits_path), dataset, data_cfg, geometry,
            float(fields_cfg["width_cells"]), cfg, tmp,
        )  # fmt: skip
        write_parquet(pieces, tmp / "environment.parquet")
    return {"rows": targets + pieces.num_rows, "target_patches": targets, "environment_pieces": pieces.num_rows}
