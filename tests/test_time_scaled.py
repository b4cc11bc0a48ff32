"""Time-scaled copies (samples/time_scaled.py), the robustness check on them (evaluation/robustness.py)
and the time-scale augmentation of training (train.common.time_scales)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from potential_field.data.schema import trajectory_table
from potential_field.evaluation.evaluate import evaluate_split
from potential_field.evaluation.robustness import robustness_fold, robustness_markdown
from potential_field.samples.time_scaled import build_time_scaled, every_nth, time_scaled_file, training_copies
from potential_field.training.data import FieldDataModule
from potential_field.training.run import train_config


def _track(frames: list[int], xs: list[float], agent: int = 7) -> pa.Table:
    n = len(frames)
    xy = np.stack([np.asarray(xs, float), np.zeros(n)], axis=1)
    return trajectory_table(dataset="eth_ucy", scene="zara1", source_file="f.txt", frame=np.asarray(frames), t=np.asarray(frames) / 25.0,
                            agent_id=np.full(n, agent), xy=xy, uv=10 * xy, agent_type="Pedestrian")  # fmt: skip


def test_a_track_read_at_a_factor_moves_that_many_times_as_far_per_step() -> None:
    # Frames 100, 110, ... 140 at x = 0, 1, 2, 3, 4 m: 1 m a step of 10 frames.
    rows = _track([100, 110, 120, 130, 140], [0.0, 1.0, 2.0, 3.0, 4.0])
    fast = time_scaled_file(rows, 2.0, 10, 0.4)
    assert fast["frame"].to_pylist() == [100, 110, 120]  # steps 0, 2, 4 stored as consecutive steps
    assert fast["x"].to_pylist() == [0.0, 2.0, 4.0] and fast["u"].to_pylist() == [0.0, 20.0, 40.0]
    assert fast["t"].to_pylist() == pytest.approx([4.0, 4.4, 4.8])  # frame / frames_per_step * seconds_per_step
    slow = time_scaled_file(rows, 0.5, 10, 0.4)
    assert slow["x"].to_pylist() == pytest.approx([0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0])  # interpolated half steps
    assert slow["frame"].to_pylist() == list(range(100, 190, 10))
    same = time_scaled_file(rows, 1.0, 10, 0.4)
    assert same["x"].to_pylist() == rows["x"].to_pylist() and same["frame"].to_pylist() == rows["frame"].to_pylist()


def test_a_gap_in_a_track_is_not_bridged_by_the_resampling() -> None:
    rows = _track([100, 110, 130, 140], [0.0, 1.0, 3.0, 4.0])  # step 2 (frame 120) missing
    slow = time_scaled_file(rows, 0.5, 10, 0.4)
    assert slow["x"].to_pylist() == pytest.approx([0.0, 0.5, 1.0, 3.0, 3.5, 4.0])  # nothing between 1 m and 3 m


def test_every_nth_window_keeps_whole_windows_of_each_file() -> None:
    table = pa.table({"source_file": ["a", "a", "a", "a", "a", "b", "b"], "window_id": [0, 0, 1, 2, 2, 5, 9], "agent_id": [1, 2, 1, 1, 2, 1, 1]})
    kept = every_nth(table, 2)
    assert list(zip(kept["source_file"].to_pylist(), kept["window_id"].to_pylist(), strict=True)) == [("a", 0), ("a", 0), ("a", 2), ("a", 2), ("b", 5)]


def test_the_robustness_check_at_factor_one_is_the_normal_validation_number(trained_fold: dict) -> None:
    params = trained_fold
    params["robustness"] |= {"folds": ["eth"], "time_scales": [0.5, 1.0, 1.25, 4.0], "methods": ["cvm", "pf"], "every_nth_window": 1}
    report = robustness_fold(params, "eth", Path("data"), Path("models/eth_ucy/eth"), Path("work"))
    stored = evaluate_split(benchmark="eth_ucy", fold="eth", dataset="eth_ucy", split="val", params=params, data_root=Path("data"),
                            models_dir=Path("models/eth_ucy/eth"), methods=["cvm", "pf"], samplers={})  # fmt: skip
    assert report["1"]["methods"]["pf"] == {key: stored["pf"][key] for key in ("ADE", "FDE", "minADE_20", "minFDE_20")}
    assert report["1"]["methods"]["cvm"] == {"ADE": stored["cvm"]["ADE"], "FDE": stored["cvm"]["FDE"]}
    assert report["1"]["targets"] == stored["pf"]["targets"]
    # A faster read needs more of the recording per window: fewer windows at 1.25, more at 0.5.
    assert report["0.5"]["targets"] > report["1"]["targets"] > report["1.25"]["targets"] > 0
    assert report["0.5"]["median_observed_step_m"] < report["1"]["median_observed_step_m"]
    assert report["0.5"]["mean_observed_step_m"] < report["1"]["mean_observed_step_m"] < report["1.25"]["mean_observed_step_m"]
    assert report["4"] == {"median_observed_step_m": None, "mean_observed_step_m": None, "targets": 0, "methods": {}}  # 40-step tracks: no 20-step window at 4
    assert not Path("work/eth-x1.25").exists()  # each factor's copies are removed once scored
    table = robustness_markdown({"eth": report}, "Reproduce: `dvc repro robustness`.")
    assert "| eth | 0.5 |" in table and "| eth | 1 |" in table and table.count("\n| eth |") == 4
    assert "| eth | 4 | – | 0 | – | – | – |" in table


def test_time_scale_augmentation_adds_the_training_files_copies_and_keeps_validation(tensors: dict) -> None:
    params = tensors
    params["train"]["common"]["time_scales"] = [0.5]
    plain = FieldDataModule(dataset="eth_ucy", fold="eth", net="motion", data_root=Path("data"), cfg=train_config(params, "motion"))
    plain.setup()
    augmented = FieldDataModule(dataset="eth_ucy", fold="eth", net="motion", data_root=Path("data"), cfg=train_config(params, "motion"))
    roots = training_copies(dataset="eth_ucy", files=augmented.files["train"], factors=[0.5], params=params, data_root=Path("data"))
    assert training_copies(dataset="eth_ucy", files=augmented.files["train"], factors=[0.5], params=params, data_root=Path("data")) == roots  # built once
    augmented.add_time_scaled(roots)
    augmented.setup()
    copies = pq.read_table(roots[0] / "fields" / "eth_ucy" / "index.parquet")
    assert set(copies["source_file"].to_pylist()) <= set(augmented.files["train"])  # no val or test file is copied
    assert len(augmented.datasets["train"]) == len(plain.datasets["train"]) + copies.num_rows
    assert len(augmented.datasets["val"]) == len(plain.datasets["val"])
    n = len(plain.datasets["train"])
    batch = augmented.datasets["train"].__getitems__([n, 0, n + 1])  # a copy's rows, then a stored one, in the asked order
    stored = plain.datasets["train"].__getitems__([0])
    assert np.array_equal(batch["past_cells"][1].numpy(), stored["past_cells"][0].numpy())
    env = FieldDataModule(dataset="eth_ucy", fold="eth", net="env", data_root=Path("data"), cfg=train_config(params, "env"))
    env.add_time_scaled(roots)
    assert env.time_scaled_roots == []  # κ's pieces are paths: the same at any speed


def test_time_scaled_copies_are_read_like_the_stored_files(tensors: dict, tmp_path: Path) -> None:
    files = ["biwi_hotel_train.txt"]
    root = build_time_scaled(dataset="eth_ucy", files=files, factor=1.0, params=tensors, trajectories_path=Path("data/trajectories/eth_ucy.parquet"),
                             out_root=tmp_path / "x1")  # fmt: skip
    stored = pq.read_table("data/windows/eth_ucy.parquet", filters=[("source_file", "in", files)])
    assert pq.read_table(root / "windows" / "eth_ucy.parquet").equals(stored)
    for name in ("fields", "neighbours", "patches"):
        assert (root / name / "eth_ucy").is_dir()
