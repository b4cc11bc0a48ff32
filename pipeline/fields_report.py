"""DVC stage ``fields_report``: every intermediate field of each fold's networks measured on its test files
-> reports/fields.{json,md}, docs/figures/fields_metrics/*.png, and ``fields/...`` metrics on the folds'
``pf`` runs of MLflow's evaluate experiment."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage
from potential_field.data.atomic import write_json, write_text
from potential_field.evaluation.fields_report import fields_report
from potential_field.evaluation.fields_tables import fields_markdown, log_fields_report
from potential_field.plotting.fields_metrics_figures import fields_metrics_figures
from potential_field.tracking import log_artifacts

COMMAND = "Reproduce: `dvc repro fields_report` (after `evaluate`)."
FIGURES = Path("docs/figures/fields_metrics")


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__).parse_args(argv)
    params = load_params()
    report, agents = fields_report(params, Path("data"), Path("models"))
    written = fields_metrics_figures(report, agents, FIGURES)
    write_json(report, Path("reports/fields.json"))
    write_text(fields_markdown(report, COMMAND) + "\n", Path("reports/fields.md"))
    log_fields_report(report, params, Path("metrics"))
    log_artifacts("figures", "fields_metrics", {"stage": "fields_report"}, written, "fields_metrics")
    print("fields report: reports/fields.md, " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    run_stage(main)
