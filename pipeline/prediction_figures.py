"""DVC stage ``prediction_figures``: Figure-4/5-style pictures of trained predictions -> docs/figures/predictions/ (and MLflow)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.plotting.prediction_figures import prediction_figures
from potential_field.tracking import log_artifacts


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__).parse_args(argv)
    params = load_params()
    cfg = section(params, "figures.predictions")
    written = prediction_figures(params, cfg["examples"], Path("docs/figures/predictions"), int(cfg["k_samples"]), int(cfg["seed"]))
    log_artifacts("figures", "predictions", {"stage": "prediction_figures"}, written, "predictions")
    print("prediction figures: " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    run_stage(main)
