"""What the social force does on a fold's validation files: the single prediction with and without F.

    .venv/bin/python benchmarks/social_validation.py --fold zara1 --model stagewise
    .venv/bin/python benchmarks/social_validation.py --fold zara1 --train --set model.social.force_groups=3 --out /tmp/g3

``--train`` first trains ρ (and with ``--finetune`` the full fine-tuned model) with the ``--set``
overrides (dotted keys of params.yaml, YAML values) into ``--out``, on top of a copy of the fold's
stage-wise env/inertial/motion/speed checkpoints; without it the fold's models in ``models/`` are
scored. Prints ADE/FDE (m) with F and with F switched off, on every val target and on the
``approaching`` subset of the evaluation (``evaluation.subsets``, the rules of ``eval.subsets``).
Validation files only: this is how ρ's settings were chosen (docs/experiments.md).
"""

from __future__ import annotations

import argparse
import copy
import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import torch

from potential_field.config import load_params, parse_yaml
from potential_field.evaluation.evaluate import load_fold_targets
from potential_field.evaluation.subsets import SubsetRules
from potential_field.geometry.frames import geometry_of
from potential_field.prediction.predictor import FoldNetworks
from potential_field.prediction.rollout import rollout
from potential_field.samples.datasets import TargetDataset, model_inputs
from potential_field.samples.folds import fold_files
from potential_field.training.run import train_network

DATASET = "eth_ucy"


def overridden(params: dict, settings: list[str]) -> dict:
    """``params`` with each ``a.b.c=value`` set (value parsed as YAML)."""
    params = copy.deepcopy(params)
    for setting in settings:
        key, value = setting.split("=", 1)
        *path, last = key.split(".")
        node = params
        for part in path:
            node = node[part]
        node[last] = parse_yaml(value, setting).value()
    return params


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fold", default="zara1")
    parser.add_argument("--model", default="stagewise", help="stagewise, or a fine-tuned variant (full, no_social)")
    parser.add_argument("--train", action="store_true")
    parser.add_argument("--finetune", action="store_true")
    parser.add_argument("--set", action="append", default=[], dest="settings")
    parser.add_argument("--out", type=Path, help="models folder of --train (its fold's subfolder is written)")
    args = parser.parse_args()
    params = overridden(load_params(), args.settings)
    torch.set_num_threads(int(params["train"]["common"]["torch_threads"]))
    models = Path("models") / DATASET
    if args.train:
        models = args.out
        fold_dir = models / args.fold
        shutil.rmtree(fold_dir, ignore_errors=True)
        fold_dir.mkdir(parents=True)
        for net in ("env", "inertial", "motion", "speed"):
            shutil.copy(Path("models") / DATASET / args.fold / f"{net}.ckpt", fold_dir)
        common = {"benchmark": DATASET, "dataset": DATASET, "fold": args.fold, "params": params, "models_dir": fold_dir,
                  "metrics_path": None, "record_path": None, "logger": False}  # fmt: skip
        train_network(net="social", resume_dir=fold_dir / ".resume-social", **common)
        if args.finetune:
            train_network(net="finetune", variant="full", resume_dir=fold_dir / ".resume-finetune", **common)
    geometry = geometry_of(params["fields"][DATASET])
    windows = params["windows"][DATASET]
    files = fold_files(Path(f"data/trajectories/{DATASET}_splits.json"), args.fold, params["train"]["held_out_val"].get(DATASET, []))["val"]
    index = pq.read_table(f"data/fields/{DATASET}/index.parquet").to_pandas()
    rows = index[index.source_file.isin(files)].reset_index(drop=True)
    data = TargetDataset(rows, Path(f"data/fields/{DATASET}"), Path(f"data/patches/{DATASET}"), True, Path(f"data/neighbours/{DATASET}"))
    networks = FoldNetworks.load(models / args.fold, params["model"], geometry.hw, int(windows["obs_len"]), int(windows["pred_len"]), model=args.model)
    steps = int(windows["obs_len"]) + int(windows["pred_len"])
    targets = load_fold_targets(Path(f"data/windows/{DATASET}.parquet"), files, int(windows["obs_len"]), steps, float(params["data"][DATASET]["seconds_per_step"]))
    if len(targets.xy) != len(data):
        raise SystemExit(f"error: data/fields/{DATASET}: labelled targets do not match the windows' targets (rerun stage label)")
    subset = targets.subsets(SubsetRules.of(params["eval"]["subsets"]))["approaching"]
    errors: dict[bool, list[np.ndarray]] = {True: [], False: []}
    for start in range(0, len(data), 512):  # batches of targets
        batch = model_inputs(data.__getitems__(list(range(start, min(start + 512, len(data))))))
        for social in (True, False):
            predicted = rollout(networks.fields(batch, environment=True, social=social), batch["past_cells"][:, -1])
            errors[social].append(((predicted - batch["future_cells"]).norm(dim=-1) * geometry.metres_per_cell).numpy())
    result = {"fold": args.fold, "model": args.model, "settings": args.settings, "targets": len(subset), "approaching": int(subset.sum())}
    for social in (True, False):
        error = np.concatenate(errors[social])
        result["with F" if social else "without F"] = {
            "all": [round(float(error.mean()), 4), round(float(error[:, -1].mean()), 4)],
            "approaching": [round(float(error[subset].mean()), 4), round(float(error[subset, -1].mean()), 4)],
        }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
