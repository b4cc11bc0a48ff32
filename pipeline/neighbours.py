"""DVC stage ``neighbours@<dataset>``: windows -> data/neighbours/<dataset>/ (the social network's neighbour states)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.fields.neighbours import neighbours_dataset
from potential_field.stage_records import measured


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dataset", required=True, help="a key of data in params.yaml")
    args = parser.parse_args(argv)
    params = load_params()
    out = Path(f"data/neighbours/{args.dataset}")
    with measured(f"neighbours-{args.dataset}", [out]) as counts:
        counts |= neighbours_dataset(
            Path(f"data/windows/{args.dataset}.parquet"),
            Path(f"data/fields/{args.dataset}"),
            out,
            float(section(params, f"fields.{args.dataset}.neighbour_radius_m")),
            int(section(params, "model.social.max_neighbours")),
            int(section(params, f"windows.{args.dataset}.obs_len")),
            int(section(params, f"windows.{args.dataset}.pred_len")),
        )
    print(f"neighbours {args.dataset}: {counts['rows']} targets from {counts['files']} files")


if __name__ == "__main__":
    run_stage(main)
