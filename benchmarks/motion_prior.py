"""Which velocity estimate to extrapolate: constant velocity from the least-squares velocity over the
last k observed positions (k = 2 is the last step), on every ETH/UCY fold's validation files.

The estimate is the agent frame's heading and psi's base speed (``fields.<ds>.geometry.heading:
least_squares`` with ``heading_steps: k``, ``model.speed.base_speed_steps: k``); this measures the
prior itself, straight lines at that velocity, in meters: per fold (its val files), then per val
file with the heading's and the speed's k chosen apart. Validation files only.

    .venv/bin/python benchmarks/motion_prior.py
"""

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from potential_field.config import read_params
from potential_field.geometry.frames import least_squares_velocity
from potential_field.windows.schema import fixed_list_to_numpy

STEPS = (2, 3, 4, 5, 6, 8)


def errors(observed: np.ndarray, future: np.ndarray, heading_k: int, speed_k: int) -> tuple[float, float]:
    """ADE/FDE (m) of the straight line along the heading estimate at the speed estimate's length."""
    heading, speed = least_squares_velocity(observed, heading_k), least_squares_velocity(observed, speed_k)
    unit = heading / np.maximum(np.linalg.norm(heading, axis=1, keepdims=True), 1e-9)
    step = unit * np.linalg.norm(speed, axis=1, keepdims=True)
    predicted = observed[:, -1, None] + np.arange(1, future.shape[1] + 1)[None, :, None] * step[:, None]
    distance = np.linalg.norm(predicted - future, axis=-1)
    return float(distance.mean()), float(distance[:, -1].mean())


def main() -> None:
    params = read_params(Path("params.yaml"))
    windows = params["windows"]["eth_ucy"]
    obs_len, steps = int(windows["obs_len"]), int(windows["obs_len"]) + int(windows["pred_len"])
    table = pq.read_table("data/windows/eth_ucy.parquet", columns=["source_file", "is_target", "xy"], filters=[("is_target", "=", True)])
    files = table["source_file"].to_numpy(zero_copy_only=False)
    xy = fixed_list_to_numpy(table["xy"], (steps, 2)).astype(np.float64)
    splits = json.loads(Path("data/trajectories/eth_ucy_splits.json").read_text())
    print("fold (val targets): ADE/FDE m for k =", ", ".join(map(str, STEPS)))
    for fold, split in splits.items():
        rows = np.isin(files, split["val"])
        scores = [errors(xy[rows, :obs_len], xy[rows, obs_len:], k, k) for k in STEPS]
        print(f"{fold} ({rows.sum()}): " + " | ".join(f"k={k} {a:.3f}/{f:.3f}" for k, (a, f) in zip(STEPS, scores)))
    print("val file (targets): ADE m, heading k x speed k")
    for name in sorted({f for split in splits.values() for f in split["val"]}):
        rows = files == name
        scores = {(h, s): errors(xy[rows, :obs_len], xy[rows, obs_len:], h, s)[0] for h in (2, 3, 4) for s in (2, 3, 4, 8)}
        print(f"{name} ({rows.sum()}): " + " ".join(f"h{h}s{s} {a:.3f}" for (h, s), a in scores.items()))


if __name__ == "__main__":
    main()
