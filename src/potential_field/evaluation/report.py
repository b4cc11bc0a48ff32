"""Per-fold metrics -> paper-style tables (stage ``report``)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from potential_field.data.atomic import write_json, write_text
from potential_field.evaluation import paper_results

Scores = dict[str, dict[str, dict[str, float]]]  # method -> scene -> metric -> value


def collect(metric_files: Mapping[str, Path]) -> Scores:
    """Fold name -> metrics file (method -> metric) into method -> fold -> metric."""
    scores: Scores = {}
    for fold, path in metric_files.items():
        for method, values in json.loads(Path(path).read_text()).items():
            scores.setdefault(method, {})[fold] = values
    return scores


def add_mean(scores: Scores, scenes: Sequence[str]) -> Scores:
    """Add a ``mean`` entry: each metric averaged over the scenes (target counts summed).

    A metric enters the mean only when every scene has it, so the mean is always over all scenes.
    """
    result: Scores = {}
    for method, per_scene in scores.items():
        present = [per_scene[s] for s in scenes if s in per_scene]
        mean: dict[str, float] = {}
        if len(present) == len(scenes):
            for key in present[0]:
                if all(key in entry for entry in present):
                    values = [entry[key] for entry in present]
                    mean[key] = sum(values) if key == "targets" else round(sum(values) / len(values), 6)
        result[method] = {**{s: per_scene[s] for s in scenes if s in per_scene}, **({"mean": mean} if mean else {})}
    return result


def _format(key: str, value: float) -> str:
    return f"{100 * value:.1f}%" if key == "collision_rate" else f"{value:.2f}"


def _cell(values: Mapping[str, float], first: str, second: str, best: Mapping[str, float]) -> str:
    if first not in values and second not in values:
        return "–"
    parts = []
    for key in (first, second):
        if key not in values:
            parts.append("–")
            continue
        text = _format(key, values[key])
        parts.append(f"**{text}**" if key in best and text == _format(key, best[key]) else text)
    return "/".join(parts)


def markdown_table(
    ours: Scores, reference: Scores, columns: Sequence[str], first: str, second: str, unit: str
) -> list[str]:
    """One row per method, one column per scene: ``first/second`` (e.g. ADE/FDE), best per column bold."""
    rows = {**{name: reference[name] for name in reference}, **ours}
    best: dict[str, dict[str, float]] = {}
    for column in columns:
        for key in (first, second):
            values = [r[column][key] for r in rows.values() if column in r and key in r[column]]
            if values:
                best.setdefault(column, {})[key] = min(values)
    lines = [
        f"| method ({first}/{second}, {unit}) | " + " | ".join(columns) + " |",
        "|---|" + "---|" * len(columns),
    ]
    for name, per_column in rows.items():
        cells = [_cell(per_column.get(c, {}), first, second, best.get(c, {})) for c in columns]
        if all(cell == "–" for cell in cells):
            continue
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


METHOD_LEGEND = (
    "Methods: `linear` least-squares line, `cvm` constant velocity, `cvm_s` CVM with sampled heading; "
    "`pf` the full potential-field model (ours, fine-tuned end to end), `pf_stagewise` the same networks "
    "before fine-tuning; `pf_no_social` (no social force) and `pf_inertial` (the inertial field alone: no "
    "environment, no social force) are fine-tuned models of their own; `pf_switch_no_social` and "
    "`pf_switch_inertial` switch those parts off in the fine-tuned `pf` without retraining."
)


def eth_ucy_markdown(scores: Scores, k: int) -> str:
    """The ETH/UCY leave-one-out report: single prediction and best-of-K tables, paper rows beside ours."""
    columns = [*paper_results.ETH_UCY_SCENES, "mean"]
    first_method = next(iter(scores.values()), {})
    counts = ", ".join(f"{s} {first_method[s]['targets']}" for s in paper_results.ETH_UCY_SCENES if s in first_method) or "none (no fold evaluated)"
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
            *markdown_table(scores, paper_results.ETH_UCY, columns, "ADE", "FDE", "m"),
            "",
            f"## Best of K = {k}",
            "",
            *markdown_table(scores, paper_results.ETH_UCY, columns, f"minADE_{k}", f"minFDE_{k}", "m"),
            "",
            "## Beyond ADE/FDE",
            "",
            f"Collision rate (share of predicted targets within the collision radius of another agent's true position",
            f"at the same step; for samplers the mean over the K = {k} samples) and KDE negative log-likelihood of the",
            "ground truth under the K samples (Trajectron++'s metric, meters; samplers only).",
            "",
            *markdown_table(scores, {}, columns, "collision_rate", "kde_nll", "–"),
            "",
            f"Target agents (the same for every method): {counts}.",
            "",
            METHOD_LEGEND,
            "",
        ]
    )


def sdd_markdown(scores: Scores, k: int) -> str:
    """The SDD report: the TrajNet protocol (fold ``trajnet``) and the paper's protocol (fold ``paper``)."""
    lines = [
        "# Stanford Drone Dataset",
        "",
        "## TrajNet split (8 observed + 12 predicted steps at 0.4 s, pixels at full resolution)",
        "",
        "Test split of TrajNet SDD (pedestrians, 17 videos); errors in pixels of the full-resolution",
        "reference image (meters / Ratio). The paper does not report this protocol.",
        "",
        f"| method | ADE | FDE | minADE_{k} | minFDE_{k} | collision rate | KDE NLL | targets |",
        "|---|---|---|---|---|---|---|---|",
    ]
    keys = ("ADE", "FDE", f"minADE_{k}", f"minFDE_{k}", "collision_rate", "kde_nll")
    best = {}
    for key in keys:
        values = [m["trajnet"][key] for m in scores.values() if key in m.get("trajnet", {})]
        if values:
            best[key] = min(values)
    for method, per_fold in scores.items():
        if "trajnet" not in per_fold:
            continue
        entry = per_fold["trajnet"]
        cells = []
        for key in keys:
            if key not in entry:
                cells.append("–")
            else:
                text = _format(key, entry[key])
                cells.append(f"**{text}**" if text == _format(key, best[key]) else text)
        lines.append(f"| {method} | " + " | ".join(cells) + f" | {entry.get('targets', '–')} |")
    lines += ["", *sdd_paper_protocol_markdown(scores, k), "", METHOD_LEGEND, ""]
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


def sdd_paper_protocol_markdown(scores: Scores, k: int, fold: str = "paper") -> list[str]:
    """Table 2 of the paper: single and best-of-K errors at 1/2/3/4 s, published rows beside ours."""
    single = {m: by_horizon(v, fold, ("ADE", "FDE")) for m, v in scores.items()}
    multi = {m: by_horizon(v, fold, (f"minADE_{k}", f"minFDE_{k}")) for m, v in scores.items()}
    targets = next((v[fold]["targets"] for v in scores.values() if fold in v), None)
    columns = list(paper_results.SDD_HORIZONS)
    return [
        "## Paper protocol (8 observed + 10 predicted steps at 0.4 s, pixels at 1/5 resolution)",
        "",
        "The paper's Table 2 protocol on the raw SDD annotations that are present (23 of the 60 videos):",
        "a seeded random 4:1 train/test split by video (`data/trajectories/sdd_raw_splits.json`, part of",
        "the training videos held out for model selection), pedestrian targets, every other agent a",
        "neighbour. Errors in pixels at 1/5 of the reference image's resolution, up to (ADE) and at (FDE)",
        "1, 2, 3 and 4 s; 1 s and 3 s fall between 0.4 s steps and are interpolated linearly. The paper's",
        "rows are its published numbers on all 60 videos with its own split, so they compare in scale only.",
        f"Target agents: {targets if targets is not None else 'none (fold not evaluated)'}.",
        "",
        "### Single prediction",
        "",
        *markdown_table(single, paper_results.SDD_PAPER_SINGLE, columns, "ADE", "FDE", "px at 1/5"),
        "",
        f"### Best of K = {k}",
        "",
        *markdown_table(multi, paper_results.SDD_PAPER_MULTI if k == 20 else {}, columns, f"minADE_{k}", f"minFDE_{k}", "px at 1/5"),
    ]


def report_stage(metrics_dir: Path, reports_dir: Path, folds: Mapping[str, Sequence[str]], k: int) -> None:
    """Write ``reports/<benchmark>.{json,md}`` from ``metrics/<benchmark>/<fold>.json``."""
    for benchmark, benchmark_folds in folds.items():
        scores = collect({fold: metrics_dir / benchmark / f"{fold}.json" for fold in benchmark_folds})
        if benchmark == "eth_ucy":
            scores = add_mean(scores, paper_results.ETH_UCY_SCENES)
            markdown = eth_ucy_markdown(scores, k)
        else:
            markdown = sdd_markdown(scores, k)
        write_json(scores, reports_dir / f"{benchmark}.json", sort_keys=False)  # scenes in table order
        write_text(markdown, reports_dir / f"{benchmark}.md")
