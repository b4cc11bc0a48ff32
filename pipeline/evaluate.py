"""DVC stage ``evaluate@<benchmark>-<fold>``: every method on one fold -> metrics/<benchmark>/<fold>.json."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.evaluation.evaluate import evaluate_stage


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--benchmark", required=True, choices=["eth_ucy", "sdd"])
    parser.add_argument("--fold", required=True)
    parser.add_argument("--dataset", required=True, choices=["eth_ucy", "sdd_trajnet"])
    args = parser.parse_args(argv)
    params = load_params()
    results = evaluate_stage(
        benchmark=args.benchmark,
        fold=args.fold,
        dataset=args.dataset,
        windows_path=Path(f"data/windows/{args.dataset}.parquet"),
        splits_path=Path(f"data/trajectories/{args.dataset}_splits.json"),
        windows_cfg=section(params, f"windows.{args.dataset}"),
        eval_cfg=section(params, "eval"),
        out_path=Path(f"metrics/{args.benchmark}/{args.fold}.json"),
    )
    for method, values in results.items():
        print(f"{args.benchmark}/{args.fold} {method}: {values}")


if __name__ == "__main__":
    run_stage(main)
