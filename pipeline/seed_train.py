"""Stage ``train@<seed>-<fold>`` of ``seeds/dvc.yaml``: the fold's five networks retrained with training
seed ``<seed>`` -> seeds/models/<seed>/<benchmark>/<fold>/, seeds/metrics/<seed>/train/<fold>/ (``training.seeded``)."""

from potential_field.config import load_params, run_stage
from potential_field.training.seeded import train_seed_fold, seed_fold_arguments


def main(argv: list[str] | None = None) -> None:
    seed, fold = seed_fold_arguments(__doc__ or "", argv)
    train_seed_fold(load_params(), seed, fold)


if __name__ == "__main__":
    run_stage(main)
