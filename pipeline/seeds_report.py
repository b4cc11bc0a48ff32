"""Stage ``summary`` of ``seeds/dvc.yaml``: every training seed's evaluation (the default pipeline's and the
seeds pipeline's) -> reports/seeds.json (mean ± sd per method, fold and metric) and reports/seeds.md."""

from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.data.atomic import write_json, write_text
from potential_field.evaluation.seeds import load_per_seed, seed_metric_files, summarise
from potential_field.evaluation.seeds_report import seeds_markdown


def main(argv: list[str] | None = None) -> None:
    params = load_params()
    summary = summarise(load_per_seed(seed_metric_files(params)), list(section(params, "seeds.methods")), section(params, "seeds.compare"))
    write_json(summary, Path("reports/seeds.json"))
    write_text(seeds_markdown(summary, str(section(params, "seeds.benchmark"))), Path("reports/seeds.md"))
    for name, metrics in summary["compare"].items():
        print(f"{name}: ADE {metrics['ADE']['mean']:+.4f} ± {metrics['ADE']['sd']:.4f} ({metrics['ADE']['verdict']})")


if __name__ == "__main__":
    run_stage(main)
