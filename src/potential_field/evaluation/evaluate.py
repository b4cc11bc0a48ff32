"""Evaluation of every method on one fold's targets (stage ``evaluate``)."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from potential_field.data.atomic import write_json
from potential_field.errors import InputError
from potential_field.evaluation import metrics
from potential_field.prediction import baselines
from potential_field.tracking import log_run
from potential_field.windows.schema import fixed_list_to_numpy

Prediction = tuple[np.ndarray | None, np.ndarray | None]  # (single (N, T, 2), samples (N, K, T, 2))
Method = Callable[[np.ndarray, int, Mapping[str, Any], np.random.Generator], Prediction]

METHODS: dict[str, Method] = {
    "linear": lambda obs, pred_len, cfg, rng: (baselines.linear(obs, pred_len), None),
    "cvm": lambda obs, pred_len, cfg, rng: (baselines.cvm(obs, pred_len), None),
    "cvm_s": lambda obs, pred_len, cfg, rng: (
        None,
        baselines.cvm_s(obs, pred_len, int(cfg["k_samples"]), float(cfg["cvm_s"]["heading_sigma_deg"]), rng),
    ),
}


def load_targets(windows_path: Path, source_files: list[str], coordinates: str, steps: int) -> np.ndarray:
    """Target trajectories ``(N, steps, 2)`` of the given files, in ``xy`` (m) or ``uv`` (px), in table order."""
    table = pq.read_table(
        windows_path,
        columns=[coordinates],
        filters=[("source_file", "in", source_files), ("is_target", "==", True)],
    )
    return fixed_list_to_numpy(table[coordinates], (steps, 2)).astype(np.float64)


def score(name: str, truth: np.ndarray, single: np.ndarray | None, samples: np.ndarray | None) -> dict[str, float]:
    """The metrics a method produces: ADE/FDE for a single prediction, minADE_K/minFDE_K for samples."""
    scores: dict[str, float] = {"targets": int(len(truth))}
    if single is not None:
        scores |= {"ADE": metrics.ade(single, truth), "FDE": metrics.fde(single, truth)}
    if samples is not None:
        k = samples.shape[1]
        scores |= {f"minADE_{k}": metrics.min_ade(samples, truth), f"minFDE_{k}": metrics.min_fde(samples, truth)}
    return {key: round(value, 6) if isinstance(value, float) else value for key, value in scores.items()}


def evaluate_fold(
    truth_windows: np.ndarray, obs_len: int, cfg: Mapping[str, Any], seed: int
) -> dict[str, dict[str, float]]:
    """Run every configured method on the targets ``(N, obs_len + pred_len, 2)``; metrics per method."""
    if len(truth_windows) == 0:
        raise InputError("evaluation", "the fold has no prediction targets")
    observed, truth = truth_windows[:, :obs_len], truth_windows[:, obs_len:]
    results = {}
    for name in cfg["methods"]:
        if name not in METHODS:
            raise InputError("eval.methods", f"unknown method {name!r} (known: {', '.join(METHODS)})")
        rng = np.random.default_rng(seed)  # each method gets the same stream, whatever the order
        single, samples = METHODS[name](observed, truth.shape[1], cfg, rng)
        results[name] = score(name, truth, single, samples)
    return results


def evaluate_stage(
    *,
    benchmark: str,
    fold: str,
    dataset: str,
    windows_path: Path,
    splits_path: Path,
    windows_cfg: Mapping[str, Any],
    eval_cfg: Mapping[str, Any],
    out_path: Path,
) -> dict[str, dict[str, float]]:
    """Evaluate all methods on a fold's split, write ``out_path`` and log one MLflow run per method."""
    bench_cfg = eval_cfg["benchmarks"][benchmark]
    splits = json.loads(splits_path.read_text())
    if fold not in splits:
        raise InputError(splits_path, f"unknown fold {fold!r} (known: {', '.join(sorted(splits))})")
    files = splits[fold][bench_cfg["split"]]
    obs_len = int(windows_cfg["obs_len"])
    steps = obs_len + int(windows_cfg["pred_len"])
    targets = load_targets(windows_path, files, bench_cfg["coordinates"], steps)
    results = evaluate_fold(targets, obs_len, eval_cfg, int(eval_cfg["seed"]))
    write_json(results, out_path)
    for method, values in results.items():
        log_run(
            experiment="evaluate",
            run_name=f"{benchmark}/{fold}/{method}",
            tags={"benchmark": benchmark, "fold": fold, "method": method, "dataset": dataset},
            params={"eval": eval_cfg, "windows": windows_cfg, "split": bench_cfg["split"]},
            metrics={f"test/{key}": value for key, value in values.items()},
        )
    return results
