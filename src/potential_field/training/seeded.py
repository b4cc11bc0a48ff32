"""Training a fold again under another training seed (the ``seeds`` pipeline, ``seeds/dvc.yaml``).

The default pipeline trains every fold once, with ``train.common.seed``. A difference between two
methods is only worth reporting when it is larger than what a different seed alone changes, so the
``seeds`` pipeline retrains the folds of ``seeds.folds`` with each seed of ``seeds.training``: the
same config with only the seed replaced, written under its own roots (``SeedRoots``) so that nothing
of the default pipeline is touched. ``evaluation.seeds`` scores them and reports the spread.
"""

from __future__ import annotations

import argparse
import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from potential_field.config import section
from potential_field.data.atomic import write_json
from potential_field.errors import InputError
from potential_field.models.build import NETWORKS
from potential_field.training.run import TIMING, train_network


@dataclass(frozen=True)
class SeedRoots:
    """Where one (seed, fold) run writes: models, results (DVC metrics), timings (records) and its resume
    checkpoints. The results live in ``seeds/metrics/``, not ``metrics/``, and the networks in ``seeds/models/``,
    not ``models/``: the default pipeline's report stage depends on ``metrics/`` and its fields_report on
    ``models/`` as a whole. So a seed run leaves that pipeline up to date, and the default pipeline's
    ``dvc repro dvc.yaml`` never pulls the seeds stages in as its upstream."""

    seed: int
    benchmark: str
    fold: str

    @property
    def models_dir(self) -> Path:
        return Path(f"seeds/models/{self.seed}/{self.benchmark}/{self.fold}")

    @property
    def train_metrics_dir(self) -> Path:
        return Path(f"seeds/metrics/{self.seed}/train/{self.fold}")

    @property
    def records_dir(self) -> Path:
        return Path(f"records/seeds/{self.seed}/train/{self.fold}")

    @property
    def evaluation_path(self) -> Path:
        return Path(f"seeds/metrics/{self.seed}/{self.benchmark}/{self.fold}.json")

    def resume_dir(self, run: str) -> Path:
        return Path(f".cache/train/seeds/{self.seed}/{self.benchmark}/{self.fold}/{run}")


def seed_fold_arguments(description: str, argv: list[str] | None) -> tuple[int, str]:
    """The ``--seed`` and ``--fold`` of a seeds-pipeline stage's command line (checked against the
    params by ``seeded_params`` and ``seed_roots``)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--seed", type=int, required=True, help="one of seeds.training")
    parser.add_argument("--fold", required=True, help="one of seeds.folds")
    args = parser.parse_args(argv)
    return int(args.seed), str(args.fold)


def seeded_params(params: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """``params`` with ``train.common.seed`` replaced by ``seed`` (every network and the fine-tuning read it);
    ``seed`` must be one of ``seeds.training``."""
    training = [int(s) for s in section(params, "seeds.training")]
    if seed not in training:
        raise InputError("--seed", f"seed {seed} is not one of seeds.training ({', '.join(map(str, training))})")
    seeded = copy.deepcopy(dict(params))
    seeded["train"]["common"]["seed"] = seed
    return seeded


def seed_roots(params: Mapping[str, Any], seed: int, fold: str) -> SeedRoots:
    """The roots of ``fold`` (a key of ``seeds.folds``) under ``seed``."""
    folds = list(section(params, "seeds.folds"))
    if fold not in folds:
        raise InputError("--fold", f"fold {fold!r} is not one of seeds.folds ({', '.join(folds)})")
    return SeedRoots(seed, str(section(params, f"evaluations.{fold}.benchmark")), fold)


def train_seed_fold(params: Mapping[str, Any], seed: int, fold: str) -> dict[str, dict[str, Any]]:
    """The fold's five networks under ``seed``, in training order, as ``train@<fold>`` trains them
    (``training.fold.train_fold``) but into ``SeedRoots``. Not logged to MLflow: the seed runs share the
    default runs' names, and their results are the committed ``seeds/metrics/`` files."""
    seeded, roots = seeded_params(params, seed), seed_roots(params, seed, fold)
    run = seeded["evaluations"][fold]
    results: dict[str, dict[str, Any]] = {}
    for net in NETWORKS:
        result = train_network(
            net=net, benchmark=run["benchmark"], dataset=run["dataset"], fold=fold, params=seeded, models_dir=roots.models_dir,
            metrics_path=roots.train_metrics_dir / f"{net}.json", record_path=roots.records_dir / f"{net}.json",
            resume_dir=roots.resume_dir(net), logger=False,
        )  # fmt: skip
        if result is not None:
            results[net] = result
            print(f"seed {seed} train {net}@{fold}: best {result['monitor']} {result['best_val']} at epoch {result['best_epoch']} ({result['wall_seconds']} s)")
    return results


def finetune_seed_fold(params: Mapping[str, Any], seed: int, fold: str) -> dict[str, dict[str, Any]]:
    """Every variant of ``ablation.variants`` tuned end to end from the fold's seed-``seed`` networks,
    as ``finetune@<fold>`` does, into ``SeedRoots``; results per variant in ``<train metrics>/finetune.json``."""
    seeded, roots = seeded_params(params, seed), seed_roots(params, seed, fold)
    run = seeded["evaluations"][fold]
    metrics, timing = {}, {}
    for variant in seeded["ablation"]["variants"]:
        result = train_network(
            net="finetune", variant=variant, benchmark=run["benchmark"], dataset=run["dataset"], fold=fold, params=seeded,
            models_dir=roots.models_dir, metrics_path=None, record_path=None, resume_dir=roots.resume_dir(f"finetune-{variant}"), logger=False,
        )  # fmt: skip
        if result is None:
            continue
        timing[variant] = {key: result.pop(key) for key in TIMING}
        metrics[variant] = result
        print(f"seed {seed} finetune {variant}@{fold}: best {result['monitor']} {result['best_val']} at epoch {result['best_epoch']}")
    if metrics:
        write_json(metrics, roots.train_metrics_dir / "finetune.json")
        write_json(timing, roots.records_dir / "finetune.json")
    return metrics
