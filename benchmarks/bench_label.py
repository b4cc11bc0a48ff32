"""Labelling and patch throughput on the real ETH/UCY windows (run after `make repro`).

Labelling = what the `label` stage does per source file (`fields.label.label_source`: agent frame,
Eq. 7 labels, inertial field of the full sample, neighbours' field B, motion targets, stored as the
shard's arrays in a temporary folder) in ``fields.eth_ucy.workers`` processes; patches = one OpenCV
warp per target from the scene image. Prints windows/s, targets/s and patches/s per file and
overall; the process pool is started (and warmed) before the clock starts. ``--repeats N`` runs the
whole pass N times in the same pool and ends with the median and range of the overall rates (this
virtual machine's speed varies by tens of percent between runs minutes apart).

    .venv/bin/python benchmarks/bench_label.py [--workers 1] [--repeats 5] [--files crowds_zara01.txt ...]
"""

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq

from potential_field.config import read_params
from potential_field.data.scenes import scene_view
from potential_field.fields.label import label_source, labelling_pool
from potential_field.fields.store import load_array
from potential_field.geometry.frames import geometry_of
from potential_field.patches.stage import read_image
from potential_field.patches.warp import warp_patches

DEFAULT_FILES = ["biwi_eth.txt", "biwi_hotel.txt", "crowds_zara01.txt", "crowds_zara02.txt", "students003.txt"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--files", nargs="+", default=DEFAULT_FILES)
    parser.add_argument("--workers", type=int, help="labelling processes (default: fields.eth_ucy.workers)")
    parser.add_argument("--repeats", type=int, default=1, help="passes over the files (median and range printed)")
    args = parser.parse_args()
    params = read_params(Path("params.yaml"))
    cfg, data_cfg = params["fields"]["eth_ucy"], params["data"]["eth_ucy"]
    obs, pred = params["windows"]["eth_ucy"]["obs_len"], params["windows"]["eth_ucy"]["pred_len"]
    workers = int(cfg["workers"]) if args.workers is None else args.workers
    cfg = cfg | {"workers": workers}
    geometry = geometry_of(cfg)
    table = pq.read_table("data/windows/eth_ucy.parquet")
    print(f"{workers} labelling processes, {cfg['chunk_targets']} targets per chunk, patch {geometry.height_cells}x{geometry.width_cells}, w={cfg['width_cells']}")
    rates = []  # (targets/s, windows/s, patches/s) per pass
    with labelling_pool(workers) as pool, tempfile.TemporaryDirectory() as tmp:
        warm = table.filter(pc.equal(table["source_file"], args.files[0])).slice(0, 256)
        seconds = float(data_cfg["seconds_per_step"])
        label_source(warm, geometry, cfg | {"chunk_targets": 16}, obs, pred, Path(tmp) / "warm", pool, seconds_per_step=seconds)  # imports, first calls
        for repeat in range(args.repeats):
            totals = np.zeros(4)  # windows, targets, label seconds, warp seconds
            for source in args.files:
                rows = table.filter(pc.equal(table["source_file"], source))
                n_windows = len(pc.unique(rows["window_id"]))
                start = time.perf_counter()
                shard = Path(tmp) / source
                index = label_source(rows, geometry, cfg, obs, pred, shard, pool, seconds_per_step=seconds)
                label_s = time.perf_counter() - start
                world_to_cell = np.array(load_array(shard, "world_to_cell"))
                shutil.rmtree(shard)  # the next pass writes it again
                neighbours = index["neighbour_count"].to_numpy()
                image_path, image_to_world = scene_view("eth_ucy", data_cfg, source, rows["scene"][0].as_py())
                image = read_image(image_path)
                start = time.perf_counter()
                warp_patches(image, image_to_world, world_to_cell, geometry.hw)
                warp_s = time.perf_counter() - start
                n_targets = len(world_to_cell)
                print(f"{source:22s} {n_windows:6d} windows {n_targets:6d} targets "
                      f"(mean {neighbours.mean():4.1f} neighbours): label {n_windows / label_s:8,.0f} windows/s "
                      f"{n_targets / label_s:8,.0f} targets/s | patches {n_targets / warp_s:8,.0f} patches/s")  # fmt: skip
                totals += (n_windows, n_targets, label_s, warp_s)
            rates.append((totals[1] / totals[2], totals[0] / totals[2], totals[1] / totals[3]))
            print(f"{'all':22s} {int(totals[0]):6d} windows {int(totals[1]):6d} targets: label {rates[-1][1]:8,.0f} windows/s "
                  f"{rates[-1][0]:8,.0f} targets/s | patches {rates[-1][2]:8,.0f} patches/s")  # fmt: skip
    if args.repeats > 1:
        targets, windows, patches = np.asarray(rates).T
        print(f"median of {args.repeats} passes: label {np.median(windows):,.0f} windows/s {np.median(targets):,.0f} targets/s "
              f"(targets/s {targets.min():,.0f}-{targets.max():,.0f}) | patches {np.median(patches):,.0f} patches/s "
              f"({patches.min():,.0f}-{patches.max():,.0f})")  # fmt: skip

if __name__ == "__main__":
    main()
