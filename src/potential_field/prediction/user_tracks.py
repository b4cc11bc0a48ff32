"""``predict`` on a user's own tracks: observed positions -> K futures per agent from a trained fold.

Input: a CSV or Parquet table with columns ``frame, agent_id, x, y`` (meters in the scene's world
frame, one row per agent and frame, frames on a regular grid). The agents predicted are those
present on each of the last ``obs_len`` grid frames; every agent present on the last frame is a
possible neighbour for the social field.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from potential_field.errors import InputError
from potential_field.fields.targets import neighbours_field
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell, transform_points
from potential_field.patches.warp import warp_patches
from potential_field.prediction.predictor import FoldNetworks, predict_batch, to_world

REQUIRED = ("frame", "agent_id", "x", "y")


def _line(path: Path, row: int) -> int | None:
    """The file line of table row ``row``: CSV has a header line; Parquet has no lines."""
    return None if path.suffix == ".parquet" else row + 2


def read_tracks(path: Path) -> pd.DataFrame:
    """Validated tracks: the required columns, numeric and finite, no duplicate (frame, agent)."""
    if not path.is_file():
        raise InputError(path, "tracks file is missing")
    if path.suffix != ".parquet":
        raw = path.read_bytes()
        try:
            raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError(path, "not UTF-8 text", raw[: exc.start].count(b"\n") + 1) from None
    try:
        table = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except (ValueError, OSError, pd.errors.ParserError) as exc:
        raise InputError(path, f"cannot read tracks ({exc})") from None
    missing = [c for c in REQUIRED if c not in table.columns]
    if missing:
        raise InputError(path, f"missing columns {', '.join(missing)} (need {', '.join(REQUIRED)})")
    if table.empty:
        raise InputError(path, "tracks file has no data rows")
    for column in REQUIRED:
        values = pd.to_numeric(table[column], errors="coerce")
        bad = values.isna() | ~np.isfinite(values.astype(float))
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            value = table[column].iloc[row]
            shown = repr(value) if isinstance(value, str) else str(value)  # 'abc', nan, inf (not np.float64(inf))
            raise InputError(path, f"{column} {shown} is not a finite number", _line(path, row))
        table[column] = values
    duplicate = table.duplicated(["frame", "agent_id"])
    if duplicate.any():
        row = int(np.flatnonzero(duplicate.to_numpy())[0])
        raise InputError(path, f"duplicate row for frame {table.frame.iloc[row]}, agent {table.agent_id.iloc[row]}", _line(path, row))
    return table.astype({"frame": np.int64, "agent_id": np.int64, "x": np.float64, "y": np.float64})


def observed_window(tracks: pd.DataFrame, obs_len: int, frames_per_step: int, source: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(agent ids (M,), xy (M, obs_len, 2), present (M, obs_len), last frame) over the last obs_len grid frames."""
    last = int(tracks.frame.max())
    offset = last - tracks.frame.to_numpy()
    off_grid = np.flatnonzero(offset % frames_per_step != 0)
    if len(off_grid):
        row = int(off_grid[0])
        raise InputError(source, f"frame {tracks.frame.iloc[row]} is off the grid of {frames_per_step} frames per step ending at frame {last}", _line(source, row))
    step = obs_len - 1 - offset // frames_per_step
    rows = tracks[(step >= 0)]
    step = step[step >= 0]
    agents, member = np.unique(rows.agent_id.to_numpy(), return_inverse=True)
    xy = np.zeros((len(agents), obs_len, 2))
    present = np.zeros((len(agents), obs_len), dtype=bool)
    xy[member, step] = rows[["x", "y"]].to_numpy()
    present[member, step] = True
    if not present.all(axis=1).any():
        raise InputError(source, f"no agent has all {obs_len} observed steps up to frame {last}; need at least {obs_len} per agent")
    return agents, xy, present, last


def predict_tracks(
    window: tuple[np.ndarray, np.ndarray, np.ndarray, int], image: np.ndarray, image_to_world: np.ndarray,
    networks: FoldNetworks, geometry: PatchGeometry, fields_cfg: Mapping[str, Any], frames_per_step: int, k: int, seed: int,
) -> pd.DataFrame:  # fmt: skip
    """Mean (sample = -1) and K sampled futures of every fully observed agent of ``window`` (what
    ``observed_window`` returns), world meters."""
    agents, xy, present, last = window
    is_target = present.all(axis=1)
    world_to_cell = agent_world_to_cell(xy[is_target], geometry)
    field, _, _ = neighbours_field(xy, present, np.zeros(len(agents), int), is_target, world_to_cell, geometry,
                                   float(fields_cfg["width_cells"]), float(fields_cfg["neighbour_radius_m"]))  # fmt: skip
    patches = warp_patches(image, image_to_world, world_to_cell, geometry.hw)
    batch = {
        "image": torch.from_numpy(patches).permute(0, 3, 1, 2).float() / 255.0,
        "past_cells": torch.from_numpy(transform_points(world_to_cell, xy[is_target])).float(),
        "neighbour_field": torch.from_numpy(field).float().unsqueeze(1),
    }
    single, samples = predict_batch(networks, batch, "pf", k, torch.Generator().manual_seed(seed))
    single, samples = to_world(single, world_to_cell), to_world(samples, world_to_cell)
    n, pred_len = single.shape[:2]
    futures = np.concatenate([single[:, None], samples], axis=1)  # (N, 1 + K, T, 2)
    index = np.stack(np.meshgrid(np.arange(n), np.arange(-1, k), np.arange(1, pred_len + 1), indexing="ij"), -1).reshape(-1, 3)
    return pd.DataFrame(
        {
            "agent_id": agents[is_target][index[:, 0]],
            "sample": index[:, 1].astype(np.int32),  # -1: the mean prediction; 0..K-1: samples
            "step": index[:, 2].astype(np.int32),
            "frame": last + index[:, 2] * frames_per_step,
            "x": futures.reshape(-1, 2)[:, 0],
            "y": futures.reshape(-1, 2)[:, 1],
        }
    )
