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
import pyarrow as pa
import torch

from potential_field.data.limits import check_frame_span, check_positions
from potential_field.data.text_table import exact_integers
from potential_field.errors import InputError
from potential_field.fields.neighbours import neighbour_states
from potential_field.fields.targets import neighbours_field, observe_targets, observed_features
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell, transform_points
from potential_field.patches.warp import warp_patches
from potential_field.paths import readable_file
from potential_field.prediction.predictor import FULL, FoldNetworks, to_world
from potential_field.prediction.rollout import rollout
from potential_field.prediction.samplers import draw_noise, draw_samples

REQUIRED = ("frame", "agent_id", "x", "y")


def _line(path: Path, row: int) -> int | None:
    """The file line of table row ``row``: CSV has a header line; Parquet has no lines."""
    return None if path.suffix == ".parquet" else row + 2


def read_tracks(path: Path, data_cfg: Mapping[str, Any]) -> pd.DataFrame:
    """Validated tracks: a readable file with the required columns, frames and agent ids exact
    integers, x and y finite, no duplicate (frame, agent), positions and speeds within
    ``data_cfg["limits"]`` (``data_cfg``: the ``data.eth_ucy`` config, whose networks predict)."""
    readable_file(path, "tracks file is missing")
    if path.suffix != ".parquet":
        raw = path.read_bytes()
        try:
            raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError(path, "not UTF-8 text", raw[: exc.start].count(b"\n") + 1) from None
    try:  # identifiers as text, never through float64 (exact_integers)
        table = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path, dtype={"frame": str, "agent_id": str})
    except (ValueError, OSError, pd.errors.ParserError) as exc:
        raise InputError(path, f"cannot read tracks ({exc})") from None
    missing = [c for c in REQUIRED if c not in table.columns]
    if missing:
        raise InputError(path, f"missing columns {', '.join(missing)} (need {', '.join(REQUIRED)})")
    if table.empty:
        raise InputError(path, "tracks file has no data rows")
    lines = None if path.suffix == ".parquet" else np.arange(len(table)) + 2
    columns = {name: exact_integers(table[name].to_numpy(), name, path, lines) for name in ("frame", "agent_id")}
    for column in ("x", "y"):
        values = pd.to_numeric(table[column], errors="coerce")
        bad = values.isna() | ~np.isfinite(values.astype(float))
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            value = table[column].iloc[row]
            shown = repr(value) if isinstance(value, str) else str(value)  # 'abc', nan, inf (not np.float64(inf))
            raise InputError(path, f"{column} {shown} is not a finite number", _line(path, row))
        columns[column] = values.to_numpy(np.float64)
    check_frame_span(path, lines, columns["frame"])
    tracks = pd.DataFrame(columns)
    duplicate = tracks.duplicated(["frame", "agent_id"])
    if duplicate.any():
        row = int(np.flatnonzero(duplicate.to_numpy())[0])
        raise InputError(path, f"duplicate row for frame {tracks.frame.iloc[row]}, agent {tracks.agent_id.iloc[row]}", _line(path, row))
    seconds_per_frame = float(data_cfg["seconds_per_step"]) / int(data_cfg["frames_per_step"])
    check_positions(path, lines, columns["frame"], columns["agent_id"], tracks[["x", "y"]].to_numpy(), seconds_per_frame,
                    data_cfg["limits"], "data.eth_ucy.limits")  # fmt: skip
    return tracks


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
    networks: FoldNetworks, geometry: PatchGeometry, fields_cfg: Mapping[str, Any], k: int, seed: int, batch_size: int,
    seconds_per_step: float, max_neighbours: int, sampler: Mapping[str, Any], pred_len: int,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(agent ids (N,), futures (N, 1 + K, T, 2) world meters) of every fully observed agent of
    ``window`` (what ``observed_window`` returns): the mean prediction, then K samples. The
    networks' inputs are the label stage's (``fields_cfg``: the ``fields.eth_ucy`` config;
    ``seconds_per_step``: ``data.eth_ucy.seconds_per_step``), the observed features included, and
    the neighbours stage's states (``max_neighbours``: ``model.social.max_neighbours``); ``pred_len``
    predicted steps.

    Agents go through the networks ``batch_size`` at a time, so memory follows the batch, not the
    agents; the K samples (``sampler``: a ``conf/sampler`` config) draw their noise for all agents at
    once, so the batching does not change them.
    """
    agents, xy, present, _ = window
    targets = np.flatnonzero(present.all(axis=1))
    noise = draw_noise(sampler, len(targets), k, pred_len, torch.Generator().manual_seed(seed))
    futures = np.zeros(0)
    for start in range(0, len(targets), batch_size):  # a loop over batches of agents
        rows = targets[start : start + batch_size]
        in_batch = np.zeros(len(agents), bool)
        in_batch[rows] = True
        world_to_cell = agent_world_to_cell(xy[rows], geometry)
        observed = observe_targets(xy, present, np.zeros(len(agents), int), in_batch, world_to_cell, float(fields_cfg["neighbour_radius_m"]))
        field, visited, _ = neighbours_field(observed, geometry, float(fields_cfg["width_cells"]))
        features = observed_features(observed, float(fields_cfg["stopped_speed_mps"]) * seconds_per_step)
        states, occupied = neighbour_states(observed, max_neighbours)
        patches = warp_patches(image, image_to_world, world_to_cell, geometry.hw)
        batch = {
            "image": torch.from_numpy(patches).permute(0, 3, 1, 2).float() / 255.0,
            "past_cells": torch.from_numpy(transform_points(world_to_cell, xy[rows])).float(),
            "neighbour_field": torch.from_numpy(field).float().unsqueeze(1),
            "neighbour_visited": torch.from_numpy(visited).unsqueeze(1),
            "neighbour_states": torch.from_numpy(states),
            "neighbour_present": torch.from_numpy(occupied),
            "observed_features": torch.from_numpy(features),
        }
        fields = networks.fields(batch, **FULL)
        begin = batch["past_cells"][:, -1]
        samples = draw_samples(fields, begin, k, sampler, noise.rows(slice(start, start + len(rows)))).futures
        cells = torch.cat([rollout(fields, begin)[:, None], samples], 1)
        if not futures.size:
            futures = np.zeros((len(targets), *cells.shape[1:]))  # (N, 1 + K, T, 2)
        futures[start : start + len(rows)] = to_world(cells.numpy().astype(np.float64), world_to_cell)
    return agents[targets], futures


def prediction_table(agent_ids: np.ndarray, futures: np.ndarray, last_frame: int, frames_per_step: int) -> pa.Table:
    """One row per (agent, sample, step): agent_id, sample (-1 = the mean, 0..K-1), step (1..T), frame, x, y."""
    n, samples, steps = futures.shape[:3]
    step = np.tile(np.arange(1, steps + 1, dtype=np.int32), n * samples)
    return pa.table(
        {
            "agent_id": np.repeat(np.asarray(agent_ids, np.int64), samples * steps),
            "sample": np.tile(np.repeat(np.arange(-1, samples - 1, dtype=np.int32), steps), n),
            "step": step,
            "frame": last_frame + step.astype(np.int64) * frames_per_step,
            "x": futures[..., 0].reshape(-1),
            "y": futures[..., 1].reshape(-1),
        }
    )
