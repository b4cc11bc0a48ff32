"""Stage ``figures``: pick examples from the stored tensors and draw Figure-3-style pictures."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.compute as pc

from potential_field.errors import InputError
from potential_field.fields.store import ENVIRONMENT_INDEX, INDEX_SCHEMA, load_array, source_key, unpack_mask
from potential_field.fields.targets import neighbour_pairs
from potential_field.geometry.frames import geometry_of, transform_points
from potential_field.paths import read_stage_table
from potential_field.plotting import fields as draw
from potential_field.windows.schema import fixed_list_to_numpy, window_schema


def _target(fields_dir: Path, patches_dir: Path, source: str, choose: str) -> dict[str, Any]:
    """One labelled target of ``source``: the longest path (``inertial``) or most neighbours (``social``)."""
    index = read_stage_table(fields_dir / "index.parquet", INDEX_SCHEMA)
    rows = index.filter(pc.equal(index["source_file"], source))
    if rows.num_rows == 0:
        raise InputError("figures.fields", f"{source} has no labelled targets to draw")
    folder = fields_dir / rows["shard"][0].as_py()
    if choose == "social":
        row = int(np.argmax(rows["neighbour_count"].to_numpy()))
    else:
        length = np.asarray(load_array(folder, "step_speed_m", rows.num_rows)).sum(axis=1)
        row = int(np.argmax(np.where(np.asarray(load_array(folder, "step_moving", rows.num_rows)).all(axis=1), length, -1)))
    offset = int(rows["offset"][row].as_py())
    get = lambda name: np.asarray(load_array(folder, name, rows.num_rows)[offset])  # noqa: E731
    width = get("inertial_field").shape[1]
    return {
        "window_id": rows["window_id"][row].as_py(),
        "agent_id": rows["agent_id"][row].as_py(),
        "image": np.asarray(load_array(patches_dir / "targets" / folder.name, "image", rows.num_rows)[offset]),
        "past": get("past_cells"),
        "future": get("future_cells"),
        "world_to_cell": get("world_to_cell"),
        "inertial": (get("inertial_field"), unpack_mask(get("inertial_visited"), width)),
        "neighbours": (get("neighbour_field"), unpack_mask(get("neighbour_visited"), width)),
    }


def _neighbour_tracks(windows_path: Path, source: str, target: dict, radius_m: float, obs_len: int, steps: int) -> list[np.ndarray]:
    """The observed tracks (cells, target frame) of the neighbours that entered the target's field B."""
    windows = read_stage_table(windows_path, window_schema(steps), filters=[("source_file", "==", source), ("window_id", "==", target["window_id"])])
    xy = fixed_list_to_numpy(windows["xy"], (steps, 2)).astype(np.float64)
    present = fixed_list_to_numpy(windows["present"], (steps,))
    agent = windows["agent_id"].to_numpy()
    is_target = agent == target["agent_id"]
    _, members = neighbour_pairs(xy[:, obs_len - 1], present[:, obs_len - 1], np.zeros(len(xy), int), is_target, radius_m)
    matrix = target["world_to_cell"][None]
    return [transform_points(matrix, xy[m, :obs_len][present[m, :obs_len]][None])[0] for m in members]


def _environment_example(patches_dir: Path, trajectories_path: Path, source: str) -> dict[str, Any]:
    """The rotated patch of ``source`` with the most left -> right pieces, and those pieces."""
    index = read_stage_table(patches_dir / "environment.parquet", ENVIRONMENT_INDEX)
    rows = index.filter(pc.equal(index["source_file"], source)).to_pandas()
    if rows.empty:
        raise InputError("figures.fields", f"{source} has no environment pieces to draw")
    patch = int(rows.patch.value_counts().sort_index(kind="stable").idxmax())
    pieces = rows[rows.patch == patch]
    folder = patches_dir / "environment" / source_key(source)
    world_to_cell = np.asarray(load_array(folder, "world_to_cell", least_rows=patch + 1)[patch])
    tracks = read_stage_table(trajectories_path, columns=["agent_id", "frame", "x", "y"], filters=[("source_file", "==", source)]).to_pandas()
    cells = []
    for piece in pieces.itertuples():
        track = tracks[(tracks.agent_id == piece.agent_id) & tracks.frame.between(piece.first_frame, piece.last_frame)]
        cells.append(transform_points(world_to_cell[None], track[["x", "y"]].to_numpy()[None])[0])
    field = np.asarray(load_array(folder, "field", len(rows)))[pieces.offset.to_numpy()]
    visited = unpack_mask(np.asarray(load_array(folder, "visited", len(rows)))[pieces.offset.to_numpy()], field.shape[2])
    return {"image": np.asarray(load_array(folder, "image", least_rows=patch + 1)[patch]), "cells": cells, "field": field, "visited": visited,
            "rotation": int(pieces.rotation.iloc[0])}  # fmt: skip


def field_figures(params: Mapping[str, Any], examples: Mapping[str, Any], out_dir: Path) -> list[Path]:
    """Draw every configured example; returns the PNG paths written."""
    written = []
    for name, example in examples.items():
        dataset = example["dataset"]
        fields_dir, patches_dir = Path(f"data/fields/{dataset}"), Path(f"data/patches/{dataset}")
        geometry = geometry_of(params["fields"][dataset])
        agent = geometry.agent_col_row
        source = example["source_file"]
        label = f"{dataset} · {source}"
        if example["kind"] == "environment":
            env = _environment_example(patches_dir, Path(f"data/trajectories/{dataset}.parquet"), source)
            fig = draw.environment_figure(env["image"], env["cells"], env["field"], env["visited"],
                                          f"(a) environment: {label}, rotation {env['rotation'] * 45}°")  # fmt: skip
        elif example["kind"] == "inertial":
            t = _target(fields_dir, patches_dir, source, "inertial")
            fig = draw.inertial_figure(t["image"], t["past"], t["future"], *t["inertial"], agent,
                                       f"(b) inertial: {label}, agent {t['agent_id']}, frame {t['window_id']}")  # fmt: skip
        else:
            t = _target(fields_dir, patches_dir, source, "social")
            windows_cfg = params["windows"][dataset]
            steps = windows_cfg["obs_len"] + windows_cfg["pred_len"]
            tracks = _neighbour_tracks(Path(f"data/windows/{dataset}.parquet"), source, t,
                                       params["fields"][dataset]["neighbour_radius_m"], windows_cfg["obs_len"], steps)  # fmt: skip
            fig = draw.neighbours_figure(t["image"], t["past"], tracks, *t["neighbours"], agent,
                                         f"(c) neighbours: {label}, agent {t['agent_id']}, frame {t['window_id']}")  # fmt: skip
        path = out_dir / f"{name}.png"
        draw.save(fig, path)
        written.append(path)
    return written
