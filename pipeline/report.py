"""DVC stage ``report``: metrics/<benchmark>/<fold>.json -> reports/<benchmark>.{json,md}."""

import argparse
from pathlib import Path

from potential_field.config import load_params, run_stage, section
from potential_field.evaluation.report import report_stage


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=__doc__).parse_args(argv)
    params = load_params()
    folds: dict[str, list[str]] = {"eth_ucy": [], "sdd": []}  # both reports, even if a profile skips one
    for fold, run in section(params, "evaluations").items():
        folds.setdefault(run["benchmark"], []).append(fold)
    report_stage(Path("metrics"), Path("reports"), folds, int(section(params, "eval.k_samples")), str(section(params, "sampler.name")))
    print("report: " + ", ".join(f"reports/{b}.md" for b in folds))


if __name__ == "__main__":
    run_stage(main)
