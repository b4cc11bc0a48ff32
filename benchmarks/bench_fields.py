"""Throughput of field rasterisation (trajectories/s) and patch warping (patches/s).

Realistic batch: random-walk pedestrian samples of 20 steps (~0.4 m per step, gently turning),
each in its own agent frame (a 24 m x 24 m patch, agent centred, w = 1.125 m; by default 32 x 32
cells of 0.75 m as in conf/fields, `--cells 64` for the earlier 0.375 m grid), and agent-frame
patches cut from a synthetic 576 x 720 scene image (ETH/UCY size).

    .venv/bin/python benchmarks/bench_fields.py [--trajectories 20000] [--repeats 3] [--cells 32]
"""

import argparse
import time

import numpy as np
import torch

from potential_field.fields.potential import potential_values_batch
from potential_field.fields.raster import rasterize_potentials
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell, transform_points
from potential_field.patches.warp import warp_patches


def random_walks(rng: np.random.Generator, n: int, steps: int, step_m: float) -> np.ndarray:
    """(n, steps, 2) world-meter walks with step lengths ~ step_m and a slowly drifting heading."""
    turns = np.cumsum(rng.normal(scale=0.15, size=(n, steps - 1)), axis=1)
    heading = rng.uniform(-np.pi, np.pi, (n, 1)) + turns
    length = np.clip(rng.normal(step_m, 0.1 * step_m, (n, steps - 1)), 0.0, None)
    moves = np.stack([np.cos(heading), np.sin(heading)], -1) * length[..., None]
    start = rng.uniform(0.0, 15.0, (n, 1, 2))
    return np.concatenate([start, start + np.cumsum(moves, axis=1)], axis=1)


def best_seconds(run, repeats: int) -> float:
    """Fastest of `repeats` timed calls of run(), after one warm-up call."""
    run()
    timings = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        timings.append(time.perf_counter() - start)
    return min(timings)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectories", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cells", type=int, default=32, help="cells per side of the 24 m patch")
    args = parser.parse_args()

    rng = np.random.default_rng(0)
    size = (args.cells, args.cells)
    geometry = PatchGeometry.centred(args.cells, args.cells, 24.0 / args.cells)
    width_cells = 1.125 / geometry.metres_per_cell
    xy_world = random_walks(rng, args.trajectories, 20, 0.4)
    world_to_cell = agent_world_to_cell(xy_world[:, :8], geometry)
    points_cr = transform_points(world_to_cell, xy_world)
    potentials = potential_values_batch(xy_world)
    valid = np.ones(potentials.shape, bool)

    raster_s = best_seconds(
        lambda: rasterize_potentials(points_cr, potentials, valid, size, width_cells), args.repeats
    )
    image = rng.integers(0, 256, (576, 720, 3), dtype=np.uint8)
    image_to_world = np.array([[0.025, 0.0, 0.0], [0.0, 0.025, 0.0], [0.0, 0.0, 1.0]])
    warp_s = best_seconds(lambda: warp_patches(image, image_to_world, world_to_cell, size), args.repeats)

    print(f"threads: torch {torch.get_num_threads()}, batch {args.trajectories} x 20 steps, {args.cells}x{args.cells} cells, w={width_cells:g} cells")
    print(f"rasterisation: {args.trajectories / raster_s:,.0f} trajectories/s ({raster_s:.3f} s per batch)")
    print(f"patch warp:    {args.trajectories / warp_s:,.0f} patches/s ({warp_s:.3f} s per batch)")


if __name__ == "__main__":
    main()
