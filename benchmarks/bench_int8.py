"""int8 for the exported predict path (issue 36 item 3), after `make repro`: is it free on this CPU?

The fold's exported graph (``prediction.exported``) is quantized by ONNX Runtime's own post-training
static quantization (``onnxruntime.quantization.quantize_static``: QDQ format, the convolutions and
transposed convolutions only, int8 weights per channel, uint8 activations), calibrated on the network
inputs of one of the fold's training files (``--calibration-file``, its windows as ``predict`` builds
them, every ``--every``-th frame). Then, on the fold's test scene (every ``--every``-th frame), it
measures what the adoption rule of issue 36 needs: bounds of how far the scene's ADE and minADE can
move (an agent's ADE moves by at most the mean distance between its fp32 and int8 predictions, its
minADE by at most the largest such distance over its K samples; the scene's are means over agents),
and the latency of a call of the agent
count nearest 20, fp32 and int8 alternating in one process (median of ``--repeats``).

    .venv/bin/python benchmarks/bench_int8.py [--fold zara2] [--calibration-file 2] [--every 5] [--repeats 20]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from bench_predict_split import fold_path, scene_calls, split_tracks
from potential_field.config import read_params
from potential_field.prediction import exported, user_tracks


def windows_of(fold: str, params: dict, split: str, index: int, every: int) -> tuple[user_tracks.Scene, list[user_tracks.Window]]:
    """The scene and the checked windows of the ``index``-th file of the fold's ``split``."""
    data_cfg = params["data"]["eth_ucy"]
    _, raw, scene_dir = split_tracks(fold, data_cfg, split, index)
    scene = user_tracks.Scene.read(scene_dir / data_cfg["image"], scene_dir / data_cfg["homography"], data_cfg, "eth_ucy")
    with tempfile.TemporaryDirectory() as tmp:
        csv_path = Path(tmp) / "tracks.csv"
        raw.to_csv(csv_path, index=False)
        return scene, scene_calls(user_tracks.read_tracks(csv_path, data_cfg), scene, params, every, csv_path)


def main() -> None:
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fold", default="zara2")
    parser.add_argument("--calibration-file", type=int, default=2, help="which of the fold's training files calibrates (an index)")
    parser.add_argument("--every", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    params = read_params(Path("params.yaml"))
    torch.set_num_threads(int(params["train"]["common"]["torch_threads"]))
    sampler, k = params["sampler"], int(params["eval"]["k_samples"])
    fp32 = fold_path(args.fold, params, "onnxruntime", sampler, k)
    feeds: list[dict[str, np.ndarray]] = []
    original = exported.ExportedPath.cells

    def recording(self: exported.ExportedPath, batch: dict, noise: exported.SamplerNoise) -> np.ndarray:
        feeds.append(self.feed(batch, noise))
        return original(self, batch, noise)

    exported.ExportedPath.cells = recording
    scene, windows = windows_of(args.fold, params, "train", args.calibration_file, args.every)
    for window in windows:
        user_tracks.predict_table(window, scene, fp32, params, "eth_ucy", k, 0, sampler)
    exported.ExportedPath.cells = original

    class Calibration(CalibrationDataReader):
        def __init__(self) -> None:
            self.remaining = iter(feeds)

        def get_next(self) -> dict[str, np.ndarray] | None:
            return next(self.remaining, None)

    with tempfile.TemporaryDirectory() as tmp:
        graph = Path(tmp) / "int8.onnx"
        started = time.perf_counter()
        quantize_static(str(fp32.graph), str(graph), Calibration(), quant_format=QuantFormat.QDQ,
                        op_types_to_quantize=["Conv", "ConvTranspose"], per_channel=True,
                        activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8)  # fmt: skip
        print(f"quantized on {len(feeds)} calibration batches of the fold's training file {args.calibration_file} in {time.perf_counter() - started:.1f} s")
        int8 = exported.ExportedPath(graph)
        scene, windows = windows_of(args.fold, params, "test", 0, args.every)
        shifts = []  # per agent: the mean step distance of its single prediction, and the largest of its K samples'
        for window in windows:
            a, b = (user_tracks.predict_table(window, scene, path, params, "eth_ucy", k, 0, sampler).futures for path in (fp32, int8))
            agent_ade = np.linalg.norm(a - b, axis=-1).mean(axis=-1)  # (N, 1 + K)
            shifts.append(np.stack([agent_ade[:, 0], agent_ade[:, 1:].max(axis=1)], axis=1))
        single, best = np.concatenate(shifts).mean(axis=0)
        print(f"test scene, {len(windows)} calls: the scene's ADE moves by at most {single:.4f} m, its minADE by at most {best:.4f} m "
              "(the mean over agents of how far each one's prediction, resp. its farthest-moved sample, moves; "
              "issue 36 adopts int8 where both move by at most 0.005 m)")  # fmt: skip
        count, chosen = min(((int(w.present.all(axis=1).sum()), w) for w in windows), key=lambda item: abs(item[0] - 20))
        timings: dict[str, list[float]] = {"fp32": [], "int8": []}
        for _ in range(args.repeats):
            for name, path in (("fp32", fp32), ("int8", int8)):
                started = time.perf_counter()
                user_tracks.predict_table(chosen, scene, path, params, "eth_ucy", k, 0, sampler)
                timings[name].append(time.perf_counter() - started)
        print(f"one call of {count} agents: " + ", ".join(f"{name} {1000 * float(np.median(t)):.1f} ms" for name, t in timings.items()))


if __name__ == "__main__":
    main()
