"""DVC stage ``social_figure``: a meeting and a following case of a fold's test targets with ρ's input
channels, the force field and the predictions with and without F, and |F| against the distance to the
nearest neighbour -> docs/figures/predictions/social_<fold>.png (the dashboard logs it into MLflow)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.plotting.social_figures import social_figures


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__).parse_args(argv)
    params = load_params()
    cfg = section(params, "figures.social")
    written = social_figures(params, cfg, Path("docs/figures/predictions"))
    print("social figure: " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    run_stage(main)
