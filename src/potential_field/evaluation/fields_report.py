"""Every intermediate field of a fold's networks measured on its test files (stage ``fields_report``).

The networks are the ones evaluation runs for ``pf`` (the fine-tuned full model: κ and φ stage-wise,
the tuned ζ_I, ζ_X, χ, ψ, ρ), on the fold's test targets in table order. Each measure sits beside a
reference that makes it readable:

- **κ** (environment): the masked squared error of P̂_I against the Eq. 7 labels of the test scene's
  own trajectories crossing rotated test patches, drawn as the environment training set is drawn
  (``fields.environment``, the fold's ``patches.<dataset>.environment`` settings, on the test files);
  references: a flat field (0) and the per-cell mean label of the fold's training files' pieces.
  **Walkability AUC**: over every test patch's cells inside the image, how well a score of P̂_I
  separates the cells some test-file trajectory walks (``fields.occupancy``) from the others:
  ``abs`` = |P̂_I| and ``descent`` = −∂P̂_I/∂col (the potential falls along a walked path); the
  headline ``walkability_auc`` is ``WALKABILITY_SCORE``. The training-mean field scores the same way.
- **φ** (inertial): the masked squared error of P̂_X against the target's full-sample field (past and
  future, the stored label) on its visited cells; reference: the field of the constant-velocity
  extrapolation (the past and the last observed step repeated), labelled and rasterised the same way.
- **O_I, O_X, O**: |angle| between each field read where a true step starts and the true step
  (moving steps only), median and 90th percentile; reference: the constant-velocity heading. Also the
  share of steps where O is closer to the truth than O_X, and than O_I.
- **Calibration**: the share of true step angles within 1σ and 2σ of each field's angle variance
  (nominal 68.3 % and 95.4 %), and of the true speeds within 1σ and 2σ of ψ's speed distribution,
  over all steps and per predicted step.
- **Y** (χ's weight of O_X): its mean where true steps start, and Spearman's ρ between an agent's
  mean Y and how much its true future turns (``field_measures.net_turn``; a negative ρ: χ leans on the
  scene where agents turn). Also the mean Y per turn bin of ``TURN_BINS_DEG``.
- **F** (social force): its mean magnitude along the true path against the distance to the nearest
  neighbour's constant-velocity position (bins of ``figures.social``), and its mean and largest
  magnitude over every cell for targets without neighbours (ρ masks it to 0 there).

Nothing here feeds back into training or model selection.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.compute as pc
import torch

from potential_field.data.schema import TRAJECTORY_SCHEMA
from potential_field.data.scenes import scene_view
from potential_field.errors import InputError
from potential_field.evaluation.evaluate import ModelContext, model_context
from potential_field.evaluation.field_measures import (
    NOMINAL, SIGMA_LEVELS, angular_errors, auc, bin_sums, constant_velocity_direction, descent_along_u, masked_squared_error,
    net_turn, rank_correlation, step_force_and_distance, within_sigmas,
)  # fmt: skip
from potential_field.fields.occupancy import walked_cells
from potential_field.fields.potential import potential_values_batch
from potential_field.fields.raster import rasterize_potentials
from potential_field.fields.store import ENVIRONMENT_INDEX, INDEX_SCHEMA, load_array, unpack_mask
from potential_field.geometry.frames import PatchGeometry, geometry_of
from potential_field.models.build import NETWORKS
from potential_field.models.motion import signed_angle
from potential_field.models.sampling import read_at
from potential_field.patches.stage import environment_pieces, padded_tracks, read_image
from potential_field.patches.warp import warp_patches
from potential_field.paths import read_split_file, read_stage_table, readable_file
from potential_field.prediction import baselines
from potential_field.prediction.predictor import FoldNetworks, Potentials, finetuned_path
from potential_field.samples.datasets import model_inputs
from potential_field.samples.folds import fold_files

MODEL = "full"  # the fine-tuned model of ``pf``, as evaluation runs it
FIELDS = ("O_I", "O_X", "O")  # the direction fields measured; ``cvm`` is their reference
WALKABILITY_SCORE = "descent"  # the headline walkability score (chosen on validation files: docs/experiments.md)
TURN_BINS_DEG = (0.0, 10.0, 30.0, 60.0, 180.0)  # the net-turn bins of the fusion weight's curve
MIN_STEP_M, MIN_TURN_MOVE_M = 0.05, 1.0  # a heading needs a last step this long, a turn a future this far (meters)
MIN_EXAMPLE_MOVE_M = 2.0  # a figure's best or worst agent moves every future step and this far in all (meters)
ENV_BATCH = 64  # test patches per forward pass of κ


@dataclass(frozen=True)
class FoldSpec:
    """Where one evaluation's inputs are: its fold, benchmark and dataset, and the test files."""

    fold: str
    benchmark: str
    dataset: str
    files: list[str]
    models_dir: Path


def fold_spec(fold: str, evaluation: Mapping[str, str], params: Mapping[str, Any], data_root: Path, models_root: Path) -> FoldSpec:
    """The fold's test files and models folder, every checkpoint ``pf`` reads checked first (an error
    names the fold and the stage to run)."""
    benchmark, dataset = evaluation["benchmark"], evaluation["dataset"]
    splits_path = data_root / "trajectories" / f"{dataset}_splits.json"
    splits = read_split_file(splits_path, "the split definitions are missing")
    if fold not in splits:
        raise InputError(splits_path, f"unknown fold {fold!r} (known: {', '.join(sorted(splits))})")
    models_dir = models_root / benchmark / fold
    for net in NETWORKS:
        readable_file(models_dir / f"{net}.ckpt", f"fold {fold!r} has no trained {net} network (run stage train@{fold})")
    readable_file(finetuned_path(models_dir, MODEL), f"fold {fold!r} has no fine-tuned {MODEL!r} model (run stage finetune@{fold})")
    return FoldSpec(fold, benchmark, dataset, list(splits[fold][params["eval"]["benchmarks"][benchmark]["split"]]), models_dir)


def training_files(spec: FoldSpec, params: Mapping[str, Any], data_root: Path) -> dict[str, list[str]]:
    """The fold's train and val files, as training split them (``train.held_out_val`` moves SDD files to val)."""
    held_out = params["train"]["held_out_val"].get(spec.dataset, [])
    return fold_files(data_root / "trajectories" / f"{spec.dataset}_splits.json", spec.fold, held_out, f"train.held_out_val.{spec.dataset}")


def constant_velocity_field(past_cr: np.ndarray, pred_len: int, hw: tuple[int, int], width_cells: float) -> np.ndarray:
    """(N, H, W) the Eq. 7 field of each past extended by its last step repeated ``pred_len`` times."""
    cells = np.concatenate([past_cr, baselines.cvm(past_cr, pred_len)], axis=1)
    field, _ = rasterize_potentials(cells, potential_values_batch(cells), np.ones(cells.shape[:2], bool), hw, width_cells)
    return field


@torch.inference_mode()
def target_arrays(
    networks: FoldNetworks, batch: Mapping[str, torch.Tensor], potentials: Potentials, width_cells: float, metres_per_cell: float
) -> dict[str, np.ndarray]:  # fmt: skip
    """Per target (N, ...) of one batch of network inputs: angular errors (radians) and variances of
    O_I, O_X, O at the true step starts, the cvm heading's errors, speed residuals and variances, Y,
    the net turn, φ's and cvm's squared errors on the label's visited cells, and |F| (m per step)
    with the nearest neighbour's distance (m) along the true path. ``potentials``: the batch's P̂_X
    and P̂_I (``FoldNetworks.potentials``)."""
    (fields,) = networks.switched_fields(batch, [(True, True)], potentials)
    directions, variances, weight = fields.components
    past, start, truth = batch["past_cells"], batch["step_start_cells"], batch["step_direction"]
    maps = {"O_I": (directions[:, 2:], variances[:, 1:]), "O_X": (directions[:, :2], variances[:, :1]), "O": (fields.direction, fields.angle_var)}
    out = {f"error_{name}": angular_errors(d, start, truth).numpy() for name, (d, _) in maps.items()}
    out |= {f"var_{name}": read_at(v, start)[..., 0].numpy() for name, (_, v) in maps.items()}
    heading = constant_velocity_direction(past)[:, None].expand_as(truth)
    out["error_cvm"] = signed_angle(heading, truth).abs().numpy()
    out["moving"] = batch["step_moving"].numpy()
    out["step_m"] = batch["step_speed_cells"].numpy().astype(np.float64) * metres_per_cell
    out["speed_residual"] = (batch["step_speed_cells"] - fields.speed_mean).numpy()
    out["speed_var"] = fields.speed_var.numpy()
    out["weight"] = read_at(weight, start)[..., 0].numpy()
    past_np, future_np = past.numpy().astype(np.float64), batch["future_cells"].numpy().astype(np.float64)
    out["start"], out["future_end"] = past_np[:, -1], future_np[:, -1]
    out["turn"] = net_turn(past_np, future_np, MIN_STEP_M / metres_per_cell, MIN_TURN_MOVE_M / metres_per_cell)
    label, visited = batch["inertial_field"][:, 0].numpy(), batch["inertial_visited"][:, 0].numpy()
    p_x = potentials.inertial[:, 0].numpy()
    cv = constant_velocity_field(past_np, truth.shape[1], label.shape[-2:], width_cells)
    out["visited_cells"] = visited.sum(axis=(1, 2))
    out["se_phi"] = np.square(p_x - label, where=visited, out=np.zeros_like(label, dtype=np.float64)).sum(axis=(1, 2))
    out["se_cvm"] = np.square(cv - label, where=visited, out=np.zeros_like(label, dtype=np.float64)).sum(axis=(1, 2))
    states, present = batch["neighbour_states"].numpy().astype(np.float64), batch["neighbour_present"].numpy()
    force = fields.force.numpy()
    magnitude, distance = step_force_and_distance(force, future_np, past_np[:, -1], states, present)
    out["force_m"], out["neighbour_m"] = magnitude * metres_per_cell, distance * metres_per_cell
    cell_magnitude = np.linalg.norm(force.reshape(len(force), -1, 2, *force.shape[-2:]), axis=2) * metres_per_cell
    out["has_neighbour"] = present.any(axis=1)
    out["force_cells_mean_m"], out["force_cells_max_m"] = cell_magnitude.mean(axis=(1, 2, 3)), cell_magnitude.max(axis=(1, 2, 3))
    return out


def _finite(value: float) -> float | None:
    return None if np.isnan(value) else value


def _share(hits: np.ndarray) -> float | None:
    return float(hits.mean()) if hits.size else None


def _deg(values: np.ndarray, q: float) -> float | None:
    return float(np.degrees(np.quantile(values, q))) if values.size else None


def _agent_mean(values: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """(N,) each agent's mean of ``values`` (N, T) over its moving steps (NaN without one)."""
    count = moving.sum(axis=1)
    return np.where(count > 0, np.where(moving, values, 0.0).sum(axis=1) / np.maximum(count, 1), np.nan)


def direction_summary(arrays: Mapping[str, np.ndarray], walking_step_m: float) -> dict[str, Any]:
    """Angular errors, the fusion's gains, the calibration shares and Y of a fold's ``target_arrays``.
    The angular errors count every step with a defined direction and, labelled ``_walking``, only the
    steps at least ``walking_step_m`` long (``fields_report.walking_step_m``): shorter ones are mostly
    the jitter of people standing still, whose direction no field can know."""
    moving = arrays["moving"]
    walking = moving & (arrays["step_m"] >= walking_step_m)
    errors = {name: arrays[f"error_{name}"][moving] for name in (*FIELDS, "cvm")}
    walking_errors = {name: arrays[f"error_{name}"][walking] for name in (*FIELDS, "cvm")}
    out: dict[str, Any] = {
        "steps": int(moving.sum()),
        "angular_error_median_deg": {name: _deg(e, 0.5) for name, e in errors.items()},
        "angular_error_p90_deg": {name: _deg(e, 0.9) for name, e in errors.items()},
        "fused_closer_than": {name: _share(errors["O"] < errors[name]) for name in ("O_X", "O_I")},
        "walking_step_m": walking_step_m,
        "walking_steps": int(walking.sum()),
        "angular_error_median_deg_walking": {name: _deg(e, 0.5) for name, e in walking_errors.items()},
    }
    coverage = {name: within_sigmas(errors[name], arrays[f"var_{name}"][moving]) for name in FIELDS}
    out["angle_coverage"] = {name: {f"{k}sigma": _share(hits[i]) for i, k in enumerate(SIGMA_LEVELS)} for name, hits in coverage.items()}
    out |= {f"angle_coverage_{k}sigma": out["angle_coverage"]["O"][f"{k}sigma"] for k in SIGMA_LEVELS}
    speed = within_sigmas(arrays["speed_residual"], arrays["speed_var"])  # (levels, N, T): every step has a speed
    out |= {f"speed_coverage_{k}sigma": _share(speed[i]) for i, k in enumerate(SIGMA_LEVELS)}
    out["speed_coverage_per_step"] = {f"{k}sigma": [float(v) for v in speed[i].mean(axis=0)] for i, k in enumerate(SIGMA_LEVELS)}
    out["nominal"] = {f"{k}sigma": NOMINAL[k] for k in SIGMA_LEVELS}
    agent_weight = _agent_mean(arrays["weight"], moving)
    turn = np.degrees(arrays["turn"])
    out["fusion_weight_mean"] = float(arrays["weight"][moving].mean()) if moving.any() else None
    out["fusion_weight_turn_spearman"] = _finite(rank_correlation(agent_weight, turn))
    which = np.digitize(turn, TURN_BINS_DEG[1:-1])
    defined = np.isfinite(turn) & np.isfinite(agent_weight)
    out["fusion_weight_by_turn"] = {
        "bins_deg": list(TURN_BINS_DEG),
        "mean": [float(agent_weight[defined & (which == b)].mean()) if (defined & (which == b)).any() else None for b in range(len(TURN_BINS_DEG) - 1)],
        "agents": [int((defined & (which == b)).sum()) for b in range(len(TURN_BINS_DEG) - 1)],
    }  # fmt: skip
    return out


def inertial_summary(arrays: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """φ's and the constant-velocity field's mean squared error over every visited label cell."""
    cells = int(arrays["visited_cells"].sum())
    return {"cells": cells, "mse": {name: float(arrays[f"se_{name}"].sum() / max(cells, 1)) for name in ("phi", "cvm")}}


def force_summary(arrays: Mapping[str, np.ndarray], bin_m: float, max_m: float) -> dict[str, Any]:
    """Mean |F| (m per step) along the true path per nearest-neighbour distance bin, and |F| over every
    cell of the targets without neighbours."""
    has = arrays["has_neighbour"]
    total, count = bin_sums(arrays["neighbour_m"][has], arrays["force_m"][has], bin_m, max_m)
    alone = ~has
    return {
        "bin_m": bin_m,
        "mean_by_distance_m": [float(t / c) if c else None for t, c in zip(total, count, strict=True)],
        "steps_by_distance": [int(c) for c in count],
        "with_neighbours_mean_m": float(arrays["force_m"][has].mean()) if has.any() else None,
        "without_neighbours": {
            "targets": int(alone.sum()),
            "mean_m": float(arrays["force_cells_mean_m"][alone].mean()) if alone.any() else None,
            "max_m": float(arrays["force_cells_max_m"][alone].max()) if alone.any() else None,
        },
    }


def training_mean_field(patches_dir: Path, files: list[str], hw: tuple[int, int]) -> np.ndarray:
    """(H, W) per-cell mean label of the environment pieces of ``files`` (0 where none is visited)."""
    index = read_stage_table(patches_dir / "environment.parquet", ENVIRONMENT_INDEX, columns=["shard", "offset"], filters=[("source_file", "in", files)])
    total, count = np.zeros(hw), np.zeros(hw)
    for shard in sorted(set(index["shard"].to_pylist())):
        rows = np.sort(index.filter(pc.equal(index["shard"], shard))["offset"].to_numpy())
        folder = patches_dir / "environment" / shard
        field = np.asarray(load_array(folder, "field", len(rows)))[rows].astype(np.float64)  # every piece of the shard's file
        visited = unpack_mask(np.asarray(load_array(folder, "visited", len(rows)))[rows], hw[1] + (-hw[1]) % 8)[..., : hw[1]]
        total += np.where(visited, field, 0.0).sum(axis=0)
        count += visited.sum(axis=0)
    return np.where(count > 0, total / np.maximum(count, 1), 0.0)


@torch.inference_mode()
def kappa_fields(networks: FoldNetworks, images: np.ndarray) -> np.ndarray:
    """(P, H, W) P̂_I of patches (P, H, W, 3) uint8, in batches of ``ENV_BATCH``."""
    out = []
    for start in range(0, len(images), ENV_BATCH):
        batch = torch.from_numpy(images[start : start + ENV_BATCH]).permute(0, 3, 1, 2).float() / 255.0
        out.append(networks.nets["env"](batch.contiguous(memory_format=torch.channels_last))[:, 0].numpy())
    return np.concatenate(out) if out else np.zeros((0, *images.shape[1:3]), np.float32)


@dataclass
class EnvironmentArrays:
    """One fold's test patches through κ: squared-error sums over the pieces' visited cells, and the
    walkability scores with the truth over every in-image cell."""

    se: dict[str, float]
    cells: int
    pieces: int
    patches: int
    scores: dict[str, list[np.ndarray]]
    walked: list[np.ndarray]


def file_environment(
    networks: FoldNetworks, spec: FoldSpec, source: str, params: Mapping[str, Any], data_root: Path, train_mean: np.ndarray,
    arrays: EnvironmentArrays,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Add one test file's patches to ``arrays``; returns the file's padded tracks (xy, present) for the
    figures' walked cells."""
    dataset = spec.dataset
    data_cfg, fields_cfg, env = params["data"][dataset], params["fields"][dataset], params["patches"][dataset]["environment"]
    geometry: PatchGeometry = geometry_of(fields_cfg)
    trajectories = read_stage_table(data_root / "trajectories" / f"{dataset}.parquet", TRAJECTORY_SCHEMA, filters=[("source_file", "=", source)])
    if trajectories.num_rows == 0:
        raise InputError(data_root / "trajectories" / f"{dataset}.parquet", f"test file {source!r} of fold {spec.fold!r} has no trajectory")
    xy, present, _, _ = padded_tracks(trajectories, int(data_cfg["frames_per_step"]))
    samples, keep = environment_pieces(xy, present, geometry, float(fields_cfg["width_cells"]), env)
    patch = samples.patch_index * int(env["rotations"]) + samples.rotation_index
    image_path, image_to_world = scene_view(dataset, data_cfg, source, trajectories["scene"][0].as_py())
    image = read_image(image_path)
    matrices = samples.world_to_cell.reshape(-1, 3, 3)
    border = int(params["patches"][dataset]["border_value"])
    predicted = kappa_fields(networks, warp_patches(image, image_to_world, matrices, geometry.hw, border))
    inside = warp_patches(np.full_like(image, 255), image_to_world, matrices, geometry.hw, 0)[..., 0] > 127
    label, visited, pieces = samples.field[keep], samples.visited[keep], patch[keep]
    for name, pred in (("kappa", predicted[pieces]), ("flat", np.zeros_like(label)), ("train_mean", np.broadcast_to(train_mean, label.shape))):
        arrays.se[name] = arrays.se.get(name, 0.0) + masked_squared_error(pred, label, visited)[0]
    arrays.cells += int(visited.sum())
    arrays.pieces += len(keep)
    arrays.patches += len(matrices)
    walked = walked_cells(xy, present, matrices, geometry.hw, float(fields_cfg["width_cells"]), geometry.metres_per_cell)
    mean = np.broadcast_to(train_mean, predicted.shape)
    for name, score in (("abs", np.abs(predicted)), ("descent", descent_along_u(predicted)),
                        ("train_mean_abs", np.abs(mean)), ("train_mean_descent", descent_along_u(mean))):  # fmt: skip
        arrays.scores.setdefault(name, []).append(score[inside])
    arrays.walked.append(walked[inside])
    return xy, present


def environment_measures(
    networks: FoldNetworks, spec: FoldSpec, sources: Sequence[str], params: Mapping[str, Any], data_root: Path, train_files: list[str],
) -> tuple[dict[str, Any], dict[str, tuple[np.ndarray, np.ndarray]]]:  # fmt: skip
    """κ's measures (``environment_summary``) over the patches of ``sources``, against the training-mean
    field of ``train_files``, and each source's padded tracks (``file_environment``)."""
    hw = geometry_of(params["fields"][spec.dataset]).hw
    train_mean = training_mean_field(data_root / "patches" / spec.dataset, train_files, hw)
    arrays = EnvironmentArrays({}, 0, 0, 0, {}, [])
    tracks = {source: file_environment(networks, spec, source, params, data_root, train_mean, arrays) for source in sources}
    return environment_summary(arrays), tracks


def environment_summary(arrays: EnvironmentArrays) -> dict[str, Any]:
    """κ's and its references' masked MSE, and each walkability score's AUC."""
    walked = np.concatenate(arrays.walked) if arrays.walked else np.zeros(0, bool)
    return {
        "pieces": arrays.pieces,
        "patches": arrays.patches,
        "cells": arrays.cells,
        "mse": {name: se / max(arrays.cells, 1) for name, se in arrays.se.items()},
        "walked_share": float(walked.mean()) if walked.size else None,
        "walkability_auc": {name: _finite(auc(np.concatenate(parts), walked)) for name, parts in arrays.scores.items()},
    }


@dataclass
class Example:
    """One test agent of a figure: where it comes from, its mean fused angular error and its arrays."""

    fold: str
    source_file: str
    agent_id: int
    window_id: int
    error_deg: float
    views: dict[str, np.ndarray]


@torch.inference_mode()
def example_views(networks: FoldNetworks, batch: Mapping[str, torch.Tensor]) -> dict[str, np.ndarray]:
    """Everything the figures draw of a one-target batch (agent-frame cells)."""
    potentials = networks.potentials(batch)
    (fields,) = networks.switched_fields(batch, [(True, True)], potentials)
    directions, _, weight = fields.components
    present = batch["neighbour_present"][0].numpy()
    return {
        "image": batch["image"][0].permute(1, 2, 0).numpy(), "p_i": potentials.environment[0, 0].numpy(),
        "p_x": potentials.inertial[0, 0].numpy(), "label": batch["inertial_field"][0, 0].numpy(),
        "visited": batch["inertial_visited"][0, 0].numpy(), "O": fields.direction[0].numpy(), "O_X": directions[0, :2].numpy(),
        "O_I": directions[0, 2:].numpy(), "var_O": fields.angle_var[0, 0].numpy(), "weight": weight[0, 0].numpy(),
        "force_m": np.linalg.norm(fields.force[0, :2].numpy(), axis=0), "past": batch["past_cells"][0].numpy(),
        "future": batch["future_cells"][0].numpy(), "neighbours": batch["neighbour_states"][0].numpy()[present],
    }  # fmt: skip


def fold_measures(
    spec: FoldSpec, params: Mapping[str, Any], data_root: Path, bin_m: float, max_m: float, walking_step_m: float
) -> tuple[dict[str, Any], list[Example]]:  # fmt: skip
    """A fold's measures (``reports/fields.json``'s scene entry) and its best and worst agent by mean
    fused angular error."""
    dataset = spec.dataset
    fields_dir, patches_dir = data_root / "fields" / dataset, data_root / "patches" / dataset
    context = model_context(spec.models_dir, fields_dir, patches_dir, data_root / "neighbours" / dataset, spec.files, params, dataset, models=(MODEL,))
    if len(context.dataset) == 0:
        raise InputError(fields_dir / "index.parquet", f"fold {spec.fold!r} has no labelled test targets")
    networks = context.networks[MODEL]
    geometry = geometry_of(params["fields"][dataset])
    width = float(params["fields"][dataset]["width_cells"])
    parts: dict[str, list[np.ndarray]] = {}
    for batch, potentials in context.inputs():
        for key, value in target_arrays(networks, batch, potentials, width, geometry.metres_per_cell).items():
            parts.setdefault(key, []).append(value)
    arrays = {key: np.concatenate(value) for key, value in parts.items()}
    env, tracks = environment_measures(networks, spec, spec.files, params, data_root, training_files(spec, params, data_root)["train"])
    measures: dict[str, Any] = {"targets": len(context.dataset), "environment": env, "walkability_auc": env["walkability_auc"][WALKABILITY_SCORE]}
    measures |= {"inertial": inertial_summary(arrays), **direction_summary(arrays, walking_step_m), "force": force_summary(arrays, bin_m, max_m)}
    return measures, examples(spec, context, networks, arrays, tracks, geometry, width, fields_dir)


def examples(
    spec: FoldSpec, context: ModelContext, networks: FoldNetworks, arrays: Mapping[str, np.ndarray],
    tracks: Mapping[str, tuple[np.ndarray, np.ndarray]], geometry: PatchGeometry, width: float, fields_dir: Path,
) -> list[Example]:  # fmt: skip
    """The fold's best and worst agent by mean fused angular error over its future steps, among the
    agents that walk (every step moving, ``MIN_EXAMPLE_MOVE_M`` in all; the first in table order on a
    tie), with the cells of its patch that the file's trajectories walk."""
    moving = arrays["moving"]
    mean = _agent_mean(arrays["error_O"], moving)
    moved = np.linalg.norm(arrays["future_end"] - arrays["start"], axis=1) * geometry.metres_per_cell
    eligible = moving.all(axis=1) & (moved >= MIN_EXAMPLE_MOVE_M)
    if not eligible.any():
        return []
    index = read_stage_table(fields_dir / "index.parquet", INDEX_SCHEMA, columns=["source_file", "window_id", "agent_id"]).to_pandas()
    rows = index[index.source_file.isin(spec.files)].reset_index(drop=True)
    chosen = [int(np.argmin(np.where(eligible, mean, np.inf))), int(np.argmax(np.where(eligible, mean, -np.inf)))]
    out = []
    for row in chosen:
        views = example_views(networks, model_inputs(context.dataset.__getitems__([row])))
        xy, present = tracks[str(rows.source_file[row])]
        views["walked"] = walked_cells(xy, present, context.world_to_cell[row][None], geometry.hw, width, geometry.metres_per_cell)[0]
        out.append(Example(spec.fold, str(rows.source_file[row]), int(rows.agent_id[row]), int(rows.window_id[row]), float(np.degrees(mean[row])), views))
    return out


def fields_report(params: Mapping[str, Any], data_root: Path, models_root: Path) -> tuple[dict[str, dict[str, Any]], dict[str, list[Example]]]:
    """``{benchmark: {scene: measures}}`` of every evaluation in ``params["evaluations"]``, and per benchmark
    its figures' agents: the best and the worst by mean fused angular error over all its scenes. Every
    fold's checkpoints are checked before any is measured."""
    social = params["figures"]["social"]
    specs = [fold_spec(fold, evaluation, params, data_root, models_root) for fold, evaluation in params["evaluations"].items()]
    report: dict[str, dict[str, Any]] = {}
    candidates: dict[str, list[Example]] = {}
    for spec in specs:
        measures, chosen = fold_measures(
            spec, params, data_root, float(social["bin_m"]), float(social["max_distance_m"]), float(params["fields_report"]["walking_step_m"])
        )  # fmt: skip
        report.setdefault(spec.benchmark, {})[spec.fold] = measures
        candidates.setdefault(spec.benchmark, []).extend(chosen)
    agents = {benchmark: [min(found, key=lambda e: e.error_deg), max(found, key=lambda e: e.error_deg)] for benchmark, found in candidates.items() if found}
    return report, agents

