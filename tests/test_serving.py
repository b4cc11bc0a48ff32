"""A registered fold served by MLflow's own model server (`mlflow models serve --env-manager local`) on
127.0.0.1: a 20-agent scene posted over HTTP gets what `potential-field predict` writes; a bounded load
gets no error; bad requests get a 4xx (the command's `error:` line where the model's checks refuse them)
and the server goes on serving the same answer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import synthetic
from potential_field.cli import main
from potential_field.prediction.mlflow_model import register_folds
from potential_field.prediction.serving import (
    bounded_load, error_line, free_port, predictions, request, request_body, start_server, stop_server,
)  # fmt: skip
from potential_field.tracking import tracking_uri


def twenty_agents() -> pd.DataFrame:
    """20 walkers, every one on each of the 8 observed frames (frames 380 to 450, step 10)."""
    rows = pd.DataFrame(synthetic.walkers(20, 50, 0, 10, seed=11), columns=["frame", "agent_id", "x", "y"])
    scene = rows[(rows.frame >= 380) & (rows.frame <= 450)].reset_index(drop=True)
    assert scene.groupby("agent_id").size().eq(8).all() and scene.agent_id.nunique() == 20
    return scene


def test_mlflow_serves_the_fold_over_http(trained_fold: dict, warm_graph_cache: Path) -> None:
    assert register_folds(trained_fold, Path("models"), ["eth"]) == {"eth": "1"}
    scene = twenty_agents()
    scene.to_csv("scene.csv", index=False)
    main(["predict", "--tracks", "scene.csv", "--scene", "eth", "--out", "cli.parquet", "--k", "20", "--seed", "3", "--runtime", "onnxruntime"])
    cli = pd.read_parquet("cli.parquet")

    port = free_port()
    server = start_server("models:/potential-field-eth/latest", port, Path("server.log"), {"MLFLOW_TRACKING_URI": tracking_uri()})
    try:
        url = f"http://127.0.0.1:{port}/invocations"
        good = request_body(scene, {"k": 20, "seed": 3})
        served = predictions(request(url, good))
        assert served[["agent_id", "sample", "step", "frame"]].astype("int64").equals(cli[["agent_id", "sample", "step", "frame"]].astype("int64"))
        np.testing.assert_allclose(served[["x", "y"]].to_numpy(), cli[["x", "y"]].to_numpy(), rtol=0, atol=1e-9)
        assert cli.agent_id.nunique() == 20

        load = bounded_load(url, good, requests=40, concurrency=4)  # bounded: 40 requests, then it stops
        assert load["errors"] == 0 and load["requests"] == 40 and 0 < load["p50_ms"] <= load["p99_ms"]

        many = pd.DataFrame({"frame": np.tile(np.arange(380, 460, 10), 10_001), "agent_id": np.repeat(np.arange(10_001), 8),
                             "x": 0.0, "y": 0.0})  # fmt: skip
        refused_by_the_model = {
            "nan": (request_body(scene.assign(x=scene.x.where(scene.index != 3)), {"k": 20}), "error: model_input: x nan is not a finite number"),
            "10001_agents": (request_body(many, {"k": 20}), "error: model_input: 10001 agents, more than predict.max_agents=10000 "
                             "(conf/predict/default.yaml: one call's memory bound)"),  # fmt: skip
            "k_beyond_max": (request_body(scene, {"k": 1000}), "error: params.k: "),
        }
        for name, (body, line) in refused_by_the_model.items():
            answer = request(url, body)
            assert answer.status == 400, (name, answer)
            assert error_line(answer).startswith(line), (name, error_line(answer))
        refused_by_mlflow = {"malformed": b'{"dataframe_split": {"columns": [', "no_y_column": request_body(scene.drop(columns="y"), {"k": 20})}
        for name, body in refused_by_mlflow.items():
            answer = request(url, body)
            assert 400 <= answer.status < 500 and answer.body["message"], (name, answer)

        again = predictions(request(url, good))  # still serving, the same answer
        pd.testing.assert_frame_equal(again, served)
    finally:
        stop_server(server)
    assert server.poll() is not None


def test_a_server_that_cannot_start_names_its_log(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match=r"^mlflow models serve exited with \d+; its output: .*bad\.log$"):
        start_server(str(tmp_path / "no_model_here"), free_port(), tmp_path / "bad.log", timeout_s=120)
