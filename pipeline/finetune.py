"""DVC stage ``finetune@<fold>``: every variant of ``ablation.variants`` tuned end to end from the
fold's stage-wise networks -> models/<benchmark>/<fold>/finetuned/<variant>.ckpt,
metrics/train/<fold>/finetune.json (results per variant) and records/train/<fold>/finetune.json (timing)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.data.atomic import write_json
from potential_field.training.run import TIMING, train_network


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--fold", required=True)
    args = parser.parse_args(argv)
    params = load_params()
    run = section(params, f"evaluations.{args.fold}")
    models_dir = Path(f"models/{run['benchmark']}/{args.fold}")
    metrics, timing = {}, {}
    for variant in section(params, "ablation.variants"):
        result = train_network(
            net="finetune", variant=variant, benchmark=run["benchmark"], dataset=run["dataset"], fold=args.fold, params=params,
            models_dir=models_dir, metrics_path=None, record_path=None,
            resume_dir=Path(f".cache/train/{run['benchmark']}/{args.fold}/finetune-{variant}"),
        )  # fmt: skip
        timing[variant] = {key: result.pop(key) for key in TIMING}
        metrics[variant] = result
        print(f"finetune {variant}@{args.fold}: best {result['monitor']} {result['best_val']} at epoch {result['best_epoch']}")
    write_json(metrics, Path(f"metrics/train/{args.fold}/finetune.json"))
    write_json(timing, Path(f"records/train/{args.fold}/finetune.json"))


if __name__ == "__main__":
    run_stage(main)
