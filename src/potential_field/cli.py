"""``potential-field``: the user-facing command (``predict`` on your own tracks)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from potential_field.config import load_params, run_stage, section
from potential_field.data.atomic import atomic_paths, disk_full_as_output_error
from potential_field.data.checks import apply_homography, check_image, load_homography
from potential_field.data.scene_checks import check_world_tracks, scene_limits
from potential_field.errors import InputError
from potential_field.geometry.frames import geometry_of
from potential_field.models.build import NETWORKS
from potential_field.patches.stage import read_image
from potential_field.prediction.outputs import TABLE_FORMATS, check_outputs, plot_formats, save_figure, write_table
from potential_field.prediction.predictor import PRECISIONS, FoldNetworks
from potential_field.prediction.user_tracks import observed_window, prediction_table, predict_tracks, read_tracks

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="potential-field", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    predict = commands.add_parser("predict", help="K predicted futures per agent of your own tracks")
    predict.add_argument("--tracks", type=Path, required=True, help="CSV or Parquet: frame, agent_id, x, y (meters)")
    predict.add_argument("--scene", help="an ETH/UCY scene (its image and homography): eth, hotel, univ, zara1, zara2")
    predict.add_argument("--image", type=Path, help="your own scene image (with --homography) instead of --scene")
    predict.add_argument("--homography", type=Path, help="3x3 image->world homography, [x, y, 1] ~ H [u, v, 1]")
    predict.add_argument("--fold", help="whose trained networks to use (default: the fold held out on --scene)")
    predict.add_argument("--out", type=Path, required=True, help="output table, .parquet or .csv: agent_id, sample (-1 = mean), step, frame, x, y")
    predict.add_argument("--plot", type=Path, help="optional image of the predictions over the scene image (.png, .pdf, .svg, .jpg, ...)")
    predict.add_argument("--k", type=int, default=None, help="samples per agent (default: eval.k_samples)")
    predict.add_argument("--seed", type=int, default=0)
    predict.add_argument("--sampler", help="how the K samples are drawn: a key of samplers in params.yaml (iid, qmc, mixture, endpoint; default: the headline sampler)")
    predict.add_argument("--precision", choices=PRECISIONS, default="fp32",
                         help="network arithmetic: fp32 (as evaluated) or bf16 (faster on CPUs with AMX / AVX-512 BF16)")
    predict.add_argument("--params", type=Path, default=Path("params.yaml"))
    predict.add_argument("--models", type=Path, default=Path("models"))
    return parser


def scene_source(args: argparse.Namespace, data_cfg: dict) -> tuple[Path, tuple[int, int], Path, np.ndarray, str]:
    """(image path, its checked (height, width), homography path, H, default fold) from --scene or --image/--homography."""
    if args.image or args.homography:
        if not (args.image and args.homography):
            raise InputError("--image/--homography", "give both your scene image and its homography")
        image_hw = check_image(args.image, scene_limits(data_cfg, "eth_ucy"))
        return args.image, image_hw, args.homography, load_homography(args.homography), ""
    views = sorted({entry["view"] for entry in data_cfg["scenes"].values()})
    if args.scene not in views:
        raise InputError("--scene", f"unknown scene {args.scene!r} (known: {', '.join(views)}; or give --image and --homography)")
    root = Path(data_cfg["root"])
    image, homography = root / args.scene / data_cfg["image"], root / args.scene / data_cfg["homography"]
    image_hw = check_image(image, scene_limits(data_cfg, "eth_ucy"))
    return image, image_hw, homography, load_homography(homography), args.scene


def _limited(value: int, limits: dict, key: str, where: str, what: str) -> None:
    """``value`` (of ``what``) must not exceed ``predict.<key>`` (one call's bounded memory)."""
    if value > int(limits[key]):
        raise InputError(where, f"{value} {what}, more than predict.{key}={limits[key]} (conf/predict/default.yaml: one call's memory bound)")


def predict(args: argparse.Namespace) -> None:
    params = load_params(args.params)
    limits = section(params, "predict", args.params)
    data_cfg = params["data"]["eth_ucy"]
    image_path, image_hw, homography_path, image_to_world, default_fold = scene_source(args, data_cfg)
    fold = args.fold or default_fold
    if fold not in params["evaluations"] or params["evaluations"][fold]["dataset"] != "eth_ucy":
        known = [f for f, run in params["evaluations"].items() if run["dataset"] == "eth_ucy"]
        raise InputError("--fold", f"unknown fold {fold!r} (known: {', '.join(known)})")
    k = int(args.k if args.k is not None else params["eval"]["k_samples"])
    if k < 1:
        raise InputError("--k", f"needs at least one sample, got {k}")
    _limited(k, limits, "max_k", "--k", "samples per agent")
    if not 0 <= args.seed < 2**64:
        raise InputError("--seed", f"must be in [0, 2^64) (a torch generator seed), got {args.seed}")
    if args.sampler is not None and args.sampler not in params["samplers"]:
        raise InputError("--sampler", f"unknown sampler {args.sampler!r} (known: {', '.join(params['samplers'])})")
    sampler = params["sampler"] if args.sampler is None else params["samplers"][args.sampler]
    checkpoints = [args.models / "eth_ucy" / fold / f"{name}.ckpt" for name in NETWORKS]
    outputs = [("--out", args.out, TABLE_FORMATS), ("--plot", args.plot, plot_formats())]
    check_outputs(outputs, [args.tracks, image_path, homography_path, args.params, *checkpoints])
    windows = params["windows"]["eth_ucy"]
    obs_len, pred_len = int(windows["obs_len"]), int(windows["pred_len"])
    frames_per_step = int(data_cfg["frames_per_step"])
    tracks = read_tracks(args.tracks, data_cfg)
    _limited(tracks.agent_id.nunique(), limits, "max_agents", str(args.tracks), "agents")
    window = observed_window(tracks, obs_len, frames_per_step, args.tracks)
    check_world_tracks(tracks[["x", "y"]].to_numpy(), image_to_world, homography_path, image_path, image_hw, args.tracks,
                       scene_limits(data_cfg, "eth_ucy"))  # the tracks must fall into the image through H  # fmt: skip
    targets = [path for _, path, _ in outputs if path is not None]
    with atomic_paths(targets) as temporaries:  # every output writable before the networks load; all or none
        geometry = geometry_of(params["fields"]["eth_ucy"])
        networks = FoldNetworks.load(args.models / "eth_ucy" / fold, params["model"], geometry.hw, obs_len, pred_len,
                                     args.precision)  # fmt: skip
        image = read_image(image_path)
        agent_ids, futures = predict_tracks(window, image, image_to_world, networks, geometry, params["fields"]["eth_ucy"],
                                            k, args.seed, int(params["eval"]["batch_size"]), float(data_cfg["seconds_per_step"]),
                                            int(params["model"]["social"]["max_neighbours"]), sampler, pred_len)  # fmt: skip
        with disk_full_as_output_error(args.out):
            write_table(prediction_table(agent_ids, futures, window[3], frames_per_step), temporaries[0], args.out.suffix.lower())
        if args.plot:
            with disk_full_as_output_error(args.plot):
                save_figure(_figure(window, image, image_to_world, futures, f"{args.tracks.name}: fold {fold}, K = {k} ({sampler['name']})"),
                            temporaries[1], args.plot.suffix.lower())  # fmt: skip
    print(f"predict: {len(agent_ids)} agents x (mean + {k} samples) x {pred_len} steps -> {args.out}")


def _figure(window: tuple, image: np.ndarray, image_to_world: np.ndarray, futures: np.ndarray, title: str) -> Figure:
    """The predictions (mean and samples) and the observed tracks of the predicted agents over the scene image."""
    from potential_field.plotting.predictions import predictions_figure

    world_to_px = np.linalg.inv(image_to_world)
    _, xy, present, _ = window
    history = [apply_homography(world_to_px, track) for track in xy[present.all(axis=1)]]
    px = apply_homography(world_to_px, futures.reshape(-1, 2)).reshape(futures.shape)
    return predictions_figure(image, history, px[:, 0], px[:, 1:], title)


def main(argv: list[str] | None = None) -> None:
    args = _parser().parse_args(argv)
    if args.command == "predict":
        run_stage(lambda _: predict(args))


if __name__ == "__main__":
    main()
