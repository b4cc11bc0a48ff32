"""Cross-dataset (zero-shot) evaluation (stage ``transfer@<pair>``): one fold's trained networks on
another fold's evaluation split, every configured method and baseline on the same targets.

The targets, their labelled inputs and patches, and the error protocol (units, horizons, subsets) are
the test fold's, exactly as its own ``evaluate`` stage reads them; only the networks come from the
training fold (built with its steps and patch geometry, which the schema checks agree with the test
side's; ``world_y`` may differ, since each dataset's frames already put the agent's left on +v). Networks that predict more steps than the test's ``pred_len`` are scored on their first
``pred_len`` (the ETH/UCY networks' 12 on SDD's 10-step paper protocol). pf samples with the headline
sampler only. A pair whose test rows the training fold learned from stops first (`check_transfer_pair`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from potential_field.data.atomic import write_json
from potential_field.data.overlap import check_transfer_pair
from potential_field.evaluation.evaluate import evaluate_split, reported_split
from potential_field.tracking import evaluation_metrics, log_run

TRANSFER_EXPERIMENT = "transfer"


def transfer_stage(pair: str, params: Mapping[str, Any], data_root: Path, models_root: Path, out_path: Path) -> dict[str, dict[str, Any]]:
    """Evaluate ``transfer.pairs.<pair>``, write ``out_path`` and log one MLflow run per method."""
    cfg = params["transfer"]["pairs"][pair]
    check_transfer_pair(pair, cfg, reported_split(params, cfg["test_benchmark"]), data_root / "trajectories")
    results = evaluate_split(
        benchmark=cfg["test_benchmark"], fold=cfg["test"], dataset=cfg["test_dataset"],
        split=reported_split(params, cfg["test_benchmark"]), params=params, data_root=data_root,
        models_dir=models_root / cfg["train_benchmark"] / cfg["train"], model_dataset=cfg["train_dataset"],
        methods=list(params["transfer"]["methods"]), samplers={}, owner=(cfg["train_benchmark"], cfg["train"]),
    )  # fmt: skip
    write_json(results, out_path)
    for method, values in results.items():
        log_run(
            experiment=TRANSFER_EXPERIMENT,
            run_name=f"{pair}/{method}",
            tags={"pair": pair, "train_fold": cfg["train"], "test_fold": cfg["test"], "method": method,
                  "train_dataset": cfg["train_dataset"], "test_dataset": cfg["test_dataset"]},  # fmt: skip
            params={"transfer": cfg, "eval": params["eval"], "windows": params["windows"][cfg["test_dataset"]]},
            metrics=evaluation_metrics(values),
        )
    return results
