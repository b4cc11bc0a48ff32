"""Evaluation of every method on one fold's targets (stage ``evaluate``).

All methods run on exactly the same targets (the evaluated split's windows, in table order: the
stage's test files, a sweep's validation files) and predict in world meters; errors are measured in
the benchmark's coordinates (ETH/UCY meters, SDD pixels of the reference image through inv(H)),
collisions in meters. Every method is also scored on
the interaction subsets of the targets (evaluation/subsets.py: ``near_2m``, ``approaching``), the
same metrics over the subset's rows.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from torch.utils.data import DataLoader

from potential_field.data.atomic import write_json
from potential_field.data.checks import apply_homography
from potential_field.data.scenes import scene_view
from potential_field.errors import InputError
from potential_field.evaluation import metrics
from potential_field.evaluation.collisions import WindowMembers, collided_within
from potential_field.evaluation.likelihood import hdr_inside, kde_nll_per_target
from potential_field.evaluation.subsets import SubsetRules, interaction_subsets
from potential_field.fields.store import INDEX_SCHEMA, load_array
from potential_field.geometry.frames import geometry_of
from potential_field.models.build import Owner
from potential_field.paths import read_split_file, read_stage_table, readable_file
from potential_field.prediction import baselines
from potential_field.prediction.predictor import METHODS, STAGEWISE, FoldNetworks, Potentials, finetuned_path, predict_fields, to_world
from potential_field.prediction.samplers import draw_noise
from potential_field.samples.datasets import TargetDataset, model_inputs
from potential_field.samples.folds import fold_files
from potential_field.tracking import EVALUATE_EXPERIMENT, HASH_TAG, evaluation_metrics, log_run, metrics_hash
from potential_field.windows.schema import fixed_list_to_numpy, target_keys, window_schema

Prediction = tuple[np.ndarray | None, np.ndarray | None]  # (single (N, T, 2), samples (N, K, T, 2)), meters
Baseline = Callable[[np.ndarray, int, Mapping[str, Any], int], Prediction]  # (observed, pred_len, eval config, seed)


def cvm_s_samples(observed: np.ndarray, pred_len: int, cfg: Mapping[str, Any], seed: int, sampler: Mapping[str, Any] | None = None) -> np.ndarray:
    """CVM-S's K samples (N, K, T, 2) with its heading noise drawn by ``sampler`` (a ``conf/sampler`` entry
    of ``baselines.CVM_S_SAMPLERS``, qmc's noise times its temperature as the fields' samples; None: iid)."""
    name = "iid" if sampler is None else sampler["name"]
    normals = baselines.cvm_s_heading_normals(name, len(observed), int(cfg["k_samples"]), seed)
    if name == "qmc":
        normals = float(sampler["temperature"]) * normals
    return baselines.cvm_s(observed, pred_len, normals, float(cfg["cvm_s"]["heading_sigma_deg"]))


BASELINES: dict[str, Baseline] = {
    "linear": lambda obs, pred_len, cfg, seed: (baselines.linear(obs, pred_len), None),
    "cvm": lambda obs, pred_len, cfg, seed: (baselines.cvm(obs, pred_len), None),
    "cvm_s": lambda obs, pred_len, cfg, seed: (None, cvm_s_samples(obs, pred_len, cfg, seed)),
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
    table = read_stage_table(windows_path, window_schema(steps), columns=["source_file", "window_id", "scene", "is_target", "present", "xy"],
                             filters=[("source_file", "in", source_files)])  # fmt: skip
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
    coverage_horizons_s: tuple[float, ...] = ()

    @classmethod
    def of(cls, eval_cfg: Mapping[str, Any], dataset: str, seconds_per_step: float) -> Protocol:
        """The ``eval.datasets.<dataset>`` settings (defaults where the dataset has none) and ``eval.coverage_horizons_s``."""
        cfg = eval_cfg.get("datasets", {}).get(dataset, {})
        coverage = tuple(float(h) for h in eval_cfg.get("coverage_horizons_s", ()))
        return cls(float(cfg.get("pixel_scale", 1.0)), tuple(float(h) for h in cfg.get("horizons_s", ())), seconds_per_step, coverage)

    def coverage_steps(self, pred_len: int) -> dict[str, int]:
        """Score-key suffix -> predicted step index of each coverage horizon within ``pred_len`` steps,
        and the prediction's last step unsuffixed (``""``: the benchmark's last horizon)."""
        if not self.coverage_horizons_s:
            return {}
        steps = {f"@{h:g}s": round(h / self.seconds_per_step) - 1 for h in self.coverage_horizons_s}
        return {**{suffix: step for suffix, step in steps.items() if 0 <= step < pred_len}, "": pred_len - 1}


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
    protocol: Protocol = Protocol(), coverage: Mapping[str, float] | None = None,
) -> dict[str, float]:  # fmt: skip
    """ADE/FDE for a single prediction, minADE_K/minFDE_K for samples (over the whole future and at the
    protocol's horizons, ``ADE@1s`` ...), collision rates (``collision_rate``, ``collision_rate_group``:
    one per radius), KDE NLL and the calibration shares (``coverage_50``, ``coverage_90@2.4s`` ...)."""
    scores: dict[str, float] = {"targets": int(len(truth)), **collisions}
    scores |= _errors(truth, single, samples)
    for horizon in protocol.horizons_s:
        cut = [None if f is None else metrics.up_to_horizon(f, horizon, protocol.seconds_per_step) for f in (truth, single, samples)]
        scores |= _errors(*cut, f"@{horizon:g}s")
    if kde is not None:
        scores["kde_nll"] = kde
    scores |= coverage or {}
    return {key: round(value, 6) if isinstance(value, float) else value for key, value in scores.items()}


COVERAGE_LEVELS = (0.5, 0.9)  # the highest-density regions of the calibration shares, coverage_50 and coverage_90


COLLISION_RADII = {"collision_rate": "collision_radius_m", "collision_rate_group": "group_collision_radius_m"}  # score key -> eval key


def scores_with_subsets(
    truth: np.ndarray, single: np.ndarray | None, samples: np.ndarray | None, hits: Mapping[str, np.ndarray],
    subsets: Mapping[str, np.ndarray], protocol: Protocol = Protocol(), density: np.ndarray | None = None,
) -> dict[str, Any]:  # fmt: skip
    """``score`` of every target, plus ``"subsets"``: the same metrics over each subset's rows (collision
    rates are means of the per-target ``hits``, (N,) or (N, K) per score key; an empty subset is
    ``{"targets": 0}``). The KDE NLL and the calibration shares are taken on ``density`` (N, K, T, 2),
    draws of the method's distribution, where its ``samples`` are not (``prediction.samplers``)."""
    density = samples if density is None else density
    kde = None if density is None else kde_nll_per_target(density, truth)  # once: a subset's NLL is its rows' mean
    steps = protocol.coverage_steps(truth.shape[1]) if density is not None else {}
    inside = hdr_inside(density[:, :, list(steps.values())], truth[:, list(steps.values())], COVERAGE_LEVELS) if steps else None

    def on(rows: slice | np.ndarray) -> dict[str, float]:
        kept = [None if f is None else f[rows] for f in (truth, single, samples)]
        coverage = {}
        if inside is not None:
            shares = inside[rows].mean(axis=0)  # (horizons, levels)
            coverage = {f"coverage_{round(100 * level)}{suffix}": float(shares[h, j])
                        for h, suffix in enumerate(steps) for j, level in enumerate(COVERAGE_LEVELS)}  # fmt: skip
        collisions = {key: float(hit[rows].mean()) for key, hit in hits.items()}
        return score(*kept, collisions, None if kde is None else float(kde[rows].mean()), protocol, coverage)

    return {**on(slice(None)), "subsets": {name: on(rows) if rows.any() else {"targets": 0} for name, rows in subsets.items()}}


def sample_scores(scores: Mapping[str, Any]) -> dict[str, Any]:
    """The metrics of a method's samples alone (best-of-K, KDE NLL, calibration, targets), also per subset."""
    kept = {key: value for key, value in scores.items() if key == "targets" or key.startswith(("minADE", "minFDE", "kde_nll", "coverage"))}
    if "subsets" in scores:
        kept["subsets"] = {name: sample_scores(subset) for name, subset in scores["subsets"].items()}
    return kept


@dataclass
class ModelContext:
    """What the potential-field methods need: the fold's trained models (``stagewise`` and each
    fine-tuned variant, by ``METHODS[method].model``) and its labelled test targets."""

    networks: Mapping[str, FoldNetworks]
    dataset: TargetDataset
    world_to_cell: np.ndarray  # (N, 3, 3)
    batch_size: int
    steps: int | None = None  # score only the first steps of the networks' rollout (a transfer to a shorter pred_len)
    _inputs: list[tuple[dict[str, torch.Tensor], Potentials]] | None = None

    def inputs(self) -> list[tuple[dict[str, torch.Tensor], Potentials]]:
        """Every batch of the targets, in table order, as network inputs, with its P̂_X and P̂_I: read
        and computed once for all the methods (κ and φ are the same networks in every model)."""
        if self._inputs is None:
            loader = DataLoader(self.dataset, batch_size=self.batch_size, shuffle=False, collate_fn=lambda b: b)
            any_model = next(iter(self.networks.values()))
            batches = [model_inputs(batch) for batch in loader]
            self._inputs = [(batch, any_model.potentials(batch)) for batch in batches]
        return self._inputs


def potential_field_predictions(
    context: ModelContext, methods: Mapping[str, Mapping[str, Mapping[str, Any]]], k: int, seed: int
) -> dict[str, tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]]]]:  # fmt: skip
    """Per potential-field method of one model (name -> its samplers: name -> a ``conf/sampler``
    config): the single prediction (N, T, 2) of every target in world meters, and per sampler its K
    futures and density draws (N, K, T, 2), world meters. Every network runs once per batch for all
    the methods; each (method, sampler) has its own generator seeded with ``seed``, so the same config
    gives the same samples under any name and beside any other method."""
    models = {METHODS[method].model for method in methods}
    if len(models) != 1:
        raise ValueError(f"methods of one model at a time, got {sorted(models)}")
    networks = context.networks[models.pop()]
    switches = [(METHODS[method].environment, METHODS[method].social) for method in methods]
    generators = {method: {name: torch.Generator().manual_seed(seed) for name in samplers} for method, samplers in methods.items()}
    singles: dict[str, list[np.ndarray]] = {method: [] for method in methods}
    sampled = {method: {name: ([], []) for name in samplers} for method, samplers in methods.items()}
    for batch, potentials in context.inputs():
        for method, fields in zip(methods, networks.switched_fields(batch, switches, potentials), strict=True):
            start, steps = batch["past_cells"][:, -1], fields.speed_mean.shape[1]
            noises = {name: draw_noise(cfg, len(start), k, steps, generators[method][name]) for name, cfg in methods[method].items()}
            single, drawn = predict_fields(fields, start, k, methods[method], noises)
            singles[method].append(single)
            for name, (futures, density) in drawn.items():
                sampled[method][name][0].append(futures)
                sampled[method][name][1].append(density)
    world = lambda parts: to_world(np.concatenate(parts)[..., : context.steps, :], context.world_to_cell)  # noqa: E731
    return {method: (world(singles[method]), {name: (world(f), world(d)) for name, (f, d) in sampled[method].items()}) for method in methods}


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

    def evaluated(*predictions: np.ndarray | None) -> list[np.ndarray | None]:
        return [None if p is None else to_eval_coordinates(p, targets.scene, image_from_world, protocol.scale) for p in predictions]

    def collisions(judged: np.ndarray) -> dict[str, np.ndarray]:  # per radius, (N,) or (N, K): subsets take their rows' mean
        within = collided_within(judged, targets.members, targets.member_future_xy, targets.member_future_present, list(radii.values()))
        return dict(zip(radii, within, strict=True))

    for name in cfg["methods"]:
        if name not in BASELINES and name not in METHODS:
            raise InputError("eval.methods", f"unknown method {name!r} (known: {', '.join(KNOWN_METHODS)})")
        if name in METHODS and context is None:
            raise InputError("eval.methods", f"method {name!r} needs the fold's trained networks")

    def samplers_of(name: str) -> dict[str, Mapping[str, Any]]:
        # Every potential-field method samples with the headline sampler; pf also with each compared one
        # (pf:<name>). A compared sampler configured as the headline draws the same samples: its row is
        # the headline's sample metrics, not drawn again. The stage-wise networks learn no modes: under the
        # modes sampler pf_stagewise is a single prediction only (no best-of-K, likelihood or coverage).
        compared = {f"{name}:{key}": value for key, value in cfg["samplers"].items()} if name == "pf" else {}
        chosen = {name: cfg["sampler"]} | {key: value for key, value in compared.items() if value != cfg["sampler"]}
        return {key: value for key, value in chosen.items() if METHODS[name].model != STAGEWISE or value["name"] != "modes"}

    results: dict[str, dict[str, Any]] = {}
    predicted: dict[str, tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]]]] = {}
    for name in cfg["methods"]:
        if name in BASELINES:
            single, samples = BASELINES[name](observed, truth.shape[1], cfg, seed)
            results[name] = scores_with_subsets(truth, *evaluated(single, samples), collisions(single if single is not None else samples), subsets, protocol)
            if name == "cvm_s":  # cvm_s:<sampler>: CVM-S with each compared sampler's heading noise (iid: cvm_s itself)
                for key, sampler in cfg["samplers"].items():
                    if sampler["name"] == "iid":
                        results[f"cvm_s:{key}"] = sample_scores(results[name])
                    elif sampler["name"] in baselines.CVM_S_SAMPLERS:
                        drawn = cvm_s_samples(observed, truth.shape[1], cfg, seed, sampler)
                        results[f"cvm_s:{key}"] = sample_scores(scores_with_subsets(truth, None, *evaluated(drawn), collisions(drawn), subsets, protocol))
            continue
        if name not in predicted:  # every method of this model at once: the networks run once per batch for all
            group = [m for m in cfg["methods"] if m in METHODS and METHODS[m].model == METHODS[name].model]
            predicted |= potential_field_predictions(context, {m: samplers_of(m) for m in group}, int(cfg["k_samples"]), seed)
        single, drawn = predicted.pop(name)
        if name not in drawn:  # no samples under this sampler (pf_stagewise under modes): the single prediction's rows only
            results[name] = scores_with_subsets(truth, *evaluated(single), None, collisions(single), subsets, protocol)
        for key, (samples, density) in drawn.items():  # a compared sampler's row: its samples' errors, likelihood and calibration
            eval_single, eval_samples, eval_density = evaluated(single if key == name else None, samples, density)
            hits = collisions(single) if key == name else {}
            results[key] = scores_with_subsets(truth, eval_single, eval_samples, hits, subsets, protocol, eval_density)
        compared = [f"{name}:{key}" for key in cfg["samplers"]] if name == "pf" else []  # in the order of cfg["samplers"]
        results |= {key: results.pop(key) if key in drawn else sample_scores(results[name]) for key in compared}
    return results


def evaluated_methods(methods: list[str], variants: list[str]) -> list[str]:
    """``eval.methods`` without the potential-field methods of fine-tuned variants this run did not
    train (``ablation.variants``: e.g. only ``pf_inertial`` under ``-S ablation=inertial``)."""
    return [m for m in methods if m not in METHODS or METHODS[m].model in (STAGEWISE, *variants)]


def model_context(
    models_dir: Path, fields_dir: Path, patches_dir: Path, neighbours_dir: Path, files: list[str], params: Mapping[str, Any], dataset: str,
    max_targets: int | None = None, models: tuple[str, ...] = (STAGEWISE, "full"), model_dataset: str | None = None,
    owner: Owner | None = None,
) -> ModelContext:
    """Load the fold's ``models`` (``stagewise`` and fine-tuned variants) and the labelled targets of
    ``files`` (the evaluated split's files; all of them, or a sample of ``max_targets`` drawn with seed 0 and kept
    in file order, for diagnostics). ``model_dataset``: the dataset the networks were trained on, when
    it is not ``dataset`` (a transfer: its steps and patch geometry build them; the first
    ``windows.<dataset>.pred_len`` predicted steps are scored); ``owner``: the (benchmark, fold) whose
    networks they must be (None: the one their ``env.ckpt`` names)."""
    windows = params["windows"][model_dataset or dataset]
    geometry = geometry_of(params["fields"][model_dataset or dataset])
    networks = {model: FoldNetworks.load(models_dir, params["model"], geometry.hw, int(windows["obs_len"]), int(windows["pred_len"]), model=model,
                                     owner=owner) for model in models}  # fmt: skip
    index = read_stage_table(fields_dir / "index.parquet", INDEX_SCHEMA).to_pandas()
    rows = index[index.source_file.isin(files)].reset_index(drop=True)
    if max_targets is not None and max_targets < len(rows):
        rows = rows.iloc[np.sort(np.random.default_rng(0).choice(len(rows), max_targets, replace=False))].reset_index(drop=True)
    data = TargetDataset(rows, fields_dir, patches_dir, with_image=True, neighbours_dir=neighbours_dir)
    labelled = index.shard.value_counts()  # the rows of each shard
    world_to_cell = np.concatenate([np.asarray(load_array(fields_dir / shard, "world_to_cell", int(labelled[shard])))[group.offset.to_numpy()]
                                    for shard, group in rows.groupby("shard", sort=False)])  # fmt: skip
    return ModelContext(networks, data, world_to_cell, int(params["eval"]["batch_size"]), int(params["windows"][dataset]["pred_len"]))


def reported_split(params: Mapping[str, Any], benchmark: str) -> str:
    """The split a benchmark reports its results on (``eval.benchmarks.<benchmark>.split``)."""
    return str(params["eval"]["benchmarks"][benchmark]["split"])


def split_files(splits_path: Path, fold: str, split: str, held_out_val: list[str]) -> list[str]:
    """The source files of a fold's ``split``: ``val`` is the validation set training selects its
    checkpoints on (``fold_files``: SDD TrajNet's ``train.held_out_val`` videos), any other split a
    list of the split file (``test``)."""
    if split == "val":
        return fold_files(splits_path, fold, held_out_val)["val"]
    splits = read_split_file(splits_path)
    if fold not in splits:
        raise InputError(splits_path, f"unknown fold {fold!r} (known: {', '.join(sorted(splits))})")
    if split not in splits[fold]:
        raise InputError(splits_path, f"fold {fold!r} has no {split!r} split (has: {', '.join(sorted(splits[fold]))})")
    return splits[fold][split]


def evaluate_split(
    *, benchmark: str, fold: str, dataset: str, split: str, params: Mapping[str, Any], data_root: Path, models_dir: Path,
    model_dataset: str | None = None, methods: list[str] | None = None, samplers: Mapping[str, Any] | None = None,
    owner: Owner | None = None,
) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Every method of ``params["eval"]["methods"]`` (or ``methods``) on the fold's ``split`` (``val``
    for tuning, ``reported_split(params, benchmark)`` for the reported results; ``split_files``), pf also
    with every sampler of ``params["samplers"]`` (or ``samplers``). ``models_dir`` holds networks
    trained on ``model_dataset`` (default: ``dataset``, the fold's own), of ``owner`` (``model_context``)."""
    splits_path = data_root / "trajectories" / f"{dataset}_splits.json"
    files = split_files(splits_path, fold, split, list(params["train"]["held_out_val"].get(dataset, [])))
    return evaluate_files(benchmark=benchmark, dataset=dataset, files=files, params=params, data_root=data_root, models_dir=models_dir,
                          model_dataset=model_dataset, methods=methods, samplers=samplers, owner=owner)  # fmt: skip


def evaluate_files(
    *, benchmark: str, dataset: str, files: list[str], params: Mapping[str, Any], data_root: Path, models_dir: Path,
    model_dataset: str | None = None, methods: list[str] | None = None, samplers: Mapping[str, Any] | None = None,
    owner: Owner | None = None,
) -> dict[str, dict[str, Any]]:  # fmt: skip
    """`evaluate_split` on the targets of ``files``, read from ``data_root``'s windows, fields, patches
    and neighbours of ``dataset`` (the stored ones, or time-scaled copies: `samples.time_scaled`)."""
    eval_cfg, windows_cfg = params["eval"], params["windows"][dataset]
    bench_cfg = eval_cfg["benchmarks"][benchmark]
    obs_len = int(windows_cfg["obs_len"])
    seconds_per_step = float(params["data"][dataset]["seconds_per_step"])
    windows_path = data_root / "windows" / f"{dataset}.parquet"
    targets = load_fold_targets(windows_path, files, obs_len, obs_len + int(windows_cfg["pred_len"]), seconds_per_step)
    if not len(targets.xy):
        raise InputError(windows_path, f"no target in the files {files} ({target_keys(dataset)})")
    image_from_world = None
    if bench_cfg["coordinates"] == "uv":
        data_cfg = params["data"][dataset]
        image_from_world = {scene: np.linalg.inv(scene_view(dataset, data_cfg, files[0], scene)[1]) for scene in np.unique(targets.scene)}
    methods = evaluated_methods(list(eval_cfg["methods"] if methods is None else methods), list(params["ablation"]["variants"]))
    context = None
    if any(m in METHODS for m in methods):
        models = tuple(dict.fromkeys(METHODS[m].model for m in methods if m in METHODS))
        for model in models:
            if model != STAGEWISE:
                readable_file(finetuned_path(models_dir, model), f"the fine-tuned {model!r} model is missing (run stage finetune)")
        context = model_context(models_dir, *(data_root / part / dataset for part in ("fields", "patches", "neighbours")), files, params, dataset,
                                models=models, model_dataset=model_dataset, owner=owner)  # fmt: skip
        if len(context.dataset) != len(targets.xy):
            raise InputError(data_root / "fields" / dataset, "labelled targets do not match the windows' targets")
    protocol = Protocol.of(eval_cfg, dataset, seconds_per_step)
    cfg = {**eval_cfg, "methods": methods, "sampler": params["sampler"], "samplers": params["samplers"] if samplers is None else samplers}
    return evaluate_fold(targets, obs_len, cfg, int(eval_cfg["seed"]), image_from_world, context, protocol)


def metrics_path(benchmark: str, fold: str) -> Path:
    """Where stage ``evaluate@<fold>`` writes the fold's metrics (a DVC metrics file)."""
    return Path(f"metrics/{benchmark}/{fold}.json")


def evaluate_stage(
    *, benchmark: str, fold: str, dataset: str, params: Mapping[str, Any], data_root: Path, models_dir: Path, out_path: Path,
) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Evaluate all methods on a fold's split, write ``out_path`` and log one MLflow run per method."""
    results = evaluate_split(benchmark=benchmark, fold=fold, dataset=dataset, split=reported_split(params, benchmark), params=params,
                             data_root=data_root, models_dir=models_dir, owner=(benchmark, fold))  # fmt: skip
    write_json(results, out_path)
    eval_cfg = params["eval"]
    for method, values in results.items():
        logged = evaluation_metrics(values)  # MLflow names: test/<key>, no '@'
        log_run(
            experiment=EVALUATE_EXPERIMENT,
            run_name=f"{benchmark}/{fold}/{method}",
            tags={"benchmark": benchmark, "fold": fold, "method": method, "dataset": dataset,
                  HASH_TAG: metrics_hash(benchmark, fold, method, logged)},  # the dashboard's runs of the same metrics carry it too
            params={"eval": eval_cfg, "windows": params["windows"][dataset], "split": reported_split(params, benchmark)},
            metrics=logged,
        )
    return results
