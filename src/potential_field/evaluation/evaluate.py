"""Evaluation of every method on one fold's targets (stage ``evaluate``).

All methods run on exactly the same targets (the fold's test files' windows, in table order) and
predict in world meters; errors are measured in the benchmark's coordinates (ETH/UCY meters, SDD
pixels of the reference image through inv(H)), collisions in meters. Every method is also scored on
the interaction subsets of the targets (evaluation/subsets.py: ``near_2m``, ``approaching``), the
same metrics over the subset's rows.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import torch
from torch.utils.data import DataLoader

from potential_field.data.atomic import write_json
from potential_field.data.checks import apply_homography
from potential_field.data.scenes import scene_view
from potential_field.errors import InputError
from potential_field.evaluation import metrics
from potential_field.evaluation.collisions import WindowMembers, collided_within
from potential_field.evaluation.likelihood import kde_nll_per_target
from potential_field.evaluation.subsets import SubsetRules, interaction_subsets
from potential_field.fields.store import load_array
from potential_field.geometry.frames import geometry_of
from potential_field.paths import readable_file
from potential_field.prediction import baselines
from potential_field.prediction.predictor import METHODS, STAGEWISE, FoldNetworks, finetuned_path, predict_batch, to_world
from potential_field.samples.datasets import TargetDataset, model_inputs
from potential_field.tracking import EVALUATE_EXPERIMENT, HASH_TAG, evaluation_metrics, log_run, metrics_hash
from potential_field.windows.schema import fixed_list_to_numpy

Prediction = tuple[np.ndarray | None, np.ndarray | None]  # (single (N, T, 2), samples (N, K, T, 2)), meters
Baseline = Callable[[np.ndarray, int, Mapping[str, Any], np.random.Generator], Prediction]

BASELINES: dict[str, Baseline] = {
    "linear": lambda obs, pred_len, cfg, rng: (baselines.linear(obs, pred_len), None),
    "cvm": lambda obs, pred_len, cfg, rng: (baselines.cvm(obs, pred_len), None),
    "cvm_s": lambda obs, pred_len, cfg, rng: (
        None,
        baselines.cvm_s(obs, pred_len, int(cfg["k_samples"]), float(cfg["cvm_s"]["heading_sigma_deg"]), rng),
    ),
}
KNOWN_METHODS = (*BASELINES, *METHODS)


@dataclass(frozen=True)
class FoldTargets:
    """The fold's targets and their windows' members (for collisions and the interaction subsets), in
    window-table order."""

    xy: np.ndarray  # (N, T, 2) meters, the targets' whole windows
    scene: np.ndarray  # (N,) str
    members: WindowMembers  # each target's own member row and every member's window
    member_future_xy: np.ndarray  # (M, T_pred, 2)
    member_future_present: np.ndarray  # (M, T_pred)
    member_observed_xy: np.ndarray  # (M, 2, 2) the last two observed steps (the one before the last, then the last)
    member_observed_present: np.ndarray  # (M, 2)
    seconds_per_step: float

    def subsets(self, rules: SubsetRules) -> dict[str, np.ndarray]:
        """Each interaction subset's targets, (N,) bool, over the prediction's horizon."""
        horizon_s = self.member_future_xy.shape[1] * self.seconds_per_step
        return interaction_subsets(self.members, self.member_observed_xy, self.member_observed_present, self.seconds_per_step, horizon_s, rules)


def load_fold_targets(windows_path: Path, source_files: list[str], obs_len: int, steps: int, seconds_per_step: float) -> FoldTargets:
    """Targets and window members of the given files (every member, for the collision metric and the
    interaction subsets)."""
    table = pq.read_table(windows_path, columns=["source_file", "window_id", "scene", "is_target", "present", "xy"],
                          filters=[("source_file", "in", source_files)])  # fmt: skip
    if table.num_rows == 0:
        raise InputError(windows_path, f"no windows in the files {source_files}")
    xy = fixed_list_to_numpy(table["xy"], (steps, 2)).astype(np.float64)
    present = fixed_list_to_numpy(table["present"], (steps,))
    is_target = table["is_target"].to_numpy(zero_copy_only=False)
    window_key = pd.factorize(pd.Series(table["source_file"].to_numpy(zero_copy_only=False)) + ":" + pd.Series(table["window_id"].to_numpy()).astype(str))[0]
    target_rows = np.flatnonzero(is_target)
    return FoldTargets(
        xy=xy[target_rows], scene=table["scene"].to_numpy(zero_copy_only=False)[target_rows], members=WindowMembers(target_rows, window_key),
        member_future_xy=xy[:, obs_len:], member_future_present=present[:, obs_len:],
        member_observed_xy=xy[:, obs_len - 2 : obs_len], member_observed_present=present[:, obs_len - 2 : obs_len],
        seconds_per_step=seconds_per_step,
    )  # fmt: skip


def to_eval_coordinates(
    world: np.ndarray, scenes: np.ndarray, image_from_world: Mapping[str, np.ndarray] | None, scale: float = 1.0
) -> np.ndarray:
    """World meters (N, ..., 2) -> the benchmark's coordinates (identity, or pixels through inv(H) per
    scene), times ``scale`` (0.2: pixels at 1/5 resolution)."""
    if image_from_world is None:
        return world * scale
    out = np.empty_like(world)
    for scene in np.unique(scenes):
        rows = scenes == scene
        out[rows] = apply_homography(image_from_world[scene], world[rows].reshape(-1, 2)).reshape(world[rows].shape)
    return out * scale


@dataclass(frozen=True)
class Protocol:
    """How errors are measured: a unit scale (SDD paper protocol: 1/5-resolution pixels) and optional
    horizons (seconds) at which ADE/FDE are also reported."""

    scale: float = 1.0
    horizons_s: tuple[float, ...] = ()
    seconds_per_step: float = 0.4

    @classmethod
    def of(cls, eval_cfg: Mapping[str, Any], dataset: str, seconds_per_step: float) -> Protocol:
        """The ``eval.datasets.<dataset>`` settings (defaults where the dataset has none)."""
        cfg = eval_cfg.get("datasets", {}).get(dataset, {})
        return cls(float(cfg.get("pixel_scale", 1.0)), tuple(float(h) for h in cfg.get("horizons_s", ())), seconds_per_step)


def _errors(truth: np.ndarray, single: np.ndarray | None, samples: np.ndarray | None, suffix: str = "") -> dict[str, float]:
    """ADE/FDE of a single prediction and minADE_K/minFDE_K of samples, keys suffixed (e.g. ``@1s``)."""
    scores: dict[str, float] = {}
    if single is not None:
        scores |= {f"ADE{suffix}": metrics.ade(single, truth), f"FDE{suffix}": metrics.fde(single, truth)}
    if samples is not None:
        k = samples.shape[1]
        scores |= {f"minADE_{k}{suffix}": metrics.min_ade(samples, truth), f"minFDE_{k}{suffix}": metrics.min_fde(samples, truth)}
    return scores


def score(
    truth: np.ndarray, single: np.ndarray | None, samples: np.ndarray | None, collisions: Mapping[str, float], kde: float | None,
    protocol: Protocol = Protocol(),
) -> dict[str, float]:  # fmt: skip
    """ADE/FDE for a single prediction, minADE_K/minFDE_K for samples (over the whole future and at the
    protocol's horizons, ``ADE@1s`` ...), collision rates (``collision_rate``, ``collision_rate_group``:
    one per radius), KDE NLL."""
    scores: dict[str, float] = {"targets": int(len(truth)), **collisions}
    scores |= _errors(truth, single, samples)
    for horizon in protocol.horizons_s:
        cut = [None if f is None else metrics.up_to_horizon(f, horizon, protocol.seconds_per_step) for f in (truth, single, samples)]
        scores |= _errors(*cut, f"@{horizon:g}s")
    if kde is not None:
        scores["kde_nll"] = kde
    return {key: round(value, 6) if isinstance(value, float) else value for key, value in scores.items()}


COLLISION_RADII = {"collision_rate": "collision_radius_m", "collision_rate_group": "group_collision_radius_m"}  # score key -> eval key


def scores_with_subsets(
    truth: np.ndarray, single: np.ndarray | None, samples: np.ndarray | None, hits: Mapping[str, np.ndarray],
    subsets: Mapping[str, np.ndarray], protocol: Protocol = Protocol(),
) -> dict[str, Any]:  # fmt: skip
    """``score`` of every target, plus ``"subsets"``: the same metrics over each subset's rows (collision
    rates are means of the per-target ``hits``, (N,) or (N, K) per score key; an empty subset is
    ``{"targets": 0}``)."""

    kde = None if samples is None else kde_nll_per_target(samples, truth)  # once: a subset's NLL is its rows' mean

    def on(rows: slice | np.ndarray) -> dict[str, float]:
        kept = [None if f is None else f[rows] for f in (truth, single, samples)]
        return score(*kept, {key: float(hit[rows].mean()) for key, hit in hits.items()}, None if kde is None else float(kde[rows].mean()), protocol)

    return {**on(slice(None)), "subsets": {name: on(rows) if rows.any() else {"targets": 0} for name, rows in subsets.items()}}


@dataclass(frozen=True)
class ModelContext:
    """What the potential-field methods need: the fold's trained models (``stagewise`` and each
    fine-tuned variant, by ``METHODS[method].model``) and its labelled test targets."""

    networks: Mapping[str, FoldNetworks]
    dataset: TargetDataset
    world_to_cell: np.ndarray  # (N, 3, 3)
    batch_size: int


def potential_field_predictions(context: ModelContext, method: str, k: int, seed: int) -> Prediction:
    """Single and K-sample futures of every target in world meters, batched over agents and samples."""
    generator = torch.Generator().manual_seed(seed)
    loader = DataLoader(context.dataset, batch_size=context.batch_size, shuffle=False, collate_fn=lambda b: b)
    networks = context.networks[METHODS[method].model]
    singles, sampled = [], []
    for batch in loader:
        single, samples = predict_batch(networks, model_inputs(batch), method, k, generator)
        singles.append(single)
        sampled.append(samples)
    single_cells, sample_cells = np.concatenate(singles), np.concatenate(sampled)
    return to_world(single_cells, context.world_to_cell), to_world(sample_cells, context.world_to_cell)


def evaluate_fold(
    targets: FoldTargets, obs_len: int, cfg: Mapping[str, Any], seed: int,
    image_from_world: Mapping[str, np.ndarray] | None = None, context: ModelContext | None = None,
    protocol: Protocol = Protocol(),
) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Run every configured method on the fold's targets; metrics per method (and per interaction subset)."""
    if len(targets.xy) == 0:
        raise InputError("evaluation", "the fold has no prediction targets")
    observed, truth_world = targets.xy[:, :obs_len], targets.xy[:, obs_len:]
    truth = to_eval_coordinates(truth_world, targets.scene, image_from_world, protocol.scale)
    radii = {key: float(cfg[name]) for key, name in COLLISION_RADII.items()}
    subsets = targets.subsets(SubsetRules.of(cfg["subsets"]))
    results = {}
    for name in cfg["methods"]:
        if name in BASELINES:
            single, samples = BASELINES[name](observed, truth.shape[1], cfg, np.random.default_rng(seed))
        elif name in METHODS:
            if context is None:
                raise InputError("eval.methods", f"method {name!r} needs the fold's trained networks")
            single, samples = potential_field_predictions(context, name, int(cfg["k_samples"]), seed)
        else:
            raise InputError("eval.methods", f"unknown method {name!r} (known: {', '.join(KNOWN_METHODS)})")
        judged = single if single is not None else samples
        within = collided_within(judged, targets.members, targets.member_future_xy, targets.member_future_present, list(radii.values()))
        hits = dict(zip(radii, within, strict=True))  # per radius, (N,) or (N, K): subsets take their rows' mean
        eval_single = None if single is None else to_eval_coordinates(single, targets.scene, image_from_world, protocol.scale)
        eval_samples = None if samples is None else to_eval_coordinates(samples, targets.scene, image_from_world, protocol.scale)
        results[name] = scores_with_subsets(truth, eval_single, eval_samples, hits, subsets, protocol)
    return results


def evaluated_methods(methods: list[str], variants: list[str]) -> list[str]:
    """``eval.methods`` without the potential-field methods of fine-tuned variants this run did not
    train (``ablation.variants``: e.g. only ``pf_inertial`` under ``-S ablation=inertial``)."""
    return [m for m in methods if m not in METHODS or METHODS[m].model in (STAGEWISE, *variants)]


def model_context(
    models_dir: Path, fields_dir: Path, patches_dir: Path, neighbours_dir: Path, files: list[str], params: Mapping[str, Any], dataset: str,
    max_targets: int | None = None, models: tuple[str, ...] = (STAGEWISE, "full"),
) -> ModelContext:
    """Load the fold's ``models`` (``stagewise`` and fine-tuned variants) and the labelled targets of
    ``files`` (its test files; all of them, or a sample of ``max_targets`` drawn with seed 0 and kept
    in file order, for diagnostics)."""
    windows = params["windows"][dataset]
    geometry = geometry_of(params["fields"][dataset])
    networks = {model: FoldNetworks.load(models_dir, params["model"], geometry.hw, int(windows["obs_len"]), int(windows["pred_len"]), model=model)
                for model in models}  # fmt: skip
    index = pq.read_table(fields_dir / "index.parquet").to_pandas()
    rows = index[index.source_file.isin(files)].reset_index(drop=True)
    if max_targets is not None and max_targets < len(rows):
        rows = rows.iloc[np.sort(np.random.default_rng(0).choice(len(rows), max_targets, replace=False))].reset_index(drop=True)
    data = TargetDataset(rows, fields_dir, patches_dir, with_image=True, neighbours_dir=neighbours_dir)
    world_to_cell = np.concatenate([np.asarray(load_array(fields_dir / shard, "world_to_cell"))[group.offset.to_numpy()]
                                    for shard, group in rows.groupby("shard", sort=False)])  # fmt: skip
    return ModelContext(networks, data, world_to_cell, int(params["eval"]["batch_size"]))


def evaluate_split(
    *, benchmark: str, fold: str, dataset: str, params: Mapping[str, Any], data_root: Path, models_dir: Path,
) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Every method of ``params["eval"]["methods"]`` on the fold's evaluation split."""
    eval_cfg, windows_cfg = params["eval"], params["windows"][dataset]
    bench_cfg = eval_cfg["benchmarks"][benchmark]
    splits_path = data_root / "trajectories" / f"{dataset}_splits.json"
    splits = json.loads(splits_path.read_text())
    if fold not in splits:
        raise InputError(splits_path, f"unknown fold {fold!r} (known: {', '.join(sorted(splits))})")
    files = splits[fold][bench_cfg["split"]]
    obs_len = int(windows_cfg["obs_len"])
    seconds_per_step = float(params["data"][dataset]["seconds_per_step"])
    targets = load_fold_targets(data_root / "windows" / f"{dataset}.parquet", files, obs_len, obs_len + int(windows_cfg["pred_len"]), seconds_per_step)
    image_from_world = None
    if bench_cfg["coordinates"] == "uv":
        data_cfg = params["data"][dataset]
        image_from_world = {scene: np.linalg.inv(scene_view(dataset, data_cfg, files[0], scene)[1]) for scene in np.unique(targets.scene)}
    methods = evaluated_methods(list(eval_cfg["methods"]), list(params["ablation"]["variants"]))
    context = None
    if any(m in METHODS for m in methods):
        models = tuple(dict.fromkeys(METHODS[m].model for m in methods if m in METHODS))
        for model in models:
            if model != STAGEWISE:
                readable_file(finetuned_path(models_dir, model), f"the fine-tuned {model!r} model is missing (run stage finetune)")
        context = model_context(models_dir, *(data_root / part / dataset for part in ("fields", "patches", "neighbours")), files, params, dataset, models=models)
        if len(context.dataset) != len(targets.xy):
            raise InputError(data_root / "fields" / dataset, "labelled targets do not match the windows' targets")
    protocol = Protocol.of(eval_cfg, dataset, seconds_per_step)
    return evaluate_fold(targets, obs_len, {**eval_cfg, "methods": methods}, int(eval_cfg["seed"]), image_from_world, context, protocol)


def evaluate_stage(
    *, benchmark: str, fold: str, dataset: str, params: Mapping[str, Any], data_root: Path, models_dir: Path, out_path: Path,
) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Evaluate all methods on a fold's split, write ``out_path`` and log one MLflow run per method."""
    results = evaluate_split(benchmark=benchmark, fold=fold, dataset=dataset, params=params, data_root=data_root, models_dir=models_dir)
    write_json(results, out_path)
    eval_cfg = params["eval"]
    for method, values in results.items():
        logged = evaluation_metrics(values)  # MLflow names: test/<key>, no '@'
        log_run(
            experiment=EVALUATE_EXPERIMENT,
            run_name=f"{benchmark}/{fold}/{method}",
            tags={"benchmark": benchmark, "fold": fold, "method": method, "dataset": dataset,
                  HASH_TAG: metrics_hash(benchmark, fold, method, logged)},  # the dashboard's runs of the same metrics carry it too
            params={"eval": eval_cfg, "windows": params["windows"][dataset], "split": eval_cfg["benchmarks"][benchmark]["split"]},
            metrics=logged,
        )
    return results
