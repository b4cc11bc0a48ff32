"""The real data against ``data.<dataset>.limits``: largest |coordinate| and fastest steps per dataset.

The chosen ``max_speed_mps`` must let every bundled file through with a margin; this prints what it
must let through. Reads data/raw through the ingest readers (every check on), writes nothing.

    python benchmarks/data_limits.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from potential_field.config import load_params
from potential_field.data import eth_ucy, sdd
from potential_field.data.text_table import read_text_table


def steps(frame: np.ndarray, agent: np.ndarray, xy: np.ndarray, seconds_per_frame: float) -> np.ndarray:
    """Speed (m/s) of every step between an agent's consecutive rows."""
    order = np.lexsort((frame, agent))
    same = np.diff(agent[order]) == 0
    metres = np.linalg.norm(np.diff(xy[order], axis=0), axis=1)
    return metres[same] / (np.diff(frame[order])[same] * seconds_per_frame)


def report(name: str, files: dict[str, tuple[np.ndarray, float]], limits: dict) -> None:
    speeds = np.concatenate([s for s, _ in files.values()])
    fastest = sorted(((float(s.max()), f) for f, (s, _) in files.items() if len(s)), reverse=True)[:3]
    bound = max(c for _, c in files.values())
    print(f"{name}: {len(speeds)} steps; fastest {', '.join(f'{v:.1f} m/s ({f})' for v, f in fastest)}; "
          f"99.99th percentile {np.quantile(speeds, 0.9999):.1f} m/s; largest |coordinate| {bound:.1f} m; "
          f"limits: {limits['max_speed_mps']:g} m/s, {limits['world_bound_m']:g} m")  # fmt: skip


def main() -> None:
    data = load_params()["data"]
    cfg = data["eth_ucy"]
    _, paths = eth_ucy.collect_folds(Path(cfg["root"]) / cfg["splits_dir"], list(cfg["folds"]))
    files = {}
    for name, path in sorted(paths.items()):
        frame, agent, xy, _ = eth_ucy.read_split_file(path, cfg)
        files[name] = (steps(frame, agent, xy, cfg["seconds_per_step"] / cfg["frames_per_step"]), float(np.abs(xy).max()))
    report("eth_ucy", files, cfg["limits"])

    cfg = data["sdd_trajnet"]
    files = {}
    for split in cfg["splits"]:
        for path in sorted((Path(cfg["root"]) / cfg["split_dir"] / split).glob("*.txt")):
            table = read_text_table(path, 4)
            xy = np.stack([table.numeric(2, "x"), table.numeric(3, "y")], axis=1)
            speed = steps(table.integer(0, "frame"), table.integer(1, "agent id"), xy, cfg["seconds_per_step"] / cfg["frames_per_step"])
            files[f"{split}/{path.name}"] = (speed, float(np.abs(xy).max()))
    report("sdd_trajnet", files, cfg["limits"])

    cfg = data["sdd_raw"]
    root = Path(cfg["root"])
    scales = sdd.read_estimated_scales(root / cfg["scales_file"])
    files = {}
    for path in sorted(root.glob(cfg["annotations_glob"])):
        video = f"{path.parent.parent.name}_{path.parent.name.removeprefix('video')}"
        rows = sdd.read_raw_annotations(path, cfg, scales[video])
        xy = rows["uv"] * scales[video]
        files[video] = (steps(rows["frame"], rows["agent_id"], xy, cfg["seconds_per_step"] / cfg["frames_per_step"]), float(np.abs(xy).max()))
    report("sdd_raw (rows kept, 0.4 s apart)", files, cfg["limits"])


if __name__ == "__main__":
    main()
