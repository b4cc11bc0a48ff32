"""The training-seed summary (``evaluation.seeds.summarise``) as markdown: ``reports/seeds.md``."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

PAIRS = (("ADE", "FDE"), ("minADE_20", "minFDE_20"))  # the tables' cells: a pair per cell
VERDICTS = {"a": "{a} lower on every seed", "b": "{b} lower on every seed", "tie": "tie (the sign differs between seeds)"}


def _cell(entry: Mapping[str, Any], pair: tuple[str, str]) -> str:
    """``mean ± sd / mean ± sd`` of a pair of metrics, or a dash where the method has neither."""
    if pair[0] not in entry:
        return "–"
    return " / ".join(f"{entry[m]['mean']:.3f} ± {entry[m]['sd']:.3f}" for m in pair)


def seeds_markdown(summary: Mapping[str, Any], benchmark: str) -> str:
    """One table per metric pair (method × fold, mean ± sd over the seeds), each seed's fold mean, and the comparisons."""
    seeds, folds = summary["seeds"], summary["folds"]
    seed_list = ", ".join(map(str, seeds))
    lines = [
        f"# Training-seed spread ({benchmark}: seeds {seed_list})",
        "",
        f"Every network of each fold trained with the training seeds {seed_list} (the default pipeline's seed, and the `seeds` "
        "pipeline's, `seeds/dvc.yaml`), everything else equal; each evaluated on the fold's test targets with the same sampling "
        "seed. Cells: mean ± sample sd (n − 1) over the seeds; \"mean\" is the fold mean, taken per seed first. "
        "The baselines do not depend on the training seed (sd 0).",
        "",
    ]
    for pair in PAIRS:
        lines += [f"## {pair[0]} / {pair[1]} (m)", "", "| method | " + " | ".join(folds) + " | mean |", "|---" * (len(folds) + 2) + "|"]
        for method, entry in summary["methods"].items():
            if pair[0] in entry["mean"]:
                lines.append(f"| {method} | " + " | ".join(_cell(entry[fold], pair) for fold in folds) + f" | {_cell(entry['mean'], pair)} |")
        lines.append("")
    lines += ["## Each seed's fold mean (ADE / FDE, m)", "", "| method | " + " | ".join(f"seed {s}" for s in seeds) + " |", "|---" * (len(seeds) + 1) + "|"]
    for method, entry in summary["methods"].items():
        if "ADE" not in entry["mean"]:  # a sampled baseline (cvm_s): no single prediction
            continue
        ade, fde = entry["mean"]["ADE"]["values"], entry["mean"]["FDE"]["values"]
        lines.append(f"| {method} | " + " | ".join(f"{a:.3f} / {f:.3f}" for a, f in zip(ade, fde, strict=True)) + " |")
    lines += ["", "## Comparisons (fold mean of a − b, m; per seed, then mean ± sd)", "", "| a − b | metric | per seed | mean ± sd | verdict |", "|---|---|---|---|---|"]
    for name, metrics in summary["compare"].items():
        a, b = name.split(" - ")
        for metric, gap in metrics.items():
            per_seed = ", ".join(f"{v:+.3f}" for v in gap["values"])
            lines.append(f"| {a} − {b} | {metric} | {per_seed} | {gap['mean']:+.3f} ± {gap['sd']:.3f} | {VERDICTS[gap['verdict']].format(a=a, b=b)} |")
    return "\n".join(lines) + "\n"
