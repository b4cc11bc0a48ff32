"""DVC stage ``evaluate@<fold>``: every method on one fold's test targets -> metrics/<benchmark>/<fold>.json."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage
from potential_field.evaluation.evaluate import evaluate_stage, metrics_path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--benchmark", required=True, help="a key of eval.benchmarks")
    parser.add_argument("--fold", required=True)
    parser.add_argument("--dataset", required=True, help="a key of data")
    args = parser.parse_args(argv)
    results = evaluate_stage(
        benchmark=args.benchmark,
        fold=args.fold,
        dataset=args.dataset,
        params=load_params(),
        data_root=Path("data"),
        models_dir=Path(f"models/{args.benchmark}/{args.fold}"),
        out_path=metrics_path(args.benchmark, args.fold),
    )
    for method, values in results.items():
        print(f"{args.benchmark}/{args.fold} {method}: {values}")


if __name__ == "__main__":
    run_stage(main)
