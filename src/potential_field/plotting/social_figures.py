"""What the social force F of the trained ρ does (stage ``social_figure``): a meeting and a following
case, each with ρ's input channels, its force field and the predictions with and without F, and the
force magnitude against the distance to the nearest neighbour over all of a fold's test targets.

The cases are chosen by rules on the observed neighbour states only (``case_masks``): a target that
walks (own speed at least ``MIN_OWN_SPEED`` cells per step) whose nearest neighbour ahead (agent-frame
col above the target's) is
- ``meeting``: 1-4 m away and walks towards it (velocity col component below -0.3 cells per step);
- ``following``: 1-3 m away and walks the same way at a similar speed (heading within 30 degrees of
  the target's, speed 0.7-1.3 times the target's).
Among a rule's candidates the figure takes the one whose mean prediction F moves most (mean over the
predicted steps of the distance between the predictions with and without F; the first such in the
fold's stored order on a tie). Everything is in the agent frame (cells, col along the past motion);
|F| is drawn in meters per predicted step.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.patheffects as pe  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure, SubFigure  # noqa: E402

from potential_field.errors import InputError  # noqa: E402
from potential_field.evaluation.field_measures import bin_sums, constant_velocity, step_force_and_distance  # noqa: E402
from potential_field.fields.store import INDEX_SCHEMA  # noqa: E402
from potential_field.geometry.frames import geometry_of  # noqa: E402
from potential_field.paths import read_split_file, read_stage_table  # noqa: E402
from potential_field.plotting.fields import _patch_axes, draw_axes, draw_field, draw_image, save  # noqa: E402
from potential_field.prediction.predictor import FoldNetworks  # noqa: E402
from potential_field.prediction.rollout import Fields, rollout  # noqa: E402
from potential_field.samples.datasets import TargetDataset, model_inputs  # noqa: E402

DATASET = "eth_ucy"  # the figure shows an ETH/UCY fold (stage social_figure's deps)
BATCH = 256  # targets per forward pass of the statistics
MIN_OWN_SPEED = 0.3  # cells per step: the target walks
MEETING_RANGE_M, MEETING_MAX_VCOL = (1.0, 4.0), -0.3  # meters; cells per step (towards the target)
FOLLOWING_RANGE_M, FOLLOWING_MAX_ANGLE_DEG, FOLLOWING_SPEED_RATIO = (1.0, 3.0), 30.0, (0.7, 1.3)
CASES = ("meeting", "following")
FAMILY_SIZES = {"field": 1, "mask": 1, "velocity": 2, "own_velocity": 2}  # occupancy: one per future step


def nearest_ahead(states: np.ndarray, present: np.ndarray, agent_cr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest present neighbour with col above the target's: its slot (N,) (-1 if none) and its
    distance (N,) in cells (inf if none). states (N, M, 4) cells and cells per step; present (N, M);
    agent_cr (N, 2) the target's last observed position."""
    offset = states[..., :2] - agent_cr[:, None, :]
    distance = np.where(present & (offset[..., 0] > 0), np.linalg.norm(offset, axis=-1), np.inf)
    slot = np.argmin(distance, axis=1)
    nearest = distance[np.arange(len(slot)), slot]
    return np.where(np.isfinite(nearest), slot, -1), nearest


def case_masks(states: np.ndarray, present: np.ndarray, past_cells: np.ndarray, metres_per_cell: float) -> dict[str, np.ndarray]:
    """Which targets (N,) are a ``meeting`` and which a ``following`` case (the module's rules), from
    the neighbour states (N, M, 4), their presence (N, M) and the target's past (N, t_obs, 2) cells."""
    own = past_cells[:, -1] - past_cells[:, -2]
    own_speed = np.linalg.norm(own, axis=1)
    slot, distance_cells = nearest_ahead(states, present, past_cells[:, -1])
    distance_m = distance_cells * metres_per_cell
    velocity = states[np.arange(len(slot)), np.maximum(slot, 0), 2:]  # (N, 2); only read where slot >= 0
    speed = np.linalg.norm(velocity, axis=1)
    walks = (slot >= 0) & (own_speed >= MIN_OWN_SPEED)
    within = lambda bounds: (distance_m >= bounds[0]) & (distance_m <= bounds[1])  # noqa: E731
    cosine = (velocity * own).sum(axis=1) / np.maximum(speed * own_speed, 1e-12)
    ratio = speed / np.maximum(own_speed, 1e-12)
    return {
        "meeting": walks & within(MEETING_RANGE_M) & (velocity[:, 0] < MEETING_MAX_VCOL),
        "following": walks & within(FOLLOWING_RANGE_M) & (cosine >= np.cos(np.radians(FOLLOWING_MAX_ANGLE_DEG)))
        & (ratio >= FOLLOWING_SPEED_RATIO[0]) & (ratio <= FOLLOWING_SPEED_RATIO[1]),
    }  # fmt: skip


def nearest_distance_map(states: np.ndarray, present: np.ndarray, hw: tuple[int, int]) -> np.ndarray:
    """(N, H, W) distance in cells from each cell centre (c + 0.5, r + 0.5) to the nearest present
    neighbour's last observed position (inf for a target without neighbours)."""
    rows, cols = np.mgrid[: hw[0], : hw[1]] + 0.5
    d_col = cols[None, None] - states[..., 0, None, None]  # (N, M, H, W)
    d_row = rows[None, None] - states[..., 1, None, None]
    distance = np.where(present[..., None, None], np.hypot(d_col, d_row), np.inf)
    return distance.min(axis=1)


@dataclass
class Statistics:
    """The fold's test targets through the model: |F| against neighbour distance (bin sums and counts,
    ``field_*`` over every cell, ``step_*`` at the mean prediction's steps; cells per step), which
    targets are meeting/following cases, how far F moves each mean prediction (mean over steps, cells)
    and which have a neighbour; the per-target arrays (N,) follow the batches' order."""

    field_sum: np.ndarray
    field_count: np.ndarray
    step_sum: np.ndarray
    step_count: np.ndarray
    cases: dict[str, np.ndarray]
    moved: np.ndarray
    with_neighbour: np.ndarray

    def mean(self, which: str) -> np.ndarray:
        """Mean |F| per bin (NaN for an empty bin) of ``field`` or ``step``."""
        total, count = getattr(self, f"{which}_sum"), getattr(self, f"{which}_count")
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def split_channels(channels: np.ndarray, families: Sequence[str], future_steps: Sequence[int]) -> dict[str, np.ndarray]:
    """ρ's input channels (C, H, W) in ``families`` order -> family -> its channels."""
    sizes = [len(future_steps) if family == "occupancy" else FAMILY_SIZES[family] for family in families]
    bounds = np.cumsum([0, *sizes])
    return {family: channels[bounds[i] : bounds[i + 1]] for i, family in enumerate(families)}


def _without_force(fields: Fields) -> Fields:
    return dataclasses.replace(fields, force=None)


def statistics(
    networks: FoldNetworks, batches: Iterable[Mapping[str, torch.Tensor]], metres_per_cell: float, bin_m: float, max_m: float
) -> Statistics:  # fmt: skip
    """``Statistics`` of the targets in ``batches`` (network inputs with the neighbour states) under the
    full model's switches (environment and social); the prediction without F drops F only."""
    sums = {key: 0.0 for key in ("field_sum", "field_count", "step_sum", "step_count")}
    cases: dict[str, list[np.ndarray]] = {name: [] for name in CASES}
    moved, with_neighbour = [], []
    for batch in batches:
        fields = networks.fields(batch, environment=True, social=True)
        start = batch["past_cells"][:, -1]
        mean, mean_no_force = rollout(fields, start).numpy(), rollout(_without_force(fields), start).numpy()
        states, present = batch["neighbour_states"].numpy().astype(np.float64), batch["neighbour_present"].numpy()
        past = batch["past_cells"].numpy().astype(np.float64)
        force = fields.force.numpy()
        has = present.any(axis=1)
        magnitude = np.linalg.norm(force[has, :2], axis=1)  # (N', H, W): group 0, the first predicted steps
        distance = nearest_distance_map(states[has], present[has], magnitude.shape[-2:]) * metres_per_cell
        field_sum, field_count = bin_sums(distance, magnitude, bin_m, max_m)
        step_force, step_distance = step_force_and_distance(force[has], mean[has], start.numpy()[has], states[has], present[has])
        step_sum, step_count = bin_sums(step_distance * metres_per_cell, step_force, bin_m, max_m)
        for key, value in zip(sums, (field_sum, field_count, step_sum, step_count), strict=True):
            sums[key] = sums[key] + value
        for name, mask in case_masks(states, present, past, metres_per_cell).items():
            cases[name].append(mask)
        moved.append(np.linalg.norm(mean - mean_no_force, axis=-1).mean(axis=1))
        with_neighbour.append(has)
    if not moved:
        raise ValueError("statistics needs at least one batch")
    return Statistics(**sums, cases={name: np.concatenate(masks) for name, masks in cases.items()}, moved=np.concatenate(moved),
                      with_neighbour=np.concatenate(with_neighbour))  # fmt: skip


def choose(stats: Statistics) -> dict[str, int | None]:
    """Per case, the candidate whose mean prediction F moves most (the first on a tie), or None."""
    return {name: int(np.argmax(np.where(mask, stats.moved, -np.inf))) if mask.any() else None for name, mask in stats.cases.items()}


def case_view(networks: FoldNetworks, batch: Mapping[str, torch.Tensor]) -> dict[str, Any]:
    """What a case's row draws of a one-target ``batch``: ρ's input channels by family, the force maps
    (G, 2, H, W) cells per step, the mean predictions with and without F, and the batch as numpy."""
    social = networks.nets["social"]
    fields = networks.fields(batch, environment=True, social=True)
    start = batch["past_cells"][:, -1]
    with torch.inference_mode():
        channels = social.channels(batch)[0].numpy()
    return {
        "channels": split_channels(channels, social.inputs, social.future_steps),
        "future_steps": tuple(social.future_steps),
        "force": fields.force[0].numpy().reshape(-1, 2, *fields.force.shape[-2:]),
        "mean": rollout(fields, start)[0].numpy(),
        "mean_no_force": rollout(_without_force(fields), start)[0].numpy(),
        "batch": {key: value[0].numpy() for key, value in batch.items()},
    }


def _step_range(group: int, groups: int, steps: int) -> str:
    """Predicted steps (1-based) that read force map ``group``."""
    taus = np.flatnonzero(np.arange(steps) * groups // steps == group) + 1
    return f"{taus[0]}" if len(taus) == 1 else f"{taus[0]}–{taus[-1]}"


def _neighbours(ax: Axes, states: np.ndarray, present: np.ndarray, steps: int) -> None:
    """Neighbours' last observed positions (dots) and their constant-velocity paths (dotted)."""
    paths = constant_velocity(states[present][None], steps)[0]
    for path in paths:
        ax.plot(*path.T, ":", color="magenta", lw=1.2)
    ax.plot(*states[present, :2].T, "o", color="magenta", ms=4, mec="black", mew=0.5, ls="none")


def _zoom(points: np.ndarray, shape: tuple[int, int], pad: float = 2.0, least: float = 12.0) -> tuple[tuple[float, float], tuple[float, float]]:
    """A square window (col, row) corners over ``points`` (P, 2) cells, ``pad`` cells around them, at
    least ``least`` cells wide, inside the patch of ``shape`` (H, W)."""
    low, high = points.min(axis=0) - pad, points.max(axis=0) + pad
    side = min(max(float((high - low).max()), least), float(min(shape)))
    centre = (low + high) / 2
    corner = np.clip(centre - side / 2, 0.0, np.array([shape[1], shape[0]]) - side)
    return (float(corner[0]), float(corner[1])), (float(corner[0] + side), float(corner[1] + side))


def _case_row(sub: SubFigure, view: dict[str, Any], title: str, metres_per_cell: float, agent_cr: tuple[float, float]) -> None:
    """One case: B, mask, neighbour velocity, occupancy, |F| of the first and last force map, the predictions."""
    batch, channels = view["batch"], view["channels"]
    image = (batch["image"].transpose(1, 2, 0) * 255).astype(np.uint8)
    states, present, past = batch["neighbour_states"], batch["neighbour_present"].astype(bool), batch["past_cells"]
    shape = batch["neighbour_field"].shape[-2:]
    steps = len(batch["future_cells"])
    groups = sorted({0, len(view["force"]) - 1})
    shown = [family for family in ("field", "mask", "velocity", "occupancy") if family in channels]
    axes = np.atleast_1d(sub.subplots(1, len(shown) + len(groups) + 1))
    for ax, family in zip(axes, shown, strict=False):
        draw_image(ax, image)
        values = channels[family]
        if family == "field":
            limit = max(1.0, float(np.abs(values).max()))
            bar = draw_field(ax, values[0], values[0] != 0, -limit, limit)
            sub.colorbar(bar, ax=ax, fraction=0.046)
            draw_axes(ax, agent_cr)
            label = "B (neighbours' field)"
        elif family == "mask":
            ax.imshow(np.ma.masked_equal(values[0], 0), extent=(0, shape[1], shape[0], 0), cmap="Greys", vmin=0, vmax=1.5, alpha=0.7)
            label = "mask of B"
        elif family == "velocity":
            bar = ax.imshow(np.linalg.norm(values, axis=0) * metres_per_cell, extent=(0, shape[1], shape[0], 0), cmap="viridis", alpha=0.7)
            sub.colorbar(bar, ax=ax, fraction=0.046, label="m/step")
            ax.quiver(*states[present, :2].T, *(3 * states[present, 2:]).T, color="magenta", angles="xy", scale_units="xy", scale=1.0, width=0.006)
            label = "neighbour velocity (splat; arrows 3 steps)"
        else:
            bar = ax.imshow(values.sum(axis=0), extent=(0, shape[1], shape[0], 0), cmap="magma", alpha=0.7)
            colours = plt.cm.cool(np.linspace(0, 1, len(values)))
            for channel, colour, step in zip(values, colours, view["future_steps"], strict=True):
                if channel.max() > 0.5:
                    ax.contour(np.arange(shape[1]) + 0.5, np.arange(shape[0]) + 0.5, channel, levels=[0.5], colors=[colour], linewidths=1.0)
                ax.plot([], [], color=colour, label=f"s = {step}")
            ax.legend(loc="lower left", fontsize=6, ncol=2)
            label = "occupancy at s steps (sum; contours)"
        ax.plot(*past[-1], "o", color="limegreen", ms=4, mec="black")
        _patch_axes(ax, shape, label)
    magnitude = np.linalg.norm(view["force"][groups], axis=1) * metres_per_cell  # (groups, H, W) m per step
    top = max(float(magnitude.max()), 1e-6)
    for ax, group, size in zip(axes[len(shown) :], groups, magnitude, strict=False):
        draw_image(ax, image)
        bar = ax.imshow(size, extent=(0, shape[1], shape[0], 0), cmap="viridis", vmin=0.0, vmax=top, alpha=0.7)
        force = view["force"][group]
        every = max(1, shape[1] // 16)
        rows, cols = np.mgrid[every // 2 : shape[0] : every, every // 2 : shape[1] : every]
        ax.quiver(cols + 0.5, rows + 0.5, force[0, rows, cols], force[1, rows, cols], color="yellow", angles="xy", scale_units="xy",
                  scale=top / metres_per_cell / (0.9 * every), width=0.004)  # fmt: skip
        ax.plot(*states[present, :2].T, "o", color="magenta", ms=4, mec="black", mew=0.5, ls="none")
        _patch_axes(ax, shape, f"|F| and F, steps {_step_range(group, len(view['force']), steps)} (map {group + 1}/{len(view['force'])})")
        sub.colorbar(bar, ax=ax, fraction=0.046, label="|F| m/step")
    ax = axes[-1]
    draw_image(ax, image)
    _neighbours(ax, states, present, steps)
    ax.plot(*past.T, "k--", lw=1.6)
    ax.plot(*np.vstack([past[-1:], batch["future_cells"]]).T, "--", color="white", lw=1.6,
            path_effects=[pe.Stroke(linewidth=3.2, foreground="black"), pe.Normal()])  # fmt: skip
    ax.plot(*np.vstack([past[-1:], view["mean"]]).T, "-", color="cyan", lw=1.4)
    ax.plot(*np.vstack([past[-1:], view["mean_no_force"]]).T, "-", color="orange", lw=1.4)
    own = past[-1] - past[-2]
    ax.annotate("", past[-1] + 3 * own, past[-1], arrowprops={"arrowstyle": "->", "color": "red", "lw": 1.5})
    ax.plot(*past[-1], "o", color="limegreen", ms=5, mec="black")
    _patch_axes(ax, shape, f"truth (white), with F (cyan), without F (orange)\nown velocity (red, 3 steps) ({own[0]:.2f}, {own[1]:.2f}) cells/step")
    (c0, r0), (c1, r1) = _zoom(np.vstack([past, batch["future_cells"], view["mean"], view["mean_no_force"], states[present, :2]]), shape)
    ax.set(xlim=(c0, c1), ylim=(r1, r0))
    sub.suptitle(title, fontsize=10)


def _curves(sub: SubFigure, stats: Statistics, bin_m: float, metres_per_cell: float) -> None:
    """Mean |F| (m per step) against the nearest neighbour's distance, over cells and at the predicted steps."""
    axes = sub.subplots(1, 2)
    edges = np.arange(len(stats.field_sum) + 1) * bin_m
    centres = (edges[:-1] + edges[1:]) / 2
    texts = (("field", "every cell: distance to the nearest neighbour's last observed position (map 1)", "cells"),
             ("step", "at the mean prediction's step τ: distance to the nearest neighbour's constant-velocity position at τ", "steps"))  # fmt: skip
    for ax, (which, title, unit) in zip(axes, texts, strict=True):
        count = getattr(stats, f"{which}_count")
        ax.plot(centres, stats.mean(which) * metres_per_cell, "o-", color="C0", ms=3)
        ax.set(xlim=(0, edges[-1]), xlabel="distance to the nearest neighbour (m)", ylabel="mean |F| (m per step)")
        ax.set_ylim(bottom=0)
        ax.set_title(title, fontsize=9)
        twin = ax.twinx()
        twin.bar(centres, count, width=0.9 * bin_m, color="grey", alpha=0.25)
        twin.set_ylabel(f"{unit} per bin", color="grey")
        twin.set_ylim(bottom=0)
        ax.set_zorder(twin.get_zorder() + 1)
        ax.patch.set_visible(False)
    targets = f"{int(stats.with_neighbour.sum())} of {len(stats.with_neighbour)} test targets have a neighbour"
    sub.suptitle(f"mean force magnitude against the distance to the nearest neighbour ({targets}; grey: counts)", fontsize=10)


def social_figure(
    views: Mapping[str, tuple[dict[str, Any] | None, str]], stats: Statistics, title: str, bin_m: float, metres_per_cell: float,
    agent_cr: tuple[float, float],
) -> Figure:  # fmt: skip
    """Rows: each case of ``views`` (name -> (``case_view`` or None, row title)), then the distance curves.
    A case without a view gets a row that says so."""
    fig = plt.figure(figsize=(22, 4.3 * len(views) + 4.0), constrained_layout=True)
    subs = fig.subfigures(len(views) + 1, 1, height_ratios=[4.3] * len(views) + [4.0])
    for sub, (name, (view, row_title)) in zip(subs, views.items(), strict=False):
        if view is None:
            ax = sub.subplots(1, 1)
            ax.axis("off")
            ax.set_title(row_title, fontsize=10)
            continue
        _case_row(sub, view, row_title, metres_per_cell, agent_cr)
    _curves(subs[-1], stats, bin_m, metres_per_cell)
    fig.suptitle(title, fontsize=11)
    return fig


def fold_test_rows(fold: str, splits_path: Path, index_path: Path, max_targets: int | None) -> Any:
    """The index rows of ``fold``'s test files (all, or ``max_targets`` drawn with seed 0, kept in stored order)."""
    splits = read_split_file(splits_path)
    if fold not in splits:
        raise InputError(splits_path, f"unknown fold {fold!r} (known: {', '.join(sorted(splits))})")
    index = read_stage_table(index_path, INDEX_SCHEMA).to_pandas()
    rows = index[index.source_file.isin(splits[fold]["test"])].reset_index(drop=True)
    if max_targets is not None and max_targets < len(rows):
        rows = rows.iloc[np.sort(np.random.default_rng(0).choice(len(rows), max_targets, replace=False))].reset_index(drop=True)
    return rows


def social_figures(params: Mapping[str, Any], cfg: Mapping[str, Any], out_dir: Path) -> list[Path]:
    """Draw ``social_<fold>.png`` of ``figures.social`` (``cfg``) into ``out_dir``; returns the paths written."""
    fold, model = cfg["fold"], cfg["model"]
    bin_m, max_m = float(cfg["bin_m"]), float(cfg["max_distance_m"])
    data_root, windows = Path("data"), params["windows"][DATASET]
    geometry = geometry_of(params["fields"][DATASET])
    fields_dir = data_root / "fields" / DATASET
    rows = fold_test_rows(fold, data_root / "trajectories" / f"{DATASET}_splits.json", fields_dir / "index.parquet", cfg["max_targets"])
    if rows.empty:
        raise InputError(fields_dir / "index.parquet", f"fold {fold!r} has no labelled test targets")
    networks = FoldNetworks.load(Path("models") / DATASET / fold, params["model"], geometry.hw, int(windows["obs_len"]), int(windows["pred_len"]),
                                 model=model)  # fmt: skip
    dataset = TargetDataset(rows, fields_dir, data_root / "patches" / DATASET, with_image=True, neighbours_dir=data_root / "neighbours" / DATASET)
    read = lambda ids: model_inputs(dataset.__getitems__(list(ids)))  # noqa: E731
    batches = (read(range(start, min(start + BATCH, len(rows)))) for start in range(0, len(rows), BATCH))
    stats = statistics(networks, batches, geometry.metres_per_cell, bin_m, max_m)
    views = {}
    for name, row in choose(stats).items():
        count = int(stats.cases[name].sum())
        if row is None:
            views[name] = (None, f"{name}: no candidate among the {len(rows)} test targets")
            continue
        moved_m = stats.moved[row] * geometry.metres_per_cell
        title = (f"{name} ({count} candidates; the one F moves most): {rows.source_file[row]}, agent {rows.agent_id[row]}, "
                 f"frame {rows.window_id[row]}; F moves the mean prediction by {moved_m:.2f} m on average")  # fmt: skip
        views[name] = (case_view(networks, read([row])), title)
    title = f"{fold}: the social force F of model {model!r}; ρ's inputs: {', '.join(params['model']['social']['inputs'])}"
    figure = social_figure(views, stats, title, bin_m, geometry.metres_per_cell, geometry.agent_col_row)
    path = out_dir / f"social_{fold}.png"
    save(figure, path)
    return [path]
