"""DVC stage ``robustness``: each fold's networks on its validation files read at other time scales ->
reports/robustness.json and reports/robustness.md (evaluation/robustness.py)."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage
from potential_field.data.atomic import write_json, write_text
from potential_field.evaluation.robustness import robustness_markdown, robustness_report

COMMAND = "Reproduce: `dvc repro robustness` (after `finetune`)."


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__).parse_args(argv)
    params = load_params()
    report = robustness_report(params, Path("data"), Path("models"))
    write_json(report, Path("reports/robustness.json"))
    write_text(robustness_markdown(report, COMMAND) + "\n", Path("reports/robustness.md"))
    print("robustness: reports/robustness.json, reports/robustness.md")


if __name__ == "__main__":
    run_stage(main)
