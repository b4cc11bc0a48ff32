"""Stage ``evaluate@<seed>-<fold>`` of ``seeds/dvc.yaml``: ``seeds.methods`` on the fold's test targets with the
seed's networks -> seeds/metrics/<seed>/<benchmark>/<fold>.json (``evaluation.seeds``)."""

import argparse

from potential_field.config import load_params, run_stage
from potential_field.evaluation.seeds import evaluate_seed_fold
from potential_field.training.seeded import seed_roots, seeded_params


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seed", type=int, required=True, help="one of seeds.training")
    parser.add_argument("--fold", required=True, help="one of seeds.folds")
    args = parser.parse_args(argv)
    params = load_params()
    roots = seed_roots(params, args.seed, args.fold)
    for method, values in evaluate_seed_fold(seeded_params(params, args.seed), args.fold, roots.models_dir, roots.evaluation_path).items():
        shown = {key: values[key] for key in ("ADE", "FDE", "minADE_20", "minFDE_20") if key in values}
        print(f"seed {args.seed} {args.fold} {method}: {shown}")


if __name__ == "__main__":
    run_stage(main)
