"""Stage ``summary`` of ``seeds/dvc.yaml``: every training seed's evaluation (the default pipeline's and the
seeds pipeline's) -> reports/seeds.json (mean ± sd per method, fold and metric) and reports/seeds.md."""

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from potential_field.config import load_params, run_stage, section
from potential_field.data.atomic import write_json, write_text
from potential_field.evaluation.evaluate import metrics_path
from potential_field.evaluation.seeds import load_per_seed, summarise
from potential_field.evaluation.seeds_report import seeds_markdown
from potential_field.training.seeded import seed_roots


def seed_metric_files(params: Mapping[str, Any]) -> dict[int, dict[str, Path]]:
    """Seed -> fold -> its metrics file: ``train.common.seed`` the default pipeline's, the others the seeds pipeline's."""
    folds = list(section(params, "seeds.folds"))
    files = {int(section(params, "train.common.seed")): {fold: metrics_path(params["evaluations"][fold]["benchmark"], fold) for fold in folds}}
    for seed in section(params, "seeds.training"):
        files[int(seed)] = {fold: seed_roots(params, int(seed), fold).evaluation_path for fold in folds}
    return files


def main(argv: list[str] | None = None) -> None:
    params = load_params()
    summary = summarise(load_per_seed(seed_metric_files(params)), list(section(params, "seeds.methods")), section(params, "seeds.compare"))
    write_json(summary, Path("reports/seeds.json"))
    write_text(seeds_markdown(summary, str(section(params, "seeds.benchmark"))), Path("reports/seeds.md"))
    for name, metrics in summary["compare"].items():
        print(f"{name}: ADE {metrics['ADE']['mean']:+.4f} ± {metrics['ADE']['sd']:.4f} ({metrics['ADE']['verdict']})")


if __name__ == "__main__":
    run_stage(main)
