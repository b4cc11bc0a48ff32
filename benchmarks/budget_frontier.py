"""What a smaller training budget would cost on validation, read off the committed training histories.

    .venv/bin/python benchmarks/budget_frontier.py [--seeds 1 2]

Training is deterministic and each epoch draws its samples from (seed, epoch), so a run with fewer
epochs or a shorter early-stopping patience is a prefix of the committed run: its kept checkpoint is the
best monitored validation number within that prefix (``metrics/train/<fold>/<net>.json``'s ``history``),
and its time is that share of the committed run's (``records/train/<fold>/<net>.json``). With
``train.common.val_epoch_samples`` the epochs are ranked on a validation subset and the kept checkpoint
is the best of the ``final_candidates`` best epochs scored again on all validation samples
(``training.run.final_choice``, the history's ``final_scores``): a cut is then exact only where every
candidate of the shorter run was a candidate of the committed one, whose scores on all samples are
known; elsewhere the kept number is unknown (``null``) and the kept epoch may move. The networks
trained after it would start from another checkpoint wherever its kept epoch moves, which this does
not model. For each network (and fine-tuned variant) and each cut, it prints the seconds saved over
the folds and each fold's change of the kept validation number, in % (null: unknown).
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
    final_scores: dict[int, float]  # epoch -> score on all val samples, of the committed candidates ({}: no final choice)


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


def kept_value(run: Run, patience: int, max_epochs: int, candidates: int) -> tuple[float | None, int]:
    """The kept checkpoint's validation number of ``run`` cut to ``patience`` and ``max_epochs``, and the
    epochs run: with a final choice, the lowest score on all samples among the ``candidates`` best epochs
    on the subset (None where one of them was never scored so), else the best subset value."""
    _, best, ran = early_stopped(run.values, patience, max_epochs)
    if not run.final_scores:
        return best, ran
    ranked = sorted(range(ran), key=lambda epoch: (run.values[epoch], epoch))[:candidates]
    if not all(epoch in run.final_scores for epoch in ranked):
        return None, ran
    return min(run.final_scores[epoch] for epoch in ranked), ran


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
            final_scores = {int(epoch): float(score) for epoch, score in result.get("final_scores", {}).items()}
            runs.append(Run(f"{net}/{variant}" if variant else net, fold, seed, values, float(wall), final_scores))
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
    candidates = int(params["train"]["common"].get("final_candidates", 2))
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
                full_value, full_epochs = kept_value(run, patience, max_epochs, candidates)
                value, ran = kept_value(run, p, epochs, candidates)
                if run.seed == 0:
                    saved += run.wall_seconds * (full_epochs - ran) / full_epochs
                change = None if value is None else round(100 * (value - full_value) / full_value, 1)
                changes[f"{run.fold}@{run.seed}" if args.seeds else run.fold] = change
            print(json.dumps({"net": net, "cut": label, "seconds_saved": round(saved), "val_change_pct": changes}))


if __name__ == "__main__":
    main()
