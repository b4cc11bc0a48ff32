"""DVC stage ``figures``: Figure-3-style pictures of the stored fields -> docs/figures/fields/ (the dashboard logs them into MLflow)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.plotting.field_figures import field_figures


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__).parse_args(argv)
    params = load_params()
    written = field_figures(params, section(params, "figures.fields"), Path("docs/figures/fields"))
    print("figures: " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    run_stage(main)
