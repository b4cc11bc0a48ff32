"""The samplers of ``conf/sampler`` on a fold's validation files: best-of-K, KDE NLL and calibration.

    .venv/bin/python benchmarks/sampler_validation.py --fold zara1 \
        --sampler '{name: iid, social_force: true}' \
        --sampler '{name: profile, social_force: true, turn_scale: 1.0, accel_scale: 0.5}'
    .venv/bin/python benchmarks/sampler_validation.py --fold zara1 --models seeds/models/1 --sampler ...
    .venv/bin/python benchmarks/sampler_validation.py --fold eth --method pf_no_social --sampler ...

Each ``--sampler`` is a YAML mapping (a ``conf/sampler`` entry, checked by the schema; default: every
entry of ``samplers`` in params.yaml). The fold's fine-tuned model of ``--method`` (default ``pf``, the full model) of ``--models``
(the pipeline's ``models``, or a training seed's ``seeds/models/<seed>``) gives the fields once per batch;
every sampler draws K = ``eval.k_samples`` futures from them with its own generator seeded by
``eval.seed``. Prints one JSON line per sampler: minADE/minFDE_K (m; SDD too: the agent frame's
meters, not the report's pixels), the KDE NLL (nats, meters) and
the share of true positions inside the 50 % and 90 % highest-density regions at ``eval.coverage_horizons_s``.
Validation files only: this is how the samplers' settings were chosen (docs/experiments.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import torch
from pydantic import ValidationError

from potential_field.config import load_params, parse_yaml
from potential_field.evaluation import metrics
from potential_field.evaluation.evaluate import COVERAGE_LEVELS, Protocol
from potential_field.evaluation.likelihood import hdr_inside, kde_nll_per_target
from potential_field.geometry.frames import geometry_of
from potential_field.params_schema import Sampler
from potential_field.prediction.predictor import METHODS, STAGEWISE, FoldNetworks
from potential_field.prediction.samplers import sample_futures
from potential_field.samples.datasets import TargetDataset, model_inputs
from potential_field.samples.folds import fold_files


def sampler_config(text: str) -> dict[str, Any]:
    """A ``--sampler`` value: a YAML mapping the schema's ``Sampler`` accepts (argparse's error line otherwise)."""
    cfg = parse_yaml(text, "--sampler").value()
    try:
        Sampler.model_validate(cfg)
    except ValidationError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: " + "; ".join(f"{'.'.join(map(str, e['loc'])) or 'sampler'}: {e['msg']}" for e in exc.errors())) from None
    return cfg


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fold", default="zara1", help="a key of evaluations (an ETH/UCY scene, or trajnet: SDD's held-out training videos)")
    parser.add_argument("--sampler", action="append", default=[], type=sampler_config, help="a conf/sampler entry as a YAML mapping")
    parser.add_argument("--models", type=Path, default=Path("models"), help="the models folder (a training seed's: seeds/models/<seed>)")
    parser.add_argument("--method", default="pf", choices=[m for m, spec in METHODS.items() if spec.model != STAGEWISE],
                        help="the potential-field method whose fields the samplers draw from (its fine-tuned model and switches)")
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--seed", type=int, default=None, help="the samplers' seed (default: eval.seed)")
    args = parser.parse_args()
    params = load_params()
    benchmark, dataset = params["evaluations"][args.fold]["benchmark"], params["evaluations"][args.fold]["dataset"]
    samplers = args.sampler or list(params["samplers"].values())
    torch.set_num_threads(int(params["train"]["common"]["torch_threads"]))
    geometry = geometry_of(params["fields"][dataset])
    windows = params["windows"][dataset]
    k, seed = int(params["eval"]["k_samples"]), int(params["eval"]["seed"] if args.seed is None else args.seed)
    protocol = Protocol.of(params["eval"], dataset, float(params["data"][dataset]["seconds_per_step"]))
    coverage_steps = protocol.coverage_steps(int(windows["pred_len"]))  # the evaluation's horizons, "" the last step
    steps = list(coverage_steps.values())
    files = fold_files(Path(f"data/trajectories/{dataset}_splits.json"), args.fold, params["train"]["held_out_val"].get(dataset, []))["val"]
    index = pq.read_table(f"data/fields/{dataset}/index.parquet").to_pandas()
    rows = index[index.source_file.isin(files)].reset_index(drop=True)
    data = TargetDataset(rows, Path(f"data/fields/{dataset}"), Path(f"data/patches/{dataset}"), True, Path(f"data/neighbours/{dataset}"))
    method = METHODS[args.method]
    networks = FoldNetworks.load(args.models / benchmark / args.fold, params["model"], geometry.hw, int(windows["obs_len"]), int(windows["pred_len"]), model=method.model)
    generators = [torch.Generator().manual_seed(seed) for _ in samplers]
    futures: list[list[np.ndarray]] = [[] for _ in samplers]
    density: list[list[np.ndarray]] = [[] for _ in samplers]
    truths = []
    for start in range(0, len(data), args.batch):
        batch = model_inputs(data.__getitems__(list(range(start, min(start + args.batch, len(data))))))
        fields = networks.fields(batch, environment=method.environment, social=method.social)
        truths.append(batch["future_cells"].double().numpy() * geometry.metres_per_cell)
        for i, cfg in enumerate(samplers):
            drawn = sample_futures(fields, batch["past_cells"][:, -1], k, cfg, generators[i])
            futures[i].append(drawn.futures.double().numpy() * geometry.metres_per_cell)
            density[i].append(drawn.density.double().numpy() * geometry.metres_per_cell)
    truth = np.concatenate(truths)
    for i, cfg in enumerate(samplers):
        sampled, drawn = np.concatenate(futures[i]), np.concatenate(density[i])
        inside = hdr_inside(drawn[:, :, steps], truth[:, steps], COVERAGE_LEVELS).mean(axis=0)  # (horizons, levels)
        result = {
            "fold": args.fold, "method": args.method, "seed": seed, "sampler": cfg, "targets": len(truth),
            f"minADE_{k}": round(metrics.min_ade(sampled, truth), 4),
            f"minFDE_{k}": round(metrics.min_fde(sampled, truth), 4),
            "kde_nll": round(float(kde_nll_per_target(drawn, truth).mean()), 4),
            "coverage": {suffix.lstrip("@") or "last step": [round(float(v), 3) for v in row] for suffix, row in zip(coverage_steps, inside, strict=True)},
        }  # fmt: skip
        print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
