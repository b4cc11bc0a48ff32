"""DVC stage ``prediction_figures@<example>``: a Figure-4/5-style picture of the fine-tuned model's predictions,
the same agent before and after fine-tuning and its learned modes -> docs/figures/predictions/<example>{,_finetuning,_modes}.png (the dashboard logs them into MLflow)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.plotting.prediction_figures import prediction_figures


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--example", required=True, help="a key of figures.predictions.examples")
    args = parser.parse_args(argv)
    params = load_params()
    cfg = section(params, "figures.predictions")
    example = section(params, f"figures.predictions.examples.{args.example}")
    written = prediction_figures(params, {args.example: example}, Path("docs/figures/predictions"), int(cfg["k_samples"]), int(cfg["seed"]))
    print("prediction figure: " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    run_stage(main)
