"""Inference throughput and latency of the full model (all five networks + rollout), after `make repro`.

Throughput: agents per second for the single prediction and for K = 20 samples, batched (batch 256)
over a fold's test targets; latency: one scene of 20 agents in one batch (median of repeats). Both
network precisions, fp32 (what evaluation uses) and bf16 autocast, each eager (evaluation) and
compiled (`FoldNetworks(compiled=True)`: one Inductor graph, weights frozen), with the mean distance
of each one's single predictions from fp32 eager. K = 20 samples come from the headline sampler
(``sampler``); last, fp32 eager K = 20 throughput of every sampler of ``samplers`` (the endpoint
sampler's reduction of its candidates included, and the same with 500 candidates);
``--samplers-only`` runs just that.

    .venv/bin/python benchmarks/bench_predict.py [--fold zara1] [--repeats 5] [--samplers-only]
"""

import argparse
import time

import numpy as np
import pyarrow.parquet as pq
import torch

from pathlib import Path

from potential_field.config import read_params, read_yaml
from potential_field.geometry.frames import geometry_of
from potential_field.prediction.predictor import FULL, PRECISIONS, FoldNetworks
from potential_field.prediction.rollout import rollout
from potential_field.prediction.samplers import sample_futures
from potential_field.samples.datasets import TargetDataset, model_inputs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fold", default="zara1")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--samplers-only", action="store_true", help="only the samplers' throughput (no precisions, no compiling)")
    args = parser.parse_args()
    params = read_params(Path("params.yaml"))
    windows = params["windows"]["eth_ucy"]
    geometry = geometry_of(params["fields"]["eth_ucy"])
    torch.set_num_threads(int(params["train"]["common"]["torch_threads"]))
    splits = read_yaml(Path("data/trajectories/eth_ucy_splits.json")).value()
    index = pq.read_table("data/fields/eth_ucy/index.parquet").to_pandas()
    rows = index[index.source_file.isin(splits[args.fold]["test"])].reset_index(drop=True)
    dataset = TargetDataset(rows, Path("data/fields/eth_ucy"), Path("data/patches/eth_ucy"), with_image=True,
                            neighbours_dir=Path("data/neighbours/eth_ucy"))
    batches = [model_inputs(dataset.__getitems__(list(range(i, min(i + args.batch, len(dataset)))))) for i in range(0, len(dataset), args.batch)]
    generator = torch.Generator().manual_seed(0)

    def run(networks: FoldNetworks, batch: dict, k: int) -> torch.Tensor:
        fields = networks.fields(batch, **FULL)
        start = batch["past_cells"][:, -1]
        return rollout(fields, start) if k == 1 else sample_futures(fields, start, k, params["sampler"], generator).futures

    print(f"torch threads {torch.get_num_threads()}, fold {args.fold}: {len(dataset)} test agents, batch {args.batch}, {geometry.height_cells}x{geometry.width_cells}")
    single = {}
    for compiled in () if args.samplers_only else (False, True):
        for precision in PRECISIONS:
            name = f"{precision} {'compiled' if compiled else 'eager'}"
            networks = FoldNetworks.load(Path("models/eth_ucy") / args.fold, params["model"], geometry.hw, windows["obs_len"], windows["pred_len"],
                                         precision, compiled)  # fmt: skip
            start = time.perf_counter()
            single[name] = torch.cat([run(networks, batch, 1) for batch in batches])  # also the warm-up (and the compilation)
            print(f"{name}: first pass {time.perf_counter() - start:.1f} s")
            for k, label in ((1, "single"), (20, "K = 20")):
                start = time.perf_counter()
                for batch in batches:
                    run(networks, batch, k)
                seconds = time.perf_counter() - start
                print(f"{name} throughput {label:7s}: {len(dataset) / seconds:8,.0f} agents/s ({seconds:.2f} s for {len(dataset)} agents)")
            scene = {key: value[:20] for key, value in batches[0].items()}
            for k, label in ((1, "single"), (20, "K = 20")):
                run(networks, scene, k)
                timings = []
                for _ in range(args.repeats):
                    start = time.perf_counter()
                    run(networks, scene, k)
                    timings.append(time.perf_counter() - start)
                print(f"{name} latency {label:7s}, one scene of 20 agents: {1000 * float(np.median(timings)):6.1f} ms (median of {args.repeats})")
    networks = FoldNetworks.load(Path("models/eth_ucy") / args.fold, params["model"], geometry.hw, windows["obs_len"], windows["pred_len"])
    samplers = dict(params["samplers"])
    endpoint = next((cfg for cfg in samplers.values() if cfg["name"] == "endpoint"), None)
    if endpoint is not None and endpoint["candidates"] != 500:
        samplers["endpoint-500"] = {**endpoint, "candidates": 500}  # the 500-sample reduction
    sample_futures(networks.fields(batches[0], **FULL), batches[0]["past_cells"][:, -1], 20, params["sampler"], generator)  # warm-up
    for name, cfg in samplers.items():  # every sampler of the comparison, fp32 eager, K = 20
        start = time.perf_counter()
        for batch in batches:
            sample_futures(networks.fields(batch, **FULL), batch["past_cells"][:, -1], 20, cfg, generator)
        seconds = time.perf_counter() - start
        print(f"fp32 eager sampler {name:12s} K = 20: {len(dataset) / seconds:8,.0f} agents/s ({seconds:.2f} s for {len(dataset)} agents)")
    for name, predictions in single.items():
        reference = single["fp32 eager"]
        gap_m = (predictions - reference).norm(dim=-1).mean().item() * geometry.metres_per_cell
        print(f"{name} vs fp32 eager single predictions: mean distance {gap_m:.6f} m per predicted step")


if __name__ == "__main__":
    main()
