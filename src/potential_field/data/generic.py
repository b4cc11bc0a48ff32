"""Your own dataset: a folder of recordings in one generic format -> trajectory table and split.

A dataset folder holds ``dataset.yaml`` (its sampling, units, file names and split; `read_dataset_yaml`)
and one folder per recording, each with ``tracks.csv`` or ``tracks.parquet`` (columns ``frame, agent_id,
x, y`` and optionally ``agent_type``), the scene image and its image->world homography. The tracks are
resampled onto the project's grid of ``data.<name>.seconds_per_step`` (`resample_tracks`), so a dataset
annotated at any rate is read like the benchmarks' 0.4 s files.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from potential_field.config import is_finite_number, read_yaml
from potential_field.data.checks import apply_homography, check_image, check_track_rows, load_homography
from potential_field.data.limits import check_float32, check_positions
from potential_field.data.scene_checks import check_world_tracks, scene_limits
from potential_field.data.schema import concat_sorted, trajectory_table
from potential_field.data.sdd import split_by_video
from potential_field.data.text_table import TextTable, exact_integers
from potential_field.errors import InputError
from potential_field.paths import read_text, readable_file

DATASET_FILE = "dataset.yaml"
SPLITS = ("train", "val", "test")
REQUIRED = ("frame", "agent_id", "x", "y")
DEFAULT_AGENT_TYPE = "Pedestrian"
TRACK_FILES = ("tracks.csv", "tracks.parquet")
UNITS = ("meters", "pixels")
SAME_STEP = 1e-9  # seconds: a dataset step this close to the grid's is the grid's, and its rows are kept as they are
ON_STEP = 1e-6  # of a dataset step: a grid point this close to a row's time is that row's time


@dataclass(frozen=True)
class SeededSplit:
    """``split:`` of dataset.yaml: a seeded random split of whole recordings (`sdd.split_by_video`)."""

    test_fraction: float
    val_fraction: float
    seed: int


@dataclass(frozen=True)
class DatasetSpec:
    """A validated ``dataset.yaml``; ``key_lines`` holds the line of each top-level key, for errors."""

    path: Path
    frames_per_step: int
    seconds_per_step: float
    units: str
    image: str
    homography: str
    splits: Mapping[str, tuple[str, ...]] | None  # recording names per split, or None with ``split``
    split: SeededSplit | None
    target_types: tuple[str, ...] | None
    key_lines: Mapping[str, int]

    def error(self, key: str, message: str) -> InputError:
        """An error naming dataset.yaml at the line of ``key``."""
        return InputError(self.path, message, self.key_lines.get(key))

    def assign(self, recordings: list[str]) -> dict[str, list[str]]:
        """Split -> sorted recording names; every recording in exactly one split, each split non-empty."""
        if self.split is not None:
            s = self.split
            assigned = split_by_video(recordings, s.test_fraction, s.val_fraction, s.seed)
            for name in SPLITS:
                if not assigned[name]:
                    raise self.error("split", f"split gives no {name} recording out of {len(recordings)}; change the fractions (or list splits)")
            return assigned
        assert self.splits is not None  # read_dataset_yaml sets exactly one of the two
        seen: dict[str, str] = {}
        for name in SPLITS:
            for recording in self.splits[name]:
                if recording in seen:
                    raise self.error("splits", f"recording {recording!r} is in split {seen[recording]} and in split {name}")
                if recording not in recordings:
                    raise self.error("splits", f"split {name} names recording {recording!r}, which has no folder in {self.path.parent}")
                seen[recording] = name
        unassigned = [r for r in recordings if r not in seen]
        if unassigned:
            raise self.error("splits", f"recording {unassigned[0]!r} is in no split (each recording folder must be in train, val or test)")
        return {name: sorted(self.splits[name]) for name in SPLITS}


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _names(value: object) -> bool:
    """A non-empty list of non-empty strings."""
    return isinstance(value, list) and bool(value) and all(isinstance(v, str) and v for v in value)


def _file_name(value: object) -> bool:
    """A plain file name inside the recording folder (no folder part)."""
    return isinstance(value, str) and value not in ("", ".", "..") and Path(value).name == value and "\\" not in value


def _load(path: Path) -> tuple[dict[Any, Any], dict[str, int]]:
    """The YAML mapping of ``path`` (`read_yaml`: a key given twice is an error there) and the line of each
    top-level key; a YAML error or a non-mapping is an error."""
    document = read_yaml(path, "dataset description is missing")
    if not isinstance(document.root, yaml.MappingNode):
        raise InputError(path, "must be a mapping of keys (frames_per_step, seconds_per_step, units, ...)")
    return document.value(), {str(key.value): document.line(key.start_mark.index) for key, _ in document.root.value}


def read_dataset_yaml(root: Path) -> DatasetSpec:
    """``<root>/dataset.yaml``, every key checked: an unknown, missing or ill-typed key is one
    `InputError` naming the file, the key's line and the key."""
    path = Path(root) / DATASET_FILE
    tree, lines = _load(path)

    def fail(key: str, message: str) -> InputError:
        return InputError(path, f"key {key!r} {message}", lines.get(key))

    known = ("frames_per_step", "seconds_per_step", "units", "image", "homography", "splits", "split", "target_types")
    for key in tree:
        if key not in known:
            raise fail(str(key), f"is unknown (known: {', '.join(known)})")
    for key in known[:5]:
        if key not in tree:
            raise InputError(path, f"missing key {key!r}")
    if ("splits" in tree) == ("split" in tree):
        raise InputError(path, "give exactly one of 'splits' (recordings per split) and 'split' (a seeded split)", lines.get("split"))
    checks = {
        "frames_per_step": (_is_int(tree["frames_per_step"]) and 1 <= tree["frames_per_step"] < 2**62, "must be an integer >= 1"),
        "seconds_per_step": (is_finite_number(tree["seconds_per_step"]) and tree["seconds_per_step"] > 0, "must be a positive number"),
        "units": (tree["units"] in UNITS, f"must be one of {', '.join(UNITS)}"),
        "image": (_file_name(tree["image"]), "must be a file name (of each recording folder's scene image)"),
        "homography": (_file_name(tree["homography"]), "must be a file name (of each recording folder's homography)"),
    }
    if "target_types" in tree:
        checks["target_types"] = (_names(tree["target_types"]), "must be a non-empty list of agent types")
    for key, (good, rule) in checks.items():
        if not good:
            raise fail(key, f"{rule}, found {tree[key]!r}")
    splits, split = None, None
    if "splits" in tree:
        value = tree["splits"]
        if not isinstance(value, dict) or sorted(value) != sorted(SPLITS):
            raise fail("splits", f"must map exactly train, val and test to recordings, found {value!r}")
        for name in SPLITS:
            if not _names(value[name]):
                raise fail("splits", f"{name} must be a non-empty list of recording folder names, found {value[name]!r}")
            if len(set(value[name])) != len(value[name]):
                raise fail("splits", f"{name} names a recording twice")
        splits = {name: tuple(value[name]) for name in SPLITS}
    else:
        value = tree["split"]
        fields = ("test_fraction", "val_fraction", "seed")
        if not isinstance(value, dict) or sorted(value) != sorted(fields):
            raise fail("split", f"must have exactly test_fraction, val_fraction and seed, found {value!r}")
        for name in fields[:2]:
            if not (is_finite_number(value[name]) and 0 < value[name] < 1):
                raise fail("split", f"{name} must be a number between 0 and 1 (exclusive), found {value[name]!r}")
        if not (_is_int(value["seed"]) and value["seed"] >= 0):
            raise fail("split", f"seed must be an integer >= 0, found {value['seed']!r}")
        split = SeededSplit(float(value["test_fraction"]), float(value["val_fraction"]), int(value["seed"]))
    return DatasetSpec(
        path=path,
        frames_per_step=int(tree["frames_per_step"]),
        seconds_per_step=float(tree["seconds_per_step"]),
        units=str(tree["units"]),
        image=str(tree["image"]),
        homography=str(tree["homography"]),
        splits=splits,
        split=split,
        target_types=tuple(tree["target_types"]) if "target_types" in tree else None,
        key_lines=lines,
    )


@dataclass(frozen=True)
class Tracks:
    """One tracks file's rows: frame (R,) int64, agent_id (R,) int64, values (R, 2) float64 (x, y in the
    dataset's units), agent_type (R,) str, and each row's file line (None for Parquet)."""

    path: Path
    frame: np.ndarray
    agent_id: np.ndarray
    values: np.ndarray
    agent_type: np.ndarray
    lines: np.ndarray | None


def tracks_file(folder: Path) -> Path:
    """The recording's one tracks file, ``tracks.csv`` or ``tracks.parquet``."""
    present = [folder / name for name in TRACK_FILES if (folder / name).exists() or (folder / name).is_symlink()]
    if not present:
        raise InputError(folder, f"recording has no tracks file ({' or '.join(TRACK_FILES)})")
    if len(present) > 1:
        raise InputError(folder, f"recording has both {TRACK_FILES[0]} and {TRACK_FILES[1]}; keep one")
    return readable_file(present[0])


def check_columns(path: Path, names: list[str]) -> None:
    """The tracks file names every required column, and each column it reads (agent_type too) once: a
    second ``x`` would otherwise be dropped unread (CSV) or stop Arrow's read in a message naming no column."""
    missing = [c for c in REQUIRED if c not in names]
    if missing:
        raise InputError(path, f"missing columns {', '.join(missing)} (need {', '.join(REQUIRED)}; optional agent_type)")
    repeated = [c for c in (*REQUIRED, "agent_type") if names.count(c) > 1]
    if repeated:
        raise InputError(path, f"column {repeated[0]} appears {names.count(repeated[0])} times; give each of {', '.join(REQUIRED)} (and agent_type) once")


def read_csv_tracks(path: Path) -> Tracks:
    """A CSV with a header line; errors name the file line (the header is line 1)."""
    reader = csv.reader(io.StringIO(read_text(path, encoding="utf-8-sig")), strict=True)
    try:
        header = [name.strip() for name in next(reader, [])]
    except csv.Error as exc:
        raise InputError(path, f"cannot read tracks ({exc})", 1) from None
    check_columns(path, header)
    rows, numbers = [], []
    try:
        for row in reader:
            if not any(cell.strip() for cell in row):
                continue
            if len(row) != len(header):
                raise InputError(path, f"expected {len(header)} columns, found {len(row)}", reader.line_num)
            rows.append(row)
            numbers.append(reader.line_num)
    except csv.Error as exc:  # a NUL byte, an unterminated quote
        raise InputError(path, f"cannot read tracks ({exc})", reader.line_num) from None
    if not rows:
        raise InputError(path, "tracks file has no data rows")
    cells = np.array(rows, dtype=str).T
    column = {name: np.char.strip(cells[header.index(name)]) for name in header}
    table = TextTable(path=path, line=np.array(numbers, dtype=np.int64), columns=[column[name] for name in REQUIRED])
    if "agent_type" in column:
        agent_type = column["agent_type"]
        empty = np.flatnonzero(agent_type == "")
        if len(empty):
            raise InputError(path, "agent_type is empty", int(table.line[empty[0]]))
    else:
        agent_type = np.full(len(rows), DEFAULT_AGENT_TYPE)
    return Tracks(
        path=path,
        frame=table.integer(0, "frame"),
        agent_id=table.integer(1, "agent_id"),
        values=np.stack([table.numeric(2, "x"), table.numeric(3, "y")], axis=1),
        agent_type=agent_type.astype(object),
        lines=table.line,
    )


def read_parquet_tracks(path: Path) -> Tracks:
    """A Parquet table: frame and agent_id of an integer type, x and y numbers, agent_type strings, no
    nulls. Parquet has no lines, so errors name the row (1-based) in the message."""
    try:
        check_columns(path, pq.read_schema(path).names)  # before the table: Arrow cannot read a name twice
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise InputError(path, f"cannot read tracks ({exc})") from None
    if table.num_rows == 0:
        raise InputError(path, "tracks file has no data rows")
    kinds = {"frame": pa.types.is_integer, "agent_id": pa.types.is_integer, "x": _is_numeric, "y": _is_numeric}
    kinds |= {"agent_type": _is_string} if "agent_type" in table.column_names else {}
    wanted = {"frame": "an integer", "agent_id": "an integer", "x": "a number", "y": "a number", "agent_type": "a string"}
    columns = {}
    for name, kind in kinds.items():
        data = table[name]
        if not kind(data.type):
            raise InputError(path, f"column {name} has type {data.type}, need {wanted[name]} type")
        if data.null_count:
            row = int(np.flatnonzero(data.is_null().to_numpy(zero_copy_only=False))[0])
            raise InputError(path, f"column {name} has a null value (row {row + 1})")
        columns[name] = data.to_numpy()
    xy = np.stack([columns["x"], columns["y"]], axis=1).astype(np.float64)
    bad = ~np.isfinite(xy)
    if bad.any():
        row, col = (int(i[0]) for i in np.nonzero(bad))
        raise InputError(path, f"{'xy'[col]} is {xy[row, col]} (NaN/inf not allowed) (row {row + 1})")
    if "agent_type" in columns and (columns["agent_type"] == "").any():
        raise InputError(path, f"agent_type is empty (row {int(np.flatnonzero(columns['agent_type'] == '')[0]) + 1})")
    return Tracks(
        path=path,
        frame=exact_integers(columns["frame"], "frame", path, None),
        agent_id=exact_integers(columns["agent_id"], "agent_id", path, None),
        values=xy,
        agent_type=columns.get("agent_type", np.full(table.num_rows, DEFAULT_AGENT_TYPE)).astype(object),
        lines=None,
    )


def _is_numeric(kind: pa.DataType) -> bool:
    return pa.types.is_integer(kind) or pa.types.is_floating(kind)


def _is_string(kind: pa.DataType) -> bool:
    return pa.types.is_string(kind) or pa.types.is_large_string(kind)


def resample_tracks(
    step: np.ndarray, agent_id: np.ndarray, xy: np.ndarray, agent_type: np.ndarray, grid_steps: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Tracks at integer dataset steps -> the grid points k * ``grid_steps`` inside each agent's rows.

    step, agent_id (R,) int64, no (step, agent) twice; xy (R, 2). Returns grid index k (G,), agent_id
    (G,), xy (G, 2) and agent_type (G,): the agent's first row's. A grid point between two rows one
    step apart is interpolated linearly; one on a row takes the row's position exactly; one between
    two rows more than one step apart is dropped (a gap is not bridged). ``grid_steps`` None: the
    grid is the dataset's own steps, and every row is kept as it is (k = step, exactly).
    Vectorised: each row owns the grid points from it up to (not including) its next row.
    """
    order = np.lexsort((step, agent_id))
    step, agent_id, xy, agent_type = step[order], agent_id[order], xy[order], agent_type[order]
    new_agent = np.r_[True, agent_id[1:] != agent_id[:-1]]
    first_type = agent_type[np.flatnonzero(new_agent)][np.cumsum(new_agent) - 1]
    if grid_steps is None:
        return step, agent_id, xy, first_type
    linked = np.r_[~new_agent[1:] & (np.diff(step) == 1), False]  # (R,) the next row is one step on
    scaled = step / grid_steps
    lo = np.ceil(scaled - ON_STEP).astype(np.int64)  # the first grid point at or after each row
    on_grid = np.abs(lo - scaled) <= ON_STEP
    hi = np.where(linked, np.r_[lo[1:], 0] - 1, np.where(on_grid, lo, lo - 1))
    count = np.maximum(hi - lo + 1, 0)
    row = np.repeat(np.arange(len(step)), count)
    k = lo[row] + np.arange(len(row)) - np.repeat(np.cumsum(count) - count, count)
    offset = k * grid_steps - step[row]  # dataset steps past the row, in [0, 1)
    weight = np.where(np.abs(offset) <= ON_STEP, 0.0, np.clip(offset, 0.0, 1.0))[:, None]
    following = np.minimum(row + 1, len(step) - 1)
    resampled = np.where(weight == 0.0, xy[row], xy[row] + weight * (xy[following] - xy[row]))
    return k, agent_id[row], resampled, first_type[row]


def read_recording(name: str, cfg: Mapping[str, Any], spec: DatasetSpec, recording: str) -> tuple[str, pa.Table]:
    """(source_file, table) of one recording: its tracks checked (sampling, limits, geometry), resampled
    and in the trajectory schema."""
    folder = Path(cfg["root"]) / recording
    path = tracks_file(folder)
    tracks = read_csv_tracks(path) if path.suffix == ".csv" else read_parquet_tracks(path)
    check_track_rows(path, tracks.lines, tracks.frame, tracks.agent_id, spec.frames_per_step)
    limits = scene_limits(cfg, name)
    image = folder / spec.image
    size = check_image(image, limits)
    homography_file = folder / spec.homography
    homography = load_homography(homography_file)
    if spec.units == "pixels":
        check_float32(path, tracks.lines, tracks.values, ("x", "y"), "px")
        xy = apply_homography(homography, tracks.values)
    else:
        xy = tracks.values
    seconds_per_frame = spec.seconds_per_step / spec.frames_per_step
    check_positions(path, tracks.lines, tracks.frame, tracks.agent_id, xy, seconds_per_frame, cfg["limits"], f"data.{name}.limits")
    check_world_tracks(xy, homography, homography_file, image, size, path, limits)
    step = (tracks.frame - tracks.frame.min()) // spec.frames_per_step
    target = float(cfg["seconds_per_step"])
    grid_steps = None if abs(spec.seconds_per_step - target) <= SAME_STEP else target / spec.seconds_per_step
    k, agent_id, xy, agent_type = resample_tracks(step, tracks.agent_id, xy, tracks.agent_type, grid_steps)
    uv = apply_homography(np.linalg.inv(homography), xy)
    check_float32(path, None, uv, ("u", "v"), "px")  # the windows store float32
    source_file = f"{recording}/{path.name}"
    return source_file, trajectory_table(
        dataset=name,
        scene=recording,
        source_file=source_file,
        frame=k * int(cfg["frames_per_step"]),
        t=k * target,
        agent_id=agent_id,
        xy=xy,
        uv=uv,
        agent_type=agent_type,
    )


def recordings_of(root: Path) -> list[str]:
    """The recording folders of a dataset (its non-hidden subfolders), sorted."""
    if not root.is_dir():
        raise InputError(root, "dataset folder is missing")
    names = sorted(p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    if not names:
        raise InputError(root, "dataset folder has no recording folders")
    return names


def check_targets(spec: DatasetSpec, table: pa.Table, test_files: list[str]) -> None:
    """``target_types`` must leave a target in the dataset and in its test split."""
    if spec.target_types is None:
        return
    types = np.asarray(table["agent_type"].to_numpy(zero_copy_only=False), dtype=object)
    files = np.asarray(table["source_file"].to_numpy(zero_copy_only=False), dtype=object)
    is_target = np.isin(types, list(spec.target_types))
    wanted = ", ".join(spec.target_types)
    if not is_target.any():
        present = ", ".join(sorted(set(types))) or "none"
        raise spec.error("target_types", f"target_types [{wanted}] leaves no target: no agent of these types in the dataset (types present: {present})")
    if not (is_target & np.isin(files, test_files)).any():
        raise spec.error("target_types", f"target_types [{wanted}] leaves no target in the test split ({', '.join(test_files)})")


def ingest_generic(name: str, cfg: Mapping[str, Any]) -> tuple[pa.Table, dict[str, dict[str, list[str]]], list[str] | None]:
    """-> (trajectory table in TRAJECTORY_SCHEMA, {name: {"train": [...], "val": [...], "test": [...]}} listing
    source_file values, target types or None).

    ``cfg``: the ``data.<name>`` section (``root``, the grid's ``seconds_per_step``, ``limits``,
    ``scene_checks``). Every recording is read and checked before anything is returned.
    """
    root = Path(cfg["root"])
    spec = read_dataset_yaml(root)
    assigned = spec.assign(recordings_of(root))
    read = {recording: read_recording(name, cfg, spec, recording) for split in SPLITS for recording in assigned[split]}
    splits = {split: sorted(read[r][0] for r in assigned[split]) for split in SPLITS}
    table = concat_sorted([table for _, table in read.values()])
    check_targets(spec, table, splits["test"])
    return table, {name: splits}, None if spec.target_types is None else list(spec.target_types)


def generic_scene_view(cfg: Mapping[str, Any], source_file: str, dataset: str = "generic") -> tuple[Path, np.ndarray]:
    """(image path, H image->world) of a recording's ``source_file`` (as in the table: ``<recording>/tracks.*``),
    the image checked with `check_image` (``dataset`` names the ``scene_checks`` key in its errors)."""
    root = Path(cfg["root"])
    spec = read_dataset_yaml(root)
    folder = root / Path(source_file).parts[0]
    image = folder / spec.image
    check_image(image, scene_limits(cfg, dataset))
    return image, load_homography(folder / spec.homography)
