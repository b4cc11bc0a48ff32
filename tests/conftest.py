"""Shared fixtures: a tiny project (synthetic data/raw + params.yaml composed from conf/)."""

from __future__ import annotations

import json
import os
import shutil
import signal
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import synthetic
from pipeline import ingest, label, neighbours, patches, windows
from potential_field.config import run_stage
from potential_field.models.build import NETWORKS
from potential_field.training.run import train_network

REPO = Path(__file__).resolve().parents[1]

# The files that take minutes (the whole tiny DAG through DVC), collected first. The Makefile runs
# pytest-xdist with `--dist loadfile --no-loadscope-reorder`, which hands the files to the workers in
# collection order; its default order (most tests first) started the one-test DAG file last, so one
# worker ran it alone while the other sat idle (BENCHMARKS.md, Tests).
LONGEST_FIRST = ("tests/test_pipeline_e2e.py", "tests/test_pipeline_e2e_sdd.py", "tests/test_cluster.py")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The ``LONGEST_FIRST`` files ahead of the others, each file's tests in their own order."""
    missing = [name for name in LONGEST_FIRST if not (REPO / name).is_file()]
    if missing:  # a renamed file would silently go back to the end of the queue
        raise pytest.UsageError(f"tests/conftest.py: LONGEST_FIRST names no such file: {', '.join(missing)}")
    rank = {name: index for index, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::", 1)[0], len(rank)))

# The tiny config: the synthetic data has two ETH/UCY folds and one SDD TrajNet split.
TINY_OVERRIDES = [
    "data.eth_ucy.folds=[eth,hotel]",
    "~evaluations.univ",
    "~evaluations.zara1",
    "~evaluations.zara2",
    "~evaluations.hotel",  # the hotel fold is ingested, but only eth and SDD TrajNet are trained and evaluated
    "figures.social.fold=eth",
    "seeds.folds=[eth]",  # the seeds pipeline covers the folds the tiny config trains
    "robustness.folds=[eth]",  # and so does the robustness check
    "~transfer.pairs",
    "+transfer.pairs={}",  # the default pairs name folds the tiny config does not train; the e2e tests set their own
    "~figures.predictions.examples",
    "+figures.predictions.examples={}",  # and so do the default prediction examples; tiny_params sets its own
]


def compose_params(overrides: list[str] | None = None) -> dict:
    """conf/ composed with Hydra's compose API, as DVC does for `dvc exp run -S ...`."""
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base=None):
        config = compose(config_name="config", overrides=overrides or [])
    return OmegaConf.to_container(config, resolve=True)


TINY_BUDGET = {"max_epochs": 2, "train_samples_per_epoch": 32, "val_samples": 16}


TINY_FIGURES = {
    "a_environment": {"kind": "environment", "dataset": "eth_ucy", "source_file": "biwi_hotel_train.txt"},
    "b_inertial": {"kind": "inertial", "dataset": "eth_ucy", "source_file": "biwi_eth.txt"},
    "b_inertial_sdd": {"kind": "inertial", "dataset": "sdd_trajnet", "source_file": "test/quad_0.txt"},
    "c_neighbours": {"kind": "social", "dataset": "eth_ucy", "source_file": "biwi_hotel.txt"},
}


@pytest.fixture(scope="session")
def tiny_params() -> dict:
    params = compose_params(TINY_OVERRIDES)
    params["figures"]["fields"] = TINY_FIGURES  # examples from the synthetic files
    params["figures"]["predictions"]["examples"] = {  # one per benchmark: the stage's deps follow the example's fold
        "eth_long": {"kind": "long", "fold": "eth", "source_file": "biwi_eth.txt", "benchmark": "eth_ucy", "dataset": "eth_ucy"},
        "trajnet_long": {"kind": "long", "fold": "trajnet", "source_file": "test/quad_0.txt", "benchmark": "sdd", "dataset": "sdd_trajnet"},
    }
    params["train"]["held_out_val"] = {"sdd_trajnet": ["train/gates_4.txt"]}
    params["data"]["sdd_raw"]["split"]["val_fraction"] = 0.5  # 3 videos: 1 test, 1 val, 1 train
    params["train"]["budget"] = {net: dict(TINY_BUDGET) for net in (*NETWORKS, "finetune")}
    params["train"]["common"]["batch_size"] = 8
    params["train"]["common"]["torch_threads"] = 1  # the test processes share the cores (Makefile: pytest -n)
    for dataset in ("eth_ucy", "sdd_trajnet", "sdd_raw"):  # the synthetic scenes are small: looser environment pieces
        params["patches"][dataset]["environment"] |= {"centre_grid_m": 1.0, "min_points": 1, "min_net_u_fraction": 0.05}
    return params


def write_tiny_project(root: Path, params: dict) -> None:
    """Synthetic ``data/raw`` and ``params.yaml`` in ``root``."""
    synthetic.write_raw_tree(root / "data" / "raw")
    OmegaConf.save(OmegaConf.create(params), root / "params.yaml")


@pytest.fixture
def tiny_project(tmp_path: Path, tiny_params: dict, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A temporary working directory with synthetic ``data/raw`` and the tiny ``params.yaml``; cwd is set."""
    write_tiny_project(tmp_path, tiny_params)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    return tmp_path


ALARM_S = 30


@pytest.fixture
def deadline() -> Iterator[None]:
    """Fail, instead of hanging the test run, when the code under test blocks (reading a FIFO) or walks
    without end (an exponentially expanding YAML)."""

    def expired(signum: int, frame: object) -> None:
        raise TimeoutError(f"still running after {ALARM_S} s (blocked on a FIFO? walking without end?)")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(ALARM_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture(scope="session")
def real_params() -> dict:
    """conf/ composed with the Zara example beside the built-in datasets: every bundled dataset."""
    return compose_params(["data=[default,zara_generic]"])


@pytest.fixture
def real_project(tmp_path: Path, real_params: dict, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working directory whose ``data/raw`` links every file to the bundled data (a test damages its own
    copy of one: `own`) and whose ``params.yaml`` is ``real_params``; cwd is set."""
    shutil.copytree(REPO / "data" / "raw", tmp_path / "data" / "raw", copy_function=os.symlink)
    OmegaConf.save(OmegaConf.create(real_params), tmp_path / "params.yaml")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def own(path: Path) -> Path:
    """``path`` as a file of its own (to damage): a link into the bundled data is replaced by a copy."""
    if path.is_symlink():
        data = path.read_bytes()
        path.unlink()
        path.write_bytes(data)
    return path


@pytest.fixture(autouse=True)
def _no_repo_mlflow(monkeypatch: pytest.MonkeyPatch, tmp_path_factory: pytest.TempPathFactory) -> None:
    """Tests never write to the repository's (or the caller's) MLflow database."""
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path_factory.getbasetemp() / 'mlflow.db'}")


@pytest.fixture(autouse=True)
def _own_graph_cache(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Each test exports its graphs (``predict --runtime onnxruntime``) into a cache of its own, never the user's."""
    monkeypatch.setenv("POTENTIAL_FIELD_CACHE", str(tmp_path / "graph_cache"))


@pytest.fixture(scope="session")
def tiny_graphs(tmp_path_factory: pytest.TempPathFactory, tiny_trained_tree: Path) -> Path:
    """The graph cache of the tiny ETH fold: its graph (the config's sampler, K = 20) exported once per
    session by a user's first ``predict --runtime onnxruntime`` call. An export takes half a minute, and the
    graph's key is the same in every test of the trained fold (its checkpoints, config and code)."""
    from potential_field.cli import main
    from potential_field.prediction.exported import cache_dir

    root = tmp_path_factory.mktemp("tiny_graphs")
    shutil.copytree(tiny_trained_tree, root, dirs_exist_ok=True)
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(root)
        patch.setenv("POTENTIAL_FIELD_CACHE", str(root / "graph_cache"))
        rows = synthetic.walkers(3, 12, 0, 10, seed=7)
        pd.DataFrame(rows, columns=["frame", "agent_id", "x", "y"]).to_csv("tracks.csv", index=False)
        main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "p.parquet", "--k", "20", "--runtime", "onnxruntime"])
        graphs = cache_dir()
        assert len(list(graphs.glob("*.onnx"))) == 1
    return graphs


@pytest.fixture
def warm_graph_cache(tiny_graphs: Path, _own_graph_cache: None) -> Path:
    """This test's graph cache holding the session's graph of the tiny ETH fold (``tiny_graphs``), for tests
    of what runs the graph (the registered model, the server, a damaged cache) rather than of its export."""
    from potential_field.prediction.exported import cache_dir

    shutil.copytree(tiny_graphs, cache_dir(), dirs_exist_ok=True)
    return cache_dir()


@pytest.fixture(scope="session")
def tiny_tensors_tree(tmp_path_factory: pytest.TempPathFactory, tiny_params: dict) -> Path:
    """The tiny project through `patches`, built once per session; tests work on copies of it."""
    root = tmp_path_factory.mktemp("tiny_tensors")
    write_tiny_project(root, tiny_params)
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(root)
        patch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{root / 'mlflow.db'}")
        for dataset in ("eth_ucy", "sdd_trajnet", "sdd_raw"):
            for stage in (ingest, windows, label, neighbours, patches):
                run_stage(stage.main, ["--dataset", dataset])
    return root


@pytest.fixture(scope="session")
def tiny_trained_tree(tmp_path_factory: pytest.TempPathFactory, tiny_tensors_tree: Path, tiny_params: dict) -> Path:
    """A copy of the tiny tensors with the five networks of the ETH fold trained and every variant
    fine-tuned, built once per session."""
    root = tmp_path_factory.mktemp("tiny_trained")
    shutil.copytree(tiny_tensors_tree, root, dirs_exist_ok=True)
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(root)
        for net in NETWORKS:
            train_network(net=net, benchmark="eth_ucy", dataset="eth_ucy", fold="eth", params=json.loads(json.dumps(tiny_params)),
                          models_dir=Path("models/eth_ucy/eth"), metrics_path=Path(f"metrics/train/eth/{net}.json"),
                          record_path=Path(f"records/train/eth/{net}.json"),
                          resume_dir=Path(".cache") / net, logger=False)  # fmt: skip
        for variant in tiny_params["ablation"]["variants"]:
            train_network(net="finetune", variant=variant, benchmark="eth_ucy", dataset="eth_ucy", fold="eth",
                          params=json.loads(json.dumps(tiny_params)), models_dir=Path("models/eth_ucy/eth"), metrics_path=None,
                          record_path=None, resume_dir=Path(".cache") / f"finetune-{variant}", logger=False)  # fmt: skip
    return root


@pytest.fixture
def tensors(tiny_project: Path, tiny_tensors_tree: Path, tiny_params: dict) -> dict:
    """The tiny project through `patches` in this test's directory; returns (a copy of) its params,
    with a tiny training budget."""
    shutil.copytree(tiny_tensors_tree, tiny_project, dirs_exist_ok=True)
    return json.loads(json.dumps(tiny_params))  # a copy the test may change


@pytest.fixture
def trained_fold(tiny_project: Path, tiny_trained_tree: Path, tiny_params: dict) -> dict:
    """Like ``tensors``, with the ETH fold's five networks trained in ``models/eth_ucy/eth``."""
    shutil.copytree(tiny_trained_tree, tiny_project, dirs_exist_ok=True)
    return json.loads(json.dumps(tiny_params))
