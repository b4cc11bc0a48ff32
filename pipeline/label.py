"""DVC stage ``label@<dataset>``: windows -> data/fields/<dataset>/ (per-target fields and motion targets)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.fields.label import label_dataset
from potential_field.stage_records import measured


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dataset", required=True, help="a key of data in params.yaml")
    args = parser.parse_args(argv)
    params = load_params()
    out = Path(f"data/fields/{args.dataset}")
    with measured(f"label-{args.dataset}", [out]) as counts:
        counts |= label_dataset(
            Path(f"data/windows/{args.dataset}.parquet"),
            section(params, f"fields.{args.dataset}"),
            int(section(params, f"windows.{args.dataset}.obs_len")),
            int(section(params, f"windows.{args.dataset}.pred_len")),
            out,
            float(section(params, f"data.{args.dataset}.seconds_per_step")),
        )
    print(f"label {args.dataset}: {counts['rows']} targets from {counts['files']} files")


if __name__ == "__main__":
    run_stage(main)
