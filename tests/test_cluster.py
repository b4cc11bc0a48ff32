"""Beyond one machine, tested on this one: a submitit sweep, two-process DDP through torchrun, a shared
MLflow server (docs/cluster.md says what these do not cover)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
import yaml

from conftest import REPO
from potential_field.models.build import NETWORKS


SLOW_RANK_ZERO_TRAIN = '''"""`python -m pipeline.train`, with each checkpoint export (rank zero's only) a second late."""
import runpy
import time

import potential_field.training.run as run

export = run.export_checkpoint


def late_export(*args, **kwargs):
    time.sleep(1.0)
    return export(*args, **kwargs)


run.export_checkpoint = late_export
runpy.run_module("pipeline.train", run_name="__main__")
'''


def _environment(**extra: str) -> dict[str, str]:
    """The test's environment for a child process: the repository importable, one thread per process."""
    return {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1", **extra}


def _validate(checkpoint: Path | None, params: dict, net: str = "inertial") -> dict[str, float]:
    """The validation numbers of an exported checkpoint (None: the untrained network), over the fold's
    whole validation subset in one process (a DDP run logs the mean of its ranks' shares, each normalised
    by its own batch statistics, so its logged number is not one process's)."""
    import lightning as L
    import torch

    from potential_field.geometry.frames import geometry_of
    from potential_field.training.data import FieldDataModule
    from potential_field.training.modules import MODULES
    from potential_field.training.run import train_config

    L.seed_everything(0)
    cfg, windows, geometry = train_config(params, net), params["windows"]["eth_ucy"], geometry_of(params["fields"]["eth_ucy"])
    module = MODULES[net](params["model"], cfg, geometry.hw, geometry.agent_col_row, int(windows["obs_len"]), int(windows["pred_len"]),
                          None, geometry.metres_per_cell)  # fmt: skip
    if checkpoint is not None:
        module.load_state_dict(torch.load(checkpoint, map_location="cpu", weights_only=True)["state_dict"])
    data = FieldDataModule(dataset="eth_ucy", fold="eth", net=net, data_root=Path("data"), cfg=cfg, held_out_val=params["train"]["held_out_val"].get("eth_ucy", []))
    trainer = L.Trainer(accelerator="cpu", devices=1, logger=False, enable_progress_bar=False, enable_model_summary=False)
    return {key: float(value) for key, value in trainer.validate(module, datamodule=data, verbose=False)[0].items()}


@pytest.mark.slow
def test_torchrun_two_process_ddp_matches_one_process_on_the_same_samples(tensors: dict, tmp_path: Path) -> None:
    """`torchrun --nproc_per_node=2 -m pipeline.train --fold eth` with `trainer=ddp` on CPU (gloo): Lightning
    takes its world from torchrun's environment (TorchElasticEnvironment), the fold's five networks train
    one after the other in the same two processes (stage `train@<fold>`), the other rank waits for each
    checkpoint rank zero writes before the next network loads it, and the inertial one validates like a
    one-process run over the same samples."""
    # Lightning swaps the project's EpochSampler for a DistributedSamplerWrapper (use_distributed_sampler):
    # each epoch's draw (seeded by seed and epoch, forwarded by set_epoch) is dealt out to the ranks, rank r
    # taking every second index from r. A step of 2 ranks x 8 samples is then the one-process step of
    # batch 16 over the same 16 samples, and DDP's averaged gradient is that batch's mean-loss gradient.
    budget = {"max_epochs": 1, "train_samples_per_epoch": 64, "val_samples": 16}
    for net in NETWORKS:
        tensors["train"]["budget"][net] = budget
    tensors["trainer"] = {**tensors["trainer"], "accelerator": "cpu", "devices": 2, "num_nodes": 1, "strategy": "ddp"}
    Path("params.yaml").write_text(yaml.safe_dump(tensors, sort_keys=False))
    # torchrun starts both ranks at once on a new SQLite file: only rank zero opens the MLflow store
    # (training/run.py), so no two processes run its schema migration at once.
    # The fold's next network loads the checkpoint rank zero has just exported (UPSTREAM): rank zero here
    # waits a second before each export, so a rank that went on without waiting for it fails every time
    # (it did once in CI, exit 2 on a missing checkpoint), not only when the file system is slow.
    launcher = tmp_path / "slow_rank_zero_train.py"
    launcher.write_text(SLOW_RANK_ZERO_TRAIN)
    torchrun = Path(sys.executable).with_name("torchrun")
    start = time.perf_counter()
    done = subprocess.run(
        [str(torchrun), "--standalone", "--nproc_per_node=2", str(launcher), "--fold", "eth"],
        capture_output=True, text=True, timeout=600, env=_environment(),
    )  # fmt: skip
    print(f"torchrun 2-process DDP: {time.perf_counter() - start:.1f} s")
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert done.returncode == 0, "\n".join(errors) + "\n" + done.stdout[-3000:] + done.stderr[-6000:]
    assert "world_size=2" in done.stdout + done.stderr or "distributed_backend=gloo" in done.stdout + done.stderr
    for net in NETWORKS:
        assert json.loads(Path(f"metrics/train/eth/{net}.json").read_text())["epochs"] == 1 and Path(f"models/eth_ucy/eth/{net}.ckpt").is_file()
    ddp_checkpoint = Path("models/eth_ucy/eth/inertial.ckpt")  # φ reads no other network: comparable alone
    metrics = json.loads(Path("metrics/train/eth/inertial.json").read_text())

    from potential_field.training.run import train_network

    common = {**tensors["train"]["common"], "batch_size": 2 * tensors["train"]["common"]["batch_size"]}
    single = {**tensors, "trainer": {**tensors["trainer"], "devices": 1, "strategy": "auto"}, "train": {**tensors["train"], "common": common}}
    start = time.perf_counter()
    train_network(net="inertial", benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=single, models_dir=tmp_path / "single",
                  metrics_path=None, record_path=None, resume_dir=tmp_path / "resume", logger=False)  # fmt: skip
    print(f"one process: {time.perf_counter() - start:.1f} s")
    ddp, one, untrained = (_validate(path, single)["val/loss"] for path in (ddp_checkpoint, tmp_path / "single" / "inertial.ckpt", None))
    print(f"val/loss over the whole validation subset: DDP {ddp:.6f}, one process {one:.6f}, untrained {untrained:.6f}; "
          f"DDP's logged mean over its ranks {metrics['best_val']}")  # fmt: skip
    # Not bitwise equal: the networks use BatchNorm, and DDP normalises each rank's 8 samples by their own
    # statistics (no SyncBatchNorm: trainer has no sync_batchnorm key), while one process normalises all
    # 16; DDP also broadcasts rank zero's running statistics, so the checkpoint holds those of its shard.
    # The gradient all-reduce adds float rounding (~1e-7). Measured here: 5.9e-5 relative after 4 steps
    # (9.308580 against 9.308027); 2.5e-4 allows 4 times that and is still 10 times smaller than what the
    # 4 steps moved the number (0.034 from the untrained 9.342): two barely trained networks do not pass.
    tolerance = 2.5e-4
    assert ddp == pytest.approx(one, rel=tolerance)
    assert abs(one - untrained) > 10 * tolerance * one


def _sweep_runs(db: Path) -> tuple[object, object]:
    """The parent and the child runs of the ``sweeps`` experiment in ``db``."""
    import mlflow

    mlflow.set_tracking_uri(f"sqlite:///{db}")
    runs = mlflow.search_runs(experiment_names=["sweeps"])
    return runs[runs["tags.mlflow.parentRunId"].isna()], runs[runs["tags.mlflow.parentRunId"].notna()]


@pytest.mark.filterwarnings("ignore:.*is validated against ConfigStore schema with the same name")
def test_slurm_launcher_config_carries_the_cluster_settings() -> None:
    """`hydra/launcher=submitit_slurm` is the plugin's SLURM launcher with the project's partition, GPUs per
    task, time limit and memory, each overridable; `submitit_local` the local one. Both entry points compose."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        slurm = compose(config_name="train_sweep", overrides=["hydra/launcher=submitit_slurm", "hydra.launcher.partition=a100"],
                        return_hydra_config=True).hydra.launcher  # fmt: skip
        local = compose(config_name="sweep", overrides=["hydra/launcher=submitit_local"], return_hydra_config=True).hydra.launcher
    assert slurm._target_.endswith("SlurmLauncher") and local._target_.endswith("LocalLauncher")
    assert (slurm.partition, slurm.gpus_per_task, slurm.timeout_min, slurm.mem_gb) == ("a100", 1, 240, 64)
    assert local.gpus_per_node == 0


@pytest.mark.slow
def test_ablation_sweep_with_submitit_local_logs_parent_and_children(trained_fold: dict) -> None:
    """pipeline/sweep.py through `hydra/launcher=submitit_local`: two jobs as submitit subprocesses, both
    results written, both MLflow children of the sweep's parent run."""
    Path("params.yaml").write_text(yaml.safe_dump(trained_fold, sort_keys=False))
    db = Path.cwd() / "sweep_mlflow.db"
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, str(REPO / "pipeline" / "sweep.py"), "--multirun", "switch=full,no_social", "fold=eth", "hydra/launcher=submitit_local"],
        capture_output=True, text=True, timeout=600, env=_environment(MLFLOW_TRACKING_URI=f"sqlite:///{db}"),
    )  # fmt: skip
    print(f"submitit_local ablation sweep, 2 jobs: {time.perf_counter() - start:.1f} s")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert len([p for p in Path("outputs/sweeps").glob("*/.submitit/*") if p.name.isdigit()]) == 2  # submitit ran them: a folder per job id
    metrics = [json.loads(path.read_text()) for path in sorted(Path("outputs/sweeps").glob("*/*/metrics.json"))]
    assert len(metrics) == 2 and all(m["ADE"] > 0 for m in metrics)
    parents, children = _sweep_runs(db)
    assert len(parents) == 1 and len(children) == 2 and set(children["tags.mlflow.parentRunId"]) == set(parents.run_id)
    assert set(children["tags.switch"]) == {"full", "no_social"} and children["metrics.val/ADE"].notna().all()
    assert sorted(children["metrics.val/ADE"]) == sorted(m["ADE"] for m in metrics)


@pytest.mark.slow
def test_training_sweep_with_submitit_local_retrains_and_evaluates(trained_fold: dict) -> None:
    """pipeline/train_sweep.py through `submitit_local`: two learning rates, each job retrains the inertial
    network into its own folder and evaluates the stage-wise model with it; models/ is left as it was."""
    Path("params.yaml").write_text(yaml.safe_dump(trained_fold, sort_keys=False))
    kept = Path("models/eth_ucy/eth/inertial.ckpt").read_bytes()
    db = Path.cwd() / "sweep_mlflow.db"
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, str(REPO / "pipeline" / "train_sweep.py"), "--multirun", "fold=eth", "train.common.lr=1e-3,3e-2",
         "train_sweep.nets=[inertial]", "train_sweep.methods=[pf_stagewise]", "hydra/launcher=submitit_local"],
        capture_output=True, text=True, timeout=600, env=_environment(MLFLOW_TRACKING_URI=f"sqlite:///{db}"),
    )  # fmt: skip
    print(f"submitit_local training sweep, 2 jobs: {time.perf_counter() - start:.1f} s")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    jobs = sorted(p for p in Path("outputs/train_sweeps").glob("*/*-eth") if p.is_dir())
    assert len(jobs) == 2
    checkpoints = [(job / "models" / "inertial.ckpt").read_bytes() for job in jobs]
    assert checkpoints[0] != checkpoints[1] and kept not in checkpoints  # each job trained its own network
    assert Path("models/eth_ucy/eth/inertial.ckpt").read_bytes() == kept
    metrics = [json.loads((job / "metrics.json").read_text())["pf_stagewise"]["ADE"] for job in jobs]
    assert metrics[0] > 0 and metrics[1] > 0
    parents, children = _sweep_runs(db)
    assert len(parents) == 1 and len(children) == 2 and set(children["tags.mlflow.parentRunId"]) == set(parents.run_id)
    assert {tag.split()[1] for tag in children["tags.overrides"]} == {"train.common.lr=0.001", "train.common.lr=0.03"}  # as Hydra writes them
    assert set(children["tags.method"]) == {"pf_stagewise"} and children["metrics.train/inertial/best_val"].notna().all()
    assert sorted(children["metrics.val/ADE"]) == sorted(metrics)


def test_training_sweep_rejects_an_unknown_network(tmp_path: Path) -> None:
    """A misspelt `train_sweep.nets` entry stops the job before it copies or trains anything."""
    from potential_field.errors import InputError
    from potential_field.training_sweep import run_training_job

    with pytest.raises(InputError, match=r"train_sweep.nets: unknown network\(s\) bogus \(known: env, inertial"):
        run_training_job({}, "eth", ["inertial", "bogus"], ["cvm"], "", tmp_path / "job", None)
    assert not (tmp_path / "job").exists()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


LOG_RUNS = """
import sys
from potential_field.tracking import log_run
for i in range(int(sys.argv[2])):
    log_run("shared", f"{sys.argv[1]}/{i}", {"writer": sys.argv[1]}, {"i": i}, {"test/ADE": 0.1 * i})
"""


@pytest.mark.slow
def test_two_processes_log_to_a_shared_mlflow_server(tmp_path: Path) -> None:
    """`mlflow server` on 127.0.0.1 with its own SQLite backend: two processes log through the project's
    helpers at once, with only MLFLOW_TRACKING_URI set; every run arrives in the server's backend."""
    import mlflow

    port, per_writer = _free_port(), 5
    uri = f"http://127.0.0.1:{port}"
    server = subprocess.Popen(
        [str(Path(sys.executable).with_name("mlflow")), "server", "--backend-store-uri", f"sqlite:///{tmp_path / 'server.db'}",
         "--artifacts-destination", str(tmp_path / "artifacts"), "--host", "127.0.0.1", "--port", str(port), "--workers", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_environment(), cwd=tmp_path, start_new_session=True,
    )  # fmt: skip
    try:
        start = time.perf_counter()
        while True:
            try:
                with urllib.request.urlopen(f"{uri}/health", timeout=2) as answer:
                    assert answer.read().strip() == b"OK"
                    break
            except OSError:
                assert server.poll() is None and time.perf_counter() - start < 120, "the server did not start"
                time.sleep(0.5)
        print(f"mlflow server up after {time.perf_counter() - start:.1f} s")
        # Both writers create and tag the new experiment at once: MLflow keeps one of two creations, and
        # tracking.use_experiment accepts the kind tag the other process set first.
        writers = [
            subprocess.Popen([sys.executable, "-c", LOG_RUNS, name, str(per_writer)], env=_environment(MLFLOW_TRACKING_URI=uri), cwd=tmp_path,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
            for name in ("a", "b")
        ]
        for writer in writers:
            _, err = writer.communicate(timeout=300)
            assert writer.returncode == 0, err[-3000:]
        print(f"two writers done after {time.perf_counter() - start:.1f} s")
        mlflow.set_tracking_uri(uri)
        runs = mlflow.search_runs(experiment_names=["shared"])
        assert sorted(runs["tags.mlflow.runName"]) == sorted(f"{w}/{i}" for w in "ab" for i in range(per_writer))
        assert (runs.status == "FINISHED").all() and runs["metrics.test/ADE"].notna().all()
        assert not (tmp_path / "mlflow.db").exists()  # nothing fell back to a local SQLite file
    finally:
        server.terminate()
        server.wait(timeout=60)
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'server.db'}")  # the server's own backend holds them
    assert len(mlflow.search_runs(experiment_names=["shared"])) == 2 * per_writer
