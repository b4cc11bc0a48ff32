"""Whether a frozen network's output for a sample depends on the batch it is computed in, bit for bit.

The motion, speed, social and fine-tuning trainings run the frozen κ and φ on every batch of every epoch
(about 30 % of their forward passes), so their fields could be computed once per sample. That cache is
exact only if a sample's field is the same whatever batch computes it. This runs a fold's κ and φ on 64
random inputs at once, then in halves, shuffled, and in batches of other sizes, and prints the largest
difference from the batch of 64 (0.0: bitwise the same).

    .venv/bin/python benchmarks/frozen_batch_exactness.py [--fold zara2]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import torch

from potential_field.config import load_params
from potential_field.geometry.frames import geometry_of
from potential_field.models.build import load_network

SIZES = (1, 2, 3, 4, 7, 8, 16, 17, 33, 48)


def largest_difference(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).abs().max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fold", default="zara2", help="an ETH/UCY fold of models/eth_ucy")
    args = parser.parse_args()
    params = load_params()
    torch.set_num_threads(int(params["train"]["common"]["torch_threads"]))
    windows, geometry = params["windows"]["eth_ucy"], geometry_of(params["fields"]["eth_ucy"])
    obs_len, pred_len = int(windows["obs_len"]), int(windows["pred_len"])
    generator = torch.Generator().manual_seed(0)
    inputs = {"env": torch.rand((64, 3, *geometry.hw), generator=generator),
              "inertial": torch.rand((64, obs_len, 2), generator=generator) * geometry.hw[1]}  # fmt: skip
    for name, x in inputs.items():
        net = load_network(Path("models/eth_ucy") / args.fold / f"{name}.ckpt", name, params["model"], geometry.hw, obs_len, pred_len,
                           owner=("eth_ucy", args.fold))  # fmt: skip
        order = torch.randperm(64, generator=generator)
        with torch.no_grad():
            whole = net(x)
            halves, shuffled = torch.cat([net(x[:32]), net(x[32:])]), net(x[order])[torch.argsort(order)]
            print(f"{name}: in halves {largest_difference(whole, halves):.1e}, shuffled {largest_difference(whole, shuffled):.1e}")
            for n in SIZES:
                print(f"{name}: a batch of {n}: {largest_difference(whole[:n], net(x[:n])):.1e}")


if __name__ == "__main__":
    main()
