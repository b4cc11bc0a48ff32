"""A fold's registered model served over HTTP by `mlflow models serve` (issue 36): latency and errors
under a bounded load, after `make repro`.

It registers the fold (`potential-field register`; nothing new when the latest version holds the same),
starts MLflow's server on 127.0.0.1 (`--env-manager local`, one uvicorn worker), and posts the fold's
test scene at the frame whose fully observed agents number nearest 20, K = 20 (the headline sampler),
as a real client would (JSON ``dataframe_split``). It measures 20 requests one after another (the
median), then ``--requests`` requests ``--concurrency`` at a time (p50, p99, requests/s, errors), then
sends bad requests (NaN coordinates, 10,001 agents, a malformed body, a missing column) and one good one
after them. The served answer is compared with `potential-field predict`'s computation in this process.

    .venv/bin/python benchmarks/bench_serve.py [--fold zara2] [--requests 500] [--concurrency 4] [--workers 1] [--threads N] [--out F]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from bench_predict_split import test_tracks  # the same test file and scene as the predict-path split
from potential_field.config import read_params
from potential_field.prediction import user_tracks
from potential_field.prediction.mlflow_model import model_name, register_folds
from potential_field.prediction.serving import bounded_load, error_line, free_port, predictions, request, request_body, start_server, stop_server
from potential_field.tracking import tracking_uri


def scene_of_about(count: int, fold: str, params: dict) -> tuple[pd.DataFrame, user_tracks.Scene]:
    """The fold's test tracks at the end frame whose fully observed agents number nearest ``count``
    (those agents' last ``obs_len`` rows), and the test scene's image and homography."""
    data_cfg = params["data"]["eth_ucy"]
    test_file, raw, scene_dir = test_tracks(fold, data_cfg)
    scene = user_tracks.Scene.read(scene_dir / data_cfg["image"], scene_dir / data_cfg["homography"], data_cfg, "eth_ucy")
    obs_len, step = int(params["windows"]["eth_ucy"]["obs_len"]), int(data_cfg["frames_per_step"])
    best: pd.DataFrame | None = None
    for end in np.unique(raw.frame)[obs_len - 1 :]:
        shown = raw[(raw.frame <= end) & (raw.frame > end - obs_len * step)]
        full = shown.groupby("agent_id").frame.transform("size") == obs_len
        if full.any() and (best is None or abs(shown[full].agent_id.nunique() - count) < abs(best.agent_id.nunique() - count)):
            best = shown[full].reset_index(drop=True)
    assert best is not None, f"{test_file}: no frame with a fully observed agent"
    return best, scene


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fold", default="zara2", help="an ETH/UCY fold: its registered model and its test scene")
    parser.add_argument("--requests", type=int, default=500)
    parser.add_argument("--concurrency", type=int, default=4)
    parser.add_argument("--workers", type=int, default=1, help="uvicorn workers of the server (mlflow models serve -w)")
    parser.add_argument("--threads", type=int, help="torch threads of each worker (OMP_NUM_THREADS; default: the training's)")
    parser.add_argument("--out", type=Path, help="a JSON file for the numbers")
    args = parser.parse_args()
    params = read_params(Path("params.yaml"))
    register_folds(params, Path("models"), [args.fold])
    tracks, scene = scene_of_about(20, args.fold, params)
    k = int(params["eval"]["k_samples"])
    torch.set_num_threads(int(params["train"]["common"]["torch_threads"]))
    networks = user_tracks.fold_networks(Path("models/eth_ucy") / args.fold, params, "eth_ucy", owner=("eth_ucy", args.fold))
    with tempfile.TemporaryDirectory() as tmp:
        window = user_tracks.checked_window(tracks, scene, params, "eth_ucy", Path(tmp) / "tracks.csv")
    local = user_tracks.predict_table(window, scene, networks, params, "eth_ucy", k, 0, params["sampler"]).table.to_pandas()

    port = free_port()
    log = Path(tempfile.gettempdir()) / f"serve-{args.fold}-{port}.log"
    started = time.perf_counter()
    env = {"MLFLOW_TRACKING_URI": tracking_uri(), **({"OMP_NUM_THREADS": str(args.threads)} if args.threads else {})}
    server = start_server(f"models:/{model_name(args.fold)}/latest", port, log, env, workers=args.workers)
    startup = time.perf_counter() - started
    try:
        url = f"http://127.0.0.1:{port}/invocations"
        body = request_body(tracks, {"k": k, "seed": 0})
        served = predictions(request(url, body))  # the first request also warms the server up
        parity = float(np.abs(served[["x", "y"]].to_numpy() - local[["x", "y"]].to_numpy()).max())
        serial = [request(url, body).seconds * 1e3 for _ in range(20)]
        load = bounded_load(url, body, args.requests, args.concurrency)
        many = pd.DataFrame({"frame": np.tile(tracks.frame.unique(), 10_001), "agent_id": np.repeat(np.arange(10_001), tracks.frame.nunique()),
                             "x": 0.0, "y": 0.0})  # fmt: skip
        bad = {
            "NaN coordinates": request_body(tracks.assign(x=tracks.x.where(tracks.index != 3)), {"k": k}),
            "10,001 agents": request_body(many, {"k": k}),
            "a malformed body": body[: len(body) // 2],
            "no y column": request_body(tracks.drop(columns="y"), {"k": k}),
        }
        refused = {name: (answer.status, round(answer.seconds * 1e3, 1), error_line(answer)[:160]) for name, answer in
                   ((name, request(url, payload)) for name, payload in bad.items())}  # fmt: skip
        after = predictions(request(url, body))
    finally:
        stop_server(server)
    result = {
        "fold": args.fold, "workers": args.workers, "threads_per_worker": args.threads, "agents": int(tracks.agent_id.nunique()), "k": k, "sampler": params["sampler"]["name"],
        "server_start_s": round(startup, 1), "max_abs_diff_from_in_process_m": parity,
        "serial_median_ms": round(float(np.median(serial)), 2), "load": load,
        "bad_requests": {name: {"status": s, "ms": ms, "message": m} for name, (s, ms, m) in refused.items()},
        "same_answer_after_bad_requests": bool(after.equals(served)),
    }  # fmt: skip
    print(json.dumps(result, indent=2))
    if args.out:
        args.out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
