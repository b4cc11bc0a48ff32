"""``reports/fields.json`` as tables (``reports/fields.md``) and as MLflow metrics (stage ``fields_report``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from potential_field.errors import InputError
from potential_field.paths import read_stage_json
from potential_field.tracking import (
    EVALUATE_EXPERIMENT, HASH_TAG, evaluation_metrics, log_finished_run, metrics_hash, run_tags, tracking_uri, use_experiment,
)  # fmt: skip

FIELDS_PREFIX = "fields/"  # the measures' MLflow names on an evaluate run: fields/<path of the key>
Row = tuple[str, str, Callable[[Mapping[str, Any]], float | None], str]  # label, reference or nominal, value, format


def scalar_metrics(measures: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    """Every number of a scene's measures, keyed by its path (``angular_error_median_deg/O``); lists
    (the per-bin and per-step curves) and missing values (None) are left out. MLflow names."""
    out: dict[str, float] = {}
    for key, value in measures.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out |= scalar_metrics(value, f"{name}/")
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out[name] = float(value)
    return out


def _get(*path: str) -> Callable[[Mapping[str, Any]], float | None]:
    def read(measures: Mapping[str, Any]) -> float | None:
        node: Any = measures
        for part in path:
            node = node.get(part) if isinstance(node, Mapping) else None
        return node

    return read


def _force_near(measures: Mapping[str, Any], within_m: float = 1.0) -> float | None:
    """Mean |F| over the steps whose nearest neighbour is closer than ``within_m``."""
    force = measures["force"]
    bins = int(round(within_m / force["bin_m"]))
    pairs = [(m, c) for m, c in zip(force["mean_by_distance_m"][:bins], force["steps_by_distance"][:bins], strict=True) if m is not None]
    steps = sum(c for _, c in pairs)
    return sum(m * c for m, c in pairs) / steps if steps else None


ROWS: list[Row] = [
    ("targets", "", _get("targets"), "d"),
    ("κ: masked MSE of P̂_I on the test scene's crossing pieces", "", _get("environment", "mse", "kappa"), "3f"),
    ("  flat field (0)", "reference", _get("environment", "mse", "flat"), "3f"),
    ("  training scenes' mean field", "reference", _get("environment", "mse", "train_mean"), "3f"),
    ("κ: walkability AUC, −∂P̂_I/∂col (headline)", "0.5", _get("environment", "walkability_auc", "descent"), "3f"),
    ("  walkability AUC, magnitude of P̂_I", "0.5", _get("environment", "walkability_auc", "abs"), "3f"),
    ("  training scenes' mean field, −∂P/∂col", "reference", _get("environment", "walkability_auc", "train_mean_descent"), "3f"),
    ("φ: masked MSE of P̂_X on the full-sample field", "", _get("inertial", "mse", "phi"), "3f"),
    ("  constant-velocity field", "reference", _get("inertial", "mse", "cvm"), "3f"),
    *((f"angular error median, {name} (°)", "" if name != "cvm" else "reference", _get("angular_error_median_deg", name), "1f")
      for name in ("O_I", "O_X", "O", "cvm")),
    ("steps at least fields_report.walking_step_m long (walking)", "", _get("walking_steps"), "d"),
    *((f"angular error median, walking steps only, {name} (°)", "" if name != "cvm" else "reference",
       _get("angular_error_median_deg_walking", name), "1f") for name in ("O_I", "O_X", "O", "cvm")),
    *((f"angular error 90th percentile, {name} (°)", "" if name != "cvm" else "reference", _get("angular_error_p90_deg", name), "1f")
      for name in ("O_I", "O_X", "O", "cvm")),
    ("O closer to the truth than O_X", "share of steps", _get("fused_closer_than", "O_X"), "%"),
    ("O closer to the truth than O_I", "share of steps", _get("fused_closer_than", "O_I"), "%"),
    *((f"true angle within {k}σ of {name}", f"{nominal}", _get("angle_coverage", name, f"{k}sigma"), "%")
      for name in ("O_I", "O_X", "O") for k, nominal in ((1, "68.3 %"), (2, "95.4 %"))),
    ("true speed within 1σ of ψ", "68.3 %", _get("speed_coverage_1sigma"), "%"),
    ("true speed within 2σ of ψ", "95.4 %", _get("speed_coverage_2sigma"), "%"),
    ("Y (χ's weight of O_X): mean at the true steps", "", _get("fusion_weight_mean"), "3f"),
    ("Y: Spearman ρ with the agent's net turn", "< 0: the scene where agents turn", _get("fusion_weight_turn_spearman"), "+3f"),
    ("F: mean magnitude along the true path, nearest neighbour < 1 m (m/step)", "", _force_near, "4f"),
    ("F: mean magnitude along the true path, with neighbours (m/step)", "", _get("force", "with_neighbours_mean_m"), "4f"),
    ("F: largest magnitude on targets without neighbours (m/step)", "0", _get("force", "without_neighbours", "max_m"), "4f"),
]  # fmt: skip
HEADLINE = ("walkability_auc", "angular_error_median_deg")  # the README's row: keys of every scene entry


def _format(value: float | None, style: str) -> str:
    if value is None:
        return "–"
    if style == "d":
        return f"{int(value):,}"
    if style == "%":
        return f"{100 * value:.1f} %"
    return format(value, f",.{style[-2]}f" if not style.startswith("+") else f"+.{style[-2]}f")


def fields_markdown(report: Mapping[str, Mapping[str, Mapping[str, Any]]], commands: str) -> str:
    """One table per benchmark: a row per measure, a column per scene (evaluation), the reference beside
    it; ETH/UCY also with the mean over its scenes."""
    lines = [
        "# The intermediate fields, measured on the test scenes", "",
        "Every measure is computed on the fold's test files with the networks evaluation runs for `pf` (stage",
        "`fields_report`; definitions in `src/potential_field/evaluation/fields_report.py`). Angles are in degrees,",
        "squared errors in potential units² (labels in [−1, 1]), forces in meters per predicted step. Nothing here",
        "feeds back into training or model selection.", "", commands, "",
    ]  # fmt: skip
    for benchmark, scenes in report.items():
        names = list(scenes)
        with_mean = len(names) > 1 and benchmark == "eth_ucy"
        header = ["measure", "reference", *names, *(["mean"] if with_mean else [])]
        lines += [f"## {benchmark}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for label, reference, read, style in ROWS:
            values = [read(scenes[name]) for name in names]
            if with_mean:  # the scenes' mean; the targets' total
                known = [v for v in values if v is not None]
                total = sum(known) if len(known) == len(values) else None
                values.append(total if total is None or style == "d" else total / len(values))
            lines.append("| " + " | ".join([label, reference, *(_format(v, style) for v in values)]) + " |")
        lines.append("")
    return "\n".join(lines)


def log_field_metrics(benchmark: str, fold: str, dataset: str, pf_metrics: Mapping[str, float], field_metrics: Mapping[str, float],
                      only_missing: bool = False) -> str:  # fmt: skip
    """Add ``field_metrics`` (``fields/<key>``) to the ``evaluate`` run of ``pf`` on the fold whose
    ``test/...`` metrics are ``pf_metrics`` (``tracking.evaluation_metrics``; found by their content
    hash); where the database holds no such run (a fresh clone: DVC skipped the evaluation), the run is
    logged first from ``pf_metrics``, tagged ``source: fields_report``. ``only_missing``: leave a run
    that already has field metrics as it is. Returns the run's id."""
    import time

    from mlflow import MlflowClient
    from mlflow.entities import Metric

    content = metrics_hash(benchmark, fold, "pf", pf_metrics)
    experiment_id = use_experiment(EVALUATE_EXPERIMENT)
    client = MlflowClient(tracking_uri())
    found = client.search_runs([experiment_id], filter_string=f"tags.{HASH_TAG} = '{content}' and attributes.status = 'FINISHED'",
                               order_by=["attributes.start_time DESC"], max_results=1)  # fmt: skip
    if found:
        run_id = found[0].info.run_id
        if only_missing and any(key.startswith(FIELDS_PREFIX) for key in found[0].data.metrics):
            return run_id
    else:
        tags = run_tags(benchmark=benchmark, fold=fold, method="pf", dataset=dataset, source="fields_report")
        run_id = log_finished_run(client, experiment_id, f"{benchmark}/{fold}/pf", tags, pf_metrics, content)
    now = int(time.time() * 1000)
    client.log_batch(run_id, metrics=[Metric(f"{FIELDS_PREFIX}{key}", float(value), now, 0) for key, value in field_metrics.items()])
    return run_id


def log_fields_report(report: Mapping[str, Mapping[str, Any]], params: Mapping[str, Any], metrics_root: Path) -> list[str]:
    """Each scene's measures as ``fields/...`` metrics of the fold's ``pf`` evaluate run (``metrics_root``:
    the folder of ``evaluate``'s ``<benchmark>/<fold>.json``); the run ids."""
    ids = []
    for benchmark, scenes in report.items():
        for fold, measures in scenes.items():
            path = metrics_root / benchmark / f"{fold}.json"
            values = read_stage_json(path, f"the evaluation of fold {fold!r} is missing")
            if "pf" not in values:
                raise InputError(path, f"no `pf` metrics to attach the field measures of fold {fold!r} to")
            dataset = params["evaluations"][fold]["dataset"]
            ids.append(log_field_metrics(benchmark, fold, dataset, evaluation_metrics(values["pf"]), scalar_metrics(measures)))
    return ids
