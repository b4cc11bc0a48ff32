"""DVC stage ``training_curves``: each fold's learning curves (metrics/train/<fold>/) -> docs/figures/training/<fold>.png (the dashboard logs them into MLflow)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.plotting.training_curves import training_curves


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__).parse_args(argv)
    params = load_params()
    written = training_curves(Path("metrics/train"), list(section(params, "evaluations")), Path("docs/figures/training"))
    print("training curves: " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    run_stage(main)
