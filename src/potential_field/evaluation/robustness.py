"""The robustness check (stage ``robustness``): each fold's networks on its validation files at other
walking speeds.

In-domain validation cannot show how a model meets a speed regime it never saw, yet the test scenes
differ: eth's test steps have a median of 0.98 m against 0.31 m on its fold's training files, and
univ's 0.25 m against 0.48 m (docs/experiments.md). The check reads the validation files at each
factor of ``robustness.time_scales`` (`samples.time_scaled`: speeds times the factor, the same
paths), every ``every_nth_window``-th window of each file, and scores every method of
``robustness.methods`` on them, exactly as the evaluation does. Factor 1 is the validation files as
stored (the same windows), so its row is the normal validation number the others are read against.
Validation files only: the test files are never resampled.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from potential_field.evaluation.evaluate import evaluate_files, split_files
from potential_field.samples.time_scaled import TIME_SCALE_NAME, build_time_scaled
from potential_field.paths import read_stage_table
from potential_field.windows.schema import fixed_list_to_numpy, window_schema

HEADLINE = ("ADE", "FDE", "minADE_20", "minFDE_20")


def observed_steps(windows_path: Path, obs_len: int, steps: int) -> dict[str, float]:
    """The median and mean length (m) of the targets' observed steps: the speed regime a factor gives
    (the median falls where standing agents are many, the mean follows the walkers)."""
    table = read_stage_table(windows_path, window_schema(steps), columns=["is_target", "xy"])
    xy = fixed_list_to_numpy(table["xy"], (steps, 2))[table["is_target"].to_numpy(zero_copy_only=False)]
    length = np.linalg.norm(np.diff(xy[:, :obs_len], axis=1), axis=-1)
    return {"median_observed_step_m": round(float(np.median(length)), 6), "mean_observed_step_m": round(float(length.mean()), 6)}


def robustness_fold(params: Mapping[str, Any], fold: str, data_root: Path, models_dir: Path, work_dir: Path) -> dict[str, Any]:
    """Factor (``"0.6"``, ``"1"``, ...) -> the median and mean observed step, the target count and each method's
    headline errors on the fold's validation files read at that factor (no target and no method where
    the recordings are too short for one window at that factor); ``work_dir`` holds each factor's
    copies while they are scored."""
    cfg, run = params["robustness"], params["evaluations"][fold]
    dataset, benchmark = run["dataset"], run["benchmark"]
    windows = params["windows"][dataset]
    files = split_files(data_root / "trajectories" / f"{dataset}_splits.json", fold, "val", list(params["train"]["held_out_val"].get(dataset, [])))
    report: dict[str, Any] = {}
    for factor in cfg["time_scales"]:
        root = build_time_scaled(
            dataset=dataset, files=files, factor=float(factor), params=params, trajectories_path=data_root / "trajectories" / f"{dataset}.parquet",
            out_root=work_dir / f"{fold}-{TIME_SCALE_NAME.format(factor=factor)}", every_nth_window=int(cfg["every_nth_window"]),
        )  # fmt: skip
        windows_path = root / "windows" / f"{dataset}.parquet"
        if pq.read_metadata(windows_path).num_rows == 0:  # recordings too short for one window at this factor
            report[f"{factor:g}"] = {"median_observed_step_m": None, "mean_observed_step_m": None, "targets": 0, "methods": {}}
        else:
            scores = evaluate_files(benchmark=benchmark, dataset=dataset, files=files, params=params, data_root=root, models_dir=models_dir,
                                    methods=list(cfg["methods"]), samplers={})  # fmt: skip
            obs_len = int(windows["obs_len"])
            report[f"{factor:g}"] = {
                **observed_steps(windows_path, obs_len, obs_len + int(windows["pred_len"])),
                "targets": int(next(iter(scores.values()))["targets"]),
                "methods": {method: {key: values[key] for key in HEADLINE if key in values} for method, values in scores.items()},
            }
        shutil.rmtree(root)
    return report


def robustness_report(params: Mapping[str, Any], data_root: Path, models_root: Path) -> dict[str, Any]:
    """`robustness_fold` of every fold of ``robustness.folds``, with its networks from
    ``models_root/<benchmark>/<fold>``; the copies live in a temporary folder."""
    with tempfile.TemporaryDirectory(prefix="robustness-") as tmp:
        return {
            fold: robustness_fold(params, fold, data_root, models_root / params["evaluations"][fold]["benchmark"] / fold, Path(tmp))
            for fold in params["robustness"]["folds"]
        }


def robustness_markdown(report: Mapping[str, Any], command: str) -> str:
    """reports/robustness.md: per fold and factor, each method's ADE/FDE, and pf against cvm."""
    methods = list(dict.fromkeys(m for fold in report.values() for factor in fold.values() for m in factor["methods"]))
    lines = [
        "# Robustness to the speed regime (validation files read at other time scales)",
        "",
        "Each fold's networks on its validation files, each track read at the factor's multiple of its own steps "
        "(speeds times the factor, the same paths; `samples/time_scaled.py`). Factor 1 is the stored validation files. "
        "ADE/FDE in meters, every n-th window of each file (`robustness.every_nth_window`). Seed 0's networks (`models/`).",
        "",
        command,
        "",
        "| fold | time scale | observed step, median/mean (m) | targets | " + " | ".join(f"{m} ADE/FDE" for m in methods) + " | pf − cvm ADE |",
        "|---|---|---|---|" + "---|" * len(methods) + "---|",
    ]
    for fold, factors in report.items():
        for factor, row in factors.items():
            cells = [f"{row['methods'][m]['ADE']:.3f}/{row['methods'][m]['FDE']:.3f}" if "ADE" in row["methods"].get(m, {}) else "–" for m in methods]
            scored = {"pf", "cvm"} <= set(row["methods"])
            gap = f"{row['methods']['pf']['ADE'] - row['methods']['cvm']['ADE']:+.3f}" if scored else "–"
            step = "–" if row["median_observed_step_m"] is None else f"{row['median_observed_step_m']:.3f}/{row['mean_observed_step_m']:.3f}"
            lines.append(f"| {fold} | {factor} | {step} | {row['targets']} | " + " | ".join(cells) + f" | {gap} |")
    return "\n".join(lines)
