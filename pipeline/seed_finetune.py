"""Stage ``finetune@<seed>-<fold>`` of ``seeds/dvc.yaml``: every variant of ``ablation.variants`` tuned end to
end from the seed's networks -> seeds/models/<seed>/<benchmark>/<fold>/finetuned/ (``training.seeded``)."""

from potential_field.config import load_params, run_stage
from potential_field.training.seeded import finetune_seed_fold, seed_fold_arguments


def main(argv: list[str] | None = None) -> None:
    seed, fold = seed_fold_arguments(__doc__ or "", argv)
    finetune_seed_fold(load_params(), seed, fold)


if __name__ == "__main__":
    run_stage(main)
