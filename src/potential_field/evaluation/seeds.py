"""The training-seed spread (the ``seeds`` pipeline): each seed's evaluation and their mean ± sd.

Seed ``train.common.seed`` is the default pipeline's run (``metrics/<benchmark>/<fold>.json``); every
seed of ``seeds.training`` is the same fold retrained with only that seed changed
(``training.seeded``) and evaluated here on the same targets with the same sampling seed
(``eval.seed``), so the spread is the training seed's alone. Per method, fold and metric the summary
holds each seed's value, their mean and their sample standard deviation (n - 1); the fold mean is
taken per seed first, then summarised the same way. A comparison of two methods (``seeds.compare``)
is a win only when one is lower on every seed; otherwise it is a tie.
"""

from __future__ import annotations

import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from potential_field.data.atomic import write_json
from potential_field.evaluation.evaluate import evaluate_split, reported_split
from potential_field.paths import read_stage_json

METRICS = ("ADE", "FDE", "minADE_20", "minFDE_20", "collision_rate")  # what the summary spreads, where a method has it


def evaluate_seed_fold(
    seeded: Mapping[str, Any], fold: str, models_dir: Path, out_path: Path, data_root: Path = Path("data")
) -> dict[str, dict[str, Any]]:  # fmt: skip
    """``seeds.methods`` on the fold's reported split with the networks in ``models_dir``, trained under
    ``seeded`` (``training.seeded.seeded_params``) -> ``out_path`` (not logged to MLflow: the default runs'
    names; see training.seeded)."""
    run = seeded["evaluations"][fold]
    results = evaluate_split(
        benchmark=run["benchmark"], fold=fold, dataset=run["dataset"], split=reported_split(seeded, run["benchmark"]), params=seeded,
        data_root=data_root, models_dir=models_dir, methods=list(seeded["seeds"]["methods"]),
    )  # fmt: skip
    write_json(results, out_path)
    return results


def spread(values: Sequence[float]) -> dict[str, Any]:
    """Each seed's value, their mean and sample standard deviation (n - 1; 0 for one value), rounded to 6
    decimals as the metrics files are (so a report's 3 decimals round once)."""
    mean = statistics.fmean(values)
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return {"values": [round(float(v), 6) + 0.0 for v in values], "mean": round(mean, 6) + 0.0, "sd": round(sd, 6)}  # + 0.0: no -0.0


def verdict(gaps: Sequence[float]) -> str:
    """``a`` when a - b < 0 on every seed, ``b`` when > 0 on every seed, else ``tie``."""
    if all(g < 0 for g in gaps):
        return "a"
    if all(g > 0 for g in gaps):
        return "b"
    return "tie"


def summarise(per_seed: Mapping[int, Mapping[str, Mapping[str, Mapping[str, Any]]]], methods: Sequence[str], compare: Sequence[Sequence[str]]) -> dict[str, Any]:
    """Seed -> fold -> method -> metrics into the summary: per method the spread of each metric per fold
    and of its fold mean ("mean"), and per comparison (a, b) the spread of a - b and its verdict."""
    seeds = sorted(per_seed)
    folds = list(per_seed[seeds[0]])
    for seed in seeds:
        if list(per_seed[seed]) != folds:
            raise ValueError(f"seed {seed} has the folds {list(per_seed[seed])}, seed {seeds[0]} has {folds}")

    def fold_mean(seed: int, method: str, metric: str) -> float:
        return sum(float(per_seed[seed][fold][method][metric]) for fold in folds) / len(folds)

    summary: dict[str, Any] = {"seeds": seeds, "folds": folds, "methods": {}, "compare": {}}
    for method in methods:
        metrics = [m for m in METRICS if all(m in per_seed[s][f].get(method, {}) for s in seeds for f in folds)]
        if not metrics:
            raise ValueError(f"method {method!r} is missing from a seed's evaluation")
        entry: dict[str, Any] = {fold: {m: spread([float(per_seed[s][fold][method][m]) for s in seeds]) for m in metrics} for fold in folds}
        entry["mean"] = {m: spread([fold_mean(s, method, m) for s in seeds]) for m in metrics}
        summary["methods"][method] = entry
    for a, b in compare:
        shared = [m for m in METRICS if m in summary["methods"][a]["mean"] and m in summary["methods"][b]["mean"]]
        gaps = {m: spread([fold_mean(s, a, m) - fold_mean(s, b, m) for s in seeds]) for m in shared}
        summary["compare"][f"{a} - {b}"] = {m: {**gap, "verdict": verdict(gap["values"])} for m, gap in gaps.items()}
    return summary


def load_per_seed(files: Mapping[int, Mapping[str, Path]]) -> dict[int, dict[str, dict[str, Any]]]:
    """The metrics files read: seed -> fold -> method -> metrics."""
    return {seed: {fold: read_stage_json(path) for fold, path in folds.items()} for seed, folds in files.items()}
