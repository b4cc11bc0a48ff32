"""Time-scaled copies of a dataset's files: every track resampled at ``factor`` of its own steps.

A factor f reads each track at the times k * f steps (linear interpolation between the recorded
steps, `data.generic.resample_tracks`, which never bridges a gap) and stores them as consecutive
steps of the dataset's own step. Walking speeds and step lengths are multiplied by f, the paths are
unchanged: f = 1.67 shows what a file sampled every 0.667 s but labelled 0.4 s looks like (the ETH
file, `data/raw/README.md`), f = 0.6 a slower crowd. The copies are windowed, labelled, given their
neighbours and warped into patches by the stages' own functions (windows, label, neighbours,
patches), so they are read exactly as the stored files are: the robustness check evaluates on the
validation files' copies (`evaluation.robustness`), and the time-scale augmentation trains on the
training files' copies (``train.common.time_scales``). No test file is ever copied.
"""

from __future__ import annotations

import atexit
import json
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from potential_field.data.atomic import write_parquet
from potential_field.data.generic import resample_tracks
from potential_field.data.schema import TRAJECTORY_SCHEMA, concat_sorted, trajectory_table
from potential_field.fields.label import label_dataset
from potential_field.fields.neighbours import neighbours_dataset
from potential_field.fields.store import INDEX_SCHEMA
from potential_field.geometry.frames import geometry_of
from potential_field.patches.stage import target_patches
from potential_field.paths import read_stage_table
from potential_field.windows.schema import window_schema
from potential_field.windows.stage import make_windows

TIME_SCALE_NAME = "x{factor:g}"  # the folder of one factor's copies


def time_scaled_file(rows: pa.Table, factor: float, frames_per_step: int, seconds_per_step: float) -> pa.Table:
    """One source file's rows with every track read at ``factor`` times its steps (speeds x ``factor``).

    The copy keeps the file's names, scene and agent ids; its frames are the file's first frame plus
    k * ``frames_per_step`` for the k-th resampled step, and ``t`` follows them. ``factor`` 1 returns
    the same positions (each grid point is a row).
    """
    frame = rows["frame"].to_numpy()
    first = int(frame.min())
    step = (frame - first) // frames_per_step
    positions = np.stack([rows[c].to_numpy() for c in ("x", "y", "u", "v")], axis=1)
    agent_type = rows["agent_type"].to_numpy(zero_copy_only=False)
    k, agent_id, resampled, types = resample_tracks(step, rows["agent_id"].to_numpy(), positions, agent_type, factor)
    new_frame = first + k * frames_per_step
    return trajectory_table(
        dataset=rows["dataset"][0].as_py(), scene=rows["scene"][0].as_py(), source_file=rows["source_file"][0].as_py(),
        frame=new_frame, t=new_frame / frames_per_step * seconds_per_step, agent_id=agent_id,
        xy=resampled[:, :2], uv=resampled[:, 2:], agent_type=types,
    )  # fmt: skip


def time_scaled_trajectories(trajectories: pa.Table, files: Sequence[str], factor: float, frames_per_step: int, seconds_per_step: float) -> pa.Table:
    """The time-scaled copies of ``files`` (each resampled on its own), sorted like the stored table."""
    tables = []
    for source in sorted(files):
        rows = trajectories.filter(pc.equal(trajectories["source_file"], source))
        if rows.num_rows:
            tables.append(time_scaled_file(rows, factor, frames_per_step, seconds_per_step))
    return concat_sorted(tables)


def build_time_scaled(
    *, dataset: str, files: Sequence[str], factor: float, params: Mapping[str, Any], trajectories_path: Path, out_root: Path,
    every_nth_window: int = 1,
) -> Path:  # fmt: skip
    """Write the time-scaled copies of ``files`` as a data root of their own: ``out_root`` gets
    ``windows/<dataset>.parquet``, ``fields/<dataset>``, ``neighbours/<dataset>`` and
    ``patches/<dataset>/targets``, the layout `evaluation.evaluate.evaluate_files` and the training
    datasets read. ``every_nth_window`` > 1 keeps every n-th window of each file (all its members), so
    a check can bound its cost. Returns ``out_root``."""
    data_cfg = params["data"][dataset]
    windows_cfg, fields_cfg = params["windows"][dataset], params["fields"][dataset]
    trajectories = read_stage_table(trajectories_path, TRAJECTORY_SCHEMA, filters=[("source_file", "in", list(files))])
    scaled = time_scaled_trajectories(trajectories, files, factor, int(data_cfg["frames_per_step"]), float(data_cfg["seconds_per_step"]))
    scaled = scaled.replace_schema_metadata(trajectories.schema.metadata)
    scaled_path = out_root / "trajectories" / f"{dataset}.parquet"
    write_parquet(scaled, scaled_path)
    windows_path = out_root / "windows" / f"{dataset}.parquet"
    make_windows(scaled_path, windows_cfg, data_cfg, windows_path)
    obs_len, pred_len = int(windows_cfg["obs_len"]), int(windows_cfg["pred_len"])
    if every_nth_window > 1:
        write_parquet(every_nth(read_stage_table(windows_path, window_schema(obs_len + pred_len)), every_nth_window), windows_path)
    fields_dir = out_root / "fields" / dataset
    label_dataset(windows_path, fields_cfg, obs_len, pred_len, fields_dir, float(data_cfg["seconds_per_step"]))
    neighbours_dataset(
        windows_path, fields_dir, out_root / "neighbours" / dataset, float(fields_cfg["neighbour_radius_m"]),
        int(params["model"]["social"]["max_neighbours"]), obs_len, pred_len,
    )  # fmt: skip
    index = read_stage_table(fields_dir / "index.parquet", INDEX_SCHEMA)
    target_patches(fields_dir, index, dataset, data_cfg, geometry_of(fields_cfg), params["patches"][dataset], out_root / "patches" / dataset)
    return out_root


def every_nth(windows: pa.Table, n: int) -> pa.Table:
    """The rows of every ``n``-th window of each source file (in window-id order): whole windows, so
    each kept target keeps all its members."""
    source = windows["source_file"].to_numpy(zero_copy_only=False)
    file_code = np.unique(source, return_inverse=True)[1]
    pairs, key = np.unique(np.stack([file_code, windows["window_id"].to_numpy()], axis=1), axis=0, return_inverse=True)
    rank_in_file = np.arange(len(pairs)) - np.searchsorted(pairs[:, 0], pairs[:, 0])  # pairs are sorted by (file, window)
    return windows.filter(pa.array(rank_in_file[key.ravel()] % n == 0))


_COPIES: dict[str, Path] = {}  # this process's training copies, by what they were built from


def training_copies(*, dataset: str, files: Sequence[str], factors: Sequence[float], params: Mapping[str, Any], data_root: Path) -> list[Path]:
    """Data roots of ``files``' copies at each of ``factors``: built once per process (every network
    of a fold's training run reads the same ones) into a temporary folder removed at exit."""
    roots = []
    for factor in factors:
        key = json.dumps([dataset, sorted(files), float(factor), str(data_root), copy_settings(params, dataset)], sort_keys=True, default=str)
        if key not in _COPIES:
            folder = Path(tempfile.mkdtemp(prefix=f"time-scaled-{TIME_SCALE_NAME.format(factor=factor)}-"))
            atexit.register(shutil.rmtree, folder, ignore_errors=True)
            _COPIES[key] = build_time_scaled(dataset=dataset, files=files, factor=float(factor), params=params,
                                             trajectories_path=data_root / "trajectories" / f"{dataset}.parquet", out_root=folder)  # fmt: skip
        roots.append(_COPIES[key])
    return roots


def copy_settings(params: Mapping[str, Any], dataset: str) -> dict[str, Any]:
    """Every setting a copy is built with (a training resume is keyed on them)."""
    return {
        "data": params["data"][dataset], "windows": params["windows"][dataset], "fields": params["fields"][dataset],
        "patches": params["patches"][dataset], "max_neighbours": params["model"]["social"]["max_neighbours"],
    }  # fmt: skip
