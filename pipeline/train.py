"""DVC stage ``train@<fold>``: the fold's five networks in training order, in one process ->
models/<benchmark>/<fold>/<net>.ckpt, metrics/train/<fold>/<net>.json (results) and
records/train/<fold>/<net>.json (timing). ``--net`` (repeatable) trains only those networks, reading
the fold's checkpoints of the others: the command for one network on a cluster (docs/cluster.md)."""

import argparse

from potential_field.config import load_params, run_stage
from potential_field.models.build import NETWORKS
from potential_field.training.fold import train_fold


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--fold", required=True)
    parser.add_argument("--net", action="append", choices=NETWORKS, help="only this network (repeatable; default: all five, in training order)")
    args = parser.parse_args(argv)
    params = load_params()
    train_fold(params, args.fold, args.net or NETWORKS)


if __name__ == "__main__":
    run_stage(main)
