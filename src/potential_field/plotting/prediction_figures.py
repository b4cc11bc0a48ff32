"""Counterparts of the paper's Figures 4 and 5 (stage ``prediction_figures``): for a few test agents,
the environment field, the inertial field, the fused direction field as arrows, and the K sampled
futures as a heat map with history, ground truth and mean prediction; one social case with the
neighbours' field and the force field. Everything in the agent frame over the warped scene patch."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.patheffects as pe  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402
import torch  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from potential_field.geometry.frames import geometry_of  # noqa: E402
from potential_field.plotting.fields import _patch_axes, draw_axes, draw_field, draw_image, save  # noqa: E402
from potential_field.prediction.predictor import FULL, FoldNetworks  # noqa: E402
from potential_field.prediction.rollout import rollout, sample_rollouts  # noqa: E402
from potential_field.samples.datasets import TargetDataset, model_inputs  # noqa: E402


def _extent(shape: tuple[int, ...]) -> tuple[int, int, int, int]:
    """imshow extent over the patch's cell grid of a map of shape (..., H, W)."""
    return (0, shape[-1], shape[-2], 0)


def _quiver(ax, direction: np.ndarray, color: str = "white") -> None:
    """16 arrows across the patch; a unit vector is drawn 0.7 of the arrow spacing long."""
    h, w = direction.shape[1:]
    every = max(1, w // 16)
    rows, cols = np.mgrid[every // 2 : h : every, every // 2 : w : every]
    ax.quiver(cols + 0.5, rows + 0.5, direction[0, rows, cols], direction[1, rows, cols], color=color, angles="xy",
              scale_units="xy", scale=1.0 / (0.7 * every), width=0.004)  # fmt: skip


def _trajectories(ax, past: np.ndarray, truth: np.ndarray, mean: np.ndarray, samples: np.ndarray, shape: tuple[int, int]) -> None:
    """Samples as a heat map (32 x 32 bins over the patch of ``shape`` cells) and lines, then history, truth, mean."""
    points = samples.reshape(-1, 2)
    density, _, _ = np.histogram2d(points[:, 0], points[:, 1], bins=32, range=((0, shape[1]), (0, shape[0])))
    ax.imshow(np.ma.masked_equal(density.T, 0), extent=_extent(shape), cmap="magma", alpha=0.6, interpolation="bilinear")
    for sample in samples:
        ax.plot(*np.vstack([past[-1:], sample]).T, "-", lw=0.6, alpha=0.7)
    ax.plot(*past.T, "k--", lw=1.6)
    ax.plot(*np.vstack([past[-1:], truth]).T, "--", color="white", lw=1.6, path_effects=[pe.Stroke(linewidth=3.2, foreground="black"), pe.Normal()])
    ax.plot(*np.vstack([past[-1:], mean]).T, "-", color="cyan", lw=1.4)
    ax.plot(*past[-1], "o", color="limegreen", ms=5, mec="black")


def agent_figure(fields: dict[str, np.ndarray], batch: dict[str, np.ndarray], title: str, agent_cr: tuple[float, float]) -> Figure:
    """(environment field, inertial field, fused directions, K samples) of one agent."""
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.9), constrained_layout=True)
    image = (batch["image"].transpose(1, 2, 0) * 255).astype(np.uint8)
    visited = np.ones(fields["env"].shape, bool)
    for ax, name, key in ((axes[0], "environment field κ(I)", "env"), (axes[1], "inertial field φ(X)", "inertial")):
        draw_image(ax, image)
        bar = draw_field(ax, fields[key], visited)
        ax.images[-1].set_alpha(0.7)
        draw_axes(ax, agent_cr)
        _patch_axes(ax, fields[key].shape, name)
    fig.colorbar(bar, ax=axes[1], fraction=0.046, label="potential")
    draw_image(axes[2], image)
    weight = axes[2].imshow(fields["weight"], extent=_extent(fields["weight"].shape), cmap="coolwarm", vmin=0, vmax=1, alpha=0.45)
    _quiver(axes[2], fields["direction"])
    _patch_axes(axes[2], fields["env"].shape, "fused directions O (arrows), weight Y of O_X")
    fig.colorbar(weight, ax=axes[2], fraction=0.046, label="Y")
    draw_image(axes[3], image)
    _trajectories(axes[3], batch["past_cells"], batch["future_cells"], fields["mean"], fields["samples"], fields["env"].shape)
    _patch_axes(axes[3], fields["env"].shape, f"K = {len(fields['samples'])} samples, truth (white), mean (cyan)")
    fig.suptitle(title, fontsize=10)
    return fig


def social_figure(fields: dict[str, np.ndarray], batch: dict[str, np.ndarray], title: str, agent_cr: tuple[float, float]) -> Figure:
    """Neighbours' field B and force field F, with the full model's and the no-social model's samples."""
    fig, axes = plt.subplots(1, 3, figsize=(10.8, 3.9), constrained_layout=True)
    image = (batch["image"].transpose(1, 2, 0) * 255).astype(np.uint8)
    b = batch["neighbour_field"][0]
    draw_image(axes[0], image)
    limit = max(1.0, float(np.abs(b).max()))
    draw_field(axes[0], b, b != 0, -limit, limit)
    draw_axes(axes[0], agent_cr)
    _patch_axes(axes[0], b.shape, "neighbours' field B")
    draw_image(axes[1], image)
    magnitude = axes[1].imshow(np.linalg.norm(fields["force"], axis=0), extent=_extent(fields["force"].shape), cmap="viridis", alpha=0.6)
    _quiver(axes[1], fields["force"] / max(np.linalg.norm(fields["force"], axis=0).max(), 1e-6), color="yellow")
    _patch_axes(axes[1], b.shape, "force field F = ρ(B) (arrows: direction)")
    fig.colorbar(magnitude, ax=axes[1], fraction=0.046, label="|F| cells/step")
    draw_image(axes[2], image)
    _trajectories(axes[2], batch["past_cells"], batch["future_cells"], fields["mean"], fields["samples"], b.shape)
    axes[2].plot(*np.vstack([batch["past_cells"][-1:], fields["mean_no_social"]]).T, "-", color="orange", lw=1.4)
    _patch_axes(axes[2], b.shape, "samples; mean with F (cyan), without F (orange)")
    fig.suptitle(title, fontsize=10)
    return fig


def prediction_figures(params: Mapping[str, Any], examples: Mapping[str, Any], out_dir: Path, k: int, seed: int) -> list[Path]:
    """Draw every configured example; returns the PNG paths written."""
    written = []
    for name, example in examples.items():
        fold, source, kind = example["fold"], example["source_file"], example["kind"]
        run = params["evaluations"][fold]
        dataset_name = run["dataset"]
        windows = params["windows"][dataset_name]
        geometry = geometry_of(params["fields"][dataset_name])
        networks = FoldNetworks.load(Path("models") / run["benchmark"] / fold, params["model"], geometry.hw,
                                     int(windows["obs_len"]), int(windows["pred_len"]))  # fmt: skip
        index = pq.read_table(Path("data/fields") / dataset_name / "index.parquet").to_pandas()
        rows = index[index.source_file == source].reset_index(drop=True)
        dataset = TargetDataset(rows, Path("data/fields") / dataset_name, Path("data/patches") / dataset_name, with_image=True)
        everything = model_inputs(dataset.__getitems__(list(range(len(dataset)))))
        future = everything["future_cells"].numpy()
        path_m = np.linalg.norm(np.diff(future, axis=1), axis=2).sum(axis=1) * geometry.metres_per_cell
        if kind == "social":
            row = int(np.argmax((everything["neighbour_field"] != 0).flatten(1).sum(1).numpy() * (path_m > 0.75)))
        elif kind == "turn":
            heading = np.arctan2(*(future[:, -1] - future[:, 0])[:, ::-1].T)
            row = int(np.argmax(np.abs(np.angle(np.exp(1j * heading))) * (path_m > 1.5)))
        else:
            row = int(np.argmax(path_m))
        batch = {key: value[row : row + 1] for key, value in everything.items()}
        generator = torch.Generator().manual_seed(seed)
        with torch.no_grad():
            full = networks.fields(batch, **FULL)
            no_social = networks.fields(batch, **(FULL | {"social": False}))
            start = batch["past_cells"][:, -1]
            motion = networks.nets["motion"]
            env_field, inertial_field = networks.nets["env"](batch["image"]), networks.nets["inertial"](batch["past_cells"])
            fused = motion["chi"](motion["zeta_x"](inertial_field), motion["zeta_i"](env_field))
            fields = {
                "env": env_field[0, 0].numpy(),
                "inertial": inertial_field[0, 0].numpy(),
                "direction": full.direction[0].numpy(),
                "weight": fused.weight[0, 0].numpy(),
                "force": full.force[0].numpy(),
                "mean": rollout(full, start)[0].numpy(),
                "mean_no_social": rollout(no_social, start)[0].numpy(),
                "samples": sample_rollouts(full, start, k, generator)[0].numpy(),
            }
        plain = {key: value[0].numpy() for key, value in batch.items()}
        title = f"{fold} · {source}, agent {rows.agent_id[row]}, frame {rows.window_id[row]}"
        figure = social_figure if kind == "social" else agent_figure
        path = out_dir / f"{name}.png"
        save(figure(fields, plain, title, geometry.agent_col_row), path)
        written.append(path)
    return written
