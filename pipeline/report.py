"""DVC stage ``report``: metrics/<benchmark>/<fold>.json -> reports/<benchmark>.{json,md}, and
metrics/transfer/<pair>.json -> reports/transfer.{json,md}."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.evaluation.report import ReportSettings, report_contents, sampler_label, write_reports
from potential_field.evaluation.transfer_report import transfer_contents
from potential_field.paths import read_split_file, stage_file_error


def paper_fold_videos(splits_path: Path) -> int | None:
    """The number of videos the SDD paper fold's split holds (train, val and test), None before ingest."""
    if not splits_path.is_file():
        return None
    splits = read_split_file(splits_path)
    if "paper" not in splits:
        raise stage_file_error(splits_path, f"has no 'paper' fold, the SDD paper protocol's (found {', '.join(map(repr, splits)) or 'no fold'}): a damaged split file")
    return sum(len(files) for files in splits["paper"].values())


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__).parse_args(argv)
    params = load_params()
    folds: dict[str, list[str]] = {"eth_ucy": [], "sdd": [], "generic": []}  # every report, even if a profile skips one
    for fold, run in section(params, "evaluations").items():
        folds.setdefault(run["benchmark"], []).append(fold)
    k = int(section(params, "eval.k_samples"))
    benchmarks = section(params, "eval.benchmarks")
    settings = ReportSettings(
        collision_radius_m=float(section(params, "eval.collision_radius_m")),
        group_collision_radius_m=float(section(params, "eval.group_collision_radius_m")),
        subsets={key: float(value) for key, value in section(params, "eval.subsets").items()},
        sdd_test_fraction=float(section(params, "data.sdd_raw.split.test_fraction")),  # the paper protocol's dataset
        sdd_videos=paper_fold_videos(Path("data/trajectories/sdd_raw_splits.json")),
        calibrated_sampler=str(section(params, "calibrated_sampler")),
    )
    contents = report_contents(Path("metrics"), folds, k, sampler_label(section(params, "sampler")), settings, {b: benchmarks[b]["unit"] for b in folds})
    pairs = section(params, "transfer.pairs")
    scales = section(params, "eval.datasets")
    units = {pair: benchmarks[cfg["test_benchmark"]]["unit"] + (f" x {scale:g}" if (scale := scales.get(cfg["test_dataset"], {}).get("pixel_scale", 1.0)) != 1.0 else "")
             for pair, cfg in pairs.items()}  # fmt: skip
    contents["transfer"] = transfer_contents(pairs, Path("metrics"), units, k)
    write_reports(contents, Path("reports"))  # every metrics file read and checked first: no report written on an error
    print("report: " + ", ".join(f"reports/{b}.md" for b in [*folds, "transfer"]))


if __name__ == "__main__":
    run_stage(main)
