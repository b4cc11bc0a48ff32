"""What a smaller training budget would cost on validation, read off the committed training histories.

    .venv/bin/python benchmarks/budget_frontier.py [--seeds 1 2]

Training is deterministic and each epoch draws its samples from (seed, epoch), so a run with fewer
epochs or a shorter early-stopping patience is a prefix of the committed run: its kept checkpoint is the
best monitored validation number within that prefix (``metrics/train/<fold>/<net>.json``'s ``history``),
and its time is that share of the committed run's (``records/train/<fold>/<net>.json``). This is exact
for the network itself; the networks trained after it would start from another checkpoint wherever its
kept epoch moves, which this does not model. For each network (and fine-tuned variant) and each cut, it
prints the seconds saved over the folds and each fold's change of the kept validation number, in %.
``--seeds`` adds the seed pipeline's histories (``seeds/metrics/<seed>/train/``, ``records/seeds/<seed>/
train/``): each fold's change is then given per training seed (``<fold>@<seed>``; the default pipeline's
run is seed 0), and the seconds are those of the default pipeline's run alone.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

from potential_field.config import read_yaml
from potential_field.training.run import train_config


@dataclass(frozen=True)
class Run:
    """One committed training: its monitored validation numbers per epoch and its wall time."""

    net: str
    fold: str
    seed: int
    values: tuple[float, ...]
    wall_seconds: float


def early_stopped(values: tuple[float, ...], patience: int, max_epochs: int) -> tuple[int, float, int]:
    """Lightning's ModelCheckpoint(mode=min) + EarlyStopping(patience) on ``values``: the kept epoch,
    its value, and the number of epochs run (a strictly lower value resets the patience)."""
    best, kept, waited = float("inf"), -1, 0
    for epoch, value in enumerate(values[:max_epochs]):
        if value < best:
            best, kept, waited = value, epoch, 0
        else:
            waited += 1
            if waited >= patience:
                return kept, best, epoch + 1
    return kept, best, min(len(values), max_epochs)


def committed_runs(metrics_dir: Path, records_dir: Path, seed: int) -> list[Run]:
    """Every committed training of every fold under ``metrics_dir`` (its timings under ``records_dir``),
    fine-tuning's variants as ``finetune/<variant>``."""
    runs = []
    for path in sorted(metrics_dir.glob("*/*.json")):
        fold, net = path.parent.name, path.stem
        metrics = json.loads(path.read_text())
        timing = json.loads((records_dir / fold / path.name).read_text())
        variants = metrics.items() if net == "finetune" else [("", metrics)]
        for variant, result in variants:
            wall = timing[variant]["wall_seconds"] if variant else timing["wall_seconds"]
            values = tuple(float(epoch[result["monitor"]]) for epoch in result["history"])
            runs.append(Run(f"{net}/{variant}" if variant else net, fold, seed, values, float(wall)))
    return runs


def budget_of(params: dict, net: str) -> tuple[int, int]:
    """(max_epochs, patience) of a network (or ``finetune/<variant>``), from the training's own settings."""
    config = train_config(params, net.split("/")[0])
    return int(config["max_epochs"]), int(config["early_stopping_patience"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, default=Path("."))
    parser.add_argument("--seeds", type=int, nargs="*", default=[], help="training seeds of the seed pipeline")
    args = parser.parse_args(argv)
    params = read_yaml(args.root / "params.yaml").value()
    runs = committed_runs(args.root / "metrics" / "train", args.root / "records" / "train", 0)
    for seed in args.seeds:
        runs += committed_runs(
            args.root / "seeds" / "metrics" / str(seed) / "train", args.root / "records" / "seeds" / str(seed) / "train", seed
        )
    for net in sorted({run.net for run in runs}):
        max_epochs, patience = budget_of(params, net)
        cuts = [(f"max_epochs {max_epochs - cut}", patience, max_epochs - cut) for cut in (1, 2)]
        cuts += [(f"patience {p}", p, max_epochs) for p in range(1, patience)]
        for label, p, epochs in cuts:
            saved, changes = 0.0, {}
            for run in (r for r in runs if r.net == net):
                _, full_value, full_epochs = early_stopped(run.values, patience, max_epochs)
                _, value, ran = early_stopped(run.values, p, epochs)
                if run.seed == 0:
                    saved += run.wall_seconds * (full_epochs - ran) / full_epochs
                changes[f"{run.fold}@{run.seed}" if args.seeds else run.fold] = round(100 * (value - full_value) / full_value, 1)
            print(json.dumps({"net": net, "cut": label, "seconds_saved": round(saved), "val_change_pct": changes}))


if __name__ == "__main__":
    main()
