"""``potential-field``: the user-facing command (``predict`` on your own tracks)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pyarrow as pa

from potential_field.config import load_params, run_stage
from potential_field.data.atomic import write_parquet
from potential_field.data.checks import apply_homography, check_image, load_homography
from potential_field.errors import InputError
from potential_field.geometry.frames import geometry_of
from potential_field.patches.stage import read_image
from potential_field.prediction.predictor import PRECISIONS, FoldNetworks
from potential_field.prediction.user_tracks import observed_window, predict_tracks, read_tracks


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="potential-field", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    predict = commands.add_parser("predict", help="K predicted futures per agent of your own tracks")
    predict.add_argument("--tracks", type=Path, required=True, help="CSV or Parquet: frame, agent_id, x, y (meters)")
    predict.add_argument("--scene", help="an ETH/UCY scene (its image and homography): eth, hotel, univ, zara1, zara2")
    predict.add_argument("--image", type=Path, help="your own scene image (with --homography) instead of --scene")
    predict.add_argument("--homography", type=Path, help="3x3 image->world homography, [x, y, 1] ~ H [u, v, 1]")
    predict.add_argument("--fold", help="whose trained networks to use (default: the fold held out on --scene)")
    predict.add_argument("--out", type=Path, required=True, help="output Parquet: agent_id, sample (-1 = mean), step, frame, x, y")
    predict.add_argument("--plot", type=Path, help="optional PNG of the predictions over the scene image")
    predict.add_argument("--k", type=int, default=None, help="samples per agent (default: eval.k_samples)")
    predict.add_argument("--seed", type=int, default=0)
    predict.add_argument("--precision", choices=PRECISIONS, default="fp32",
                         help="network arithmetic: fp32 (as evaluated) or bf16 (faster on CPUs with AMX / AVX-512 BF16)")
    predict.add_argument("--params", type=Path, default=Path("params.yaml"))
    predict.add_argument("--models", type=Path, default=Path("models"))
    return parser


def scene_source(args: argparse.Namespace, data_cfg: dict) -> tuple[Path, np.ndarray, str]:
    """(image path, H, default fold) from --scene or --image/--homography."""
    if args.image or args.homography:
        if not (args.image and args.homography):
            raise InputError("--image/--homography", "give both your scene image and its homography")
        check_image(args.image)
        return args.image, load_homography(args.homography), ""
    views = sorted({entry["view"] for entry in data_cfg["scenes"].values()})
    if args.scene not in views:
        raise InputError("--scene", f"unknown scene {args.scene!r} (known: {', '.join(views)}; or give --image and --homography)")
    root = Path(data_cfg["root"])
    image = root / args.scene / data_cfg["image"]
    check_image(image)
    return image, load_homography(root / args.scene / data_cfg["homography"]), args.scene


def predict(args: argparse.Namespace) -> None:
    params = load_params(args.params)
    data_cfg = params["data"]["eth_ucy"]
    image_path, image_to_world, default_fold = scene_source(args, data_cfg)
    fold = args.fold or default_fold
    if fold not in params["evaluations"] or params["evaluations"][fold]["dataset"] != "eth_ucy":
        known = [f for f, run in params["evaluations"].items() if run["dataset"] == "eth_ucy"]
        raise InputError("--fold", f"unknown fold {fold!r} (known: {', '.join(known)})")
    k = int(args.k if args.k is not None else params["eval"]["k_samples"])
    if k < 1:
        raise InputError("--k", f"needs at least one sample, got {k}")
    windows = params["windows"]["eth_ucy"]
    obs_len, pred_len = int(windows["obs_len"]), int(windows["pred_len"])
    frames_per_step = int(data_cfg["frames_per_step"])
    tracks = read_tracks(args.tracks)
    window = observed_window(tracks, obs_len, frames_per_step, args.tracks)  # every input checked before the networks load
    geometry = geometry_of(params["fields"]["eth_ucy"])
    networks = FoldNetworks.load(args.models / "eth_ucy" / fold, params["model"], geometry.hw, obs_len, pred_len,
                                 args.precision)  # fmt: skip
    image = read_image(image_path)
    result = predict_tracks(window, image, image_to_world, networks, geometry, params["fields"]["eth_ucy"], frames_per_step, k, args.seed)
    write_parquet(pa.Table.from_pandas(result, preserve_index=False), args.out)
    if args.plot:
        from potential_field.plotting.fields import save
        from potential_field.plotting.predictions import predictions_figure

        world_to_px = np.linalg.inv(image_to_world)
        _, xy, present, _ = window
        full = present.all(axis=1)
        history = [apply_homography(world_to_px, track) for track in xy[full]]
        to_px = lambda a: apply_homography(world_to_px, a.reshape(-1, 2)).reshape(a.shape)  # noqa: E731
        ordered = result.sort_values(["agent_id", "sample", "step"])
        futures = ordered[["x", "y"]].to_numpy().reshape(full.sum(), k + 1, pred_len, 2)
        save(predictions_figure(image, history, to_px(futures[:, 0]), to_px(futures[:, 1:]), f"{args.tracks.name}: fold {fold}, K = {k}"), args.plot)
    print(f"predict: {result.agent_id.nunique()} agents x (mean + {k} samples) x {pred_len} steps -> {args.out}")


def main(argv: list[str] | None = None) -> None:
    args = _parser().parse_args(argv)
    if args.command == "predict":
        run_stage(lambda _: predict(args))


if __name__ == "__main__":
    main()
