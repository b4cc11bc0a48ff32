"""The counterparts of the paper's Figure 3: environment, inertial and neighbours' fields in the agent frame.

Conventions: a patch is drawn in cell coordinates (col to the right, row down, cell (r, c) covering
[c, c + 1) x [r, r + 1)); fields use viridis (yellow = high potential, blue = low) with unvisited
cells left transparent over the image; trajectories are drawn on top; the agent-frame axes (+u along
the past motion, +v) start at the agent's last observed position. In a y-up world frame (UCY, ETH),
+v is the agent's left, so the patch is a mirror image of the photo; geometry is unaffected.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from potential_field.data.atomic import atomic_path, disk_full_as_output_error  # noqa: E402
from potential_field.errors import OutputError  # noqa: E402

FIELD_CMAP = "viridis"


def _patch_axes(ax: Axes, shape: tuple[int, int], title: str) -> None:
    ax.set_xlim(0, shape[1])
    ax.set_ylim(shape[0], 0)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])


def draw_image(ax: Axes, image: np.ndarray) -> None:
    """An (H, W, 3) uint8 patch in cell coordinates."""
    ax.imshow(image, extent=(0, image.shape[1], image.shape[0], 0), interpolation="nearest")


def draw_field(ax: Axes, field: np.ndarray, visited: np.ndarray, vmin: float = -1.0, vmax: float = 1.0):
    """A field over its visited cells (others transparent); returns the image for a colour bar."""
    shown = np.ma.masked_where(~visited, field.astype(np.float32))
    return ax.imshow(
        shown, extent=(0, field.shape[1], field.shape[0], 0), cmap=FIELD_CMAP, vmin=vmin, vmax=vmax,
        interpolation="nearest",
    )  # fmt: skip


def draw_axes(ax: Axes, agent_cr: tuple[float, float], length: float = 8.0) -> None:
    """The agent frame's +u (past motion, red) and +v (white) axes from the agent's position."""
    c, r = agent_cr
    ax.annotate("", (c + length, r), (c, r), arrowprops={"arrowstyle": "->", "color": "red", "lw": 1.5})
    ax.annotate("", (c, r + length), (c, r), arrowprops={"arrowstyle": "->", "color": "white", "lw": 1.5})
    ax.text(c + length, r - 1.5, "+u", color="red", fontsize=8)
    ax.text(c + 1, r + length + 2.5, "+v", color="white", fontsize=8)


def draw_track(ax: Axes, cells: np.ndarray, style: str = "-", color: str = "white", label: str | None = None) -> None:
    """A polyline in cell coordinates with a dark outline, so it shows on any background."""
    ax.plot(cells[:, 0], cells[:, 1], style, color="black", lw=3.0, alpha=0.6)
    ax.plot(cells[:, 0], cells[:, 1], style, color=color, lw=1.4, label=label)


def environment_figure(
    image: np.ndarray, pieces_cells: list[np.ndarray], fields: np.ndarray, visited: np.ndarray, title: str
) -> Figure:
    """(a) A rotated scene patch, the training pieces crossing it left -> right, and their fields."""
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.8), constrained_layout=True)
    shape = image.shape[:2]
    draw_image(axes[0], image)
    for cells in pieces_cells:
        draw_track(axes[0], cells, color="yellow")
        axes[0].annotate("", cells[-1], cells[-2], arrowprops={"arrowstyle": "->", "color": "yellow"})
    _patch_axes(axes[0], shape, f"patch I and {len(pieces_cells)} left→right pieces")
    draw_image(axes[1], image)
    mean = np.where(visited.any(0), (fields * visited).sum(0) / np.maximum(visited.sum(0), 1), 0.0)
    bar = draw_field(axes[1], mean, visited.any(0))
    _patch_axes(axes[1], shape, "fields P_s over the patch (mean where visited)")
    axes[2].imshow(visited.sum(0), extent=(0, shape[1], shape[0], 0), cmap="gray", interpolation="nearest")
    _patch_axes(axes[2], shape, "masks M_s (count of pieces)")
    fig.colorbar(bar, ax=axes[1], fraction=0.046, label="potential")
    fig.suptitle(title, fontsize=10)
    return fig


def inertial_figure(
    image: np.ndarray, past_cells: np.ndarray, future_cells: np.ndarray, field: np.ndarray, visited: np.ndarray,
    agent_cr: tuple[float, float], title: str,
) -> Figure:  # fmt: skip
    """(b) A past trajectory in its agent frame, the full-sample inertial field and its mask."""
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.8), constrained_layout=True)
    shape = field.shape
    draw_image(axes[0], image)
    draw_track(axes[0], past_cells, "--", "white", "observed")
    draw_track(axes[0], np.vstack([past_cells[-1:], future_cells]), "-", "cyan", "future")
    draw_axes(axes[0], agent_cr)
    axes[0].legend(loc="lower left", fontsize=7)
    _patch_axes(axes[0], shape, "scene patch, observed (dashed) and future")
    draw_image(axes[1], image)
    bar = draw_field(axes[1], field, visited)
    draw_track(axes[1], past_cells, "--", "white")
    draw_axes(axes[1], agent_cr)
    _patch_axes(axes[1], shape, "inertial field P_X of the full sample")
    axes[2].imshow(visited, extent=(0, shape[1], shape[0], 0), cmap="gray", interpolation="nearest")
    _patch_axes(axes[2], shape, "visited mask M")
    fig.colorbar(bar, ax=axes[1], fraction=0.046, label="potential")
    fig.suptitle(title, fontsize=10)
    return fig


def neighbours_figure(
    image: np.ndarray, past_cells: np.ndarray, neighbour_cells: list[np.ndarray], field: np.ndarray,
    visited: np.ndarray, agent_cr: tuple[float, float], title: str,
) -> Figure:  # fmt: skip
    """(c) The neighbours' field B (sum of their observed-track fields) in the target's agent frame."""
    fig, axes = plt.subplots(1, 2, figsize=(7.6, 3.8), constrained_layout=True)
    shape = field.shape
    draw_image(axes[0], image)
    for cells in neighbour_cells:
        draw_track(axes[0], cells, "-", "orange")
    draw_track(axes[0], past_cells, "--", "white")
    draw_axes(axes[0], agent_cr)
    _patch_axes(axes[0], shape, f"target (dashed) and {len(neighbour_cells)} neighbours' observed tracks")
    draw_image(axes[1], image)
    limit = max(1.0, float(np.abs(field[visited]).max()) if visited.any() else 1.0)
    bar = draw_field(axes[1], field, visited, -limit, limit)
    draw_track(axes[1], past_cells, "--", "white")
    draw_axes(axes[1], agent_cr)
    _patch_axes(axes[1], shape, "neighbours' field B")
    fig.colorbar(bar, ax=axes[1], fraction=0.046, label="summed potential")
    fig.suptitle(title, fontsize=10)
    return fig


def save(fig: Figure, path: Path) -> None:
    """Write a PNG (fixed DPI, no timestamp metadata) and close the figure. It is drawn into a temporary
    beside ``path`` and renamed onto it, so a failure or a kill mid-write leaves no part of the picture
    and the previous one intact; a place that cannot be written, or a full disk, is one `OutputError`
    naming ``path``."""
    try:
        with atomic_path(path) as temporary, disk_full_as_output_error(path):
            fig.savefig(temporary, format="png", dpi=110, metadata={"Software": None})
    except OSError as exc:  # savefig's own (no permission, say): the disk-full and rename errors are OutputErrors already
        raise OutputError.of(path, exc) from None
    finally:
        plt.close(fig)
