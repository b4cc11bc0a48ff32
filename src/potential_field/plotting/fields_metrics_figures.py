"""One figure per measure family of ``reports/fields.json`` (stage ``fields_report``):
docs/figures/fields_metrics/<family>.png.

Each figure's top row shows the family's measures per scene beside their references; its bottom row
shows the same fields for each benchmark's best and worst test agent by mean fused angular error
(``evaluation.fields_report.Example``), in the agent frame (col along the past motion).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from potential_field.data.atomic import atomic_directory  # noqa: E402
from potential_field.evaluation.fields_report import FIELDS, Example  # noqa: E402
from potential_field.plotting.fields import FIELD_CMAP, _patch_axes, draw_field, draw_image, draw_track, save  # noqa: E402

Report = Mapping[str, Mapping[str, Mapping[str, Any]]]
COLOURS = {"O_I": "tab:green", "O_X": "tab:blue", "O": "tab:purple", "cvm": "tab:gray"}
QUIVER_STRIDE = 2  # every other cell's arrow


def _scenes(report: Report) -> list[tuple[str, Mapping[str, Any]]]:
    return [(f"{benchmark}/{scene}" if benchmark != "eth_ucy" else scene, measures) for benchmark, scenes in report.items() for scene, measures in scenes.items()]


def _bars(ax: Axes, report: Report, series: Mapping[str, Callable[[Mapping[str, Any]], float | None]], title: str, ylabel: str) -> None:
    """Grouped bars: a group per scene, a bar per series (a missing value is left out)."""
    scenes = _scenes(report)
    width = 0.8 / len(series)
    for i, (name, read) in enumerate(series.items()):
        values = [read(m) for _, m in scenes]
        ax.bar(np.arange(len(scenes)) + (i - (len(series) - 1) / 2) * width, [np.nan if v is None else v for v in values], width,
               label=name, color=COLOURS.get(name))  # fmt: skip
    ax.set_xticks(np.arange(len(scenes)), [name for name, _ in scenes], rotation=30, fontsize=8)
    ax.set_title(title, fontsize=9)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.legend(fontsize=7)


def _title(example: Example, which: str) -> str:
    return f"{which}: {example.fold}, {example.source_file}\nagent {example.agent_id}, frame {example.window_id}: {example.error_deg:.1f}°"


def _layout(columns: int, title: str) -> tuple[Figure, list[Axes], Any]:
    """A figure with ``columns`` measure panels on top and the bottom subfigure for the agents."""
    fig = plt.figure(figsize=(20, 10.5), constrained_layout=True)
    top, bottom = fig.subfigures(2, 1, height_ratios=[1.0, 1.15])
    fig.suptitle(title, fontsize=11)
    return fig, list(np.atleast_1d(top.subplots(1, columns))), bottom


def _agents(bottom: Any, agents: Mapping[str, Sequence[Example]], draw: Callable[[Axes, Example], None]) -> None:
    """A panel per example agent (best then worst of each benchmark) in the bottom subfigure."""
    examples = [(e, which) for found in agents.values() for e, which in zip(found, ("best", "worst"), strict=False)]
    if not examples:
        return
    for ax, (example, which) in zip(np.atleast_1d(bottom.subplots(1, len(examples))), examples, strict=True):
        _patch_axes(ax, example.views["label"].shape, _title(example, which))
        draw(ax, example)


def _colour_maps(
    bottom: Any, agents: Mapping[str, Sequence[Example]], values: Callable[[Example], np.ndarray],
    limits: Callable[[Example], tuple[float, float]], label: str, extra: Callable[[Axes, Example], None] | None = None,
) -> None:  # fmt: skip
    """Each agent's map ``values`` (H, W) in colour between ``limits``, with a colour bar, then ``extra`` and its path."""

    def draw(ax: Axes, e: Example) -> None:
        shown = values(e)
        plt.colorbar(draw_field(ax, shown, np.ones(shown.shape, bool), *limits(e)), ax=ax, fraction=0.046, label=label)
        if extra is not None:
            extra(ax, e)
        _path(ax, e)

    _agents(bottom, agents, draw)


def _path(ax: Axes, example: Example) -> None:
    v = example.views
    draw_track(ax, v["past"], color="white")
    draw_track(ax, np.concatenate([v["past"][-1:], v["future"]]), color="yellow")


def _quiver(ax: Axes, direction: np.ndarray, colour: str, label: str) -> None:
    rows, cols = np.mgrid[: direction.shape[1] : QUIVER_STRIDE, : direction.shape[2] : QUIVER_STRIDE] + 0.5
    d = direction[:, ::QUIVER_STRIDE, ::QUIVER_STRIDE]
    ax.quiver(cols, rows, d[0], -d[1], color=colour, scale=22, width=0.005, label=label)  # rows grow downwards: flip v for the arrows


def environment_figure(report: Report, agents: Mapping[str, Sequence[Example]]) -> Figure:
    fig, (mse, walk), bottom = _layout(2, "Environment field κ: bottom, the scene patch, the cells some test trajectory walks (orange), "
                                          "P̂_I's contours, the past (white) and the true future (yellow)")  # fmt: skip
    _bars(mse, report, {
        "κ (P̂_I)": lambda m: m["environment"]["mse"]["kappa"], "training mean": lambda m: m["environment"]["mse"]["train_mean"],
        "flat (0)": lambda m: m["environment"]["mse"]["flat"]}, "κ: masked MSE on the test scene's own crossing pieces (lower is better)", "MSE")  # fmt: skip
    _bars(walk, report, {
        "−∂P̂_I/∂col (headline)": lambda m: m["environment"]["walkability_auc"]["descent"], "|P̂_I|": lambda m: m["environment"]["walkability_auc"]["abs"],
        "training mean, −∂P/∂col": lambda m: m["environment"]["walkability_auc"]["train_mean_descent"]},
        "walkability AUC: walked against unwalked cells of the test patches (0.5: no information)", "AUC")  # fmt: skip
    walk.axhline(0.5, color="black", lw=0.8, ls="--")

    def draw(ax: Axes, e: Example) -> None:
        h, w = e.views["label"].shape
        draw_image(ax, e.views["image"])
        ax.imshow(np.ma.masked_where(~e.views["walked"], e.views["walked"]), extent=(0, w, h, 0), cmap="autumn", alpha=0.35)
        ax.contour(np.arange(w) + 0.5, np.arange(h) + 0.5, e.views["p_i"], levels=np.linspace(-0.8, 0.8, 9), cmap=FIELD_CMAP, linewidths=1.0)
        _path(ax, e)

    _agents(bottom, agents, draw)
    return fig


def inertial_figure(report: Report, agents: Mapping[str, Sequence[Example]]) -> Figure:
    fig, (mse,), bottom = _layout(1, "Inertial field φ: bottom, P̂_X (colour, −1 to 1), the true field's visited cells (white outline), the past and the true future")
    _bars(mse, report, {"φ (P̂_X)": lambda m: m["inertial"]["mse"]["phi"], "constant velocity": lambda m: m["inertial"]["mse"]["cvm"]},
          "φ: masked MSE against the full-sample field of the true trajectory (lower is better)", "MSE")  # fmt: skip

    def draw(ax: Axes, e: Example) -> None:
        h, w = e.views["label"].shape
        draw_field(ax, e.views["p_x"], np.ones_like(e.views["visited"]))
        ax.contour(np.arange(w) + 0.5, np.arange(h) + 0.5, np.where(e.views["visited"], 1.0, 0.0), levels=[0.5], colors="white", linewidths=0.8)
        _path(ax, e)

    _agents(bottom, agents, draw)
    return fig


def directions_figure(report: Report, agents: Mapping[str, Sequence[Example]]) -> Figure:
    fig, (median, p90, closer), bottom = _layout(3, "Direction fields O_I, O_X and the fused O at the true steps; bottom, the best and the worst agents by mean fused error")
    names = (*FIELDS, "cvm")
    _bars(median, report, {n: (lambda m, n=n: m["angular_error_median_deg"][n]) for n in names}, "median angular error", "degrees")
    _bars(p90, report, {n: (lambda m, n=n: m["angular_error_p90_deg"][n]) for n in names}, "90th percentile of the angular error", "degrees")
    _bars(closer, report, {"than O_X": lambda m: m["fused_closer_than"]["O_X"], "than O_I": lambda m: m["fused_closer_than"]["O_I"]},
          "share of steps where the fused O is closer to the truth", "share")  # fmt: skip
    closer.axhline(0.5, color="black", lw=0.8, ls="--")

    def draw(ax: Axes, e: Example) -> None:
        draw_image(ax, e.views["image"])
        for name in FIELDS:
            _quiver(ax, e.views[name], COLOURS[name], name)
        _path(ax, e)
        ax.legend(fontsize=6, loc="lower right")

    _agents(bottom, agents, draw)
    return fig


def calibration_figure(report: Report, agents: Mapping[str, Sequence[Example]]) -> Figure:
    fig, axes, bottom = _layout(3, "Calibration: how often the truth lies within the predicted spread (lines: nominal 68.3 % and 95.4 %); bottom, σ of O")
    nominal = next(m for _, m in _scenes(report))["nominal"]
    for ax, k in zip(axes, (1, 2), strict=False):
        _bars(ax, report, {n: (lambda m, n=n, k=k: m["angle_coverage"][n][f"{k}sigma"]) for n in FIELDS}, f"true step angles within {k}σ", "share")
        ax.axhline(nominal[f"{k}sigma"], color="black", lw=0.8, ls="--")
    speed = axes[2]
    for name, measures in _scenes(report):
        line = None
        for k, style in (("1sigma", "-"), ("2sigma", "--")):
            per_step = measures["speed_coverage_per_step"][k]
            (line,) = speed.plot(np.arange(1, len(per_step) + 1), per_step, style, color=None if line is None else line.get_color(),
                                 label=name if k == "1sigma" else None)  # fmt: skip
    for level in nominal.values():
        speed.axhline(level, color="black", lw=0.6, ls=":")
    speed.set_title("true speeds within 1σ (solid) and 2σ (dashed) of ψ, per predicted step", fontsize=9)
    speed.set_xlabel("predicted step", fontsize=8)
    speed.legend(fontsize=6, ncol=2)

    _colour_maps(bottom, agents, lambda e: np.degrees(np.sqrt(e.views["var_O"])), lambda e: (0.0, 60.0), "σ of O (°)")
    return fig


def fusion_figure(report: Report, agents: Mapping[str, Sequence[Example]]) -> Figure:
    fig, (bars, curves), bottom = _layout(2, "Fusion weight Y (1: O = O_X, the inertial field; 0: O = O_I, the scene's); bottom, Y over the patch")
    _bars(bars, report, {"mean Y": lambda m: m["fusion_weight_mean"], "Spearman ρ(Y, turn)": lambda m: m["fusion_weight_turn_spearman"]},
          "χ's weight Y of O_X: its mean, and its rank correlation with the agent's net turn", "")  # fmt: skip
    bars.axhline(0.0, color="black", lw=0.6)
    for name, measures in _scenes(report):
        curve = measures["fusion_weight_by_turn"]
        bins = curve["bins_deg"]
        labels = [f"{a:g}–{b:g}°" for a, b in zip(bins[:-1], bins[1:], strict=True)]
        curves.plot(labels, [np.nan if v is None else v for v in curve["mean"]], "o-", label=name)
    curves.set_title("mean Y of the agents per net turn of their true future", fontsize=9)
    curves.legend(fontsize=7)

    _colour_maps(bottom, agents, lambda e: e.views["weight"], lambda e: (0.0, 1.0), "Y")
    return fig


def social_figure(report: Report, agents: Mapping[str, Sequence[Example]]) -> Figure:
    fig, (curve, bars), bottom = _layout(2, "Social force F: its magnitude against the nearest neighbour's distance; bottom, |F| of the first steps and the neighbours (red)")
    for name, measures in _scenes(report):
        force = measures["force"]
        centres = (np.arange(len(force["mean_by_distance_m"])) + 0.5) * force["bin_m"]
        curve.plot(centres, [np.nan if v is None else v for v in force["mean_by_distance_m"]], label=name)
    curve.set_xlabel("distance to the nearest neighbour's constant-velocity position (m)", fontsize=8)
    curve.set_ylabel("mean |F| along the true path (m per step)", fontsize=8)
    curve.set_title("social force against the nearest neighbour's distance", fontsize=9)
    curve.legend(fontsize=7)
    _bars(bars, report, {"largest |F| without neighbours": lambda m: m["force"]["without_neighbours"]["max_m"],
                         "mean |F| with neighbours": lambda m: m["force"]["with_neighbours_mean_m"]},
          "targets without neighbours (ρ masks F to 0) against those with", "m per step")  # fmt: skip

    def neighbours(ax: Axes, e: Example) -> None:
        if len(e.views["neighbours"]):
            ax.plot(e.views["neighbours"][:, 0], e.views["neighbours"][:, 1], "o", color="red", ms=4)

    _colour_maps(bottom, agents, lambda e: e.views["force_m"], lambda e: (0.0, max(float(e.views["force_m"].max()), 1e-6)), "|F| (m per step)", neighbours)
    return fig


FAMILIES: dict[str, Callable[[Report, Mapping[str, Sequence[Example]]], Figure]] = {
    "environment": environment_figure, "inertial": inertial_figure, "directions": directions_figure,
    "calibration": calibration_figure, "fusion": fusion_figure, "social": social_figure,
}  # fmt: skip


def fields_metrics_figures(report: Report, agents: Mapping[str, Sequence[Example]], out_dir: Path) -> list[Path]:
    """Draw every family's figure into ``out_dir`` (replaced as a whole, only once all are drawn)."""
    with atomic_directory(out_dir) as tmp:
        for name, draw in FAMILIES.items():
            save(draw(report, agents), tmp / f"{name}.png")
    return [out_dir / f"{name}.png" for name in FAMILIES]
