"""Stage ``evaluate@<seed>-<fold>`` of ``seeds/dvc.yaml``: ``seeds.methods`` on the fold's test targets with the
seed's networks -> seeds/metrics/<seed>/<benchmark>/<fold>.json (``evaluation.seeds``)."""

from potential_field.config import load_params, run_stage
from potential_field.evaluation.seeds import evaluate_seed_fold
from potential_field.training.seeded import seed_fold_arguments, seed_roots, seeded_params


def main(argv: list[str] | None = None) -> None:
    seed, fold = seed_fold_arguments(__doc__ or "", argv)
    params = load_params()
    roots = seed_roots(params, seed, fold)
    for method, values in evaluate_seed_fold(seeded_params(params, seed), fold, roots.models_dir, roots.evaluation_path).items():
        shown = {key: values[key] for key in ("ADE", "FDE", "minADE_20", "minFDE_20") if key in values}
        print(f"seed {seed} {fold} {method}: {shown}")


if __name__ == "__main__":
    run_stage(main)
