"""The predict path exported as one ONNX graph and run by onnxruntime (``prediction.exported``,
``predict --runtime onnxruntime``): the torch path's predictions within 1e-4 m and the same samples for a
seed, whatever the number of agents; a cache keyed on what the graph is built from; a missing runtime or
a damaged graph named in one ``error:`` line with the fallback."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import synthetic
from potential_field.cli import main
from potential_field.errors import InputError
from potential_field.prediction.exported import ExportedPath, cache_dir, graph_key

PARITY_M = 1e-4  # issue 36's parity of the exported fp32 path with the torch path


@pytest.fixture
def fold(trained_fold: dict) -> dict:
    """The tiny trained ETH fold, its params.yaml, and two scenes: 20 walkers and 3 (conftest gives each test its graph cache)."""
    Path("params.yaml").write_text(yaml.safe_dump(trained_fold, sort_keys=False))
    for name, agents in (("twenty.csv", 20), ("three.csv", 3)):
        rows = pd.DataFrame(synthetic.walkers(agents, 50, 0, 10, seed=11), columns=["frame", "agent_id", "x", "y"])
        rows[(rows.frame >= 380) & (rows.frame <= 450)].to_csv(name, index=False)
    return trained_fold


def predict(tracks: str, out: str, *extra: str) -> pd.DataFrame:
    main(["predict", "--tracks", tracks, "--scene", "eth", "--out", out, "--k", "20", "--seed", "3", *extra])
    return pd.read_parquet(out)


def test_the_exported_graph_gives_the_torch_path_s_predictions(fold: dict, warm_graph_cache: Path) -> None:
    """The session's graph (conftest.tiny_graphs: exported by a first `predict --runtime onnxruntime` of 3
    agents) against the torch path, on 20 agents and on 3."""
    for scene in ("twenty.csv", "three.csv"):  # one graph, exported once, for any number of agents
        torch_path = predict(scene, f"torch_{scene}.parquet")
        exported = predict(scene, f"onnx_{scene}.parquet", "--runtime", "onnxruntime")
        keys = ["agent_id", "sample", "step", "frame"]
        assert exported[keys].equals(torch_path[keys])
        gap = np.abs(exported[["x", "y"]].to_numpy() - torch_path[["x", "y"]].to_numpy()).max()
        assert gap <= PARITY_M, gap
        assert exported.groupby("sample").x.mean().std() > 0  # K distinct samples, not copies of the mean
    assert len(list(cache_dir().glob("*.onnx"))) == 1
    again = predict("twenty.csv", "again.parquet", "--runtime", "onnxruntime")
    assert again.equals(pd.read_parquet("onnx_twenty.csv.parquet"))  # the cached graph, the same bytes out


def test_the_cache_key_follows_checkpoints_sampler_and_k(fold: dict) -> None:
    fold_dir, owner, sampler = Path("models/eth_ucy/eth"), ("eth_ucy", "eth"), fold["sampler"]
    key = graph_key(fold_dir, owner, fold, "eth_ucy", sampler, 20)
    assert key == graph_key(fold_dir, owner, fold, "eth_ucy", sampler, 20)
    assert key != graph_key(fold_dir, owner, fold, "eth_ucy", sampler, 40)
    assert key != graph_key(fold_dir, ("eth_ucy", "hotel"), fold, "eth_ucy", sampler, 20)
    assert key != graph_key(fold_dir, owner, fold, "eth_ucy", {**sampler, "social_force": not sampler["social_force"]}, 20)
    checkpoint = fold_dir / "speed.ckpt"
    checkpoint.write_bytes(checkpoint.read_bytes() + b"\0")
    assert key != graph_key(fold_dir, owner, fold, "eth_ucy", sampler, 20)


def test_a_missing_runtime_is_named_with_the_fallback(fold: dict, capsys, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # the import fails as for a package not installed
    with pytest.raises(SystemExit) as exit_info:
        predict("twenty.csv", "p.parquet", "--runtime", "onnxruntime")
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.count("\n") == 1, err
    assert err.startswith("error: --runtime: onnxruntime is missing or fails to load") and "use --runtime torch" in err, err
    assert not Path("p.parquet").exists()


def test_a_damaged_graph_is_named(fold: dict, warm_graph_cache: Path, capsys) -> None:
    (graph,) = cache_dir().glob("*.onnx")
    graph.write_bytes(graph.read_bytes()[:1000])  # cut short
    with pytest.raises(SystemExit):
        predict("three.csv", "q.parquet", "--runtime", "onnxruntime")
    err = capsys.readouterr().err
    assert err.startswith(f"error: {graph}: not a readable exported graph") and "--runtime torch" in err, err
    assert not Path("q.parquet").exists()


def test_bf16_is_torch_only(fold: dict, capsys) -> None:
    with pytest.raises(SystemExit):
        predict("three.csv", "p.parquet", "--runtime", "onnxruntime", "--precision", "bf16")
    assert capsys.readouterr().err.startswith("error: --precision: bf16 runs with --runtime torch only"), "bf16 refused"



def test_a_graph_copied_into_place_or_not_exported_by_predict_is_named(fold: dict, warm_graph_cache: Path, capsys) -> None:
    """issue 37's third hostile trial: another fold's graph copied under a fold's cache name predicted with the
    other fold's networks, exit code 0 (10.6 m off on the bundled ETH tracks); a graph without its sampler and
    K was a KeyError, one of another K a ValueError. Each graph records the key it was exported under."""
    import onnx

    predict("three.csv", "p.parquet", "--runtime", "onnxruntime")  # the cached graph of its key
    (graph,) = cache_dir().glob("*.onnx")
    copied = graph.with_name(f"{'0' * 64}.onnx")  # the cache name of another fold, sampler, K, config or code
    copied.write_bytes(graph.read_bytes())
    with pytest.raises(InputError, match=rf"^{copied}: was exported under graph key {graph.stem[:12]}, not its name's 000000000000: another fold's"):
        ExportedPath(copied, key=copied.stem)
    copied.unlink()
    model = onnx.load(graph)
    for entry in model.metadata_props:
        if entry.key == "k":
            entry.value = "10"  # a graph of another K under this one's name and key
    onnx.save(model, graph)
    with pytest.raises(SystemExit):
        predict("three.csv", "q.parquet", "--runtime", "onnxruntime")
    assert capsys.readouterr().err.startswith(f"error: {graph}: draws K = 10 of "), "one error line, not a ValueError traceback"
    del model.metadata_props[:]
    onnx.save(model, graph)
    with pytest.raises(SystemExit):
        predict("three.csv", "q.parquet", "--runtime", "onnxruntime")
    err = capsys.readouterr().err
    assert err.startswith(f"error: {graph}: not a graph potential-field exported (its metadata lacks a readable sampler and K)"), err
    assert not Path("q.parquet").exists()
