"""``predict`` on a user's own tracks: observed positions -> K futures per agent from a trained fold.

Input: a table with columns ``frame, agent_id, x, y`` (meters in the scene's world frame, one row per
agent and frame, frames on a regular grid): a CSV or Parquet file (``read_tracks``) or a DataFrame
(``check_tracks``). The agents predicted are those present on each of the last ``obs_len`` grid
frames; every agent present on the last frame is a possible neighbour for the social field.

``config`` below is a ``params.yaml``-shaped mapping holding at least what a prediction reads:
``model``, ``fields.<dataset>``, ``windows.<dataset>``, ``data.<dataset>`` (limits, scene_checks,
frames_per_step, seconds_per_step), ``patches.<dataset>.border_value``, ``eval.k_samples``,
``eval.batch_size`` and ``predict``; the
command line passes the whole ``params.yaml``, the MLflow model the part it was logged with. The
command line and the MLflow model (``prediction/mlflow_model.py``) run the same checks
(``check_sampling``, ``check_tracks``, ``checked_window``) and the same prediction (``predict_table``).
"""

from __future__ import annotations

import csv
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import torch

from potential_field.data.checks import check_image, load_homography
from potential_field.data.limits import check_frame_span, check_positions, line_of
from potential_field.data.scene_checks import check_world_tracks, scene_limits
from potential_field.data.text_table import exact_integers, numbered_lines
from potential_field.errors import InputError
from potential_field.fields.neighbours import neighbour_states
from potential_field.fields.targets import neighbours_field, observe_targets, observed_features
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell, geometry_of, transform_points
from potential_field.models.build import Owner
from potential_field.patches.stage import read_image
from potential_field.patches.warp import warp_patches
from potential_field.paths import read_text, readable_file
from potential_field.prediction.exported import ExportedPath
from potential_field.prediction.predictor import FULL, FoldNetworks, predict_fields, to_world
from potential_field.prediction.samplers import draw_noise

REQUIRED = ("frame", "agent_id", "x", "y")
BOOLEAN_TEXT = frozenset({"True", "TRUE", "true", "False", "FALSE", "false"})  # what pandas' read_csv read as booleans
LINE = "line"  # the column of checked tracks read from a CSV that holds each row's line in the file


class Window(NamedTuple):
    """The observed window: agent ids (M,), xy (M, obs_len, 2) meters, present (M, obs_len), the last frame."""

    agents: np.ndarray
    xy: np.ndarray
    present: np.ndarray
    last_frame: int


@dataclass(frozen=True)
class Scene:
    """A checked scene: its image (H, W, 3) uint8 RGB, the image->world homography, and the files that
    errors about it name."""

    image: np.ndarray
    image_to_world: np.ndarray
    image_file: Path
    homography_file: Path

    @classmethod
    def read(cls, image_file: Path, homography_file: Path, data_cfg: Mapping[str, Any], dataset: str) -> Scene:
        """The image (decodable to its end, large enough: ``data.<dataset>.scene_checks``) and its homography."""
        check_image(image_file, scene_limits(data_cfg, dataset))
        image_to_world = load_homography(homography_file)
        return cls(read_image(image_file), image_to_world, image_file, homography_file)


def _line(tracks: pd.DataFrame, row: int) -> int | None:
    """The file line of row ``row`` of checked ``tracks`` (``check_tracks``); None where they hold none (Parquet, a DataFrame)."""
    return int(tracks[LINE].iloc[row]) if LINE in tracks.columns else None


def read_tracks(path: Path, data_cfg: Mapping[str, Any], dataset: str = "eth_ucy") -> pd.DataFrame:
    """Validated tracks of a readable CSV (UTF-8) or Parquet file (``check_tracks``; ``data_cfg``: the
    ``data.<dataset>`` config, whose networks predict); a CSV's rows keep their file line (column ``line``)."""
    if path.suffix != ".parquet":
        table, lines = read_csv_text(path)
        return check_tracks(table, data_cfg, dataset, path, lines)
    readable_file(path, "tracks file is missing")
    try:
        check_columns_once(pq.read_schema(path).names, path)  # pandas' reader fails on a repeated field with Arrow's internals
        table = pd.read_parquet(path)
    except (ValueError, OSError) as exc:
        raise InputError(path, f"cannot read tracks ({exc})") from None
    return check_tracks(table, data_cfg, dataset, path, None)


def check_columns_once(names: list[Any], source: Path | str) -> None:
    """Each required column at most once among ``names``."""
    repeated = [c for c in REQUIRED if names.count(c) > 1]
    if repeated:
        raise InputError(source, f"column {repeated[0]} appears {names.count(repeated[0])} times; give each of {', '.join(REQUIRED)} once")


def read_csv_text(path: Path) -> tuple[pd.DataFrame, np.ndarray]:
    """A CSV with a header line as a table of text cells (stripped of surrounding white space; identifiers
    stay text, never float64: ``exact_integers``), and each data row's line in the file (R,), counted as
    editors count them, on "\\n" (``numbered_lines``: a CRLF's "\\r" dropped).

    Blank lines are skipped but counted, a field may not run past the end of its line (a quote left
    open), and every row has as many fields as the header: pandas, which read these files before,
    dropped blank lines and split lines at a lone "\\r" (so every later error named an earlier line),
    let a quoted field swallow the next lines, and took a first column that the header lacks as the
    table's index, shifting every value one column to the left.
    """
    text = read_text(path, "tracks file is missing").removeprefix("\ufeff")  # UTF-8, or the line of the first bad byte
    filled = [(number, content) for number, content in numbered_lines(text) if content.strip()]
    if not filled:  # zero bytes, or blank lines only
        raise InputError(path, "tracks file has no data rows")
    records = csv.reader((content for _, content in filled), strict=True)
    header: list[str] = []
    rows: list[list[str]] = []
    lines: list[int] = []
    for index, (number, content) in enumerate(filled):
        if "\r" in content:
            raise InputError(path, "a carriage return (\\r) inside the line; lines end at \\n or \\r\\n", number)
        try:
            fields = next(records)
        except csv.Error as exc:  # a quote left open at the end of the file, a field beyond the csv module's size limit
            raise InputError(path, f"cannot read tracks ({exc})", number) from None
        if records.line_num != index + 1:  # the reader took the next line into this record
            raise InputError(path, "a quoted field runs past the end of the line (a quote left open)", number)
        if not header:
            header = [name.strip() for name in fields]
        elif len(fields) != len(header):
            raise InputError(path, f"expected {len(header)} columns, found {len(fields)}", number)
        else:
            rows.append([cell.strip() for cell in fields])
            lines.append(number)
    return pd.DataFrame(rows, columns=header, dtype=object), np.array(lines, np.int64)


def check_tracks(table: pd.DataFrame, data_cfg: Mapping[str, Any], dataset: str, source: Path, lines: np.ndarray | None) -> pd.DataFrame:
    """Validated tracks (frame, agent_id int64; x, y float64) of a table: a DataFrame with each required
    column once, frames and agent ids exact integers, x and y finite real numbers, no duplicate (frame,
    agent), positions and speeds within ``data_cfg["limits"]``. Errors name ``source``, and a row's file
    line where ``lines`` (R,) holds them (a CSV's: the checked tracks keep them in column ``line``)."""
    if not isinstance(table, pd.DataFrame):
        raise InputError(source, f"tracks must be a pandas DataFrame with columns {', '.join(REQUIRED)}, found a {type(table).__name__}")
    missing = [c for c in REQUIRED if c not in table.columns]
    if missing:
        found = ", ".join(repr(str(c)) for c in table.columns[:8])
        raise InputError(source, f"missing columns {', '.join(missing)} (need {', '.join(REQUIRED)}; found {found or 'none'})")
    check_columns_once(list(table.columns), source)  # pandas renamed a CSV's second x to x.1; a DataFrame's table["x"] would be a table
    if table.empty:
        raise InputError(source, "tracks file has no data rows")
    columns = {name: _identifiers(table[name], name, source, lines) for name in ("frame", "agent_id")}
    columns |= {name: _coordinates(table[name], name, source, lines) for name in ("x", "y")}
    check_frame_span(source, lines, columns["frame"])
    tracks = pd.DataFrame(columns | ({} if lines is None else {LINE: lines}))
    duplicate = tracks.duplicated(["frame", "agent_id"])
    if duplicate.any():
        row = int(np.flatnonzero(duplicate.to_numpy())[0])
        raise InputError(source, f"duplicate row for frame {tracks.frame.iloc[row]}, agent {tracks.agent_id.iloc[row]}", line_of(lines, row))
    seconds_per_frame = float(data_cfg["seconds_per_step"]) / int(data_cfg["frames_per_step"])
    check_positions(source, lines, columns["frame"], columns["agent_id"], tracks[["x", "y"]].to_numpy(), seconds_per_frame,
                    data_cfg["limits"], f"data.{dataset}.limits")  # fmt: skip
    return tracks


def _identifiers(column: pd.Series, name: str, source: Path, lines: np.ndarray | None) -> np.ndarray:
    """(R,) int64 of a frame or agent id column (``exact_integers``); a date or duration column is refused
    by its type (its values are no frame numbers, and ``exact_integers`` cannot show them)."""
    if column.dtype.kind in "mM":
        raise InputError(source, f"column {name} holds {column.dtype} values, need integers")
    return exact_integers(column.to_numpy(), name, source, lines)


def _coordinates(column: pd.Series, name: str, source: Path, lines: np.ndarray | None) -> np.ndarray:
    """(R,) float64 of an x or y column: finite real numbers; a boolean (``pd.to_numeric`` would read it
    as 0 or 1), a complex number (whose imaginary part float64 would drop) and an integer beyond float64
    (on which ``pd.to_numeric`` raises an OverflowError) are refused."""
    for what, found in (("a boolean, not a number", _booleans(column)), ("a complex number, not a real one", _complex(column))):
        if found.any():
            row = int(np.flatnonzero(found)[0])
            raise InputError(source, f"{name} {column.iloc[row]} is {what}", line_of(lines, row))
    try:
        values = pd.to_numeric(column, errors="coerce")
    except OverflowError:
        row = next(i for i, value in enumerate(column) if isinstance(value, int) and abs(value) > sys.float_info.max)
        raise InputError(source, f"{name} is an integer of {len(str(abs(column.iloc[row])))} digits, beyond float64", line_of(lines, row)) from None
    bad = values.isna() | ~np.isfinite(values.astype(float))
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        value = column.iloc[row]
        shown = repr(value) if isinstance(value, str) else str(value)  # 'abc', nan, inf (not np.float64(inf))
        raise InputError(source, f"{name} {shown} is not a finite number", line_of(lines, row))
    return values.to_numpy(np.float64)


def _complex(column: pd.Series) -> np.ndarray:
    """(R,) bool: the values that are complex numbers (a complex column, or complex values among others)."""
    if column.dtype.kind == "c":
        return np.ones(len(column), bool)
    if column.dtype == object:
        return np.array([isinstance(value, complex | np.complexfloating) for value in column], bool)
    return np.zeros(len(column), bool)


def _booleans(column: pd.Series) -> np.ndarray:
    """(R,) bool: the values that are booleans, which ``pd.to_numeric`` would read as 0 and 1 (a Parquet
    bool column, a DataFrame's Python bools, a CSV's True or False)."""
    if pd.api.types.is_bool_dtype(column.dtype):
        return np.ones(len(column), bool)
    if column.dtype == object:
        return np.array([isinstance(value, bool | np.bool_) or (isinstance(value, str) and value in BOOLEAN_TEXT) for value in column], bool)
    return np.zeros(len(column), bool)


def check_sampling(config: Mapping[str, Any], k: int | None, seed: int, option: str, sampler: Mapping[str, Any]) -> int:
    """K (``eval.k_samples`` where None): at least 1 and at most ``predict.max_k``, and for the modes
    ``sampler`` a multiple of the model's learned modes; the seed a torch generator's, in [0, 2^64).
    Errors name ``<option>k`` and ``<option>seed`` (``--`` on the command line)."""
    k = int(k if k is not None else config["eval"]["k_samples"])
    if k < 1:
        raise InputError(f"{option}k", f"needs at least one sample, got {k}")
    _limited(k, config["predict"], "max_k", f"{option}k", "samples per agent")
    modes = int(config["model"]["modes"]["count"])
    if sampler["name"] == "modes" and k % modes:
        raise InputError(f"{option}k", f"the modes sampler draws K in multiples of the model's {modes} learned modes (model.modes.count), got {k}; "
                         f"choose another sampler of samplers for this K ({option}sampler)")  # fmt: skip
    if not 0 <= seed < 2**64:
        raise InputError(f"{option}seed", f"must be in [0, 2^64) (a torch generator seed), got {seed}")
    return k


def _limited(value: int, limits: Mapping[str, Any], key: str, where: str, what: str) -> None:
    """``value`` (of ``what``) must not exceed ``predict.<key>`` (one call's bounded memory)."""
    if value > int(limits[key]):
        raise InputError(where, f"{value} {what}, more than predict.{key}={limits[key]} (conf/predict/default.yaml: one call's memory bound)")


def checked_window(tracks: pd.DataFrame, scene: Scene, config: Mapping[str, Any], dataset: str, source: Path) -> Window:
    """The observed window of checked ``tracks`` (``check_tracks``): at most ``predict.max_agents``
    agents, frames on the dataset's grid, and the tracks inside the scene image through its homography."""
    data_cfg = config["data"][dataset]
    _limited(tracks.agent_id.nunique(), config["predict"], "max_agents", str(source), "agents")
    window = observed_window(tracks, int(config["windows"][dataset]["obs_len"]), int(data_cfg["frames_per_step"]), source)
    image_hw = (int(scene.image.shape[0]), int(scene.image.shape[1]))
    check_world_tracks(tracks[["x", "y"]].to_numpy(), scene.image_to_world, scene.homography_file, scene.image_file, image_hw,
                       source, scene_limits(data_cfg, dataset))  # the tracks must fall into the image through H  # fmt: skip
    return window


def fold_networks(fold_dir: Path, config: Mapping[str, Any], dataset: str, precision: str = "fp32", owner: Owner | None = None) -> FoldNetworks:
    """The fold's fine-tuned full model (``FoldNetworks.load``, of ``owner``'s fold: every checkpoint checked,
    every weight finite) for the config's patch geometry and windows."""
    windows = config["windows"][dataset]
    geometry = geometry_of(config["fields"][dataset])
    return FoldNetworks.load(fold_dir, config["model"], geometry.hw, int(windows["obs_len"]), int(windows["pred_len"]), precision, owner=owner)


def observed_window(tracks: pd.DataFrame, obs_len: int, frames_per_step: int, source: Path) -> Window:
    """The last obs_len grid frames of checked ``tracks`` (errors name ``source``, and a file line where the tracks hold one)."""
    last = int(tracks.frame.max())
    offset = last - tracks.frame.to_numpy()
    off_grid = np.flatnonzero(offset % frames_per_step != 0)
    if len(off_grid):
        row = int(off_grid[0])
        raise InputError(source, f"frame {tracks.frame.iloc[row]} is off the grid of {frames_per_step} frames per step ending at frame {last}", _line(tracks, row))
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
    return Window(agents, xy, present, last)


def predict_tracks(
    window: Window, image: np.ndarray, image_to_world: np.ndarray,
    networks: FoldNetworks | ExportedPath, geometry: PatchGeometry, fields_cfg: Mapping[str, Any], k: int, seed: int, batch_size: int,
    seconds_per_step: float, max_neighbours: int, sampler: Mapping[str, Any], pred_len: int, border_value: int,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(agent ids (N,), futures (N, 1 + K, T, 2) world meters) of every fully observed agent of
    ``window`` (what ``observed_window`` returns): the mean prediction, then K samples. The
    networks' inputs are the label stage's (``fields_cfg``: the ``fields.<dataset>`` config;
    ``seconds_per_step``: ``data.<dataset>.seconds_per_step``), the observed features included, and
    the neighbours stage's states (``max_neighbours``: ``model.social.max_neighbours``), the patches
    stage's image patches (``border_value``: ``patches.<dataset>.border_value``); ``pred_len``
    predicted steps.

    Agents go through the networks ``batch_size`` at a time, so memory follows the batch, not the
    agents; the K samples (``sampler``: a ``conf/sampler`` config) draw their noise for all agents at
    once, so the batching does not change them. ``networks``: the fold's torch networks, or its exported
    graph of the same sampler and K (``prediction.exported``), which gives the same within float rounding.
    """
    if isinstance(networks, ExportedPath) and not networks.serves(sampler, k):
        raise InputError(networks.graph, f"draws K = {networks.k} of {networks.sampler}, not K = {k} of {dict(sampler)}: a graph of another "
                         "sampler or K; export it again (delete it) or use --runtime torch")  # fmt: skip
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
        patches = warp_patches(image, image_to_world, world_to_cell, geometry.hw, border_value)
        batch = {
            "image": torch.from_numpy(patches).permute(0, 3, 1, 2).float() / 255.0,
            "past_cells": torch.from_numpy(transform_points(world_to_cell, xy[rows])).float(),
            "neighbour_field": torch.from_numpy(field).float().unsqueeze(1),
            "neighbour_visited": torch.from_numpy(visited).unsqueeze(1),
            "neighbour_states": torch.from_numpy(states),
            "neighbour_present": torch.from_numpy(occupied),
            "observed_features": torch.from_numpy(features),
        }
        rows_noise = noise.rows(slice(start, start + len(rows)))
        if isinstance(networks, ExportedPath):
            cells = networks.cells(batch, rows_noise)
        else:
            fields = networks.fields(batch, **FULL)
            single, drawn = predict_fields(fields, batch["past_cells"][:, -1], k, {"predict": sampler}, {"predict": rows_noise})
            cells = np.concatenate([single[:, None], drawn["predict"][0]], axis=1)
        if not futures.size:
            futures = np.zeros((len(targets), *cells.shape[1:]))  # (N, 1 + K, T, 2)
        futures[start : start + len(rows)] = to_world(cells, world_to_cell)
    return agents[targets], futures


class Prediction(NamedTuple):
    """Agent ids (N,), futures (N, 1 + K, T, 2) world meters (the mean, then K samples), and their table."""

    agent_ids: np.ndarray
    futures: np.ndarray
    table: pa.Table


def predict_table(
    window: Window, scene: Scene, networks: FoldNetworks | ExportedPath, config: Mapping[str, Any], dataset: str, k: int, seed: int,
    sampler: Mapping[str, Any],
) -> Prediction:  # fmt: skip
    """The futures of every fully observed agent of a checked ``window`` (``checked_window``) and their
    ``prediction_table``: ``predict_tracks`` with the config's fields, batch, neighbours, windows and patch border."""
    fields_cfg, data_cfg = config["fields"][dataset], config["data"][dataset]
    agent_ids, futures = predict_tracks(window, scene.image, scene.image_to_world, networks, geometry_of(fields_cfg), fields_cfg, k, seed,
                                        int(config["eval"]["batch_size"]), float(data_cfg["seconds_per_step"]),
                                        int(config["model"]["social"]["max_neighbours"]), sampler, int(config["windows"][dataset]["pred_len"]),
                                        int(config["patches"][dataset]["border_value"]))  # fmt: skip
    return Prediction(agent_ids, futures, prediction_table(agent_ids, futures, window.last_frame, int(data_cfg["frames_per_step"])))


def predict_dataframe(
    tracks: pd.DataFrame, scene: Scene, networks: FoldNetworks | ExportedPath, config: Mapping[str, Any], dataset: str, k: int | None, seed: int,
    sampler: Mapping[str, Any], source: Path = Path("model_input"), option: str = "params.", graph: ExportedPath | None = None,
) -> pa.Table:  # fmt: skip
    """``potential-field predict`` on a tracks DataFrame (frame, agent_id, x, y meters) instead of a
    file: the same checks (an InputError naming ``source``, or ``<option>k`` / ``<option>seed``) and
    the same prediction table for the same inputs and seed. ``graph``: the fold's exported path, used
    where it serves the sampler and K (else ``networks``)."""
    k = check_sampling(config, k, seed, option, sampler)
    window = checked_window(check_tracks(tracks, config["data"][dataset], dataset, source, None), scene, config, dataset, source)
    path = graph if graph is not None and graph.serves(sampler, k) else networks
    return predict_table(window, scene, path, config, dataset, k, seed, sampler).table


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
