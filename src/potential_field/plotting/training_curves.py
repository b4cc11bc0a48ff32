"""Learning curves of a fold's training runs (stage ``training_curves``): one figure per fold.

Each network's ``metrics/train/<fold>/<net>.json`` and the fine-tuned variants of
``metrics/train/<fold>/finetune.json`` (variant -> the same record) carry a per-epoch ``history``
(``epoch`` from 0, ``train/loss``, ``val/loss`` and optionally more validation numbers) and the
``best_epoch`` the kept checkpoint comes from. A panel per network: the losses on the left axis (log
scale where they are positive and span a decade), ``val/ade_m`` and ``val/fde_m`` on the right axis,
the best epoch marked; the fine-tuning panel draws a colour per variant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import LogFormatter, MaxNLocator  # noqa: E402

from potential_field.errors import InputError  # noqa: E402
from potential_field.paths import read_stage_json  # noqa: E402
from potential_field.plotting.fields import save  # noqa: E402

NETWORKS = ("env", "inertial", "motion", "speed", "social")  # the stage-wise networks, in training order
LOSSES = ("train/loss", "val/loss")  # every epoch has both (left axis)
ERRORS_M = ("val/ade_m", "val/fde_m")  # drawn on the right axis where the history has them
STYLE = {"train/loss": "--", "val/loss": "-", "val/ade_m": ":", "val/fde_m": "-."}
BEST_STYLE = (0, (1, 3))  # the best epoch: a sparse dotted vertical line


@dataclass(frozen=True)
class Curves:
    """One training run's history: ``series[name]`` (E,) float over ``epochs`` (E,) int, NaN where an
    epoch did not log ``name``."""

    epochs: np.ndarray
    series: dict[str, np.ndarray]
    best_epoch: int
    monitor: str
    best_val: float


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def parse_curves(record: Any, source: Path, where: str = "") -> Curves:
    """The history of one run record (a ``metrics/train`` JSON object), checked; ``where`` prefixes the
    key in errors (``"full."`` for a fine-tuned variant). Any problem is an `InputError` naming
    ``source`` and the key."""
    if not isinstance(record, dict):
        raise InputError(source, f"{where or '<top>'}: expected an object with monitor, best_val, best_epoch and history")
    history = record.get("history")
    if not isinstance(history, list) or not history:
        raise InputError(source, f"{where}history: missing or empty (a per-epoch list: retrain with the trainer that writes it)")
    for i, entry in enumerate(history):
        if not isinstance(entry, dict):
            raise InputError(source, f"{where}history[{i}]: expected an object {{epoch, train/loss, val/loss, ...}}")
        epoch = entry.get("epoch")
        if not isinstance(epoch, int) or isinstance(epoch, bool) or epoch != i:
            raise InputError(source, f"{where}history[{i}].epoch: expected {i} (epochs count from 0, one entry each), found {epoch!r}")
        for key in LOSSES:
            if key not in entry:
                raise InputError(source, f"{where}history[{i}].{key}: missing")
        for key, value in entry.items():
            if not _number(value):
                raise InputError(source, f"{where}history[{i}].{key}: must be a number, found {value!r}")
    monitor, best_epoch, best_val = record.get("monitor"), record.get("best_epoch"), record.get("best_val")
    if not isinstance(monitor, str) or not monitor:
        raise InputError(source, f"{where}monitor: must be the name of the monitored validation number, found {monitor!r}")
    if not isinstance(best_epoch, int) or isinstance(best_epoch, bool) or not 0 <= best_epoch < len(history):
        raise InputError(source, f"{where}best_epoch: must be an epoch of the history (0 to {len(history) - 1}), found {best_epoch!r}")
    if not _number(best_val):
        raise InputError(source, f"{where}best_val: must be a number, found {best_val!r}")
    names = [*LOSSES, *sorted({key for entry in history for key in entry} - {"epoch", *LOSSES})]
    series = {name: np.array([entry.get(name, math.nan) for entry in history], dtype=np.float64) for name in names}
    return Curves(np.arange(len(history)), series, best_epoch, monitor, float(best_val))


def read_json(path: Path) -> Any:
    """A training metrics file's content (`read_stage_json`: UTF-8 JSON, one object, bounded nesting), or an
    `InputError` naming it and its stage (missing, unreadable, not JSON, nested past the bound)."""
    return read_stage_json(path, "training metrics are missing (run the fold's training stages first)")


def read_fold(fold_dir: Path) -> tuple[dict[str, Curves], dict[str, Curves]]:
    """(network -> curves, fine-tuned variant -> curves) of one fold's ``metrics/train/<fold>/``."""
    networks = {net: parse_curves(read_json(fold_dir / f"{net}.json"), fold_dir / f"{net}.json") for net in NETWORKS}
    path = fold_dir / "finetune.json"
    variants = read_json(path)
    if not isinstance(variants, dict) or not variants:
        raise InputError(path, "expected a non-empty object {variant: training record}")
    return networks, {name: parse_curves(record, path, f"{name}.") for name, record in variants.items()}


class PlainLogFormatter(LogFormatter):
    """The log axis's choice of labelled ticks, written as plain numbers (0.6, not 6e-01)."""

    def __call__(self, x: float, pos: int | None = None) -> str:
        return f"{x:g}" if super().__call__(x, pos) else ""


def log_scale_helps(values: np.ndarray) -> bool:
    """A log axis for losses that are all positive and span at least a factor of 10 (finite ones)."""
    finite = values[np.isfinite(values)]
    return bool(finite.size > 0 and (finite > 0).all() and finite.max() >= 10 * finite.min())


def _panel(ax: Axes, runs: dict[str, Curves], title: str) -> None:
    """Losses (left) and metre errors (right) of one or more runs, a colour per run when there are several
    (then the legend names the colours and the line styles apart)."""
    right = ax.twinx()
    losses = np.concatenate([run.series[name] for run in runs.values() for name in LOSSES])
    several = len(runs) > 1
    for i, (name, run) in enumerate(runs.items()):
        for key in (*LOSSES, *ERRORS_M):
            if key in run.series:
                colour = f"C{i}" if several else ("C0" if key in LOSSES else "C3")
                (ax if key in LOSSES else right).plot(run.epochs, run.series[key], STYLE[key], color=colour, lw=1.4, marker=".", ms=4, label=key)
        best = f"best epoch {run.best_epoch}: {run.monitor} = {run.best_val:.4g}"
        ax.axvline(run.best_epoch, color=f"C{i}" if several else "grey", ls=BEST_STYLE, lw=1.2, label=best)
    if log_scale_helps(losses):
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(PlainLogFormatter())
        ax.yaxis.set_minor_formatter(PlainLogFormatter(labelOnlyBase=False))
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if right.lines:
        right.set_ylabel("validation error, m")
    else:
        right.set_yticks([])
    if several:
        drawn = [key for key in (*LOSSES, *ERRORS_M) if any(key in run.series for run in runs.values())]
        handles = [Line2D([], [], color=f"C{i}", lw=3, label=name) for i, name in enumerate(runs)]
        handles += [Line2D([], [], color="black", ls=STYLE[key], lw=1.2, label=key) for key in drawn]
        handles.append(Line2D([], [], color="black", ls=BEST_STYLE, lw=1.2, label="best epoch"))
    else:
        handles = [h for axis in (ax, right) for h in axis.get_legend_handles_labels()[0]]
    right.legend(handles=handles, fontsize=6, loc="upper right")  # on the axis drawn last, above every line
    ax.set_title(title, fontsize=9)


def fold_figure(fold: str, networks: dict[str, Curves], variants: dict[str, Curves]) -> Figure:
    """A 2 x 3 grid: a panel per network, then the fine-tuned variants."""
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5), constrained_layout=True)
    for ax, (net, run) in zip(axes.flat, networks.items()):
        _panel(ax, {net: run}, f"{net} (monitor {run.monitor})")
    monitors = ", ".join(sorted({run.monitor for run in variants.values()}))
    _panel(axes.flat[len(networks)], variants, f"finetune: {', '.join(variants)} (monitor {monitors})")
    fig.suptitle(f"learning curves, fold {fold}", fontsize=11)
    return fig


def training_curves(metrics_dir: Path, folds: list[str], out_dir: Path) -> list[Path]:
    """``out_dir/<fold>.png`` for each fold, from ``metrics_dir/<fold>/``; returns the paths written.
    Every fold is read (and checked) before any figure is written."""
    curves = {fold: read_fold(metrics_dir / fold) for fold in folds}
    written = []
    for fold, (networks, variants) in curves.items():
        path = out_dir / f"{fold}.png"
        save(fold_figure(fold, networks, variants), path)
        written.append(path)
    return written
