"""Counterparts of the paper's Figures 4 and 5 (stage ``prediction_figures``): for a few test agents,
the environment field, the inertial field, the fused direction field as arrows, and the K sampled
futures as a heat map with history, ground truth and mean prediction; the ``social`` example is the
agent with the most neighbours (what ρ's force does there is stage ``social_figure``'s picture).
Everything in the agent frame over the warped scene patch.
These pictures show the evaluated model ``pf``, the fine-tuned full model.

Beside each, ``<example>_finetuning.png`` shows the same agent before and after fine-tuning (top:
the stage-wise model ``pf_stagewise``; bottom: ``pf``): the fused directions O, the fused angle
standard deviation sigma_O, the speed profile S(tau) +- sigma_S against the true step speeds, and
the K samples of the calibrated sampler (``calibrated_sampler``: the stage-wise networks learn no
modes), each row titled with its single prediction's ADE/FDE in meters. Both rows share the colour
scale of sigma_O, the speed axis and the K noise draws, so what differs is the fields only.

``<example>_modes.png`` shows each of the model's M learned modes (``model.modes.count``) rolled out
through its fields, numbered, over the fused directions, with history and truth."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.patheffects as pe  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from potential_field.evaluation.metrics import ade, fde  # noqa: E402
from potential_field.fields.store import INDEX_SCHEMA  # noqa: E402
from potential_field.geometry.frames import geometry_of  # noqa: E402
from potential_field.paths import read_stage_table  # noqa: E402
from potential_field.plotting.fields import _patch_axes, draw_axes, draw_field, draw_image, save  # noqa: E402
from potential_field.prediction.predictor import FULL, STAGEWISE, FoldNetworks  # noqa: E402
from potential_field.prediction.rollout import rollout, rollouts  # noqa: E402
from potential_field.prediction.samplers import profile_steps, sample_futures  # noqa: E402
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


def modes_figure(fields: dict[str, np.ndarray], batch: dict[str, np.ndarray], title: str, agent_cr: tuple[float, float]) -> Figure:
    """The M learned modes of one agent (``fields["modes"]``: (M, T, 2) cells), each a numbered path
    over the scene patch and the fused directions, with the history (black dashed) and truth (white).
    A model without modes (``model.modes.count`` 0) gets its K samples (``fields["samples"]``), so named."""
    fig, ax = plt.subplots(figsize=(5.2, 5.0), constrained_layout=True)
    draw_image(ax, (batch["image"].transpose(1, 2, 0) * 255).astype(np.uint8))
    _quiver(ax, fields["direction"], color="0.85")
    past, colours = batch["past_cells"], plt.get_cmap("tab20")
    paths = fields["modes"] if "modes" in fields else fields["samples"]
    for m, path in enumerate(paths):
        line = np.vstack([past[-1:], path])
        ax.plot(*line.T, "-", lw=1.4, color=colours(m % 20))
        ax.annotate(str(m), path[-1], color=colours(m % 20), fontsize=7, path_effects=[pe.withStroke(linewidth=2, foreground="black")])
    ax.plot(*past.T, "k--", lw=1.6)
    ax.plot(*np.vstack([past[-1:], batch["future_cells"]]).T, "-", color="white", lw=1.8)
    draw_axes(ax, agent_cr)
    named = f"M = {len(paths)} learned modes" if "modes" in fields else f"no learned modes (model.modes.count 0): K = {len(paths)} samples"
    _patch_axes(ax, fields["direction"].shape[1:], f"{named} (numbered), truth (white)")
    fig.suptitle(title, fontsize=10)
    return fig


def errors_m(mean_cells: np.ndarray, truth_cells: np.ndarray, metres_per_cell: float) -> tuple[float, float]:
    """ADE and FDE in meters of one agent's single prediction (T, 2) against its truth (T, 2), both in cells."""
    pred, truth = mean_cells[None] * metres_per_cell, truth_cells[None] * metres_per_cell
    return ade(pred, truth), fde(pred, truth)


def step_speeds_m(past_cells: np.ndarray, future_cells: np.ndarray, metres_per_cell: float) -> np.ndarray:
    """(T,) true speeds in meters per step: the lengths of the steps from the last observed position
    (``past_cells`` (T_obs, 2)) through the future (``future_cells`` (T, 2))."""
    return np.linalg.norm(np.diff(np.vstack([past_cells[-1:], future_cells]), axis=0), axis=1) * metres_per_cell


def finetuning_figure(
    rows: Sequence[tuple[str, dict[str, np.ndarray]]], batch: dict[str, np.ndarray], title: str, metres_per_cell: float
) -> Figure:  # fmt: skip
    """One row per model (label, its fields from ``model_fields``) of the same agent: fused directions O,
    sigma_O (rad), speed profile S(tau) +- sigma_S against the true step speeds (m per step), and the
    K samples; the colour scale of sigma_O and the speed axis are shared by the rows."""
    fig = plt.figure(figsize=(14, 3.9 * len(rows)), constrained_layout=True)
    image = (batch["image"].transpose(1, 2, 0) * 255).astype(np.uint8)
    past, future = batch["past_cells"], batch["future_cells"]
    shape = rows[0][1]["direction"].shape[1:]
    truth_speed = step_speeds_m(past, future, metres_per_cell)
    steps = np.arange(1, len(truth_speed) + 1)
    sigma_max = max(float(fields["sigma_o"].max()) for _, fields in rows)
    speed_top = 1.1 * max(float(truth_speed.max()), *(float((f["speed_mean"] + f["speed_sd"]).max()) * metres_per_cell for _, f in rows))
    for sub, (label, fields) in zip(np.atleast_1d(fig.subfigures(len(rows), 1)), rows, strict=True):
        axes = sub.subplots(1, 4)
        draw_image(axes[0], image)
        _quiver(axes[0], fields["direction"])
        axes[0].plot(*past.T, "k--", lw=1.4)
        _patch_axes(axes[0], shape, "fused directions O")
        draw_image(axes[1], image)
        sigma = axes[1].imshow(fields["sigma_o"], extent=_extent(shape), cmap="plasma", vmin=0.0, vmax=sigma_max, alpha=0.75)
        axes[1].plot(*past.T, "k--", lw=1.4)
        _patch_axes(axes[1], shape, "fused angle std σ_O")
        sub.colorbar(sigma, ax=axes[1], fraction=0.046, label="σ_O (rad)")
        mean, sd = fields["speed_mean"] * metres_per_cell, fields["speed_sd"] * metres_per_cell
        axes[2].fill_between(steps, np.maximum(mean - sd, 0.0), mean + sd, color="C0", alpha=0.3, label="± σ_S (samples cut at 0)")
        axes[2].plot(steps, mean, "o-", color="C0", ms=3, label="predicted S(τ)")
        axes[2].plot(steps, truth_speed, "s--", color="black", ms=3, label="truth")
        axes[2].set(xlim=(0.5, steps[-1] + 0.5), ylim=(0.0, speed_top), xlabel="future step τ", ylabel="speed (m per step)")
        axes[2].set_title("speed profile", fontsize=9)
        axes[2].legend(loc="lower right", fontsize=7)
        draw_image(axes[3], image)
        _trajectories(axes[3], past, future, fields["mean"], fields["samples"], shape)
        _patch_axes(axes[3], shape, f"K = {len(fields['samples'])} samples, truth (white), mean (cyan)")
        error_ade, error_fde = errors_m(fields["mean"], future, metres_per_cell)
        sub.suptitle(f"{label}: single prediction ADE {error_ade:.2f} m, FDE {error_fde:.2f} m", fontsize=10)
    fig.suptitle(title, fontsize=11)
    return fig


def choose_row(everything: Mapping[str, torch.Tensor], kind: str, metres_per_cell: float) -> int:
    """The example's agent among a file's targets: the most neighbours (``social``, moving over 0.75 m),
    the largest turn (``turn``, moving over 1.5 m), else the longest future path."""
    future = everything["future_cells"].numpy()
    path_m = np.linalg.norm(np.diff(future, axis=1), axis=2).sum(axis=1) * metres_per_cell
    if kind == "social":
        return int(np.argmax((everything["neighbour_field"] != 0).flatten(1).sum(1).numpy() * (path_m > 0.75)))
    if kind == "turn":
        heading = np.arctan2(*(future[:, -1] - future[:, 0])[:, ::-1].T)
        return int(np.argmax(np.abs(np.angle(np.exp(1j * heading))) * (path_m > 1.5)))
    return int(np.argmax(path_m))


def model_fields(
    networks: FoldNetworks, batch: Mapping[str, torch.Tensor], k: int, seed: int, sampler: Mapping[str, Any]
) -> dict[str, np.ndarray]:  # fmt: skip
    """What the figures draw of one model for a one-agent ``batch``: the environment, inertial and fused
    fields, sigma_O, the speed profile (cells per step), the single prediction and K samples (cells)
    drawn by ``sampler`` (a ``conf/sampler`` config: the headline one, as evaluation draws them); the
    samples' noise comes from ``seed``, the same for every model. (What the force does is stage
    ``social_figure``'s, ``plotting.social_figures``.)"""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        full = networks.fields(batch, **FULL)
        start = batch["past_cells"][:, -1]
        motion = networks.nets["motion"]
        env_field, inertial_field = networks.nets["env"](batch["image"]), networks.nets["inertial"](batch["past_cells"])
        fused = motion["chi"](motion["zeta_x"](inertial_field), motion["zeta_i"](env_field))
        modes = {}
        if full.modes is not None:
            per_step = profile_steps(full.modes, full.speed_mean.shape[1])
            modes["modes"] = rollouts(full, start[:, None].expand(-1, full.modes.shape[1], 2), per_step.heading, per_step.speed)[0].numpy()
        return modes | {
            "env": env_field[0, 0].numpy(),
            "inertial": inertial_field[0, 0].numpy(),
            "direction": full.direction[0].numpy(),
            "weight": fused.weight[0, 0].numpy(),
            "sigma_o": full.angle_var[0, 0].sqrt().numpy(),
            "speed_mean": full.speed_mean[0].numpy(),
            "speed_sd": full.speed_var[0].sqrt().numpy(),
            "mean": rollout(full, start)[0].numpy(),
            "samples": sample_futures(full, start, k, sampler, generator).futures[0].numpy(),
        }


def prediction_figures(params: Mapping[str, Any], examples: Mapping[str, Any], out_dir: Path, k: int, seed: int) -> list[Path]:
    """Draw every configured example (``<name>.png`` of ``pf`` and ``<name>_finetuning.png``, stage-wise
    above fine-tuned); returns the PNG paths written."""
    written = []
    for name, example in examples.items():
        fold, source, kind, dataset_name = example["fold"], example["source_file"], example["kind"], example["dataset"]
        windows = params["windows"][dataset_name]
        geometry = geometry_of(params["fields"][dataset_name])
        load = {"models_dir": Path("models") / example["benchmark"] / fold, "model_cfg": params["model"], "geometry_hw": geometry.hw,
                "obs_len": int(windows["obs_len"]), "pred_len": int(windows["pred_len"])}  # fmt: skip
        index = read_stage_table(Path("data/fields") / dataset_name / "index.parquet", INDEX_SCHEMA).to_pandas()
        rows = index[index.source_file == source].reset_index(drop=True)
        dataset = TargetDataset(rows, Path("data/fields") / dataset_name, Path("data/patches") / dataset_name, with_image=True,
                                neighbours_dir=Path("data/neighbours") / dataset_name)
        everything = model_inputs(dataset.__getitems__(list(range(len(dataset)))))
        row = choose_row(everything, kind, geometry.metres_per_cell)
        batch = {key: value[row : row + 1] for key, value in everything.items()}
        tuned_networks = FoldNetworks.load(**load)
        tuned = model_fields(tuned_networks, batch, k, seed, params["sampler"])
        calibrated = params["samplers"][params["calibrated_sampler"]]  # both models draw it: the stage-wise networks learn no modes
        before = [model_fields(networks, batch, k, seed, calibrated) for networks in (FoldNetworks.load(**load, model=STAGEWISE), tuned_networks)]
        plain = {key: value[0].numpy() for key, value in batch.items()}
        title = f"{fold} · {source}, agent {rows.agent_id[row]}, frame {rows.window_id[row]}"
        path, before_after, modes_path = (out_dir / f"{name}{suffix}.png" for suffix in ("", "_finetuning", "_modes"))
        save(agent_figure(tuned, plain, f"{title} · pf (fine-tuned)", geometry.agent_col_row), path)
        pictures = [("stage-wise (pf_stagewise)", before[0]), ("fine-tuned (pf)", before[1])]
        save(finetuning_figure(pictures, plain, f"{title}: before and after fine-tuning, samples of {params['calibrated_sampler']}",
                               geometry.metres_per_cell), before_after)  # fmt: skip
        save(modes_figure(tuned, plain, f"{title} · pf's learned modes", geometry.agent_col_row), modes_path)
        written += [path, before_after, modes_path]
    return written
