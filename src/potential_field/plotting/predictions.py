"""Predictions over the scene image (Trajectron++'s conventions): history dashed black, each sample a
thin coloured line, the mean prediction white dashed with a dark outline, the current position a
green dot, and a density shading of the K samples' positions."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.patheffects as pe  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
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
    colours = plt.cm.tab10(np.arange(samples_px.shape[1]) % 10)
    for agent, past in enumerate(history_px):
        for j in range(samples_px.shape[1]):
            ax.plot(*np.vstack([past[-1:], samples_px[agent, j]]).T, "-", color=colours[j], lw=0.6, alpha=0.8)
        ax.plot(*np.vstack([past[-1:], mean_px[agent]]).T, "--", color="white", lw=1.5,
                path_effects=[pe.Stroke(linewidth=3, foreground="black"), pe.Normal()])  # fmt: skip
        ax.plot(*past.T, "k--", lw=1.5)
        ax.plot(*past[-1], "o", color="limegreen", ms=5, mec="black")
    ax.set_xlim(0, width)
    ax.set_ylim(height, 0)
    ax.set_axis_off()
    ax.set_title(title, fontsize=10)
    return fig
