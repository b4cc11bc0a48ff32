"""DVC stage ``social_figure``: a meeting and a following case of a fold's test targets with ρ's input
channels, the force field and the predictions with and without F, and |F| against the distance to the
nearest neighbour -> docs/figures/predictions/social_<fold>.png (and MLflow)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.plotting.social_figures import social_figures
from potential_field.tracking import log_artifacts


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__).parse_args(argv)
    params = load_params()
    cfg = section(params, "figures.social")
    written = social_figures(params, cfg, Path("docs/figures/predictions"))
    log_artifacts("figures", f"social/{cfg['fold']}", {"stage": "social_figure"}, written, "predictions")
    print("social figure: " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    run_stage(main)
