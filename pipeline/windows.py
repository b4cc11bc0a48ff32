"""DVC stage ``windows@<dataset>``: trajectories -> data/windows/<dataset>.parquet."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.windows.stage import make_windows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dataset", required=True, help="a key of data in params.yaml")
    args = parser.parse_args(argv)
    params = load_params()
    counts = make_windows(
        Path(f"data/trajectories/{args.dataset}.parquet"),
        section(params, f"windows.{args.dataset}"),
        section(params, f"data.{args.dataset}"),
        Path(f"data/windows/{args.dataset}.parquet"),
        args.dataset,
    )
    print(f"windows {args.dataset}: {counts['windows']} windows, {counts['targets']} targets, {counts['rows']} rows")


if __name__ == "__main__":
    run_stage(main)
