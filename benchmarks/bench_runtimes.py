"""ONNX Runtime against OpenVINO on the fold's exported predict path (issue 36 item 2), after `make repro`.

Both run the same exported graph (``prediction.exported``: the networks, rollout and K samples) on
the same inputs, fp32, two threads, in one process, alternating: a batch of ``--agents`` agents
(latency, median of ``--repeats``) and one of 256 (throughput). Each one's largest distance from the
torch path's futures on that batch is printed as well (cells, agent frame). OpenVINO is not a
dependency of the project: ``.venv/bin/pip install openvino`` first.

    .venv/bin/python benchmarks/bench_runtimes.py [--fold zara2] [--agents 17] [--repeats 30]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from bench_predict_split import fold_path
from potential_field.config import read_params
from potential_field.prediction import exported, user_tracks
from potential_field.prediction.predictor import FULL, predict_fields


def median_ms(run: Callable[[], object], repeats: int) -> float:
    timings = []
    for _ in range(repeats):
        started = time.perf_counter()
        run()
        timings.append(time.perf_counter() - started)
    return 1000 * float(np.median(timings))


def main() -> None:
    import openvino

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fold", default="zara2")
    parser.add_argument("--agents", type=int, default=17)
    parser.add_argument("--repeats", type=int, default=30)
    args = parser.parse_args()
    params = read_params(Path("params.yaml"))
    threads = int(params["train"]["common"]["torch_threads"])
    torch.set_num_threads(threads)
    sampler, k = params["sampler"], int(params["eval"]["k_samples"])
    graph = fold_path(args.fold, params, "onnxruntime", sampler, k)
    networks = user_tracks.fold_networks(Path("models/eth_ucy") / args.fold, params, "eth_ucy", owner=("eth_ucy", args.fold))
    compiled = openvino.Core().compile_model(str(graph.graph), "CPU", {"INFERENCE_NUM_THREADS": threads, "INFERENCE_PRECISION_HINT": "f32",
                                                                       "PERFORMANCE_HINT": "LATENCY"})  # fmt: skip
    request = compiled.create_infer_request()
    for agents in (args.agents, 256):
        batch, noise = exported.example_inputs(params, "eth_ucy", sampler, k, n=agents)
        feed = graph.feed(batch, noise)
        single, drawn = predict_fields(networks.fields(batch, **FULL), batch["past_cells"][:, -1], k, {"s": sampler}, {"s": noise})
        reference = np.concatenate([single[:, None], drawn["s"][0]], axis=1)
        runs = {"onnxruntime": lambda: graph.cells(batch, noise), "openvino": lambda: request.infer(feed)[compiled.output(0)]}
        for name, run in runs.items():
            gap = float(np.abs(np.asarray(run(), dtype=np.float64) - reference).max())
            print(f"{agents} agents, {name}: {median_ms(run, args.repeats):.2f} ms a call (median of {args.repeats}), "
                  f"largest distance from torch {gap:.2e} cells")  # fmt: skip


if __name__ == "__main__":
    main()
