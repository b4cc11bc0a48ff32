"""Peak memory of the two hostile inputs of issue 17, class 2, each in a fresh process (Linux wait4).

* ``windows``: the real ETH/UCY trajectories (data/trajectories/eth_ucy.parquet) plus one extra
  agent's single row at frame 20,000,000 in one file, through the ``windows`` stage code (the dense
  steps x agents grid this replaced allocated 4.4 GiB for it); and the same without that row, whose
  windows it must equal.
* ``predict``: ``potential-field predict`` on N agents in one call (default 10,000, the
  ``predict.max_agents`` limit), each walking 8 observed steps at 1.25 m/s inside the zara1 scene
  image (so every point is inside the scene: a crowd of ~50 agents per m^2, each target with
  thousands of neighbours within r = 5 m), with K samples (20, and ``predict.max_k``).
  Needs the zara1 networks (``dvc repro train@zara1``).

    .venv/bin/python benchmarks/bench_hostile_memory.py [--agents 10000] [--out benchmarks/results/hostile_memory.json] [--case predict --runtime onnxruntime]

Prints a Markdown table (peak resident set in MB, wall and CPU seconds) and writes the JSON record.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from potential_field.config import read_yaml

GAP_FRAME = 20_000_000


def measured(command: list[str]) -> dict[str, float]:
    """Run ``command``; its peak resident set (MB, ``ru_maxrss`` from wait4), wall and CPU seconds."""
    started = time.monotonic()
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    output = child.stdout.read().decode(errors="replace")
    _, status, usage = os.wait4(child.pid, 0)
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({child.returncode}):\n{output[-3000:]}")
    return {"peak_rss_mb": round(usage.ru_maxrss / 1024, 1), "seconds": round(time.monotonic() - started, 1),
            "cpu_seconds": round(usage.ru_utime + usage.ru_stime, 1), "output": output.strip().splitlines()[-1:]}  # fmt: skip


def windows_case(trajectories: Path, out: Path, gap: bool) -> None:
    """(child) Windows of the ETH/UCY trajectories, with or without one row at frame 20,000,000."""
    from potential_field.windows.stage import make_windows

    params = read_yaml(Path("params.yaml")).value()
    table = pq.read_table(trajectories)
    if gap:
        first = table.slice(0, 1)  # a copy of the first row: same file, a new agent, far in the future
        extra = first.set_column(table.schema.get_field_index("frame"), "frame", pa.array([GAP_FRAME], pa.int64()))
        new_id = pc.max(table["agent_id"]).as_py() + 1
        extra = extra.set_column(table.schema.get_field_index("agent_id"), "agent_id", pa.array([new_id], pa.int64()))
        table = pa.concat_tables([table, extra.cast(table.schema)])
        trajectories = out.with_suffix(".input.parquet")
        pq.write_table(table, trajectories)
    counts = make_windows(trajectories, params["windows"]["eth_ucy"], params["data"]["eth_ucy"], out)
    print(f"windows: {counts} from {table.num_rows} rows, frames {pc.min(table['frame']).as_py()}..{pc.max(table['frame']).as_py()}")


def crowd_tracks(path: Path, agents: int, seed: int = 0) -> None:
    """``agents`` walkers of 8 steps (10 frames apart, 0.5 m per step) inside the zara1 image."""
    from potential_field.data.checks import apply_homography, load_homography

    params = read_yaml(Path("params.yaml")).value()
    data = params["data"]["eth_ucy"]
    root = Path(data["root"]) / "zara1"
    import cv2

    height, width = cv2.imread(str(root / data["image"])).shape[:2]
    corners = apply_homography(load_homography(root / data["homography"]), np.array([[0, 0], [width, 0], [0, height], [width, height]], float))
    low, high = corners.min(axis=0), corners.max(axis=0)
    margin = 0.2 * (high - low) + 3.5  # the walk (3.5 m) stays in the inner 60 % of the image's box
    rng = np.random.default_rng(seed)
    start = rng.uniform(low + margin, high - margin, (agents, 2))
    heading = rng.uniform(0, 2 * np.pi, agents)
    xy = start[:, None] + 0.5 * np.arange(8)[None, :, None] * np.stack([np.cos(heading), np.sin(heading)], 1)[:, None]
    frame = np.tile(np.arange(8) * int(data["frames_per_step"]), agents)
    agent = np.repeat(np.arange(1, agents + 1), 8)
    pa_table = pa.table({"frame": frame, "agent_id": agent, "x": xy[..., 0].reshape(-1), "y": xy[..., 1].reshape(-1)})
    import pyarrow.csv as pacsv

    pacsv.write_csv(pa_table, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, default=10_000)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/hostile_memory.json"))
    parser.add_argument("--models", type=Path, default=Path("models"), help="trained networks: <models>/eth_ucy/zara1/*.ckpt")
    parser.add_argument("--k", type=int, action="append", help="K of the predict case (default: eval.k_samples and predict.max_k)")
    parser.add_argument("--case", choices=["windows", "predict"], action="append", help="run only these (default both)")
    parser.add_argument("--runtime", default="torch", help="predict's --runtime (onnxruntime: its first call exports the graph into the cache)")
    parser.add_argument("--child-windows", nargs=3, metavar=("TRAJECTORIES", "OUT", "GAP"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child_windows:
        trajectories, out, gap = args.child_windows
        windows_case(Path(trajectories), Path(out), gap == "1")
        return
    cases = args.case or ["windows", "predict"]
    params = read_yaml(Path("params.yaml")).value()
    results: dict[str, dict] = {}
    env_python = [sys.executable]
    with tempfile.TemporaryDirectory() as scratch:
        tmp = Path(scratch)
        if "windows" in cases:
            trajectories = Path("data/trajectories/eth_ucy.parquet")
            for name, gap in (("windows, eth_ucy as is", "0"), (f"windows, eth_ucy + 1 row at frame {GAP_FRAME:,}", "1")):
                out = tmp / f"windows_{gap}.parquet"
                results[name] = measured([*env_python, __file__, "--child-windows", str(trajectories), str(out), gap])
            same = pq.read_table(tmp / "windows_0.parquet").equals(pq.read_table(tmp / "windows_1.parquet"))
            results[f"windows, eth_ucy + 1 row at frame {GAP_FRAME:,}"]["same_windows_as_without_the_row"] = same
        if "predict" in cases:
            tracks = tmp / "crowd.csv"
            crowd_tracks(tracks, args.agents)
            command = str(Path(sys.executable).with_name("potential-field"))
            for k in args.k or sorted({int(params["eval"]["k_samples"]), int(params["predict"]["max_k"])}):
                name = f"predict, {args.agents:,} agents x 8 steps in zara1, K = {k}" + (f", {args.runtime}" if args.runtime != "torch" else "")
                results[name] = measured([command, "predict", "--tracks", str(tracks), "--scene", "zara1", "--k", str(k), "--runtime", args.runtime,
                                          "--out", str(tmp / "pred.parquet"), "--models", str(args.models)])  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    print("| case | peak RSS (MB) | wall (s) | CPU (s) |\n| --- | ---: | ---: | ---: |")
    for name, record in results.items():
        print(f"| {name} | {record['peak_rss_mb']:,.0f} | {record['seconds']:.1f} | {record['cpu_seconds']:.1f} |")


if __name__ == "__main__":
    main()
