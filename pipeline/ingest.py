"""DVC stage ``ingest@<dataset>``: raw files -> data/trajectories/<dataset>.parquet."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.data.ingest import ingest
from potential_field.errors import InputError


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dataset", required=True, help="a key of params.yaml's data section")
    args = parser.parse_args(argv)
    params = load_params()
    if args.dataset not in params["data"]:
        raise InputError("--dataset", f"unknown dataset {args.dataset!r} (known: {', '.join(params['data'])})")
    counts = ingest(args.dataset, section(params, f"data.{args.dataset}"), Path("data/trajectories"))
    print(f"ingest {args.dataset}: {counts['rows']} rows from {counts['files']} files")


if __name__ == "__main__":
    run_stage(main)
