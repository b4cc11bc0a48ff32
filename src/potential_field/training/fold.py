"""A fold's stage-wise training (stage ``train@<fold>``): its five networks in training order, one process."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from potential_field.config import section
from potential_field.models.build import NETWORKS
from potential_field.training.run import train_network


def train_fold(params: Mapping[str, Any], fold: str, nets: Sequence[str] = NETWORKS) -> dict[str, dict[str, Any]]:
    """Train ``nets`` of ``fold`` in training order (``NETWORKS``, each after the frozen ones it reads)
    into ``models/<benchmark>/<fold>``; each writes ``metrics/train/<fold>/<net>.json`` (results) and
    ``records/train/<fold>/<net>.json`` (timing).

    One process for the five, not one each: a process spends about 10 s importing Lightning and
    MLflow's SQL store before its first step (docs/experiments.md, 2026-12-22). Every network is seeded
    by its own config, so the checkpoints equal those of separate processes byte for byte
    (benchmarks/fold_in_one_process.py). Returns each network's results and timing; under DDP the
    processes other than global zero write nothing and return ``{}``.
    """
    run = section(params, f"evaluations.{fold}")  # an unknown fold: one error line naming the key
    results: dict[str, dict[str, Any]] = {}
    for net in (name for name in NETWORKS if name in nets):
        result = train_network(
            net=net, benchmark=run["benchmark"], dataset=run["dataset"], fold=fold, params=params,
            models_dir=Path(f"models/{run['benchmark']}/{fold}"),
            metrics_path=Path(f"metrics/train/{fold}/{net}.json"), record_path=Path(f"records/train/{fold}/{net}.json"),
            resume_dir=Path(f".cache/train/{run['benchmark']}/{fold}/{net}"),
        )  # fmt: skip
        if result is not None:
            results[net] = result
            print(f"train {net}@{fold}: best {result['monitor']} {result['best_val']} at epoch {result['best_epoch']} ({result['wall_seconds']} s)")
    return results
