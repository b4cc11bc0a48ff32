"""The walkability scores of κ's P̂_I on a fold's validation files: which score the report's headline uses.

    .venv/bin/python benchmarks/fields_validation.py --fold zara1

Runs the fold's κ on the rotated patches of each validation file exactly as stage ``fields_report``
runs it on the test files (``evaluation.fields_report.environment_measures``) and prints one JSON line:
κ's masked MSE against the files' own crossing pieces beside a flat and the training-mean field, and
the AUC of every walkability score (``abs`` = |P̂_I|, ``descent`` = −∂P̂_I/∂col, and the training-mean
field's). Validation files only: this is how ``WALKABILITY_SCORE`` was chosen (docs/experiments.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from potential_field.config import load_params
from potential_field.evaluation.fields_report import MODEL, environment_measures, fold_spec, training_files
from potential_field.geometry.frames import geometry_of
from potential_field.prediction.predictor import FoldNetworks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fold", default="zara1", help="a key of evaluations")
    args = parser.parse_args()
    params, data_root = load_params(), Path("data")
    spec = fold_spec(args.fold, params["evaluations"][args.fold], params, data_root, Path("models"))
    files = training_files(spec, params, data_root)
    geometry = geometry_of(params["fields"][spec.dataset])
    windows = params["windows"][spec.dataset]
    networks = FoldNetworks.load(spec.models_dir, params["model"], geometry.hw, int(windows["obs_len"]), int(windows["pred_len"]), model=MODEL)
    summary, _ = environment_measures(networks, spec, files["val"], params, data_root, files["train"])
    print(json.dumps({"fold": args.fold, "files": "val", **summary}))


if __name__ == "__main__":
    main()
