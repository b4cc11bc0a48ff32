"""Labelling and patch throughput on the real ETH/UCY windows (run after `make repro`).

Labelling = `fields.targets.target_samples` (agent frame, Eq. 7 labels, inertial field of the full
sample, neighbours' field B, motion targets) over whole windows; patches = one OpenCV warp per
target from the scene image. Prints windows/s, targets/s and patches/s per file and overall.

    .venv/bin/python benchmarks/bench_label.py [--files crowds_zara01.txt crowds_zara02.txt ...]
"""

import argparse
import time

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq
import torch
from omegaconf import OmegaConf

from potential_field.data.scenes import scene_view
from potential_field.fields.label import geometry_of
from potential_field.fields.targets import target_samples
from potential_field.patches.stage import read_image
from potential_field.patches.warp import warp_patches
from potential_field.windows.schema import fixed_list_to_numpy

DEFAULT_FILES = ["biwi_eth.txt", "biwi_hotel.txt", "crowds_zara01.txt", "crowds_zara02.txt", "students003.txt"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--files", nargs="+", default=DEFAULT_FILES)
    args = parser.parse_args()
    params = OmegaConf.to_container(OmegaConf.load("params.yaml"), resolve=True)
    cfg, data_cfg = params["fields"]["eth_ucy"], params["data"]["eth_ucy"]
    obs, steps = params["windows"]["eth_ucy"]["obs_len"], sum(params["windows"]["eth_ucy"][k] for k in ("obs_len", "pred_len"))
    geometry = geometry_of(cfg)
    table = pq.read_table("data/windows/eth_ucy.parquet")
    totals = np.zeros(4)  # windows, targets, label seconds, warp seconds
    print(f"torch threads {torch.get_num_threads()}, patch {geometry.height_cells}x{geometry.width_cells}, w={cfg['width_cells']}")
    for source in args.files:
        rows = table.filter(pc.equal(table["source_file"], source))
        xy = fixed_list_to_numpy(rows["xy"], (steps, 2)).astype(np.float64)
        present = fixed_list_to_numpy(rows["present"], (steps,))
        is_target = rows["is_target"].to_numpy(zero_copy_only=False)
        window_ids, window_index = np.unique(rows["window_id"].to_numpy(), return_inverse=True)
        start = time.perf_counter()
        samples = target_samples(xy, present, window_index, is_target, geometry, float(cfg["width_cells"]),
                                 float(cfg["neighbour_radius_m"]), obs, steps)  # fmt: skip
        label_s = time.perf_counter() - start
        image_path, image_to_world = scene_view("eth_ucy", data_cfg, source, rows["scene"][0].as_py())
        image = read_image(image_path)
        start = time.perf_counter()
        warp_patches(image, image_to_world, samples.world_to_cell, (geometry.height_cells, geometry.width_cells))
        warp_s = time.perf_counter() - start
        n_targets = len(samples.member_index)
        print(f"{source:22s} {len(window_ids):6d} windows {n_targets:6d} targets "
              f"(mean {samples.neighbour_count.mean():4.1f} neighbours): label {len(window_ids) / label_s:8,.0f} windows/s "
              f"{n_targets / label_s:8,.0f} targets/s | patches {n_targets / warp_s:8,.0f} patches/s")  # fmt: skip
        totals += (len(window_ids), n_targets, label_s, warp_s)
    print(f"{'all':22s} {int(totals[0]):6d} windows {int(totals[1]):6d} targets: label {totals[0] / totals[2]:8,.0f} windows/s "
          f"{totals[1] / totals[2]:8,.0f} targets/s | patches {totals[1] / totals[3]:8,.0f} patches/s")  # fmt: skip


if __name__ == "__main__":
    main()
