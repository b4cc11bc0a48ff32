"""DVC stage ``train_<net>@<fold>``: one network on one fold -> models/<benchmark>/<fold>/<net>.ckpt,
metrics/train/<fold>/<net>.json (results) and records/train/<fold>/<net>.json (timing)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.models.build import NETWORKS
from potential_field.training.run import train_network


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--net", required=True, choices=NETWORKS)
    parser.add_argument("--fold", required=True)
    args = parser.parse_args(argv)
    params = load_params()
    run = section(params, f"evaluations.{args.fold}")
    metrics = train_network(
        net=args.net,
        benchmark=run["benchmark"],
        dataset=run["dataset"],
        fold=args.fold,
        params=params,
        models_dir=Path(f"models/{run['benchmark']}/{args.fold}"),
        metrics_path=Path(f"metrics/train/{args.fold}/{args.net}.json"),
        record_path=Path(f"records/train/{args.fold}/{args.net}.json"),
        resume_dir=Path(f".cache/train/{run['benchmark']}/{args.fold}/{args.net}"),
    )
    print(f"train {args.net}@{args.fold}: {metrics}")


if __name__ == "__main__":
    run_stage(main)
