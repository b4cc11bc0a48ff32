"""``reports/transfer.{json,md}``: every cross-dataset pair's methods beside the test fold's own model.

One row per pair (train fold -> test fold), in the test fold's benchmark units. The single prediction
(ADE/FDE) of linear, cvm, pf and pf_inertial and the best of K (minADE/minFDE) of cvm_s, pf and
pf_inertial, then the test fold's own pf (trained on its own dataset: what the transfer gives up), and
whether pf beats cvm (ADE and FDE) and cvm_s (minADE and minFDE).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from potential_field.evaluation.report import check_metrics, write_reports
from potential_field.paths import read_stage_json

SINGLE = ("linear", "cvm", "pf", "pf_inertial")
SAMPLED = ("cvm_s", "pf", "pf_inertial")
IN_DOMAIN = "in_domain_pf"  # the test fold's own pf (metrics/<test_benchmark>/<test>.json)


def _read(path: Path, what: str) -> dict[str, Any]:
    """A metrics file of stage ``transfer`` or ``evaluate`` (`read_stage_json`: UTF-8 JSON, one object, bounded
    nesting), its values checked (`check_metrics`)."""
    metrics = read_stage_json(path, f"{what} is missing")
    check_metrics(path, metrics)
    return metrics


def transfer_scores(pairs: Mapping[str, Mapping[str, Any]], metrics_dir: Path, k: int) -> dict[str, dict[str, Any]]:
    """Pair -> its folds, unit-free scores per method (no subsets), the test fold's own pf and the two
    verdicts; pairs in the configured order."""
    keys = ("ADE", "FDE", f"minADE_{k}", f"minFDE_{k}", "targets")
    scores: dict[str, dict[str, Any]] = {}
    for pair, cfg in pairs.items():
        measured = _read(metrics_dir / "transfer" / f"{pair}.json", f"pair {pair}'s metrics (run stage transfer@{pair})")
        own = _read(metrics_dir / cfg["test_benchmark"] / f"{cfg['test']}.json", f"fold {cfg['test']}'s metrics (run stage evaluate@{cfg['test']})")
        methods = {name: {key: values[key] for key in keys if key in values} for name, values in measured.items()}
        if "pf" in own:
            methods[IN_DOMAIN] = {key: own["pf"][key] for key in keys if key in own["pf"]}
        pf, cvm, cvm_s = methods.get("pf", {}), methods.get("cvm", {}), methods.get("cvm_s", {})
        verdicts = {}
        if pf and cvm:
            verdicts["pf_beats_cvm"] = pf["ADE"] < cvm["ADE"] and pf["FDE"] < cvm["FDE"]
        if pf and cvm_s:
            verdicts["pf_beats_cvm_s"] = pf[f"minADE_{k}"] < cvm_s[f"minADE_{k}"] and pf[f"minFDE_{k}"] < cvm_s[f"minFDE_{k}"]
        scores[pair] = {"train": cfg["train"], "test": cfg["test"], "train_dataset": cfg["train_dataset"], "test_dataset": cfg["test_dataset"],
                        "test_benchmark": cfg["test_benchmark"], "methods": methods, **verdicts}  # fmt: skip
    return scores


def _pair_cell(values: Mapping[str, float], first: str, second: str) -> str:
    return f"{values[first]:.2f}/{values[second]:.2f}" if first in values and second in values else "–"


def transfer_markdown(scores: Mapping[str, Mapping[str, Any]], units: Mapping[str, str], k: int) -> str:
    """The transfer tables: single prediction, then best of K, one row per pair."""
    lines = [
        "# Cross-dataset (zero-shot) evaluation",
        "",
        "A fold's trained networks predict another dataset's test targets, filmed by other cameras, with no",
        "retraining (stage `transfer@<pair>`, `conf/profile/`: `transfer.pairs`). Every method runs on the same",
        "targets under the test fold's protocol and units; the networks' first steps are scored where they predict",
        "more than the test's horizon. `own pf` is the test fold's own model, trained on its own dataset: what the",
        f"transfer costs. pf samples with the headline sampler. Lower is better; K = {k}.",
        "",
    ]
    if not scores:
        return "\n".join([*lines, "No transfer pair is configured in this profile.", ""])
    single = [*SINGLE, IN_DOMAIN]
    lines += [
        "## Single prediction (ADE/FDE)",
        "",
        "| pair | datasets (train -> test) | unit | targets | " + " | ".join("own pf" if m == IN_DOMAIN else m for m in single) + " | pf beats cvm |",
        "|---|---|---|---|" + "---|" * (len(single) + 1),
    ]
    for pair, entry in scores.items():
        methods = entry["methods"]
        cells = [_pair_cell(methods.get(m, {}), "ADE", "FDE") for m in single]
        targets = methods.get("cvm", methods.get("pf", {})).get("targets", "–")
        verdict = {True: "yes", False: "**no**"}.get(entry.get("pf_beats_cvm"), "–")
        lines.append(f"| {pair} | {entry['train_dataset']} -> {entry['test_dataset']} | {units[pair]} | {targets} | " + " | ".join(cells) + f" | {verdict} |")
    sampled = [*SAMPLED, IN_DOMAIN]
    lines += [
        "",
        f"## Best of K = {k} (minADE/minFDE)",
        "",
        "| pair | datasets (train -> test) | unit | " + " | ".join("own pf" if m == IN_DOMAIN else m for m in sampled) + " | pf beats cvm_s |",
        "|---|---|---|" + "---|" * (len(sampled) + 1),
    ]
    for pair, entry in scores.items():
        methods = entry["methods"]
        cells = [_pair_cell(methods.get(m, {}), f"minADE_{k}", f"minFDE_{k}") for m in sampled]
        verdict = {True: "yes", False: "**no**"}.get(entry.get("pf_beats_cvm_s"), "–")
        lines.append(f"| {pair} | {entry['train_dataset']} -> {entry['test_dataset']} | {units[pair]} | " + " | ".join(cells) + f" | {verdict} |")
    return "\n".join([*lines, ""])


def transfer_report(pairs: Mapping[str, Mapping[str, Any]], metrics_dir: Path, reports_dir: Path, units: Mapping[str, str], k: int) -> None:
    """Write ``reports/transfer.json`` and ``reports/transfer.md``."""
    write_reports({"transfer": transfer_contents(pairs, metrics_dir, units, k)}, reports_dir)


def transfer_contents(pairs: Mapping[str, Mapping[str, Any]], metrics_dir: Path, units: Mapping[str, str], k: int) -> tuple[dict[str, Any], str]:
    """(the scores of ``reports/transfer.json``, the text of ``reports/transfer.md``)."""
    scores = transfer_scores(pairs, metrics_dir, k)
    return scores, transfer_markdown(scores, units, k)
