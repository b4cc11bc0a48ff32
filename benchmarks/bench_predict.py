"""Inference throughput and latency of the full model (all five networks + rollout), after `make repro`.

Throughput: agents per second for the single prediction and for K = 20 samples, batched (batch 256)
over a fold's test targets; latency: one scene of 20 agents in one batch (median of repeats). Both
network precisions: fp32 (what evaluation uses) and bf16 autocast, with the mean distance between
their single predictions.

    .venv/bin/python benchmarks/bench_predict.py [--fold zara1] [--repeats 5]
"""

import argparse
import time

import numpy as np
import pyarrow.parquet as pq
import torch
from omegaconf import OmegaConf

from pathlib import Path

from potential_field.fields.label import geometry_of
from potential_field.prediction.predictor import ABLATIONS, PRECISIONS, FoldNetworks, model_inputs
from potential_field.prediction.rollout import rollout, sample_rollouts
from potential_field.training.data import TargetDataset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fold", default="zara1")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=256)
    args = parser.parse_args()
    params = OmegaConf.to_container(OmegaConf.load("params.yaml"), resolve=True)
    windows = params["windows"]["eth_ucy"]
    geometry = geometry_of(params["fields"]["eth_ucy"])
    networks = FoldNetworks.load(Path("models/eth_ucy") / args.fold, params["model"], (64, 64), windows["obs_len"], windows["pred_len"])
    torch.set_num_threads(int(params["train"]["common"]["torch_threads"]))
    splits = OmegaConf.to_container(OmegaConf.load("data/trajectories/eth_ucy_splits.json"))
    index = pq.read_table("data/fields/eth_ucy/index.parquet").to_pandas()
    rows = index[index.source_file.isin(splits[args.fold]["test"])].reset_index(drop=True)
    dataset = TargetDataset(rows, Path("data/fields/eth_ucy"), Path("data/patches/eth_ucy"), with_image=True)
    batches = [model_inputs(dataset.__getitems__(list(range(i, min(i + args.batch, len(dataset)))))) for i in range(0, len(dataset), args.batch)]
    generator = torch.Generator().manual_seed(0)

    def run(batch: dict, k: int) -> torch.Tensor:
        fields = networks.fields(batch, **ABLATIONS["pf"])
        start = batch["past_cells"][:, -1]
        return rollout(fields, start) if k == 1 else sample_rollouts(fields, start, k, generator)

    print(f"torch threads {torch.get_num_threads()}, fold {args.fold}: {len(dataset)} test agents, batch {args.batch}, {geometry.height_cells}x{geometry.width_cells}")
    single = {}
    for precision in PRECISIONS:
        networks.precision = precision
        single[precision] = torch.cat([run(batch, 1) for batch in batches])  # also the warm-up
        for k, name in ((1, "single"), (20, "K = 20")):
            start = time.perf_counter()
            for batch in batches:
                run(batch, k)
            seconds = time.perf_counter() - start
            print(f"{precision} throughput {name:7s}: {len(dataset) / seconds:8,.0f} agents/s ({seconds:.2f} s for {len(dataset)} agents)")
        scene = {key: value[:20] for key, value in batches[0].items()}
        for k, name in ((1, "single"), (20, "K = 20")):
            run(scene, k)
            timings = []
            for _ in range(args.repeats):
                start = time.perf_counter()
                run(scene, k)
                timings.append(time.perf_counter() - start)
            print(f"{precision} latency {name:7s}, one scene of 20 agents: {1000 * float(np.median(timings)):6.1f} ms (median of {args.repeats})")
    gap_m = (single["bf16"] - single["fp32"]).norm(dim=-1).mean().item() * geometry.metres_per_cell
    print(f"bf16 vs fp32 single predictions: mean distance {gap_m:.4f} m per predicted step")

if __name__ == "__main__":
    main()
