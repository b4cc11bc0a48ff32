"""DVC stage ``patches@<dataset>``: scene patches of every target and the environment set -> data/patches/<dataset>/."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.patches.stage import patch_dataset
from potential_field.stage_records import measured


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dataset", required=True, help="a key of data in params.yaml")
    args = parser.parse_args(argv)
    params = load_params()
    out = Path(f"data/patches/{args.dataset}")
    with measured(f"patches-{args.dataset}", [out]) as counts:
        counts |= patch_dataset(
            dataset=args.dataset,
            fields_dir=Path(f"data/fields/{args.dataset}"),
            trajectories_path=Path(f"data/trajectories/{args.dataset}.parquet"),
            splits_path=Path(f"data/trajectories/{args.dataset}_splits.json"),
            data_cfg=section(params, f"data.{args.dataset}"),
            fields_cfg=section(params, f"fields.{args.dataset}"),
            cfg=section(params, f"patches.{args.dataset}"),
            out_dir=out,
        )
    print(f"patches {args.dataset}: {counts['target_patches']} target patches, {counts['environment_pieces']} environment pieces")


if __name__ == "__main__":
    run_stage(main)
