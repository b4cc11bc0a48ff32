"""Files between stages are inputs too (issue 37, classes 1 and 9; RELIABILITY.md, Hostile input: files between stages, checkpoints).

A Parquet table, ``.npy`` shard, split file or checkpoint that one stage wrote for the next, found
missing, foreign, truncated, damaged or of another schema, is one ``error:`` line naming the file, what
was expected and the stage that writes it (`potential_field.paths.stage_file`, `read_stage_table`,
`potential_field.models.build.read_checkpoint`); exit code 2; the reading stage writes nothing. The
files are the real ones: the tiny project's pipeline outputs (`tensors`, `trained_fold`), damaged the
way an interrupted copy, a hand edit or a file copied into place damages them. Checkpoints are read
weights-only: a pickle that would run code is refused without running it.
"""

from __future__ import annotations

import json
import os
import pickle
import re
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mlflow
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
import yaml

import synthetic
from conftest import REPO
from pipeline import evaluate, figures, label, neighbours, patches, report, windows
from potential_field.cli import main as cli_main
from potential_field.config import read_params, run_stage
from potential_field.data.split_guard import guard_split_file
from potential_field.errors import InputError
from potential_field.fields.store import INDEX_SCHEMA
from potential_field.paths import MAX_JSON_DEPTH, read_stage_table
from potential_field.evaluation.dashboard import log_committed_field_measures, read_metrics
from potential_field.evaluation.transfer_report import transfer_scores
from potential_field.plotting.training_curves import read_json
from potential_field.prediction.mlflow_model import (
    CONFIG_ARTIFACT, HOMOGRAPHY_ARTIFACT, IMAGE_ARTIFACT, NETWORKS_ARTIFACT, FoldModel, prediction_config, read_model_config,
)  # fmt: skip
from potential_field.samples.datasets import TargetDataset
from potential_field.samples.folds import fold_files
from potential_field.windows.stage import make_windows
from test_reliability import fails_with

TRAJECTORIES = Path("data/trajectories/eth_ucy.parquet")
SPLITS = Path("data/trajectories/eth_ucy_splits.json")
WINDOWS = Path("data/windows/eth_ucy.parquet")
INDEX = Path("data/fields/eth_ucy/index.parquet")
SHARD = Path("data/fields/eth_ucy/biwi_eth/world_to_cell.npy")
ENVIRONMENT = Path("data/patches/eth_ucy/environment.parquet")
METRICS = Path("metrics/eth_ucy/eth.json")


def _rerun(stage: str) -> str:
    return f"(written by stage {stage}; rerun it: dvc repro {stage})"


def truncate(path: Path) -> None:
    """The first half of the file: an interrupted copy."""
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def write_text(path: Path) -> None:
    path.write_text("source_file,frame,agent_id\nbiwi_eth.txt,780,1\n")


def damage_pages(path: Path) -> None:
    """Zeros over the first data pages; the footer (and so the schema) stays intact."""
    data = bytearray(path.read_bytes())
    data[8:4096] = bytes(4088)
    path.write_bytes(bytes(data))


def cut_json(path: Path) -> None:
    """JSON cut short after its third line (an interrupted hand edit)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text('{\n  "eth": {\n    "test": [\n')


def fifo(path: Path) -> None:
    path.unlink()
    os.mkfifo(path)


def windows_of_other_steps(path: Path) -> None:
    """The windows stage's real output under another config (pred_len 10): its steps are not the reader's."""
    config = yaml.safe_load(Path("params.yaml").read_text())
    make_windows(TRAJECTORIES, {**config["windows"]["eth_ucy"], "pred_len": 10}, config["data"]["eth_ucy"], path)


def column_twice(name: str) -> Callable[[Path], None]:
    """The stage's table with its column ``name`` appended a second time (Arrow's read stopped with a KeyError)."""

    def damage(path: Path) -> None:
        table = pq.read_table(path)
        pq.write_table(table.append_column(name, table[name]), path)

    return damage


def value_at(name: str, row: int, value: float) -> Callable[[Path], None]:
    """The first value of column ``name`` (a list column: its first item) in ``row`` (0-based) set to ``value``."""

    def damage(path: Path) -> None:
        table = pq.read_table(path)
        column = table[name].combine_chunks()
        listed = isinstance(column.type, pa.FixedSizeListType)
        values = (column.flatten() if listed else column).to_numpy(zero_copy_only=False).copy()
        values[row * (column.type.list_size if listed else 1)] = value
        changed = pa.FixedSizeListArray.from_arrays(pa.array(values, column.type.value_type), type=column.type) if listed else pa.array(values, column.type)
        pq.write_table(table.set_column(table.schema.get_field_index(name), table.schema.field(name), changed), path)

    return damage


def reshaped(change: Callable[[np.ndarray], np.ndarray]) -> Callable[[Path], None]:
    """The shard's array replaced by ``change`` of it, a valid .npy file of another shape."""
    return lambda path: np.save(path, change(np.load(path)))


def with_nan(row: int) -> Callable[[np.ndarray], np.ndarray]:
    """The array with its first value of ``row`` (0-based) NaN."""

    def change(array: np.ndarray) -> np.ndarray:
        array = array.copy()
        array[row].flat[0] = np.nan
        return array

    return change


def first_offset(value: int) -> Callable[[Path], None]:
    """The index with the offset of its first row set to ``value``: past its shard's end, or negative."""

    def damage(path: Path) -> None:
        table = pq.read_table(path)
        offsets = table["offset"].to_numpy().copy()
        offsets[0] = value
        pq.write_table(table.set_column(table.schema.get_field_index("offset"), table.schema.field("offset"), pa.array(offsets, pa.int64())), path)

    return damage


def target_types_metadata(stored: bytes) -> Callable[[Path], None]:
    """The table with ``stored`` as its target types (the schema metadata a generic dataset's ingest writes)."""
    return lambda path: pq.write_table(pq.read_table(path).replace_schema_metadata({b"potential_field.target_types": stored}), path)


STAGE_FILE_CASES = [
    # (id, file, damage, stage that reads it, the stage's output, message)
    ("trajectories_truncated", TRAJECTORIES, truncate, windows, "data/windows/eth_ucy.parquet",
     f"truncated: a Parquet file whose end is missing (an interrupted write or copy) {_rerun('ingest@eth_ucy')}"),
    ("windows_not_parquet", WINDOWS, write_text, label, "data/fields/eth_ucy", f"not a Parquet file {_rerun('windows@eth_ucy')}"),
    ("windows_another_table", WINDOWS, lambda path: shutil.copyfile(TRAJECTORIES, path), label, "data/fields/eth_ucy",
     "lacks the column(s) window_id, start_frame, is_target, present, xy, uv (found: dataset, scene, source_file, frame, t, agent_id, x, y, u, v, agent_type)"),
    ("windows_of_other_steps", WINDOWS, windows_of_other_steps, neighbours, "data/neighbours/eth_ucy",
     f"column present has type fixed_size_list<bool>[18], want fixed_size_list<bool>[20] {_rerun('windows@eth_ucy')}"),
    ("windows_damaged_pages", WINDOWS, damage_pages, neighbours, "data/neighbours/eth_ucy", "damaged Parquet file ("),
    ("windows_fifo", WINDOWS, fifo, label, "data/fields/eth_ucy", f"is a named pipe (FIFO), not a regular file {_rerun('windows@eth_ucy')}"),
    ("index_missing", INDEX, Path.unlink, neighbours, "data/neighbours/eth_ucy", f"is missing {_rerun('label@eth_ucy')}"),
    ("shard_truncated", SHARD, truncate, neighbours, "data/neighbours/eth_ucy",
     f"damaged or truncated .npy array (mmap length is greater than file size) {_rerun('label@eth_ucy')}"),
    ("shard_not_npy", SHARD, write_text, patches, "data/patches/eth_ucy", f"not a .npy array {_rerun('label@eth_ucy')}"),
    ("environment_zero_bytes", ENVIRONMENT, lambda path: path.write_bytes(b""), figures, "docs/figures/fields",
     f"is empty (0 bytes), not a Parquet file {_rerun('patches@eth_ucy')}"),
    ("splits_not_json", SPLITS, cut_json, patches, "data/patches/eth_ucy", f"not valid JSON (Expecting value) {_rerun('ingest@eth_ucy')}"),
    ("metrics_not_json", METRICS, cut_json, report, "reports", f"not valid JSON (Expecting value) {_rerun('evaluate@eth')}"),
    # issue 37, the second hostile trial: a KeyError traceback (a column twice), a traceback in label (inf), silently accepted (NaN)
    ("trajectories_column_twice", TRAJECTORIES, column_twice("x"), windows, "data/windows/eth_ucy.parquet",
     f"column x appears 2 times (a stage writes each column once) {_rerun('ingest@eth_ucy')}"),
    ("windows_column_twice", WINDOWS, column_twice("xy"), label, "data/fields/eth_ucy", "column xy appears 2 times (a stage writes each column once)"),
    ("trajectories_nan", TRAJECTORIES, value_at("y", 3, float("nan")), windows, "data/windows/eth_ucy.parquet",
     f"y is nan in row 4 (NaN/inf not allowed) {_rerun('ingest@eth_ucy')}"),
    ("windows_inf", WINDOWS, value_at("xy", 3, float("inf")), label, "data/fields/eth_ucy", f"xy is inf in row 4 (NaN/inf not allowed) {_rerun('windows@eth_ucy')}"),
    # issue 37, the third hostile trial: an IndexError in evaluate (an offset past the shard), silently read (a negative offset,
    # a shard of integers, a bool one, NaN in a shard); a JSONDecodeError or TypeError traceback in windows (target types)
    ("index_offset_past_the_end", INDEX, first_offset(10**9), neighbours, "data/neighbours/eth_ucy",
     "(the rows of its arrays) (written by stage label@eth_ucy"),
    ("index_offset_negative", INDEX, first_offset(-1), neighbours, "data/neighbours/eth_ucy", "has offsets -1 to "),
    ("shard_of_integers", SHARD, reshaped(lambda a: a.astype(np.int64)), neighbours, "data/neighbours/eth_ucy",
     f"holds int64 values, want float64 {_rerun('label@eth_ucy')}"),
    ("shard_of_booleans", SHARD, reshaped(lambda a: a.astype(bool)), patches, "data/patches/eth_ucy", "holds bool values, want float64"),
    ("shard_of_objects", SHARD, lambda path: np.save(path, np.load(path).astype(object), allow_pickle=True), neighbours, "data/neighbours/eth_ucy",
     "holds object values, want float64"),  # numpy's "Array can't be memory-mapped: Python objects in dtype" before
    ("shard_nan", SHARD, reshaped(with_nan(2)), neighbours, "data/neighbours/eth_ucy",
     f"row 3 holds NaN or inf (NaN/inf not allowed; rows counted from 1) {_rerun('label@eth_ucy')}"),
    ("target_types_not_json", TRAJECTORIES, target_types_metadata(b"not json"), windows, "data/windows/eth_ucy.parquet",
     f"its schema metadata potential_field.target_types is 'not json', not a JSON list of agent type names {_rerun('ingest@eth_ucy')}"),
    ("target_types_numbers", TRAJECTORIES, target_types_metadata(b"[1, 2]"), windows, "data/windows/eth_ucy.parquet",
     "its schema metadata potential_field.target_types is '[1, 2]', not a JSON list of agent type names"),
]  # fmt: skip
PER_DATASET = (windows, label, neighbours, patches)  # the stages run per dataset (--dataset)


def _remove(output: Path) -> None:
    """What DVC does before it runs a stage: its output is gone."""
    if output.is_dir():
        shutil.rmtree(output)
    else:
        output.unlink(missing_ok=True)


@pytest.mark.parametrize(("path", "damage", "stage", "output", "message"), [c[1:] for c in STAGE_FILE_CASES], ids=[c[0] for c in STAGE_FILE_CASES])
def test_a_damaged_file_between_stages_is_one_error_naming_its_stage(
    tensors: dict, capsys, deadline, path: Path, damage: Callable[[Path], None], stage, output: str, message: str
) -> None:  # fmt: skip
    damage(path)
    out = Path(output)
    _remove(out)
    argv = ["--dataset", "eth_ucy"] if stage in PER_DATASET else []
    where = f"{path}:4:" if path.suffix == ".json" else f"{path}:"  # a JSON syntax error names its line
    fails_with(capsys, lambda: run_stage(stage.main, argv), message, where)
    assert not out.exists() and list(out.parent.glob(f".{out.name}.*")) == [], "the reading stage writes nothing"


@pytest.mark.parametrize(("stage", "output", "change", "found"), [
    (neighbours, "data/neighbours/eth_ucy", lambda a: a[:-1], lambda rows: (rows - 1, 3, 3)),  # an IndexError before
    (patches, "data/patches/eth_ucy", lambda a: np.concatenate([a, a[:1]]).reshape(len(a) + 1, 9), lambda rows: (rows + 1, 9)),  # patches of one row more
], ids=["a_row_short", "another_rank_and_a_row_more"])  # fmt: skip
def test_a_shard_of_another_shape_is_one_error_naming_both_shapes(tensors: dict, capsys, stage, output: str, change, found) -> None:
    """A shard has a row per entry of its index, each of the shape its stage writes (`fields.store.ROW_SHAPES`)."""
    rows = int((read_stage_table(INDEX).to_pandas().shard == SHARD.parent.name).sum())
    reshaped(change)(SHARD)
    _remove(Path(output))
    fails_with(capsys, lambda: run_stage(stage.main, ["--dataset", "eth_ucy"]),
               f"holds an array of shape {found(rows)}, want {rows} rows (one per entry of its index) of shape (3, 3) {_rerun('label@eth_ucy')}", f"{SHARD}:")  # fmt: skip
    assert not Path(output).exists()


def test_a_dataset_reading_past_its_shard_names_the_rows(tensors: dict) -> None:
    """The training and evaluation datasets read the rows their index names: an array cut short is one error
    (an IndexError before), however many of the rows the reader asked for."""
    index = read_stage_table(INDEX, INDEX_SCHEMA).to_pandas()
    rows = index[index.shard == SHARD.parent.name].reset_index(drop=True)
    field = SHARD.parent / "inertial_field.npy"
    reshaped(lambda a: a[:-1])(field)
    data = TargetDataset(rows, INDEX.parent, Path("data/patches/eth_ucy"), with_image=False)
    with pytest.raises(InputError, match=rf"^{field}: holds an array of shape \({len(rows) - 1}, \d+, \d+\), want at least {len(rows)} rows of shape \(any, any\)"):
        data.__getitems__(list(range(len(rows))))


SPLIT_CASES = [
    # (id, the split file's content, message): an AttributeError, a TypeError, a KeyError, a RecursionError before
    ("fold_a_list", '{"eth": ["biwi_eth.txt"]}', "fold 'eth' is [\"biwi_eth.txt\"], not a mapping of its splits to file names: a damaged split file"),
    ("files_a_number", '{"eth": {"train": 5, "test": ["biwi_eth.txt"]}}', "eth/train is 5, not a list of file names: a damaged split file"),
    ("a_file_a_number", '{"eth": {"train": [5], "test": ["biwi_eth.txt"]}}', "eth/train is [5], not a list of file names: a damaged split file"),
    ("no_test_split", '{"eth": {"train": ["biwi_eth.txt"]}}', "fold 'eth' has no 'test' split (a fold has train, test and optionally val): a damaged split file"),
    ("another_split", '{"eth": {"train": [], "test": [], "tset": []}}', "fold 'eth' has a split 'tset' (a fold has train, test and optionally val)"),
    ("nested_past_the_bound", '{"eth": {"train": ' + "[" * (MAX_JSON_DEPTH - 1) + "]" * (MAX_JSON_DEPTH - 1) + "}}",
     f"nested deeper than {MAX_JSON_DEPTH} levels (potential_field.paths.MAX_JSON_DEPTH)"),
    ("nested_past_the_parser", "[" * 100_000 + "]" * 100_000, f"nested deeper than {MAX_JSON_DEPTH} levels"),
]  # fmt: skip


@pytest.mark.parametrize(("content", "message"), [c[1:] for c in SPLIT_CASES], ids=[c[0] for c in SPLIT_CASES])
def test_a_split_file_of_another_structure_is_one_error(tensors: dict, capsys, content: str, message: str) -> None:
    """The split file is read through one reader (`paths.read_split_file`), which checks its structure before any
    stage indexes into it: the patches stage, and the folds every training and evaluation reads."""
    SPLITS.write_text(content)
    _remove(Path("data/patches/eth_ucy"))
    fails_with(capsys, lambda: run_stage(patches.main, ["--dataset", "eth_ucy"]), f"{message}", f"{SPLITS}: ")
    assert not Path("data/patches/eth_ucy").exists()
    with pytest.raises(InputError, match=rf"^{SPLITS}: .*{_rerun('ingest@eth_ucy').replace('(', '[(]').replace(')', '[)]')}$"):
        fold_files(SPLITS, "eth")


def test_ingest_compares_a_committed_split_file_nested_past_the_parser_in_one_line(tmp_path: Path) -> None:
    """Ingest's comparison with the committed split file (`data.split_guard`): a RecursionError before."""
    path = tmp_path / "eth_ucy_splits.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(InputError, match=r"^.*eth_ucy_splits.json: cannot compare with the committed split file \(maximum recursion depth exceeded"):
        guard_split_file(path, {"eth": {"train": [], "test": []}}, False, "data.eth_ucy.regenerate_splits")


METRICS_VALUE_CASES = [
    # (id, the metrics file's content, message): values `report` used to print (true as 1.00) or fail on (a TypeError, an AttributeError)
    ("text", {"cvm": {"ADE": "abc", "FDE": 1.0}}, 'cvm.ADE is "abc", not a finite number: a damaged metrics file'),
    ("boolean", {"cvm": {"ADE": True, "FDE": 1.0}}, "cvm.ADE is true, not a finite number: a damaged metrics file"),
    ("nan", {"cvm": {"ADE": float("nan"), "FDE": 1.0}}, "cvm.ADE is NaN, not a finite number: a damaged metrics file"),
    ("subset_text", {"cvm": {"ADE": 0.5, "subsets": {"near": {"ADE": "x"}}}}, 'cvm.subsets.near.ADE is "x", not a finite number: a damaged metrics file'),
    ("method_a_number", {"pf": 5}, "pf is 5, not a mapping of metrics: a damaged metrics file"),
]  # fmt: skip


@pytest.mark.parametrize(("metrics", "message"), [c[1:] for c in METRICS_VALUE_CASES], ids=[c[0] for c in METRICS_VALUE_CASES])
def test_a_metrics_file_of_other_values_is_one_error_and_no_report(tensors: dict, capsys, metrics: dict, message: str) -> None:
    METRICS.parent.mkdir(parents=True, exist_ok=True)
    METRICS.write_text(json.dumps(metrics))
    _remove(Path("reports"))
    fails_with(capsys, lambda: run_stage(report.main, []), f"{message} {_rerun('evaluate@eth')}", f"{METRICS}:")
    assert not Path("reports").exists()


JSON_READERS = [
    # (id, the file, how its reader reads it, the stage that writes it): each had its own json.loads, which a file
    # not UTF-8 or nested past the parser ended in a traceback (UnicodeDecodeError, RecursionError), a list in another
    # (a TypeError in the registered model's load, an AttributeError in the dashboard)
    ("transfer_metrics", Path("metrics/transfer/p.json"), lambda path: transfer_scores({"p": {}}, Path("metrics"), 20), "transfer@p"),
    ("training_metrics", Path("metrics/train/eth/env.json"), read_json, "train@eth"),
    ("dashboard_metrics", Path("metrics/eth_ucy/eth.json"), lambda path: read_metrics(Path.cwd(), str(path)), "evaluate@eth"),
    ("dashboard_field_measures", Path("reports/fields.json"), lambda path: log_committed_field_measures(Path.cwd(), {}, []), None),
    ("registered_model_config", Path("artifacts/config.json"), read_model_config, None),
]  # fmt: skip
BAD_JSON = [
    ("not_utf8", b"\xff\xfe{}", "not UTF-8 text"),
    ("nested_past_the_parser", b"[" * 100_000 + b"]" * 100_000, f"nested deeper than {MAX_JSON_DEPTH} levels"),
    ("a_list", b"[1]", "not a JSON mapping (found [1])"),
]


@pytest.mark.parametrize(("content", "message"), [b[1:] for b in BAD_JSON], ids=[b[0] for b in BAD_JSON])
@pytest.mark.parametrize(("path", "read", "stage"), [r[1:] for r in JSON_READERS], ids=[r[0] for r in JSON_READERS])
def test_every_json_file_a_stage_wrote_is_read_by_one_reader(tmp_path: Path, monkeypatch, path: Path, read, stage, content: bytes, message: str) -> None:
    """The transfer report's, the training curves', the dashboard's and a registered model's JSON go through
    `paths.read_stage_json`, as the split files and evaluation metrics do: one error naming the file (and its stage)."""
    monkeypatch.chdir(tmp_path)
    path.parent.mkdir(parents=True)
    path.write_bytes(content)
    with pytest.raises(InputError) as info:
        read(path)
    assert str(info.value).startswith(f"{path}: {message}"), info.value
    assert stage is None or _rerun(stage) in str(info.value), info.value


def test_the_dashboard_refuses_field_measures_of_another_structure(tmp_path: Path) -> None:
    """A benchmark of reports/fields.json that is not a mapping of folds (an AttributeError in `make dashboard`)."""
    (tmp_path / "reports").mkdir()
    (tmp_path / "reports/fields.json").write_text('{"eth_ucy": [1]}')
    with pytest.raises(InputError, match=r"^reports/fields.json: eth_ucy is \[1\], not a mapping of folds to their field measures"):
        log_committed_field_measures(tmp_path, {}, [])


@pytest.mark.parametrize(("key", "value", "message"), [
    (("eval", "batch_size"), 0, "eval.batch_size: must be greater than or equal to 1, found 0"),  # a ValueError in range() before
    (("model", "social", "max_neighbours"), True, "model.social.max_neighbours: must be a valid integer, found True"),
    (("data", "eth_ucy", "limits", "max_speed_mps"), -1.0, "data.eth_ucy.limits.max_speed_mps: must be greater than 0, found -1.0"),
])  # fmt: skip
def test_a_registered_model_config_of_a_bad_value_is_refused(tmp_path: Path, key: tuple[str, ...], value: Any, message: str) -> None:
    """The config artifact's values follow params.yaml's rules (`mlflow_model.config_schema`): `register` writes it
    from a checked params.yaml, so only a hand edit reaches the load."""
    config = json.loads(json.dumps(prediction_config(read_params(REPO / "params.yaml"), "eth_ucy")))
    node = config
    for part in key[:-1]:
        node = node[part]
    node[key[-1]] = value
    path = tmp_path / "config.json"
    path.write_text(json.dumps(config))
    with pytest.raises(InputError, match="^config artifact: " + re.escape(message) + ": a damaged model"):
        read_model_config(path)


def test_a_registered_model_config_of_two_datasets_is_refused(tmp_path: Path) -> None:
    """Its networks are one dataset's (a ValueError, too many values to unpack, at the load before)."""
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"data": {"eth_ucy": {}, "sdd_raw": {}}}))
    with pytest.raises(InputError, match=r"^config artifact: 'data' holds 2 datasets \(eth_ucy, sdd_raw\), want the one dataset"):
        read_model_config(path)


def test_report_writes_nothing_before_every_metrics_file_is_read(tensors: dict, capsys) -> None:
    """Before: reports/eth_ucy.{md,json} were written, then the stage failed on the SDD fold's missing metrics."""
    for fold, run in tensors["evaluations"].items():
        if run["benchmark"] == "eth_ucy":
            Path(f"metrics/eth_ucy/{fold}.json").parent.mkdir(parents=True, exist_ok=True)
            Path(f"metrics/eth_ucy/{fold}.json").write_text(json.dumps({"cvm": {"ADE": 0.5, "FDE": 1.0, "targets": 3}}))
    sdd = next(fold for fold, run in tensors["evaluations"].items() if run["benchmark"] == "sdd")
    Path(f"metrics/sdd/{sdd}.json").unlink(missing_ok=True)
    _remove(Path("reports"))
    fails_with(capsys, lambda: run_stage(report.main, []), "is missing", f"metrics/sdd/{sdd}.json:")
    assert not Path("reports").exists()


# --- checkpoints (class 9): predict, evaluate and the MLflow model ---------------------------------

MODELS = Path("models/eth_ucy/eth")
ENV, SPEED, FULL = MODELS / "env.ckpt", MODELS / "speed.ckpt", MODELS / "finetuned" / "full.ckpt"


def _resave(path: Path, change: Callable[[dict], dict]) -> None:
    checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    torch.save(change(checkpoint), path)


def _copy_as(source: Path, path: Path, net: str) -> None:
    """``source`` copied to ``path`` with a provenance record that claims ``net``: only its weights tell."""
    shutil.copyfile(source, path)
    _resave(path, lambda c: c | {"provenance": c["provenance"] | {"net": net}})


def _cut_pickle(path: Path) -> None:
    """The archive rewritten whole, its ``data.pkl`` member cut to half (its zip directory intact)."""
    with zipfile.ZipFile(path) as archive:
        members = [(info, archive.read(info)) for info in archive.infolist()]
    with zipfile.ZipFile(path, "w") as archive:
        for info, data in members:
            archive.writestr(info, data[: len(data) // 2] if info.filename.endswith("/data.pkl") else data)


CHECKPOINT_CASES = [
    # (id, checkpoint, damage, message)
    ("truncated", ENV, truncate, "damaged checkpoint (PytorchStreamReader failed reading zip archive: failed finding central directory)"),
    ("not_zip", ENV, write_text, "not a PyTorch checkpoint (a zip archive)"),
    ("plain_pickle", ENV, lambda path: path.write_bytes(pickle.dumps(torch.load(path, weights_only=True))), "not a PyTorch checkpoint (a zip archive)"),
    ("no_state_dict", ENV, lambda path: _resave(path, lambda c: {"weights": c["state_dict"]}), "holds no state_dict of weights"),
    ("no_provenance", ENV, lambda path: _resave(path, lambda c: {k: v for k, v in c.items() if k != "provenance"}),
     "holds no provenance record (benchmark, fold, network, training data)"),
    ("another_network", SPEED, lambda path: shutil.copyfile(MODELS / "motion.ckpt", path),
     "is the motion checkpoint of eth_ucy fold 'eth', not a speed checkpoint: another network's checkpoint copied into place"),
    ("another_fold", SPEED, lambda path: _resave(path, lambda c: c | {"provenance": c["provenance"] | {"fold": "hotel"}}),
     "is the speed checkpoint of eth_ucy fold 'hotel' (trained on data "),
    ("another_networks_weights", SPEED, lambda path: _copy_as(MODELS / "motion.ckpt", path, "speed"), "does not hold the speed network's weights ("),
    ("another_dataset", SPEED, lambda path: _resave(path, lambda c: c | {"hyper_parameters": c["hyper_parameters"] | {"pred_len": 10}}),
     "was trained for pred_len 10 where this run has 12: a checkpoint of another dataset or of an older config"),
    ("another_variant", FULL, lambda path: shutil.copyfile(MODELS / "finetuned" / "no_social.ckpt", path),
     "holds the fine-tuned 'no_social' model, not the fine-tuned 'full' model"),
    ("stagewise_as_finetuned", FULL, lambda path: shutil.copyfile(ENV, path), "is the env checkpoint of eth_ucy fold 'eth', not a finetune checkpoint"),
    ("finetuned_without_modes", FULL, lambda path: _resave(path, lambda c: c | {"state_dict": {k: v for k, v in c["state_dict"].items() if not k.startswith("net.modes.")}}),
     "does not hold the modes network's weights ("),  # fine-tuned before model.modes.count was 20: refused, not run without modes
    # issue 37, the second hostile trial: accepted (no hyper_parameters), `damaged checkpoint ()` (a cut pickle)
    ("no_hyper_parameters", ENV, lambda path: _resave(path, lambda c: {k: v for k, v in c.items() if k != "hyper_parameters"}),
     "holds no hyper_parameters (the geometry_hw, obs_len, pred_len its networks were trained for): not a checkpoint of the training stages"),
    ("hyper_parameters_without_pred_len", SPEED, lambda path: _resave(path, lambda c: c | {"hyper_parameters": {k: v for k, v in c["hyper_parameters"].items() if k != "pred_len"}}),
     "its hyper_parameters lack pred_len (the geometry_hw, obs_len, pred_len its networks were trained for)"),
    ("pickle_cut_short", ENV, _cut_pickle, "damaged checkpoint (its data.pkl is cut short)"),
]  # fmt: skip


def _tracks() -> None:
    rows = synthetic.walkers(4, 12, 0, 10, seed=7)
    pd.DataFrame(rows, columns=["frame", "agent_id", "x", "y"]).to_csv("tracks.csv", index=False)


def _predict() -> None:
    _tracks()
    cli_main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "out/pred.parquet"])


def _evaluate() -> None:
    run_stage(evaluate.main, ["--benchmark", "eth_ucy", "--fold", "eth", "--dataset", "eth_ucy"])


def _load_mlflow_model(params: dict) -> None:
    """What `mlflow.pyfunc.load_model` runs on a registered fold: ``FoldModel.load_context`` over the
    model's artifacts (its networks folder holds the damaged checkpoint)."""
    artifacts = Path("artifacts")
    shutil.copytree(MODELS, artifacts / NETWORKS_ARTIFACT)
    (artifacts / "config.json").write_text(json.dumps(prediction_config(params, "eth_ucy")))
    scene = Path(params["data"]["eth_ucy"]["root"]) / "eth"
    context = mlflow.pyfunc.PythonModelContext(
        {CONFIG_ARTIFACT: str(artifacts / "config.json"), NETWORKS_ARTIFACT: str(artifacts / NETWORKS_ARTIFACT),
         IMAGE_ARTIFACT: str(scene / params["data"]["eth_ucy"]["image"]), HOMOGRAPHY_ARTIFACT: str(scene / params["data"]["eth_ucy"]["homography"])},
        {},
    )  # fmt: skip
    FoldModel().load_context(context)


@pytest.mark.parametrize(("checkpoint", "damage", "message"), [c[1:] for c in CHECKPOINT_CASES], ids=[c[0] for c in CHECKPOINT_CASES])
@pytest.mark.parametrize("reader", ["predict", "evaluate"])
def test_a_damaged_or_foreign_checkpoint_is_one_error_naming_its_stage(
    trained_fold: dict, capsys, reader: str, checkpoint: Path, damage: Callable[[Path], None], message: str
) -> None:  # fmt: skip
    damage(checkpoint)
    line = fails_with(capsys, _predict if reader == "predict" else _evaluate, message, f"{checkpoint}:")
    assert line.endswith(_rerun("finetune@eth" if checkpoint == FULL else "train@eth")), line
    assert not Path("out").exists() and not Path("metrics/eth_ucy/eth.json").exists(), "nothing written"


@pytest.mark.parametrize(("checkpoint", "damage", "message"), [c[1:] for c in CHECKPOINT_CASES], ids=[c[0] for c in CHECKPOINT_CASES])
def test_a_registered_model_with_a_damaged_checkpoint_is_one_error(trained_fold: dict, checkpoint: Path, damage: Callable[[Path], None], message: str) -> None:
    damage(checkpoint)
    with pytest.raises(InputError) as raised:
        _load_mlflow_model(trained_fold)
    assert str(raised.value).startswith(f"artifacts/{NETWORKS_ARTIFACT}/{checkpoint.relative_to(MODELS)}: ") and message in str(raised.value)
    assert str(raised.value).endswith("by `potential-field register`: register the fold again)"), raised.value


def _nan_weights(path: Path) -> None:
    _resave(path, lambda c: c | {"state_dict": {k: torch.full_like(v, float("nan")) if v.is_floating_point() else v for k, v in c["state_dict"].items()}})


def model_versions() -> list[tuple[str, str]]:
    """Every (model, version) of the MLflow registry, which the test files of one pytest process share."""
    return sorted((version.name, version.version) for version in mlflow.MlflowClient().search_model_versions())


NAN_CASES = [(ENV, "the env network holds "), (FULL, "the motion network holds ")]  # FULL: the first network it tunes


@pytest.mark.parametrize(("checkpoint", "message"), NAN_CASES, ids=["env", "finetuned_full"])
def test_a_checkpoint_of_nan_weights_is_refused_by_predict_evaluate_and_register(trained_fold: dict, capsys, checkpoint: Path, message: str) -> None:
    """Before: it loaded, and predict wrote every prediction NaN with exit code 0; `register` made a model
    version of it; `evaluate` read it without complaint. The check is in `models.build.load_network`, which
    every reader of a checkpoint goes through."""
    _nan_weights(checkpoint)
    for reader in (_predict, _evaluate):
        line = fails_with(capsys, reader, f"{message}", f"{checkpoint}:")
        assert "NaN or infinite weights: a damaged checkpoint" in line and line.endswith(_rerun("finetune@eth" if checkpoint == FULL else "train@eth"))
    assert not Path("out").exists() and not Path("metrics/eth_ucy/eth.json").exists(), "nothing written"
    before = model_versions()
    line = fails_with(capsys, lambda: cli_main(["register", "--fold", "eth"]), message, f"{checkpoint}:")
    assert model_versions() == before, "no model version registered"
    with pytest.raises(InputError, match=rf"^artifacts/{NETWORKS_ARTIFACT}/{checkpoint.relative_to(MODELS)}: {message}.*register the fold again\)$"):
        _load_mlflow_model(trained_fold)


def test_a_missing_finetuned_model_is_named_as_such(trained_fold: dict, capsys) -> None:
    """Before: `checkpoint of the motion network is missing`, the first network the fine-tuned model holds."""
    FULL.unlink()
    fails_with(capsys, _predict, f"checkpoint of the fine-tuned 'full' model is missing {_rerun('finetune@eth')}", f"{FULL}:")


def test_register_refuses_a_truncated_checkpoint(trained_fold: dict, capsys) -> None:
    """Before: `potential-field register` made a model version of it; the error came only when it was loaded."""
    truncate(ENV)
    before = model_versions()
    fails_with(capsys, lambda: cli_main(["register", "--fold", "eth"]), "damaged checkpoint (", f"{ENV}:")
    assert model_versions() == before, "no model version registered"


class OpensAFile:
    """A pickle that creates ``marker`` when it is unpickled: code a checkpoint must never run."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return open, (str(self.marker), "w")


def test_a_checkpoint_that_would_run_code_is_refused_without_running_it(trained_fold: dict, capsys, tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    pickle.loads(pickle.dumps(OpensAFile(marker))).close()  # the payload works: unpickling it runs open()
    assert marker.exists()
    marker.unlink()
    torch.save({"state_dict": {}, "hyper_parameters": OpensAFile(marker)}, ENV)  # inside a real checkpoint archive
    fails_with(capsys, _predict, "holds pickled objects other than weights (io.open), refused: checkpoints are read weights-only", f"{ENV}:")
    assert not marker.exists(), "the pickled call never ran"
    ENV.write_bytes(pickle.dumps({"state_dict": OpensAFile(marker)}))  # a bare pickle: refused before any unpickler sees it
    fails_with(capsys, _predict, "not a PyTorch checkpoint (a zip archive)", f"{ENV}:")
    assert not marker.exists(), "the pickled call never ran"
