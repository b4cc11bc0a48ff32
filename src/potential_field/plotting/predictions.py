"""Predictions over the scene image (Trajectron++'s conventions): history dashed black, each sample a
thin coloured line, the mean prediction white dashed with a dark outline, the current position a
green dot, and a density shading of the K samples' positions; a legend names each, and a caption under
the picture says what was predicted (fold, sampler, K) and what the shading counts."""

from __future__ import annotations

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.patheffects as pe  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

DENSITY_BIN_PX = 8  # the shading's bins, pixels a side


DENSITY_SMOOTHING_BINS = 1.5  # the Gaussian's sd, in bins
DENSITY_CMAP = plt.get_cmap("magma")


def shading_caption(bin_px: int = DENSITY_BIN_PX) -> str:
    """What the density shading counts, for the caption."""
    return (f"shading: density of the K samples' positions over all predicted steps ({bin_px}-px bins, Gaussian sd "
            f"{DENSITY_SMOOTHING_BINS:g} bins); brighter, more opaque = more samples")  # fmt: skip


def density_rgba(points_px: np.ndarray, width: int, height: int, bin_px: int = DENSITY_BIN_PX) -> np.ndarray:
    """(H / bin, W / bin, 4) RGBA of the points' smoothed 2-D histogram: colour and opacity grow with the
    density (0 where none), so sparse samples stay faint over the image and the image shows through."""
    counts, _, _ = np.histogram2d(points_px[:, 0], points_px[:, 1], bins=(max(1, width // bin_px), max(1, height // bin_px)),
                                  range=((0, width), (0, height)))  # fmt: skip
    smooth = cv2.GaussianBlur(counts.T.astype(np.float32), (0, 0), DENSITY_SMOOTHING_BINS)
    share = smooth / smooth.max() if smooth.max() > 0 else smooth
    rgba = DENSITY_CMAP(0.35 + 0.65 * share)
    rgba[..., 3] = 0.7 * np.sqrt(share)
    return rgba


def predictions_figure(
    image: np.ndarray, history_px: list[np.ndarray], mean_px: np.ndarray, samples_px: np.ndarray, title: str, caption: str,
) -> Figure:  # fmt: skip
    """image (H, W, 3) uint8; history_px: per agent (t, 2) pixels; mean_px (N, T, 2); samples_px (N, K, T, 2);
    ``caption``: a line under the picture (what was predicted), before the shading's explanation."""
    height, width = image.shape[:2]
    fig, ax = plt.subplots(figsize=(8, 8 * height / width + 0.4), constrained_layout=True)
    ax.imshow(image)
    points = samples_px.reshape(-1, 2)
    inside = (points[:, 0] >= 0) & (points[:, 0] < width) & (points[:, 1] >= 0) & (points[:, 1] < height)
    if inside.sum() > 1:
        ax.imshow(density_rgba(points[inside], width, height), extent=(0, width, height, 0), interpolation="bilinear")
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
    outline = [pe.Stroke(linewidth=3, foreground="black"), pe.Normal()]
    handles = [
        Line2D([], [], color="black", lw=1.5, ls="--", label="observed history"),
        Line2D([], [], color="limegreen", marker="o", markeredgecolor="black", ls="", label="current position"),
        Line2D([], [], color="white", lw=1.5, ls="--", path_effects=outline, label="mean prediction"),
        Line2D([], [], color=plt.cm.tab10(0), lw=0.8, label=f"K = {k} samples (one colour each)"),
        Patch(color=DENSITY_CMAP(0.8), alpha=0.6, label="density of the samples (caption)"),
    ]
    ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.85)
    fig.supxlabel(f"{caption}\n{shading_caption()}", fontsize=7)  # laid out under the picture, not over it
    return fig
