"""``potential-field``: the user-facing command (``predict`` on your own tracks, ``register`` the trained folds in MLflow)."""

from __future__ import annotations

import potential_field.isa  # noqa: F401, I001  (first: pins the instruction set before numpy/torch load)

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from potential_field.config import load_params, run_stage
from potential_field.data.atomic import atomic_paths, disk_full_as_output_error
from potential_field.data.checks import apply_homography
from potential_field.errors import InputError
from potential_field.models.build import NETWORKS
from potential_field.prediction.exported import RUNTIMES, ExportedPath, cached_path
from potential_field.prediction.outputs import TABLE_FORMATS, check_outputs, plot_formats, save_figure, write_table
from potential_field.prediction.predictor import PRECISIONS, FoldNetworks
from potential_field.prediction.user_tracks import Scene, Window, check_sampling, checked_window, fold_networks, predict_table, read_tracks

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
    predict.add_argument("--sampler", help="how the K samples are drawn: a key of samplers in params.yaml (default: the headline sampler)")
    predict.add_argument("--precision", choices=PRECISIONS, default="fp32",
                         help="network arithmetic: fp32 (as evaluated) or bf16 (faster on CPUs with AMX / AVX-512 BF16)")
    predict.add_argument("--runtime", choices=RUNTIMES, default="torch",
                         help="torch (the reference), or onnxruntime: the networks, rollout and sampler as one exported graph "
                              "(fp32, equal within float rounding; exported once per fold, sampler and K into $POTENTIAL_FIELD_CACHE)")
    predict.add_argument("--params", type=Path, default=Path("params.yaml"))
    predict.add_argument("--models", type=Path, default=Path("models"))
    register = commands.add_parser("register", help="each trained fold as a registered MLflow model, models:/potential-field-<fold>/<version>")
    register.add_argument("--fold", action="append", help="a fold to register (a key of evaluations in params.yaml; repeatable; default: all)")
    register.add_argument("--params", type=Path, default=Path("params.yaml"))
    register.add_argument("--models", type=Path, default=Path("models"))
    return parser


def scene_source(args: argparse.Namespace, data_cfg: dict) -> tuple[Scene, str]:
    """The checked scene (image and homography) and the default fold, from --scene or --image/--homography."""
    if args.image or args.homography:
        if not (args.image and args.homography):
            raise InputError("--image/--homography", "give both your scene image and its homography")
        return Scene.read(args.image, args.homography, data_cfg, "eth_ucy"), ""
    views = sorted({entry["view"] for entry in data_cfg["scenes"].values()})
    if args.scene not in views:
        raise InputError("--scene", f"unknown scene {args.scene!r} (known: {', '.join(views)}; or give --image and --homography)")
    root = Path(data_cfg["root"])
    return Scene.read(root / args.scene / data_cfg["image"], root / args.scene / data_cfg["homography"], data_cfg, "eth_ucy"), args.scene


def predict(args: argparse.Namespace) -> None:
    params = load_params(args.params)
    data_cfg = params["data"]["eth_ucy"]
    scene, default_fold = scene_source(args, data_cfg)
    fold = args.fold or default_fold
    if fold not in params["evaluations"] or params["evaluations"][fold]["dataset"] != "eth_ucy":
        known = [f for f, run in params["evaluations"].items() if run["dataset"] == "eth_ucy"]
        raise InputError("--fold", f"unknown fold {fold!r} (known: {', '.join(known)})")
    if args.sampler is not None and args.sampler not in params["samplers"]:
        raise InputError("--sampler", f"unknown sampler {args.sampler!r} (known: {', '.join(params['samplers'])})")
    sampler = params["sampler"] if args.sampler is None else params["samplers"][args.sampler]
    k = check_sampling(params, args.k, args.seed, "--", sampler)
    checkpoints = [args.models / "eth_ucy" / fold / f"{name}.ckpt" for name in NETWORKS]
    outputs = [("--out", args.out, TABLE_FORMATS), ("--plot", args.plot, plot_formats())]
    check_outputs(outputs, [args.tracks, scene.image_file, scene.homography_file, args.params, *checkpoints])
    window = checked_window(read_tracks(args.tracks, data_cfg), scene, params, "eth_ucy", args.tracks)
    targets = [path for _, path, _ in outputs if path is not None]
    with atomic_paths(targets) as temporaries:  # every output writable before the networks load; all or none
        networks = _networks(args, params, fold, sampler, k)
        prediction = predict_table(window, scene, networks, params, "eth_ucy", k, args.seed, sampler)
        with disk_full_as_output_error(args.out):
            write_table(prediction.table, temporaries[0], args.out.suffix.lower())
        if args.plot:
            with disk_full_as_output_error(args.plot):
                caption = f"fold {fold} (networks models/eth_ucy/{fold}), sampler {_sampler_text(sampler)}, K = {k}, seed {args.seed}"
                save_figure(_figure(window, scene, prediction.futures, f"{args.tracks.name}: fold {fold}, K = {k} ({sampler['name']})", caption),
                            temporaries[1], args.plot.suffix.lower())  # fmt: skip
    pred_len = int(params["windows"]["eth_ucy"]["pred_len"])
    print(f"predict: {len(prediction.agent_ids)} agents x (mean + {k} samples) x {pred_len} steps -> {args.out}")


def _networks(args: argparse.Namespace, params: dict, fold: str, sampler: dict, k: int) -> FoldNetworks | ExportedPath:
    """The fold's checked networks for ``--runtime`` and ``--precision``: torch's, or its exported graph
    (from the cache, exported from the checked torch networks when the cache does not hold it)."""
    fold_dir, owner = args.models / "eth_ucy" / fold, ("eth_ucy", fold)
    if args.runtime == "torch":
        return fold_networks(fold_dir, params, "eth_ucy", args.precision, owner=owner)
    if args.precision != "fp32":
        raise InputError("--precision", f"{args.precision} runs with --runtime torch only; the exported graph is fp32")
    return cached_path(lambda: fold_networks(fold_dir, params, "eth_ucy", owner=owner), fold_dir, owner, params, "eth_ucy", sampler, k)


def register(args: argparse.Namespace) -> None:
    """Log and register each fold's trained networks as one MLflow pyfunc model (what changed only)."""
    from potential_field.prediction.mlflow_model import register_folds  # imports MLflow: slow

    register_folds(load_params(args.params), args.models, args.fold)


def _sampler_text(sampler: dict) -> str:
    """``modes (social_force true, spread 0)``: a sampler config as the plot's caption names it."""
    settings = ", ".join(f"{key} {str(value).lower() if isinstance(value, bool) else f'{value:g}' if isinstance(value, float) else value}"
                         for key, value in sampler.items() if key != "name")  # fmt: skip
    return f"{sampler['name']} ({settings})" if settings else str(sampler["name"])


def _figure(window: Window, scene: Scene, futures: np.ndarray, title: str, caption: str) -> Figure:
    """The predictions (mean and samples) and the observed tracks of the predicted agents over the scene
    image, with a legend and ``caption`` (what was predicted) under it."""
    from potential_field.plotting.predictions import predictions_figure

    world_to_px = np.linalg.inv(scene.image_to_world)
    _, xy, present, _ = window
    history = [apply_homography(world_to_px, track) for track in xy[present.all(axis=1)]]
    px = apply_homography(world_to_px, futures.reshape(-1, 2)).reshape(futures.shape)
    return predictions_figure(scene.image, history, px[:, 0], px[:, 1:], title, caption)


COMMANDS = {"predict": predict, "register": register}


def main(argv: list[str] | None = None) -> None:
    args = _parser().parse_args(argv)
    run_stage(lambda _: COMMANDS[args.command](args))


if __name__ == "__main__":
    main()
