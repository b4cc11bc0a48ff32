"""One scene held out of a fold's training and validation files: what a change does on a scene the networks never saw.

    .venv/bin/python benchmarks/inner_holdout.py --fold eth --scene biwi_hotel --seed 0 --kappa-only train.env.piece_target=absolute
    .venv/bin/python benchmarks/inner_holdout.py --fold eth --scene biwi_hotel --seed 0 +train.common.env_dropout=0.25

A fold's validation files come from its training scenes, so they cannot show how κ, or how far χ
trusts κ, fares on an unseen scene (issue 34, causes 1 and 6). This benchmark trains on the fold's
training files minus the scene's (the files whose names start with ``--scene``), selects on its
validation files minus the scene's, and scores on the scene's training and validation files: never
a test file. It reads the stored data through a scratch data root (links to ``data/``) whose splits
file is the fold's minus the scene, so the training and evaluation code run unchanged. An override of
``patches.<dataset>.environment`` (for example a higher ``max_pieces_per_patch``) rebuilds κ's
environment set in that root with the patches stage's code; the target patches stay linked.

``--kappa-only`` trains κ alone and prints the fields report's κ measures (walkability AUCs, masked
MSE beside the flat and training-mean fields), always on the pieces the stored patches settings give,
so that runs with other patches overrides are scored on the same cells. Otherwise it trains all five
networks and the ``full`` fine-tuning and prints the single and best-of-20 scores of ``pf``, ``pf_stagewise`` and
``cvm``. Overrides are Hydra overrides of ``conf/``, as for ``dvc exp run -S`` (``+key=value`` for a
key the configs leave to the schema's default), composed and checked by ``pipeline.compose``. Outputs go under
``outputs/inner_holdout/`` (ignored by git).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from potential_field.config import load_params, read_params
from potential_field.data.atomic import write_parquet
from potential_field.evaluation.evaluate import evaluate_files
from potential_field.evaluation.fields_report import FoldSpec, environment_measures
from potential_field.geometry.frames import geometry_of
from potential_field.models.build import NETWORKS, load_network
from potential_field.patches.stage import environment_set, training_files
from potential_field.prediction.predictor import FoldNetworks
from potential_field.training.run import train_network

DATA = Path("data")
METHODS = ["pf", "pf_stagewise", "cvm"]


def composed_params(overrides: list[str]) -> dict[str, Any]:
    """conf/ composed with Hydra ``overrides`` (as for ``dvc exp run -S``) by ``pipeline.compose``, which
    checks them and the result against the schema; a bad one is its ``error:`` line and exit code."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "params.yaml"
        composed = subprocess.run([sys.executable, "-m", "pipeline.compose", *overrides, "--out", str(out)], check=False)
        if composed.returncode:
            raise SystemExit(composed.returncode)
        return read_params(out)


def rebuilt_patches(patches: Path, dataset: str, params: dict[str, Any]) -> None:
    """A patches folder with the stored target patches and an environment set rebuilt by
    ``patches.<dataset>`` of ``params``, from the same files as the stored one."""
    stored = DATA / "patches"
    patches.mkdir()
    for other in stored.iterdir():
        if other.name != dataset:
            (patches / other.name).symlink_to(other.resolve(), target_is_directory=True)
    own = patches / dataset
    own.mkdir()
    (own / "targets").symlink_to((stored / dataset / "targets").resolve(), target_is_directory=True)
    fields_cfg = params["fields"][dataset]
    pieces = environment_set(
        pq.read_table(DATA / "trajectories" / f"{dataset}.parquet"), training_files(DATA / "trajectories" / f"{dataset}_splits.json"),
        dataset, params["data"][dataset], geometry_of(fields_cfg), float(fields_cfg["width_cells"]), params["patches"][dataset], own,
    )  # fmt: skip
    write_parquet(pieces, own / "environment.parquet")


def scratch_root(root: Path, dataset: str, fold: str, scene: str, params: dict[str, Any] | None = None) -> tuple[list[str], list[str]]:
    """A data root under ``root`` that reads the stored tensors and whose splits leave the scene out of
    ``fold``; returns the scene's files (held out) and the remaining training files. With ``params``,
    its environment set is rebuilt from them (``rebuilt_patches``) instead of linked."""
    splits = json.loads((DATA / "trajectories" / f"{dataset}_splits.json").read_text())
    files = splits[fold]
    held = sorted(f for f in files["train"] + files.get("val", []) if f.startswith(scene))
    if not held or any(f.startswith(scene) for f in files["test"]):
        raise SystemExit(f"error: --scene {scene!r}: no training file of fold {fold!r} starts with it, or a test file does")
    splits[fold] = {split: [f for f in names if not f.startswith(scene)] for split, names in files.items()}
    shutil.rmtree(root, ignore_errors=True)
    (root / "trajectories").mkdir(parents=True)
    for part in ("windows", "fields", "neighbours", *([] if params else ["patches"])):
        (root / part).symlink_to((DATA / part).resolve(), target_is_directory=True)
    if params:
        rebuilt_patches(root / "patches", dataset, params)
    (root / "trajectories" / f"{dataset}.parquet").symlink_to((DATA / "trajectories" / f"{dataset}.parquet").resolve())
    (root / "trajectories" / f"{dataset}_splits.json").write_text(json.dumps(splits, indent=2))
    return held, splits[fold]["train"]


def kappa_measures(params: dict[str, Any], spec: FoldSpec, root: Path, train_files: list[str]) -> dict[str, Any]:
    """The fields report's κ measures on the held-out files (``fields_report.file_environment``)."""
    geometry = geometry_of(params["fields"][spec.dataset])
    windows = params["windows"][spec.dataset]
    env = load_network(spec.models_dir / "env.ckpt", "env", params["model"], geometry.hw, int(windows["obs_len"]), int(windows["pred_len"]))
    return environment_measures(FoldNetworks({"env": env}), spec, spec.files, params, root, train_files)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fold", required=True, help="a key of evaluations")
    parser.add_argument("--scene", required=True, help="prefix of the held-out scene's files (e.g. biwi_hotel, crowds_zara01)")
    parser.add_argument("--seed", type=int, default=0, help="train.common.seed")
    parser.add_argument("--kappa-only", action="store_true", help="train and score κ alone")
    parser.add_argument("--name", default=None, help="output folder under outputs/inner_holdout (default: from the arguments)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/, as for `dvc exp run -S`, e.g. +train.common.env_dropout=0.25")
    args = parser.parse_args()
    stored = load_params()  # params.yaml: conf/ composed without overrides (the drift test keeps them equal)
    params = composed_params(args.overrides)
    params["train"]["common"]["seed"] = args.seed  # after the schema: seeds.training may hold it, which is fine here
    run = params["evaluations"][args.fold]
    benchmark, dataset = run["benchmark"], run["dataset"]
    name = args.name or "-".join([args.fold, args.scene, f"s{args.seed}", *(["kappa"] if args.kappa_only else []), *args.overrides])
    out = Path("outputs/inner_holdout") / name
    root, models = out / "data", out / "models"
    rebuild = params["patches"][dataset] != stored["patches"][dataset]
    held, train_files = scratch_root(root, dataset, args.fold, args.scene, params if rebuild else None)
    trained = ["env"] if args.kappa_only else [*NETWORKS, "finetune"]
    best = {}
    for net in trained:
        result = train_network(
            net=net, variant="full" if net == "finetune" else None, benchmark=benchmark, dataset=dataset, fold=args.fold, params=params,
            models_dir=models, metrics_path=None, record_path=None, resume_dir=Path(".cache/inner_holdout") / name / net, data_root=root, logger=False,
        )  # fmt: skip
        best[net] = {key: result[key] for key in ("monitor", "best_val", "best_epoch")}
    spec = FoldSpec(args.fold, benchmark, dataset, held, models)
    piece_files = pq.read_table(root / "patches" / dataset / "environment.parquet", columns=["source_file"])["source_file"]
    report: dict[str, Any] = {
        "fold": args.fold, "scene": args.scene, "held_out_files": held, "seed": args.seed, "overrides": args.overrides,
        "environment_pieces": int(pc.sum(pc.is_in(piece_files, pa.array(train_files))).as_py() or 0), "training": best,
    }  # fmt: skip
    if args.kappa_only:
        # scored on the pieces the fields report scores (the stored patches settings), whatever the overrides
        report["kappa"] = kappa_measures({**params, "patches": stored["patches"]}, spec, root, train_files)
    else:
        scores = evaluate_files(benchmark=benchmark, dataset=dataset, files=held, params=params, data_root=root, models_dir=models, methods=METHODS)
        report["scores"] = {m: {k: scores[m][k] for k in ("ADE", "FDE", "minADE_20", "minFDE_20", "targets") if k in scores[m]} for m in METHODS}
    (out / "report.json").write_text(json.dumps(report, indent=2))
    print(json.dumps(report))


if __name__ == "__main__":
    main()
