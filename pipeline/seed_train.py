"""Stage ``train@<seed>-<fold>`` of ``seeds/dvc.yaml``: the fold's five networks retrained with training
seed ``<seed>`` -> models/seeds/<seed>/<benchmark>/<fold>/, seeds/metrics/<seed>/train/<fold>/ (``training.seeded``)."""

import argparse

from potential_field.config import load_params, run_stage
from potential_field.training.seeded import train_seed_fold


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seed", type=int, required=True, help="one of seeds.training")
    parser.add_argument("--fold", required=True, help="one of seeds.folds")
    args = parser.parse_args(argv)
    train_seed_fold(load_params(), args.seed, args.fold)


if __name__ == "__main__":
    run_stage(main)
