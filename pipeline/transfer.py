"""DVC stage ``transfer@<pair>``: a fold's networks on another fold's test targets -> metrics/transfer/<pair>.json."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.evaluation.transfer import transfer_stage


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--pair", required=True, help="a key of transfer.pairs")
    args = parser.parse_args(argv)
    params = load_params()
    section(params, f"transfer.pairs.{args.pair}")
    results = transfer_stage(args.pair, params, Path("data"), Path("models"), Path(f"metrics/transfer/{args.pair}.json"))
    k = int(section(params, "eval.k_samples"))
    for method, values in results.items():
        shown = {key: round(values[key], 3) for key in ("ADE", "FDE", f"minADE_{k}", f"minFDE_{k}") if key in values}
        print(f"transfer {args.pair} {method}: {shown}")


if __name__ == "__main__":
    run_stage(main)
