"""Test rows new to the networks: agent-step hashes, the fold and transfer-pair refusals, and
``train.held_out_val`` checked against the split file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from conftest import REPO, compose_params
from pipeline import ingest as ingest_stage
from potential_field.config import run_stage
from potential_field.data.ingest import ingest
from potential_field.data.overlap import check_transfer_pair
from potential_field.data.row_hashes import ROW_HASH_SCHEMA, hashes_of, read_row_hashes, row_hashes, rows_path
from potential_field.data.schema import trajectory_table
from potential_field.errors import InputError
from potential_field.evaluation.transfer import transfer_stage
from potential_field.samples.folds import fold_files

ETH_TRAIN = Path("data/raw/eth_ucy/sgan_splits/eth/train/biwi_hotel_train.txt")
ETH_TEST = Path("data/raw/eth_ucy/sgan_splits/eth/test/biwi_eth.txt")


def _table(source_file: str, frame: list[int], agent_id: list[int], xy: list[tuple[float, float]]) -> pa.Table:
    n = len(frame)
    return trajectory_table(dataset="d", scene="s", source_file=source_file, frame=np.array(frame), t=np.zeros(n),
                            agent_id=np.array(agent_id), xy=np.array(xy, float), uv=np.zeros((n, 2)), agent_type="Pedestrian")  # fmt: skip


WALK = dict(frame=[0, 10, 20, 0, 10, 0, 30], agent_id=[1, 1, 1, 2, 2, 3, 3],
            xy=[(0.0, 0.0), (0.5, 0.0), (1.0, 0.2), (3.0, 3.0), (3.0, 3.0), (5.0, 5.0), (5.5, 5.0)])  # fmt: skip


def test_a_key_per_moving_step_whatever_the_names_ids_and_frames() -> None:
    """Agent 1 walks two steps (two keys); agent 2 stands still (none); agent 3's rows are three steps
    apart (no step, none). A copy under another file name, other agent ids, frames counted from another
    origin and positions moved by less than half a millimetre has the same keys; a millimetre apart, not."""
    keys = row_hashes(_table("a.txt", **WALK), frames_per_step=10)
    assert keys.schema.equals(ROW_HASH_SCHEMA) and keys.num_rows == 2
    assert keys["source_file"].to_pylist() == ["a.txt", "a.txt"]
    copy = _table("rec/tracks.csv", [f // 10 + 7 for f in WALK["frame"]], [a + 40 for a in WALK["agent_id"]],
                  [(x + 4e-4, y - 4e-4) for x, y in WALK["xy"]])  # fmt: skip
    copied = row_hashes(copy, frames_per_step=1)
    assert sorted(copied["row_hash"].to_pylist()) == sorted(keys["row_hash"].to_pylist())
    moved = _table("a.txt", WALK["frame"], WALK["agent_id"], [(x + 1e-3, y) for x, y in WALK["xy"]])
    assert set(row_hashes(moved, 10)["row_hash"].to_pylist()).isdisjoint(keys["row_hash"].to_pylist())
    assert row_hashes(_table("a.txt", **WALK), 10).equals(keys)  # deterministic


def test_ingest_refuses_a_fold_testing_on_rows_it_trains_on(tiny_project: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The eth fold's test file, renamed agents and shifted frames, appended to its train file: ingest
    stops with one line naming the fold and both files, and writes nothing."""
    rows = np.loadtxt(ETH_TEST)
    rows[:, 0] += 100000  # after the train file's frames
    rows[:, 1] += 500
    with ETH_TRAIN.open("a") as handle:
        handle.write("".join(f"{f:.1f}\t{a:.1f}\t{x:.4f}\t{y:.4f}\n" for f, a, x, y in rows))
    with pytest.raises(SystemExit) as exit_info:
        run_stage(ingest_stage.main, ["--dataset", "eth_ucy"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("error: data/trajectories/eth_ucy_splits.json: a fold would test on rows its networks train on: fold 'eth': biwi_eth.txt shares ")
    assert err.rstrip().endswith("agent steps with biwi_hotel_train.txt")
    assert not any(Path("data/trajectories").glob("eth_ucy*"))


def test_the_clean_synthetic_folds_pass_and_their_hashes_are_written(tiny_project: Path) -> None:
    run_stage(ingest_stage.main, ["--dataset", "eth_ucy"])
    hashes = read_row_hashes(rows_path(Path("data/trajectories"), "eth_ucy"))
    table = pq.read_table("data/trajectories/eth_ucy.parquet")
    assert set(hashes["source_file"].to_pylist()) == set(table["source_file"].to_pylist())
    assert 0 < hashes.num_rows < table.num_rows  # every walker's last row has no step


@pytest.fixture(scope="module")
def real_trajectories(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The bundled ETH/UCY and the Zara example dataset, ingested (a few seconds)."""
    params = compose_params(["data=[default,zara_generic]"])
    out = tmp_path_factory.mktemp("real_rows")
    for name in ("eth_ucy", "zara_generic"):
        cfg = params["data"][name] | {"root": str(REPO / params["data"][name]["root"])}
        ingest(name, cfg, out)
    return out


def _pair(train: str, train_dataset: str, test: str, test_dataset: str) -> dict:
    return {"train": train, "train_dataset": train_dataset, "test": test, "test_dataset": test_dataset}


def test_zara_generic_holds_the_eth_folds_training_rows(real_trajectories: Path) -> None:
    """zara_generic's test recording zara01 is ETH/UCY's crowds_zara01 at 25 fps, renamed, resampled and
    written with 6 decimals: the eth fold trains on part of it, so eth-to-zara_generic is refused. The zara1
    fold leaves crowds_zara01 for its test, so the smoke profile's two pairs pass, as do the bundled folds."""
    with pytest.raises(InputError) as refused:
        check_transfer_pair("eth-to-zara_generic", _pair("eth", "eth_ucy", "zara_generic", "zara_generic"), "test", real_trajectories)
    message = str(refused.value)
    assert message.startswith("transfer.pairs.eth-to-zara_generic: zara_generic fold 'zara_generic' would be tested on rows that eth_ucy fold 'eth' trains on: ")
    shared, total = (int(n) for n in message.split("zara01/tracks.csv shares ")[1].split(" agent steps")[0].split(" of its "))
    eth_rows = read_row_hashes(rows_path(real_trajectories, "eth_ucy"))
    assert total == len(hashes_of(eth_rows, ["crowds_zara01.txt"]))  # the same recording, the same steps
    learned = len(hashes_of(eth_rows, ["crowds_zara01_train.txt", "crowds_zara01_val.txt"]))
    assert 0.99 * learned <= shared <= learned  # a few keys lost to the CSV's 6 decimals, none gained
    assert "with crowds_zara01_train.txt, crowds_zara01_val.txt" in message
    check_transfer_pair("zara1-to-zara_generic", _pair("zara1", "eth_ucy", "zara_generic", "zara_generic"), "test", real_trajectories)
    check_transfer_pair("zara_generic-to-zara1", _pair("zara_generic", "zara_generic", "zara1", "eth_ucy"), "test", real_trajectories)
    with pytest.raises(InputError, match=r"crowds_zara02\.txt shares 8990 of its 8990 agent steps with zara02/tracks\.parquet"):
        check_transfer_pair("zara_generic-to-zara2", _pair("zara_generic", "zara_generic", "zara2", "eth_ucy"), "test", real_trajectories)


def test_the_transfer_stage_checks_before_it_evaluates(real_trajectories: Path, tmp_path: Path, tiny_params: dict) -> None:
    """transfer@<pair> stops on the overlap before it reads any model (there is none here)."""
    params = json.loads(json.dumps(tiny_params))
    params["transfer"]["pairs"] = {"eth-to-zara_generic": _pair("eth", "eth_ucy", "zara_generic", "zara_generic")
                                   | {"train_benchmark": "eth_ucy", "test_benchmark": "generic"}}  # fmt: skip
    params["eval"]["benchmarks"]["generic"] = {"split": "test"}
    (tmp_path / "trajectories").symlink_to(real_trajectories)
    with pytest.raises(InputError, match=r"^transfer\.pairs\.eth-to-zara_generic: .*zara01/tracks\.csv shares"):
        transfer_stage("eth-to-zara_generic", params, tmp_path, tmp_path / "models", tmp_path / "out.json")


def test_missing_or_foreign_row_hashes_name_the_file(tmp_path: Path) -> None:
    trajectories = tmp_path / "data" / "trajectories"
    rerun = r" \(written by stage ingest@x; rerun it: dvc repro ingest@x\)$"
    with pytest.raises(InputError, match=r"x_rows\.parquet: is missing" + rerun):
        read_row_hashes(trajectories / "x_rows.parquet")
    trajectories.mkdir(parents=True)
    pq.write_table(pa.table({"source_file": ["a"]}), trajectories / "x_rows.parquet")
    with pytest.raises(InputError, match=r"x_rows\.parquet: lacks the column\(s\) row_hash \(found: source_file\)" + rerun):
        read_row_hashes(trajectories / "x_rows.parquet")


def _splits(tmp_path: Path, fold: dict) -> Path:
    path = tmp_path / "sdd_trajnet_splits.json"
    path.write_text(json.dumps({"trajnet": fold}))
    return path


def test_held_out_val_names_train_files_of_a_fold_without_val(tmp_path: Path) -> None:
    key = "train.held_out_val.sdd_trajnet"
    path = _splits(tmp_path, {"train": ["train/a.txt", "train/b.txt"], "test": ["test/c.txt"]})
    assert fold_files(path, "trajnet", ["train/b.txt"], key) == {"train": ["train/a.txt"], "val": ["train/b.txt"]}
    for wrong in ("train/typo.txt", "test/c.txt"):
        with pytest.raises(InputError) as refused:
            fold_files(path, "trajnet", ["train/b.txt", wrong], key)
        assert str(refused.value) == f"{key}: {wrong!r} not a train file of fold 'trajnet' in {path}"
    with_val = _splits(tmp_path, {"train": ["train/a.txt", "train/b.txt"], "val": ["val/d.txt"], "test": ["test/c.txt"]})
    with pytest.raises(InputError, match=rf"^{key}: fold 'trajnet' has val files of its own in .*; held_out_val is for folds without$"):
        fold_files(with_val, "trajnet", ["train/b.txt"], key)
    assert fold_files(with_val, "trajnet", [], key) == {"train": ["train/a.txt", "train/b.txt"], "val": ["val/d.txt"]}
