"""Where the time of the user's predict path goes, part by part (issue 36), after `make repro`.

The path is `potential-field predict`'s (``prediction.user_tracks``) on a test scene's own tracks: the
CSV read and checked (``read_tracks``), then one call per frame of the grid, each predicting every
fully observed agent of its last ``obs_len`` steps (``checked_window`` + ``predict_tracks`` +
``prediction_table``, as the command and the MLflow model do), then the whole table written. Each
part is timed where it runs, by wrapping the functions ``predict_tracks`` calls (the targets'
rasters and neighbour channels, the patch warps, the rollout, the samples, the conversion back to
the world) and by forward hooks on each network; nothing of the path is rewritten here, so the split
measures the code users run. The one-time costs (loading the networks, the scene image) are listed
apart. Last, the latency of one call on the frame whose agent count is nearest 20 (median of
``--repeats``).

``--runtime onnxruntime`` runs the exported graph (``prediction.exported``: the networks, rollout and
samples in one ONNX Runtime call, timed as one part) instead of torch. ``--parity`` instead compares the
two runtimes on every ETH/UCY fold's test scene (every ``--every``-th frame): the largest distance
between their predictions, in meters, over all agents, the mean and the K samples.

    .venv/bin/python benchmarks/bench_predict_split.py [--fold zara2] [--k 20] [--every 1] [--repeats 20] [--runtime torch|onnxruntime]
    .venv/bin/python benchmarks/bench_predict_split.py --parity [--every 10]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import torch

from potential_field.config import read_params, read_yaml
from potential_field.prediction import exported, predictor, user_tracks
from potential_field.prediction.outputs import write_table

SPENT: dict[str, float] = defaultdict(float)
CALLS: dict[str, int] = defaultdict(int)


def timed(name: str, function: Callable[..., Any]) -> Callable[..., Any]:
    """``function`` that adds its wall time to ``SPENT[name]``."""

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            SPENT[name] += time.perf_counter() - start
            CALLS[name] += 1

    return wrapper


def hook_networks(networks: predictor.FoldNetworks) -> None:
    """Forward hooks that time each network of ``networks`` (``net: <name>``; the motion networks' parts,
    which run one by one, as ``net: motion.<part>``)."""
    parts = [(f"{name}.{part}", module) for name, net in networks.nets.items() if isinstance(net, torch.nn.ModuleDict) for part, module in net.items()]
    for name, net in [*((n, m) for n, m in networks.nets.items() if not isinstance(m, torch.nn.ModuleDict)), *parts]:
        started: list[float] = []
        net.register_forward_pre_hook(lambda module, args, started=started: started.append(time.perf_counter()))
        net.register_forward_hook(lambda module, args, out, name=name, started=started: timed_hook(f"net: {name}", started))


def timed_hook(name: str, started: list[float]) -> None:
    SPENT[name] += time.perf_counter() - started.pop()
    CALLS[name] += 1


def instrument() -> None:
    """Wrap what ``predict_tracks`` and ``predict_fields`` call with timers, by the names they look up."""
    for name, part in (("observe_targets", "inputs: agent frames and neighbours"), ("neighbours_field", "inputs: neighbour field B"),
                       ("observed_features", "inputs: observed features"), ("neighbour_states", "inputs: neighbour states"),
                       ("warp_patches", "inputs: patch warps"), ("agent_world_to_cell", "inputs: agent frames"),
                       ("draw_noise", "samples: noise"), ("to_world", "outputs: back to the world")):  # fmt: skip
        setattr(user_tracks, name, timed(part, getattr(user_tracks, name)))
    predictor.rollout = timed("rollout: single prediction", predictor.rollout)
    predictor.draw_samples = timed("samples: K rollouts", predictor.draw_samples)
    predictor.FoldNetworks.fields = timed("fields: the networks and their fusion", predictor.FoldNetworks.fields)
    exported.ExportedPath.cells = timed("graph: networks, rollout and samples (onnxruntime)", exported.ExportedPath.cells)


def fold_path(fold: str, params: dict, runtime: str, sampler: dict, k: int) -> predictor.FoldNetworks | exported.ExportedPath:
    """The fold's torch networks, or its exported graph (from the cache, exported first when it is not there)."""
    fold_dir, owner = Path("models/eth_ucy") / fold, ("eth_ucy", fold)
    networks = lambda: user_tracks.fold_networks(fold_dir, params, "eth_ucy", owner=owner)  # noqa: E731
    return networks() if runtime == "torch" else exported.cached_path(networks, fold_dir, owner, params, "eth_ucy", sampler, k)


def scene_calls(tracks: pd.DataFrame, scene: user_tracks.Scene, params: dict, every: int, source: Path) -> list[user_tracks.Window]:
    """The checked window of every ``every``-th frame of the grid that has a fully observed agent."""
    obs_len, frames_per_step = int(params["windows"]["eth_ucy"]["obs_len"]), int(params["data"]["eth_ucy"]["frames_per_step"])
    frames = np.unique(tracks.frame.to_numpy())
    windows = []
    for end in frames[obs_len - 1 :: every]:
        shown = tracks[(tracks.frame <= end) & (tracks.frame > end - obs_len * frames_per_step)]
        try:
            windows.append(user_tracks.checked_window(shown, scene, params, "eth_ucy", source))
        except user_tracks.InputError:  # no agent observed for all obs_len steps at this frame
            continue
    return windows


def parity(params: dict, k: int, every: int) -> None:
    """The largest distance between the torch and the exported path's predictions on every fold's test scene."""
    data_cfg, sampler = params["data"]["eth_ucy"], params["sampler"]
    for fold in [f for f, run in params["evaluations"].items() if run["dataset"] == "eth_ucy"]:
        test_file, raw, scene_dir = test_tracks(fold, data_cfg)
        scene = user_tracks.Scene.read(scene_dir / data_cfg["image"], scene_dir / data_cfg["homography"], data_cfg, "eth_ucy")
        with tempfile.TemporaryDirectory() as tmp:
            csv_path = Path(tmp) / "tracks.csv"
            raw.to_csv(csv_path, index=False)
            windows = scene_calls(user_tracks.read_tracks(csv_path, data_cfg), scene, params, every, csv_path)
        paths = {runtime: fold_path(fold, params, runtime, sampler, k) for runtime in ("torch", "onnxruntime")}
        gaps = []  # per call: each agent's mean and samples, their largest coordinate distance (N, 1 + K)
        for window in windows:
            torch_path, graph = (user_tracks.predict_table(window, scene, paths[r], params, "eth_ucy", k, 0, sampler) for r in paths)
            gaps.append(np.abs(torch_path.futures - graph.futures).max(axis=(2, 3)))
        gap = np.concatenate(gaps)
        print(f"parity {fold} ({test_file}): {len(windows)} calls, {len(gap):,} agents x (1 + {k}): largest distance {gap.max():.2e} m, "
              f"of the mean predictions {gap[:, 0].max():.2e} m; {(gap[:, 1:] > 1e-4).sum()} of {gap[:, 1:].size:,} samples beyond 1e-4 m")  # fmt: skip


def test_tracks(fold: str, data_cfg: dict) -> tuple[str, pd.DataFrame, Path]:
    """An ETH/UCY fold's test file: its name, its rows (frame, agent_id as integers; x, y) and the folder
    of its scene's image and homography."""
    return split_tracks(fold, data_cfg, "test", 0)


def split_tracks(fold: str, data_cfg: dict, split: str, index: int) -> tuple[str, pd.DataFrame, Path]:
    """The ``index``-th file of an ETH/UCY fold's ``split`` (test, train, val), as ``test_tracks``."""
    name = read_yaml(Path("data/trajectories/eth_ucy_splits.json")).value()[fold][split][index]
    raw = pd.read_csv(Path(data_cfg["root"]) / "sgan_splits" / fold / split / name, sep=r"\s+", header=None, names=["frame", "agent_id", "x", "y"])
    view = next(scene["view"] for prefix, scene in data_cfg["scenes"].items() if name.startswith(prefix))
    return name, raw.astype({"frame": "int64", "agent_id": "int64"}), Path(data_cfg["root"]) / view


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fold", default="zara2", help="an ETH/UCY fold: its networks and its test scene's tracks")
    parser.add_argument("--k", type=int, default=20)
    parser.add_argument("--every", type=int, default=1, help="predict on every n-th frame of the grid")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--runtime", choices=exported.RUNTIMES, default="torch")
    parser.add_argument("--parity", action="store_true", help="compare the two runtimes on every fold's test scene instead")
    args = parser.parse_args()
    params = read_params(Path("params.yaml"))
    data_cfg = params["data"]["eth_ucy"]
    torch.set_num_threads(int(params["train"]["common"]["torch_threads"]))
    if args.parity:
        parity(params, user_tracks.check_sampling(params, args.k, 0, "--", params["sampler"]), args.every)
        return
    test_file, raw, scene_dir = test_tracks(args.fold, data_cfg)
    with tempfile.TemporaryDirectory() as tmp:
        csv_path = Path(tmp) / "tracks.csv"
        raw.to_csv(csv_path, index=False)
        once: dict[str, float] = {}
        start = time.perf_counter()
        scene = user_tracks.Scene.read(scene_dir / data_cfg["image"], scene_dir / data_cfg["homography"], data_cfg, "eth_ucy")
        once["scene image and homography"] = time.perf_counter() - start
        start = time.perf_counter()
        sampler = params["sampler"]
        k = user_tracks.check_sampling(params, args.k, 0, "--", sampler)
        networks = fold_path(args.fold, params, args.runtime, sampler, k)
        once[f"networks loaded ({args.runtime})"] = time.perf_counter() - start
        if args.runtime == "torch":
            hook_networks(networks)
        instrument()
        tracks = timed("read and check the CSV", user_tracks.read_tracks)(csv_path, data_cfg)
        total = time.perf_counter()
        windows = timed("window: the observed steps", scene_calls)(tracks, scene, params, args.every, csv_path)
        tables, agents, calls, per_call = [], 0, 0, []  # per call: its agents, its last frame, its window
        for window in windows:
            prediction = user_tracks.predict_table(window, scene, networks, params, "eth_ucy", k, 0, sampler)
            per_call.append((len(prediction.agent_ids), int(window.last_frame), window))
            tables.append(prediction.table)
            agents += len(prediction.agent_ids)
            calls += 1
        start = time.perf_counter()
        write_table(pa.concat_tables(tables), Path(tmp) / "predictions.parquet", ".parquet")
        SPENT["outputs: table written (Parquet)"] += time.perf_counter() - start
        CALLS["outputs: table written (Parquet)"] += 1
        total = time.perf_counter() - total + SPENT["read and check the CSV"]
    networks_total = sum(v for key, v in SPENT.items() if key.startswith("net: "))
    print(f"fold {args.fold}, {test_file}: {calls} calls (every {args.every}. frame), {agents:,} agent predictions, K = {k} ({sampler['name']}), "
          f"torch threads {torch.get_num_threads()}, runtime {args.runtime}")  # fmt: skip
    print(f"whole path: {total:.2f} s, {agents / total:,.0f} agents/s")
    for name, seconds in sorted(SPENT.items(), key=lambda item: -item[1]):
        inside = " (inside fields)" if name.startswith("net: ") else ""
        print(f"  {name:42s} {seconds:7.2f} s  {100 * seconds / total:5.1f} %  {CALLS[name]:6d} calls{inside}")
    if args.runtime == "torch":
        glue = SPENT["fields: the networks and their fusion"] - networks_total
        print(f"  {'fields minus the networks (fusion, glue)':42s} {glue:7.2f} s  {100 * glue / total:5.1f} %")
    for name, seconds in once.items():
        print(f"  once: {name:36s} {seconds:7.2f} s")
    count, chosen, window = min(per_call, key=lambda call: abs(call[0] - 20))
    timings = []
    for _ in range(args.repeats):
        started = time.perf_counter()
        user_tracks.predict_table(window, scene, networks, params, "eth_ucy", k, 0, sampler)
        timings.append(time.perf_counter() - started)
    print(f"one call of {count} agents (frame {chosen}): {1000 * float(np.median(timings)):.1f} ms (median of {args.repeats})")


if __name__ == "__main__":
    main()
