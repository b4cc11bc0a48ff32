"""Training on the tiny synthetic project: every network trains, checkpoints reload exactly, runs are
deterministic, and an interrupted run resumes from its last checkpoint."""

from __future__ import annotations

import json
from pathlib import Path

import lightning as L
import numpy as np
import pyarrow.parquet as pq
import pytest
import torch

from potential_field.data.schema import concat_sorted, trajectory_table
from potential_field.models.build import NETWORKS, UPSTREAM, load_network
from potential_field.training.data import FieldDataModule
from potential_field.training.data import stride_subset
from potential_field.training.modules import MODULES, along_track_ade, direction_rollout_ade, displacement_errors_m, straight_ahead
from potential_field.training.run import best_epoch, export_checkpoint, train_config, train_network, training_data_hash

TIMING = ("wall_seconds", "validation_seconds", "samples_per_second")  # the record's fields, apart from the results


def train(params: dict, net: str, fold: str = "eth", root: Path = Path("models")) -> dict:
    return train_network(
        net=net, benchmark="eth_ucy", dataset="eth_ucy", fold=fold, params=params, models_dir=root / fold,
        metrics_path=root / f"{fold}-{net}.json", record_path=root / "records" / f"{fold}-{net}.json",
        resume_dir=Path(".cache") / root.name / net, logger=False,
    )  # fmt: skip


def test_every_network_trains_in_order_and_writes_metrics(tensors: dict) -> None:
    for net in NETWORKS:
        metrics = train(tensors, net)
        # the per-epoch subset (train.common.val_epoch_samples) and the full-set scores of the final candidates
        assert set(metrics) == {"monitor", "best_val", "best_epoch", "epochs", "parameters", "train_samples", "val_samples", "history",
                                "val_epoch_samples", "final_scores", *TIMING}  # fmt: skip
        assert metrics["val_epoch_samples"] >= 1
        assert metrics["epochs"] == 2 and metrics["parameters"] > 1000
        assert 0 <= metrics["validation_seconds"] < metrics["wall_seconds"]  # rounded to 0.1 s: a tiny net's validation may round to 0
        history = metrics["history"]
        assert [entry["epoch"] for entry in history] == [0, 1] and all("train/loss" in e and "val/loss" in e for e in history)
        # the epochs are ranked on the subset (history); the kept one's score is on all val samples
        assert metrics["final_scores"][str(metrics["best_epoch"])] == metrics["best_val"]
        if net in ("motion", "speed", "social"):  # a single prediction rolled out: meters on the val files
            assert all(0 < e["val/ade_m"] < e["val/fde_m"] for e in history)
        assert torch.isfinite(torch.tensor(metrics["best_val"]))
        assert (Path("models/eth") / f"{net}.ckpt").is_file()
        # The results are the DVC metric; the timing, which differs on every run, is a record beside it.
        assert json.loads(Path(f"models/eth-{net}.json").read_text()) == {k: v for k, v in metrics.items() if k not in TIMING}
        assert json.loads(Path(f"models/records/eth-{net}.json").read_text()) == {k: metrics[k] for k in TIMING}
    assert not Path(".cache/models").exists() or not any(Path(".cache/models").iterdir()), "resume state removed"


def test_downstream_network_needs_its_upstream_checkpoints(tensors: dict) -> None:
    with pytest.raises(Exception, match="checkpoint of the env network is missing"):
        train(tensors, "motion")


def test_training_is_deterministic(tensors: dict) -> None:
    first = train(tensors, "inertial", root=Path("run_a"))
    second = train(tensors, "inertial", root=Path("run_b"))
    assert Path("run_a/eth-inertial.json").read_bytes() == Path("run_b/eth-inertial.json").read_bytes()
    assert {k: v for k, v in first.items() if k not in TIMING} == {k: v for k, v in second.items() if k not in TIMING}
    assert Path("run_a/eth/inertial.ckpt").read_bytes() == Path("run_b/eth/inertial.ckpt").read_bytes()


def test_a_stage_wise_checkpoint_does_not_depend_on_the_modes_count(tensors: dict) -> None:
    # The train stages do not declare model.modes (only fine-tuning trains the modes), so their bytes must not read it.
    train(tensors, "inertial", root=Path("run_a"))
    other = {**tensors, "model": {**tensors["model"], "modes": {**tensors["model"]["modes"], "count": tensors["model"]["modes"]["count"] + 3}}}
    train(other, "inertial", root=Path("run_b"))
    assert Path("run_a/eth/inertial.ckpt").read_bytes() == Path("run_b/eth/inertial.ckpt").read_bytes()
    assert "modes" not in torch.load("run_a/eth/inertial.ckpt", weights_only=False)["hyper_parameters"]["model_cfg"]


def test_exported_checkpoint_reproduces_the_network_exactly(tensors: dict, tmp_path: Path) -> None:
    cfg = train_config(tensors, "env")
    data = FieldDataModule(dataset="eth_ucy", fold="eth", net="env", data_root=Path("data"), cfg=cfg)
    module = MODULES["env"](tensors["model"], cfg, (64, 64), (24.0, 32.0), 8, 12, {})
    trainer = L.Trainer(max_steps=3, accelerator="cpu", logger=False, enable_checkpointing=False, enable_progress_bar=False, num_sanity_val_steps=0, limit_val_batches=0)
    trainer.fit(module, datamodule=data)
    trainer.save_checkpoint(tmp_path / "full.ckpt")
    provenance = {"benchmark": "eth_ucy", "dataset": "eth_ucy", "fold": "eth", "net": "env", "variant": "", "training_data": "0" * 64}
    export_checkpoint(tmp_path / "full.ckpt", tmp_path / "env.ckpt", provenance)
    loaded = load_network(tmp_path / "env.ckpt", "env", tensors["model"], (64, 64), 8, 12)
    images = torch.rand(4, 3, 64, 64)
    module.net.eval()
    assert torch.equal(loaded(images), module.net(images))
    assert UPSTREAM["social"] == ("env", "inertial", "motion", "speed")


class Interrupt(L.Callback):
    """Stops a run as the second epoch starts, as a kill would (epoch 0's last.ckpt is written)."""

    def on_train_epoch_start(self, trainer: L.Trainer, module: L.LightningModule) -> None:
        if trainer.current_epoch == 1:
            raise RuntimeError("interrupted")


def test_interrupted_training_resumes_and_matches_an_uninterrupted_run(tensors: dict, capsys) -> None:
    for net in ("env",):  # env: rotation jitter and the epoch sampler both must survive the resume
        whole = train(tensors, net, root=Path("whole"))
        with pytest.raises(RuntimeError, match="interrupted"):
            train_network(
                net=net, benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=tensors, models_dir=Path("cut/eth"),
                metrics_path=Path("cut/m.json"), record_path=Path("cut/r.json"), resume_dir=Path(".cache/cut") / net,
                logger=False, callbacks=[Interrupt()],
            )  # fmt: skip
        assert (Path(".cache/cut") / net / "last.ckpt").is_file() and not Path("cut/eth/env.ckpt").exists()
        resumed = train(tensors, net, root=Path("cut"))
        assert "resuming eth_ucy/eth/env from" in capsys.readouterr().out
        assert resumed["best_val"] == whole["best_val"] and resumed["epochs"] == whole["epochs"]
        assert resumed["history"] == whole["history"]  # epoch 0's entry came back from the checkpoint
        assert Path("cut/eth/env.ckpt").read_bytes() == Path("whole/eth/env.ckpt").read_bytes()


def _interrupted(params: dict, net: str, root: Path) -> None:
    """A run of ``net`` killed as its second epoch starts, its ``last.ckpt`` left in ``.cache/<root>/<net>``."""
    with pytest.raises(RuntimeError, match="interrupted"):
        train_network(
            net=net, benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=params, models_dir=root / "eth",
            metrics_path=None, record_path=None, resume_dir=Path(".cache") / root.name / net, logger=False, callbacks=[Interrupt()],
        )  # fmt: skip
    assert (Path(".cache") / root.name / net / "last.ckpt").is_file()


def test_a_changed_learning_rate_does_not_resume_and_equals_a_clean_run(tensors: dict, capsys) -> None:
    """Kill, change ``train.common.lr``, rerun: the old weights and optimizer (its learning rate) are
    dropped, and the result is that of a clean run with the new rate."""
    _interrupted(tensors, "inertial", Path("cut"))
    changed = json.loads(json.dumps(tensors))
    changed["train"]["common"]["lr"] = tensors["train"]["common"]["lr"] * 3
    capsys.readouterr()
    rerun = train(changed, "inertial", root=Path("cut"))
    out = capsys.readouterr().out
    assert "not resuming eth_ucy/eth/inertial: its config or input changed since the checkpoint" in out and "resuming eth_ucy/eth/inertial from" not in out
    clean = train(changed, "inertial", root=Path("clean"))
    assert {k: v for k, v in rerun.items() if k not in TIMING} == {k: v for k, v in clean.items() if k not in TIMING}
    assert Path("cut/eth/inertial.ckpt").read_bytes() == Path("clean/eth/inertial.ckpt").read_bytes()
    old_rate = train(tensors, "inertial", root=Path("old"))
    assert old_rate["history"] != clean["history"]  # the rate changes the run: a resumed one would not be the clean one


def test_changed_input_data_or_upstream_network_does_not_resume(tensors: dict, capsys) -> None:
    """New labels (a byte of a field shard) or a retrained upstream network make the checkpoint stale;
    an unchanged config and input resume it."""
    train(tensors, "env", root=Path("cut"))
    train(tensors, "inertial", root=Path("cut"))
    _interrupted(tensors, "motion", Path("cut"))
    capsys.readouterr()
    with pytest.raises(RuntimeError, match="interrupted"):  # unchanged: resumed (and killed again at its second epoch)
        train_network(net="motion", benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=tensors, models_dir=Path("cut/eth"),
                      metrics_path=None, record_path=None, resume_dir=Path(".cache/cut/motion"), logger=False, callbacks=[Interrupt()])  # fmt: skip
    assert "resuming eth_ucy/eth/motion from" in capsys.readouterr().out
    upstream = Path("cut/eth/inertial.ckpt")
    upstream.write_bytes(upstream.read_bytes() + b"\0")  # another inertial network (the loader ignores trailing bytes)
    with pytest.raises(RuntimeError, match="interrupted"):
        train_network(net="motion", benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=tensors, models_dir=Path("cut/eth"),
                      metrics_path=None, record_path=None, resume_dir=Path(".cache/cut/motion"), logger=False, callbacks=[Interrupt()])  # fmt: skip
    assert "not resuming eth_ucy/eth/motion: its config or input changed" in capsys.readouterr().out


def test_resume_key_follows_the_bytes_of_every_input_file(tmp_path: Path) -> None:
    """The key changes with one byte of a file in an input folder, not with the folder's location."""
    from potential_field.training.resume import resume_key

    for root in ("a", "b"):
        (tmp_path / root / "shard").mkdir(parents=True)
        (tmp_path / root / "shard" / "field.npy").write_bytes(b"\x00\x01")
        (tmp_path / root / "index.parquet").write_bytes(b"index")
    key = resume_key({"lr": 1e-3}, {"fields": tmp_path / "a"})
    assert key == resume_key({"lr": 1e-3}, {"fields": tmp_path / "b"})
    assert set(key["inputs"]["fields"]) == {"index.parquet", "shard/field.npy"}
    (tmp_path / "b" / "shard" / "field.npy").write_bytes(b"\x00\x02")
    assert key != resume_key({"lr": 1e-3}, {"fields": tmp_path / "b"})
    assert key != resume_key({"lr": 3e-3}, {"fields": tmp_path / "a"})


def test_the_fold_stage_trains_the_five_in_one_process_as_separate_runs_do(tensors: dict) -> None:
    """Stage `train@eth` (`pipeline.train --fold eth`: the five in one call) writes the checkpoints and
    training metrics byte-identical to one `--net` run per network, each reading the others' checkpoints."""
    import shutil

    import yaml

    from pipeline import train as stage

    Path("params.yaml").write_text(yaml.safe_dump(tensors, sort_keys=False))
    written = [Path(f"models/eth_ucy/eth/{net}.ckpt") for net in NETWORKS] + [Path(f"metrics/train/eth/{net}.json") for net in NETWORKS]
    for net in NETWORKS:
        stage.main(["--fold", "eth", "--net", net])
    separate = {str(path): path.read_bytes() for path in written}
    for folder in ("models", "metrics", "records"):
        shutil.rmtree(folder)
    stage.main(["--fold", "eth"])
    assert {str(path): path.read_bytes() for path in written} == separate
    assert all(set(json.loads(Path(f"records/train/eth/{net}.json").read_text())) == set(TIMING) for net in NETWORKS)


@pytest.mark.slow
def test_ddp_on_cpu_with_two_processes(tensors: dict) -> None:
    """`trainer=ddp`: two CPU processes (gloo) train one epoch; only rank zero writes the outputs."""
    import os
    import subprocess
    import sys

    import yaml

    tensors["trainer"] = {**tensors["trainer"], "accelerator": "cpu", "devices": 2, "strategy": "ddp"}
    tensors["train"]["budget"]["inertial"]["max_epochs"] = 1
    Path("params.yaml").write_text(yaml.safe_dump(tensors, sort_keys=False))
    done = subprocess.run(
        [sys.executable, "-m", "pipeline.train", "--net", "inertial", "--fold", "eth"],
        capture_output=True, text=True, timeout=600, env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])},
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "world_size=2" in done.stdout + done.stderr or "distributed_backend=gloo" in done.stdout + done.stderr
    metrics = json.loads(Path("metrics/train/eth/inertial.json").read_text())
    assert metrics["epochs"] == 1 and Path("models/eth_ucy/eth/inertial.ckpt").is_file()
    assert set(json.loads(Path("records/train/eth/inertial.json").read_text())) == {"wall_seconds", "validation_seconds", "samples_per_second"}


def test_rollout_selection_metrics_hand_case() -> None:
    direction = torch.zeros(1, 2, 16, 16)
    direction[:, 0] = 1.0  # +u everywhere
    start = torch.tensor([[5.0, 5.0]])
    truth = torch.tensor([[[6.0, 5.0], [8.0, 8.0]]])  # 0 then 3 cells from the rollout (6, 5), (8, 5)
    speeds = torch.tensor([[1.0, 2.0]])
    assert direction_rollout_ade(direction, speeds, start, truth).item() == pytest.approx(1.5)
    # Travel 1, 2 against 1, 3: along-track errors 0 and 1.
    assert along_track_ade(torch.tensor([[1.0, 1.0]]), speeds).item() == pytest.approx(0.5)


def test_rollout_ade_trains_the_direction_field_towards_the_truth() -> None:
    """The rollout term of the motion loss is differentiable in the field: a gradient step on a +u
    field, for a truth that turns downwards (+row), lowers the ADE by rotating the cells the rollout read."""
    direction = torch.zeros(1, 2, 16, 16)
    direction[:, 0] = 1.0
    direction.requires_grad_(True)
    start, speeds = torch.tensor([[5.0, 5.0]]), torch.tensor([[1.0, 1.0]])
    truth = torch.tensor([[[5.8, 5.6], [6.6, 6.2]]])
    ade = direction_rollout_ade(direction, speeds, start, truth)
    ade.backward()
    grad = direction.grad[0]
    assert grad[1, 5, 5] < 0, "the row component at the start cell is pushed up (towards the truth)"
    assert grad[:, 12:, :].abs().sum() == 0 and grad[:, :, 12:].abs().sum() == 0, "cells the rollout never read get none"
    with torch.no_grad():
        stepped = direction - 0.5 * direction.grad
    assert direction_rollout_ade(stepped, speeds, start, truth) < ade


def test_validation_subset_strides_over_every_file() -> None:
    assert stride_subset(10, 3) == [0, 3, 6, 9]  # stride 10 // 3 = 3: at least 3 samples
    assert stride_subset(5, 8000) == [0, 1, 2, 3, 4]  # fewer than asked: all of them
    assert len(stride_subset(20_001, 8000)) == 10_001  # stride 2


def test_best_epoch_is_the_first_lowest_monitored_value() -> None:
    history = [{"epoch": 0, "val/ade_m": 0.5}, {"epoch": 1, "val/ade_m": 0.4}, {"epoch": 2, "val/ade_m": 0.4}, {"epoch": 3}]
    assert best_epoch(history, "val/ade_m") == 1
    with pytest.raises(ValueError, match="val/fde_m"):
        best_epoch(history, "val/fde_m")


def test_displacement_errors_in_meters_hand_case() -> None:
    predicted = straight_ahead(torch.tensor([[12.0, 16.0]]), torch.tensor([[1.0, 2.0]]))  # (13, 16), (15, 16)
    assert predicted.tolist() == [[[13.0, 16.0], [15.0, 16.0]]]
    truth = torch.tensor([[[13.0, 17.0], [15.0, 20.0]]])  # 1 and 4 cells off
    errors = displacement_errors_m(predicted, truth, metres_per_cell=0.75)
    assert errors["ade_m"].item() == pytest.approx(2.5 * 0.75) and errors["fde_m"].item() == pytest.approx(3.0)


def test_the_social_network_trains_only_on_targets_with_a_neighbour(tensors: dict) -> None:
    """ρ's training and validation targets are those with a neighbour within r (F = 0 for the rest);
    the other networks and fine-tuning keep every target."""
    import pyarrow.parquet as pq

    index = pq.read_table("data/fields/eth_ucy/index.parquet").to_pandas()
    assert (index.neighbour_count == 0).any() and (index.neighbour_count > 0).any()  # the tiny data has both kinds
    sizes = {}
    for net in ("speed", "social", "finetune"):
        data = FieldDataModule(dataset="eth_ucy", fold="eth", net=net, data_root=Path("data"), cfg=train_config(tensors, net))
        data.setup()
        sizes[net] = {split: len(d) for split, d in data.datasets.items()}
        if net != "speed":
            batch = data.datasets["train"].__getitems__(list(range(len(data.datasets["train"]))))
            assert batch["neighbour_present"].any(dim=1).all() == (net == "social")
    assert sizes["finetune"] == sizes["speed"]
    assert all(sizes["social"][split] < sizes["speed"][split] for split in sizes["speed"])


def test_a_file_is_hashed_once_per_version_for_the_resume_keys(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # A fold's networks share their input files: the resume key hashes each version of a file once per
    # process, and a rewritten file (a new version: another inode or modification time) is hashed again.
    import hashlib
    import os

    from potential_field.training import resume

    reads: list[str] = []
    digest = hashlib.file_digest
    monkeypatch.setattr(resume.hashlib, "file_digest", lambda file, name: reads.append(file.name) or digest(file, name))
    shard = tmp_path / "shard.bin"
    shard.write_bytes(b"first")
    first = resume.file_sha256(shard)
    assert resume.file_sha256(shard) == first == hashlib.sha256(b"first").hexdigest() and len(reads) == 1
    stat = shard.stat()
    shard.write_bytes(b"other")  # the same size, rewritten in place
    os.utime(shard, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1))
    assert resume.file_sha256(shard) == hashlib.sha256(b"other").hexdigest() and len(reads) == 2


def test_the_validation_clock_sums_every_validation_loop(monkeypatch: pytest.MonkeyPatch) -> None:
    # Lightning's Timer keeps only a stage's last interval; the clock adds them up: 0.5 s + 1.25 s.
    from potential_field.training import run

    ticks = iter([10.0, 10.5, 20.0, 21.25])
    monkeypatch.setattr(run.time, "perf_counter", lambda: next(ticks))
    clock = run.ValidationClock()
    for _ in range(2):
        clock.on_validation_start(None, None)  # type: ignore[arg-type]
        clock.on_validation_end(None, None)  # type: ignore[arg-type]
    assert clock.seconds == 1.75


def _trajectories(path: Path, x_of_c: float = 0.0, x_of_a: float = 0.0, reverse: bool = True) -> None:
    """Three files a, b, c of two agents over three frames each, written in reverse order (or sorted)."""
    tables = []
    for name, shift in (("c", x_of_c), ("a", x_of_a), ("b", 0.0)):
        frame, agent = np.array([2, 1, 0, 2, 1, 0]), np.array([1, 1, 1, 0, 0, 0])
        xy = np.stack([frame + 10.0 * agent, agent + 0.0], axis=1)
        xy[0, 0] += shift
        tables.append(trajectory_table(dataset="d", scene=name, source_file=name, frame=frame, t=frame * 0.4, agent_id=agent, xy=xy, uv=xy, agent_type="Pedestrian"))
    pq.write_table(concat_sorted(tables)[::-1] if reverse else concat_sorted(tables), path)


def test_the_training_data_hash_reads_the_train_and_val_rows_only(tmp_path: Path) -> None:
    files = {"train": ["a"], "val": ["b"], "test": ["c"]}
    _trajectories(tmp_path / "t.parquet")
    first = training_data_hash(tmp_path / "t.parquet", files)
    assert len(first) == 64 and first == training_data_hash(tmp_path / "t.parquet", files)
    _trajectories(tmp_path / "t.parquet", reverse=False)  # the same rows in the table's order
    assert training_data_hash(tmp_path / "t.parquet", files) == first
    _trajectories(tmp_path / "t.parquet", x_of_c=0.5)  # a test file's row moves: not training data
    assert training_data_hash(tmp_path / "t.parquet", files) == first
    _trajectories(tmp_path / "t.parquet", x_of_a=1e-9)  # a training row moves by a nanometre
    assert training_data_hash(tmp_path / "t.parquet", files) != first
    _trajectories(tmp_path / "t.parquet")
    assert training_data_hash(tmp_path / "t.parquet", {"train": ["a"], "val": ["c"]}) != first


def test_a_checkpoint_records_whose_networks_it_holds(trained_fold: dict) -> None:
    files = FieldDataModule(dataset="eth_ucy", fold="eth", net="env", data_root=Path("data"), cfg=train_config(trained_fold, "env")).files
    data = training_data_hash(Path("data/trajectories/eth_ucy.parquet"), files)
    for path, net, variant in (("env.ckpt", "env", ""), ("speed.ckpt", "speed", ""), ("finetuned/no_social.ckpt", "finetune", "no_social")):
        record = torch.load(Path("models/eth_ucy/eth") / path, map_location="cpu", weights_only=True)["provenance"]
        assert record == {"benchmark": "eth_ucy", "dataset": "eth_ucy", "fold": "eth", "net": net, "variant": variant, "training_data": data}


@pytest.mark.parametrize("planted", ["pickled_code", "cut_short"])
def test_a_resume_checkpoint_that_does_not_read_weights_only_is_not_resumed(tensors: dict, capsys, planted: str) -> None:
    """A ``last.ckpt`` under a matching key that holds pickled code (here an object whose unpickling would
    write a file), or whose archive is cut short, is neither unpickled nor resumed: the run starts again
    and equals a clean run."""
    clean = train(tensors, "env", root=Path("clean"))
    _interrupted(tensors, "env", Path("planted"))
    checkpoint = Path(".cache/planted/env/last.ckpt")
    if planted == "pickled_code":
        torch.save({"state_dict": {}, "payload": _Planted()}, checkpoint)
    else:
        checkpoint.write_bytes(checkpoint.read_bytes()[:1000])
    resumed = train(tensors, "env", root=Path("planted"))
    assert "not resuming eth_ucy/eth/env: .cache/planted/env/last.ckpt does not read weights-only" in capsys.readouterr().out
    assert not Path("unpickled").exists()
    assert resumed["history"] == clean["history"]
    assert Path("planted/eth/env.ckpt").read_bytes() == Path("clean/eth/env.ckpt").read_bytes()


class _Planted:
    """An object whose unpickling runs code: it writes the file ``unpickled``."""

    def __reduce__(self) -> tuple:
        return (Path.write_text, (Path("unpickled"), "ran"))
