"""Predictions over the scene image (Trajectron++'s conventions): history dashed black, each sample a
thin coloured line, the mean prediction white dashed with a dark outline, the current position a
green dot, and a density shading of the K samples' positions."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.patheffects as pe  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402


def predictions_figure(image: np.ndarray, history_px: list[np.ndarray], mean_px: np.ndarray, samples_px: np.ndarray, title: str) -> Figure:
    """image (H, W, 3) uint8; history_px: per agent (t, 2) pixels; mean_px (N, T, 2); samples_px (N, K, T, 2)."""
    height, width = image.shape[:2]
    fig, ax = plt.subplots(figsize=(8, 8 * height / width), constrained_layout=True)
    ax.imshow(image)
    points = samples_px.reshape(-1, 2)
    inside = (points[:, 0] >= 0) & (points[:, 0] < width) & (points[:, 1] >= 0) & (points[:, 1] < height)
    if inside.sum() > 1:
        density, xs, ys = np.histogram2d(points[inside, 0], points[inside, 1], bins=(width // 8, height // 8), range=((0, width), (0, height)))
        ax.imshow(np.ma.masked_equal(density.T, 0), extent=(0, width, height, 0), cmap="magma", alpha=0.5, interpolation="bilinear")
    # One collection per kind of line (not one artist per agent and sample): 10,000 agents x K samples
    # stay a few arrays, not a million Line2D objects.
    n, k = samples_px.shape[:2]
    current = np.array([past[-1] for past in history_px]).reshape(n, 1, 2)
    sample_lines = np.concatenate([np.repeat(current[:, None], k, axis=1), samples_px], axis=2).reshape(n * k, -1, 2)
    colours = np.tile(plt.cm.tab10(np.arange(k) % 10), (n, 1))
    ax.add_collection(LineCollection(sample_lines, colors=colours, linewidths=0.6, alpha=0.8))
    ax.add_collection(LineCollection(np.concatenate([current, mean_px], axis=1), colors="white", linewidths=1.5, linestyles="--",
                                     path_effects=[pe.Stroke(linewidth=3, foreground="black"), pe.Normal()]))  # fmt: skip
    ax.add_collection(LineCollection(list(history_px), colors="black", linewidths=1.5, linestyles="--"))
    ax.scatter(current[:, 0, 0], current[:, 0, 1], s=25, color="limegreen", edgecolors="black", zorder=3)
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.set_axis_off()
    ax.set_title(title, fontsize=10)
    return fig
