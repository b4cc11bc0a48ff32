"""Per-fold metrics -> paper-style tables (stage ``report``)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from potential_field.data.atomic import atomic_paths, disk_full_as_output_error, json_text
from potential_field.evaluation import paper_results
from potential_field.paths import read_stage_json, stage_file_error

Scores = dict[str, dict[str, dict[str, Any]]]  # method -> scene -> metric -> value (and "subsets" -> subset -> metric -> value)
SUBSETS = ("near_2m", "approaching")  # the interaction subsets of evaluation.subsets, in report order
COLLISIONS = ("collision_rate", "collision_rate_group")


@dataclass(frozen=True)
class ReportSettings:
    """The config values the reports' text states, read from params by the stage (never typed in)."""

    collision_radius_m: float  # eval.collision_radius_m
    group_collision_radius_m: float  # eval.group_collision_radius_m
    subsets: Mapping[str, float]  # eval.subsets (the thresholds evaluation.subsets.SubsetRules reads)
    sdd_test_fraction: float  # data.<the paper fold's dataset>.split.test_fraction
    sdd_videos: int | None = None  # the videos of the paper fold's split (data/trajectories/sdd_raw_splits.json), None if not ingested
    calibrated_sampler: str | None = None  # calibrated_sampler: the key of samplers chosen for calibration, None: not named

    @property
    def radii(self) -> tuple[str, str]:
        """The two collision radii as the text writes them ("0.2 m", "0.5 m")."""
        return f"{self.collision_radius_m:g} m", f"{self.group_collision_radius_m:g} m"

    @property
    def collision_caption(self) -> str:
        return "collision rate at {}/{}".format(*self.radii)

    @property
    def collision_headers(self) -> tuple[str, str]:
        return tuple(f"collision {radius}" for radius in self.radii)  # type: ignore[return-value]

    @property
    def sdd_split_ratio(self) -> str:
        """The paper protocol's train:test split by video, e.g. "4:1" for a test fraction of 0.2."""
        return f"{(1 - self.sdd_test_fraction) / self.sdd_test_fraction:g}:1"

    def subset_descriptions(self) -> dict[str, str]:
        """Each interaction subset in words, with its thresholds."""
        rules = self.subsets
        return {
            "near_2m": f"a neighbour within {rules['near_radius_m']:g} m (`eval.subsets.near_radius_m`) at the last observed step",
            "approaching": f"a neighbour at least {rules['approach_min_distance_m']:g} m away, closing in faster than {rules['closing_speed_mps']:g} m/s, "
            f"whose constant-velocity path comes within {rules['approach_radius_m']:g} m of the target's within the prediction's horizon (`eval.subsets`)",
        }


def check_metrics(path: Path, metrics: Mapping[str, Any]) -> None:
    """A metrics file (method -> metric -> number, ``subsets`` one level deeper) holds finite numbers only:
    text, a boolean (``true`` was printed as 1.00), NaN or a method that is no mapping is refused, naming
    the file, the key and the stage that writes it."""

    def walk(value: Any, key: str) -> None:
        if isinstance(value, Mapping):
            for name, inner in value.items():
                walk(inner, f"{key}.{name}")
        elif isinstance(value, bool) or not isinstance(value, (int, float)) or value != value or value in (float("inf"), float("-inf")):
            raise stage_file_error(path, f"{key} is {json.dumps(value)[:40]}, not a finite number: a damaged metrics file")

    for method, values in metrics.items():
        if not isinstance(values, Mapping):
            raise stage_file_error(path, f"{method} is {json.dumps(values)[:40]}, not a mapping of metrics: a damaged metrics file")
        walk(values, method)


def collect(metric_files: Mapping[str, Path]) -> Scores:
    """Fold name -> metrics file (method -> metric) into method -> fold -> metric."""
    scores: Scores = {}
    for fold, path in metric_files.items():
        metrics = read_stage_json(path)
        check_metrics(path, metrics)
        for method, values in metrics.items():
            scores.setdefault(method, {})[fold] = values
    return scores


def mean_of(entries: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Each metric every entry has, averaged (``targets`` summed); ``subsets`` likewise per subset that
    every entry has."""
    mean: dict[str, Any] = {}
    for key in entries[0]:
        if all(key in entry for entry in entries):
            values = [entry[key] for entry in entries]
            if key == "subsets":
                mean[key] = {name: mean_of([v[name] for v in values]) for name in values[0] if all(name in v for v in values)}
            else:
                mean[key] = sum(values) if key == "targets" else round(sum(values) / len(values), 6)
    return mean


def add_mean(scores: Scores, scenes: Sequence[str]) -> Scores:
    """Add a ``mean`` entry: each metric averaged over the scenes (target counts summed), also per
    interaction subset.

    A metric enters the mean only when every scene has it, so the mean is always over all scenes.
    """
    result: Scores = {}
    for method, per_scene in scores.items():
        present = [per_scene[s] for s in scenes if s in per_scene]
        mean = mean_of(present) if len(present) == len(scenes) else {}
        result[method] = {**{s: per_scene[s] for s in scenes if s in per_scene}, **({"mean": mean} if mean else {})}
    return result


def subset_scores(scores: Scores, subset: str) -> Scores:
    """method -> scene -> the metrics on one interaction subset's targets."""
    return {method: {scene: values.get("subsets", {}).get(subset, {}) for scene, values in per_scene.items()} for method, per_scene in scores.items()}


def methods_only(scores: Scores) -> Scores:
    """The methods' rows, without the sampler comparison rows ``pf:<sampler>`` (their own tables)."""
    return {method: values for method, values in scores.items() if ":" not in method}


def sampler_rows(scores: Scores) -> Scores:
    """``pf`` (the headline sampler), ``pf:<sampler>`` for each compared sampler, ``cvm_s`` (the sampled
    baseline) and ``cvm_s:<sampler>`` (its heading noise drawn by a compared sampler)."""
    return {method: values for method, values in scores.items() if method.startswith(("pf:", "cvm_s:")) or method in ("pf", "cvm_s")}


SAMPLER_KEYS = ("kde_nll", "coverage_50", "coverage_90")


def sampler_label(cfg: Mapping[str, Any]) -> str:
    """A sampler's name with the setting that tells it from its conf/sampler default, as the reports write it."""
    if cfg["name"] == "qmc":
        return f"`qmc` at temperature {float(cfg['temperature']):g}"
    return f"`modes` at spread {float(cfg['spread']):g}" if cfg["name"] == "modes" else f"`{cfg['name']}`"


def sampler_intro(headline: str, k: int, calibrated: str | None = None) -> list[str]:
    """What the sampler tables show (``prediction.samplers``, ``conf/sampler``); ``headline`` is the
    label of ``pf``'s sampler (``sampler_label``), ``calibrated`` the key of samplers chosen for calibration."""
    calibration = ([f"`pf:{calibrated}` is the sampler chosen for calibration (`calibrated_sampler`: coverage_50 and coverage_90",
                    "nearest 0.50 and 0.90 on the validation files)."] if calibrated else [])  # fmt: skip
    return [
        f"The K = {k} samples of method `pf` drawn by each sampler of `samplers` (conf/sampler/) from the same",
        f"fields (`pf:<sampler>`); `pf` is the best-of-K sampler (`sampler`: {headline}, chosen for minADE/minFDE on the",
        "validation files, docs/experiments.md), that of every potential-field method.",
        *calibration,
        "`iid`: one heading and one speed",
        "draw per sample (the paper's); `qmc`: the same distribution from scrambled Sobol points shifted per agent,",
        "both noises times a temperature (1: the model's distribution);",
        "`profile`: `qmc` over four dimensions, a turn rate and a speed tilt added to the heading and speed;",
        "`mixture`: each sample follows O, O_X or O_I (by χ's weight) with an AR(1) heading walk; `endpoint`:",
        "candidates of the `profile` construction reduced to K by k-means on their endpoints; `modes`: the model's M",
        "learned modes (`model.modes.count`, fine-tuned winner-takes-all), sample j at mode j mod M, so with spread 0",
        "and M = K the K modes themselves (the stage-wise networks learn none: under it `pf_stagewise` has no samples). KDE NLL as above;",
        "`coverage_50`/`coverage_90`: the share of true positions inside the samples' 50 %/90 % highest-density",
        "regions (a calibrated model: 0.50/0.90) at the prediction's last step. For `endpoint` both are measured on",
        "its first K candidates, unreduced, so that the reduction cannot flatter them. `cvm_s:<sampler>`: CVM-S with its one heading angle per sample",
        "drawn by that sampler (`iid`, `qmc` with its temperature; `cvm_s:iid` is `cvm_s`): `cvm_s` − `cvm_s:qmc` is what the sampler",
        "alone gains, without the fields.",
    ]


def _format(key: str, value: float) -> str:
    return f"{100 * value:.1f}%" if key in COLLISIONS else f"{value:.2f}"


def _cell(values: Mapping[str, float], keys: Sequence[str], best: Mapping[str, float]) -> str:
    if not any(key in values for key in keys):
        return "–"
    parts = []
    for key in keys:
        if key not in values:
            parts.append("–")
            continue
        text = _format(key, values[key])
        parts.append(f"**{text}**" if key in best and text == _format(key, best[key]) else text)
    return "/".join(parts)


def markdown_table(
    ours: Scores, reference: Scores, columns: Sequence[str], keys: Sequence[str], unit: str, label: str | None = None,
    bold: Sequence[str] | None = None,
) -> list[str]:  # fmt: skip
    """One row per method, one column per scene: ``keys`` joined by ``/`` (e.g. ADE/FDE), the lowest per
    column bold (of the ``bold`` keys, default all: a calibration share is best near its level, not
    lowest); the header names them as ``label`` (default the keys)."""
    rows = {**{name: reference[name] for name in reference}, **ours}
    best: dict[str, dict[str, float]] = {}
    for column in columns:
        for key in keys if bold is None else bold:
            values = [r[column][key] for r in rows.values() if column in r and key in r[column]]
            if values:
                best.setdefault(column, {})[key] = min(values)
    lines = [
        f"| method ({label or '/'.join(keys)}, {unit}) | " + " | ".join(columns) + " |",
        "|---|" + "---|" * len(columns),
    ]
    for name, per_column in rows.items():
        cells = [_cell(per_column.get(c, {}), keys, best.get(c, {})) for c in columns]
        if all(cell == "–" for cell in cells):
            continue
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


METHOD_LEGEND = (
    "Methods: `linear` least-squares line, `cvm` constant velocity, `cvm_s` CVM with sampled heading; "
    "`pf` the full potential-field model (ours, fine-tuned end to end), `pf_stagewise` the same networks "
    "before fine-tuning (no learned modes: no samples under the `modes` sampler); `pf_no_social` (no social force) and `pf_inertial` (the inertial field alone: no "
    "environment, no social force) are fine-tuned models of their own; `pf_switch_no_social` and "
    "`pf_switch_inertial` switch those parts off in the fine-tuned `pf` without retraining."
)


def subset_counts(scores: Scores, subset: str, columns: Sequence[str]) -> str:
    """``eth 47 (26 %), ...``: a subset's targets per scene (``mean``: all scenes) and their share of the
    scene's targets (the same for every method: the first method's)."""
    first_method = next(iter(scores.values()), {})
    parts = []
    for column in columns:
        entry = first_method.get(column, {})
        count = entry.get("subsets", {}).get(subset, {}).get("targets")
        if count is not None and entry.get("targets"):
            parts.append(f"{'all scenes' if column == 'mean' else column} {count} ({100 * count / entry['targets']:.0f} %)")
    return ", ".join(parts) or "none (no fold evaluated)"


def subset_intro(unit: str, horizon: str, settings: ReportSettings) -> list[str]:
    """What the interaction subsets are (the defaults of ``eval.subsets``)."""
    return [
        "The same metrics on the targets that interact, picked from observed data only. A neighbour is another",
        "agent of the target's window present at the last observed step (for velocities also at the step before;",
        "velocity = the last observed step's displacement). Subsets (the defaults of `eval.subsets`):",
        "",
        *(f"- `{name}`: {text}." for name, text in settings.subset_descriptions().items()),
        "",
        "The horizon: {}. Errors in {}; collision rates at {} and {} as above.".format(horizon, unit, *settings.radii),
    ]


def eth_ucy_markdown(all_scores: Scores, k: int, headline: str, settings: ReportSettings) -> str:
    """The ETH/UCY leave-one-out report: single prediction and best-of-K tables, paper rows beside ours,
    collisions and KDE NLL, the samplers compared (``headline``: the sampler of ``pf``), and the
    same per interaction subset."""
    scores, samplers = methods_only(all_scores), sampler_rows(all_scores)
    columns = [*paper_results.ETH_UCY_SCENES, "mean"]
    first_method = next(iter(scores.values()), {})
    counts = ", ".join(f"{s} {first_method[s]['targets']}" for s in paper_results.ETH_UCY_SCENES if s in first_method) or "none (no fold evaluated)"
    subsets: list[str] = []
    for name in SUBSETS:
        on_subset = subset_scores(scores, name)
        subsets += [
            "",
            f"### `{name}`",
            "",
            f"Targets: {subset_counts(scores, name, columns)}.",
            "",
            *markdown_table(on_subset, {}, columns, ("ADE", "FDE"), "m"),
            "",
            *markdown_table(on_subset, {}, columns, (f"minADE_{k}", f"minFDE_{k}"), "m"),
            "",
            *markdown_table(on_subset, {}, columns, COLLISIONS, "–", settings.collision_caption),
        ]
    return "\n".join(
        [
            "# ETH/UCY leave-one-out (Social-GAN splits, 8 observed + 12 predicted steps at 0.4 s)",
            "",
            "Errors in meters on each held-out scene's test files, averaged over target agents;",
            "`mean` is the average of the five scenes. Paper rows are the published numbers (Su et al.,",
            "ECCV 2020); the other rows come from `dvc repro` of this repository. Best per column in bold.",
            "",
            "## Single prediction",
            "",
            *markdown_table(scores, paper_results.ETH_UCY, columns, ("ADE", "FDE"), "m"),
            "",
            f"## Best of K = {k}",
            "",
            *markdown_table(scores, paper_results.ETH_UCY, columns, (f"minADE_{k}", f"minFDE_{k}"), "m"),
            "",
            "## Beyond ADE/FDE",
            "",
            "Collision rates (share of predicted targets within a radius of another agent's true position at the",
            "same step: {}, `eval.collision_radius_m`, and {}, `eval.group_collision_radius_m`, for people".format(*settings.radii),
            f"walking in groups; for samplers the mean over the K = {k} samples) and KDE negative log-likelihood of",
            "the ground truth under the K samples (Trajectron++'s metric, meters; samplers only).",
            "",
            *markdown_table(scores, {}, columns, (*COLLISIONS, "kde_nll"), "–", f"{settings.collision_caption}/KDE NLL"),
            "",
            f"Target agents (the same for every method): {counts}.",
            "",
            "## Samplers",
            "",
            *sampler_intro(headline, k, settings.calibrated_sampler),
            "",
            *markdown_table(samplers, {}, columns, (f"minADE_{k}", f"minFDE_{k}"), "m"),
            "",
            *markdown_table(samplers, {}, columns, SAMPLER_KEYS, "–", "KDE NLL/coverage_50/coverage_90 at 4.8 s", bold=("kde_nll",)),
            "",
            "## Interaction subsets",
            "",
            *subset_intro("meters", "12 steps, 4.8 s", settings),
            *subsets,
            "",
            METHOD_LEGEND,
            "",
        ]
    )


def fold_table(scores: Scores, fold: str, keys: Sequence[str], headers: Sequence[str], bold: Sequence[str] | None = None) -> list[str]:
    """One row per method with metrics on ``fold``: its ``keys`` (the lowest per column bold, of the
    ``bold`` keys, default all), then its targets."""
    entries = {method: per_fold[fold] for method, per_fold in scores.items() if per_fold.get(fold)}
    best = {key: min(values) for key in (keys if bold is None else bold) if (values := [entry[key] for entry in entries.values() if key in entry])}
    lines = ["| method | " + " | ".join(headers) + " | targets |", "|---|" + "---|" * (len(headers) + 1)]
    for method, entry in entries.items():
        cells = []
        for key in keys:
            if key not in entry:
                cells.append("–")
            else:
                text = _format(key, entry[key])
                cells.append(f"**{text}**" if key in best and text == _format(key, best[key]) else text)
        lines.append(f"| {method} | " + " | ".join(cells) + f" | {entry.get('targets', '–')} |")
    return lines


SDD_FOLDS = {"trajnet": ("TrajNet split", "pixels at full resolution"), "paper": ("Paper protocol", "pixels at 1/5 resolution")}


def sdd_subsets_markdown(scores: Scores, k: int, settings: ReportSettings) -> list[str]:
    """Per fold (``trajnet``, ``paper``) and interaction subset: errors, collisions and targets."""
    keys = ("ADE", "FDE", f"minADE_{k}", f"minFDE_{k}", *COLLISIONS)
    headers = ("ADE", "FDE", f"minADE_{k}", f"minFDE_{k}", *settings.collision_headers)
    lines = ["## Interaction subsets", "", *subset_intro("each fold's pixels (ADE/FDE over the whole prediction)", "4.8 s (TrajNet), 4 s (paper protocol)", settings)]
    for fold, (title, unit) in SDD_FOLDS.items():
        lines += ["", f"### {title} ({unit})"]
        for name in SUBSETS:
            lines += ["", f"`{name}`:", "", *fold_table(subset_scores(scores, name), fold, keys, headers)]
    return lines


def sdd_markdown(all_scores: Scores, k: int, headline: str, settings: ReportSettings) -> str:
    """The SDD report: the TrajNet protocol (fold ``trajnet``), the paper's protocol (fold ``paper``),
    the samplers compared on both (``headline``: the sampler of ``pf``), and both per interaction subset."""
    scores, samplers = methods_only(all_scores), sampler_rows(all_scores)
    sampler_keys = (f"minADE_{k}", f"minFDE_{k}", *SAMPLER_KEYS)
    sampler_headers = (f"minADE_{k}", f"minFDE_{k}", "KDE NLL", "coverage_50", "coverage_90")
    keys = ("ADE", "FDE", f"minADE_{k}", f"minFDE_{k}", *COLLISIONS, "kde_nll")
    headers = ("ADE", "FDE", f"minADE_{k}", f"minFDE_{k}", *settings.collision_headers, "KDE NLL")
    lines = [
        "# Stanford Drone Dataset",
        "",
        "## TrajNet split (8 observed + 12 predicted steps at 0.4 s, pixels at full resolution)",
        "",
        "Test split of TrajNet SDD (pedestrians, 17 videos); errors in pixels of the full-resolution",
        "reference image (meters / Ratio). The paper does not report this protocol. Collision rates at",
        "{} and {} (`eval.collision_radius_m`, `eval.group_collision_radius_m`), in meters.".format(*settings.radii),
        "",
        *fold_table(scores, "trajnet", keys, headers),
        "",
        *sdd_paper_protocol_markdown(scores, k, settings),
        "",
        "## Samplers",
        "",
        *sampler_intro(headline, k, settings.calibrated_sampler),
        "",
        *(line for fold, (title, unit) in SDD_FOLDS.items()
          for line in (f"### {title} ({unit}; KDE NLL in those pixels)", "", *fold_table(samplers, fold, sampler_keys, sampler_headers, sampler_keys[:3]), "")),
        *sdd_subsets_markdown(scores, k, settings),
        "",
        METHOD_LEGEND,
        "",
    ]
    return "\n".join(lines)


def by_horizon(per_fold: Mapping[str, Mapping[str, float]], fold: str, keys: Sequence[str]) -> dict[str, dict[str, float]]:
    """A fold's ``<key>@<h>s`` metrics regrouped as horizon column -> key -> value (paper Table 2 layout)."""
    entry = per_fold.get(fold, {})
    columns: dict[str, dict[str, float]] = {}
    for column in paper_results.SDD_HORIZONS:
        suffix = f"@{column.split()[0]}s"
        values = {key: entry[key + suffix] for key in keys if key + suffix in entry}
        if values:
            columns[column] = values
    return columns


def sdd_paper_protocol_markdown(scores: Scores, k: int, settings: ReportSettings, fold: str = "paper") -> list[str]:
    """Table 2 of the paper: single and best-of-K errors at 1/2/3/4 s, published rows beside ours."""
    single = {m: by_horizon(v, fold, ("ADE", "FDE")) for m, v in scores.items()}
    multi = {m: by_horizon(v, fold, (f"minADE_{k}", f"minFDE_{k}")) for m, v in scores.items()}
    targets = next((v[fold]["targets"] for v in scores.values() if fold in v), None)
    columns = list(paper_results.SDD_HORIZONS)
    return [
        "## Paper protocol (8 observed + 10 predicted steps at 0.4 s, pixels at 1/5 resolution)",
        "",
        "The paper's Table 2 protocol on the raw SDD annotations that are present"
        + (f" ({settings.sdd_videos} of the {paper_results.SDD_VIDEOS} videos):" if settings.sdd_videos is not None else ":"),
        f"a seeded random {settings.sdd_split_ratio} train/test split by video (`data/trajectories/sdd_raw_splits.json`, part of",
        "the training videos held out for model selection), pedestrian targets, every other agent a",
        "neighbour. Errors in pixels at 1/5 of the reference image's resolution, up to (ADE) and at (FDE)",
        "1, 2, 3 and 4 s; 1 s and 3 s fall between 0.4 s steps and are interpolated linearly. The paper's",
        f"rows are its published numbers on all {paper_results.SDD_VIDEOS} videos with its own split, so they compare in scale only.",
        f"Target agents: {targets if targets is not None else 'none (fold not evaluated)'}.",
        "",
        "### Single prediction",
        "",
        *markdown_table(single, paper_results.SDD_PAPER_SINGLE, columns, ("ADE", "FDE"), "px at 1/5"),
        "",
        f"### Best of K = {k}",
        "",
        *markdown_table(multi, paper_results.SDD_PAPER_MULTI if k == 20 else {}, columns, (f"minADE_{k}", f"minFDE_{k}"), "px at 1/5"),
    ]


def generic_markdown(all_scores: Scores, k: int, headline: str, unit: str, settings: ReportSettings) -> str:
    """The report of the datasets of your own (benchmark ``generic``): per fold (one per dataset, named
    after it) every method on its test recordings, then the samplers compared."""
    scores, samplers = methods_only(all_scores), sampler_rows(all_scores)
    keys = ("ADE", "FDE", f"minADE_{k}", f"minFDE_{k}", *COLLISIONS, "kde_nll")
    headers = ("ADE", "FDE", f"minADE_{k}", f"minFDE_{k}", *settings.collision_headers, "KDE NLL")
    sampler_keys = (f"minADE_{k}", f"minFDE_{k}", *SAMPLER_KEYS)
    sampler_headers = (f"minADE_{k}", f"minFDE_{k}", "KDE NLL", "coverage_50", "coverage_90")
    folds = list(dict.fromkeys(fold for per_fold in all_scores.values() for fold in per_fold))
    lines = [
        "# Datasets of your own",
        "",
        "Each dataset in the generic format (`conf/data/<name>.yaml`, docs/your_own_data.md) is one fold named",
        "after it: trained on its train recordings, model selection on its val recordings, evaluated on its",
        f"test recordings. Errors in {unit}.",
        "",
    ]
    if not folds:
        return "\n".join([*lines, "No dataset of your own is configured in this profile.", ""])
    for fold in folds:
        lines += [f"## {fold}", "", *fold_table(scores, fold, keys, headers), "", f"### Samplers ({headline} is pf's)", "",
                  *fold_table(samplers, fold, sampler_keys, sampler_headers, sampler_keys[:3]), ""]  # fmt: skip
    return "\n".join([*lines, METHOD_LEGEND, ""])


def report_stage(
    metrics_dir: Path, reports_dir: Path, folds: Mapping[str, Sequence[str]], k: int, headline: str, settings: ReportSettings,
    units: Mapping[str, str] | None = None,
) -> None:  # fmt: skip
    """Write ``reports/<benchmark>.{json,md}`` from ``metrics/<benchmark>/<fold>.json`` (``report_contents``)."""
    write_reports(report_contents(metrics_dir, folds, k, headline, settings, units), reports_dir)


def report_contents(
    metrics_dir: Path, folds: Mapping[str, Sequence[str]], k: int, headline: str, settings: ReportSettings,
    units: Mapping[str, str] | None = None,
) -> dict[str, tuple[dict[str, Any], str]]:  # fmt: skip
    """Benchmark -> (the scores of ``reports/<benchmark>.json``, the text of ``reports/<benchmark>.md``),
    every metrics file read and checked before anything is written; ``headline`` names the sampler of
    ``pf`` (``sampler.name``), ``settings`` the config values the text states, ``units`` each benchmark's unit."""
    contents = {}
    for benchmark, benchmark_folds in folds.items():
        scores = collect({fold: metrics_dir / benchmark / f"{fold}.json" for fold in benchmark_folds})
        if benchmark == "eth_ucy":
            scores = add_mean(scores, paper_results.ETH_UCY_SCENES)
            markdown = eth_ucy_markdown(scores, k, headline, settings)
        elif benchmark == "sdd":
            markdown = sdd_markdown(scores, k, headline, settings)
        else:
            markdown = generic_markdown(scores, k, headline, (units or {}).get(benchmark, "the benchmark's unit"), settings)
        contents[benchmark] = (scores, markdown)
    return contents


def write_reports(contents: Mapping[str, tuple[Mapping[str, Any], str]], reports_dir: Path) -> None:
    """``reports/<name>.json`` and ``reports/<name>.md`` of each entry of ``contents`` (scenes in table order),
    all or none (`atomic_paths`): an output that cannot be written (a folder at ``reports/eth_ucy.md``) used
    to fail after the reports before it were written."""
    texts = {reports_dir / f"{name}.{kind}": text for name, (scores, markdown) in contents.items()
             for kind, text in (("json", json_text(scores, sort_keys=False)), ("md", markdown))}  # fmt: skip
    with atomic_paths(list(texts)) as temporaries:
        for (target, text), temporary in zip(texts.items(), temporaries, strict=True):
            with disk_full_as_output_error(target):
                temporary.write_text(text)
