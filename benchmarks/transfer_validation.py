"""The validation side of the transfer pairs: trained networks on recordings of another camera that no
fold tests on.

    .venv/bin/python benchmarks/transfer_validation.py [--trained trajnet eth]

The SDD TrajNet networks on the ETH/UCY recordings that are no fold's test file (``crowds_zara03`` and
``uni_examples``, their train and val slices), and the eth fold's networks on SDD raw's validation
videos (held out of its training videos, never a test video): ``cvm``, ``cvm_s`` and the
potential-field models, through ``evaluate_split`` exactly as stage ``transfer`` runs them on the test
targets. It reads the committed data and models through a scratch folder holding split files that name
those recordings as the test split, and prints one JSON line per pair. Validation only: this is what a
transfer change would be chosen on (docs/experiments.md).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from potential_field.config import load_params
from potential_field.evaluation.evaluate import evaluate_split

KEYS = ("ADE", "FDE", "minADE_20", "minFDE_20", "targets")
NEVER_TESTED = ("crowds_zara03", "uni_examples")  # ETH/UCY recordings only in train/val splits


def validation_root(data: Path, scratch: Path) -> Path:
    """A data root whose split files name the validation recordings as each pair's test split."""
    for part in ("windows", "fields", "patches", "neighbours"):
        (scratch / part).symlink_to((data / part).resolve())
    (scratch / "trajectories").mkdir()
    eth = json.loads((data / "trajectories" / "eth_ucy_splits.json").read_text())
    files = sorted({f for fold in eth.values() for split in fold.values() for f in split})
    folds = {f"val_{name}": {"test": [f for f in files if f.startswith(name)]} for name in NEVER_TESTED}
    (scratch / "trajectories" / "eth_ucy_splits.json").write_text(json.dumps(folds))
    sdd = json.loads((data / "trajectories" / "sdd_raw_splits.json").read_text())
    (scratch / "trajectories" / "sdd_raw_splits.json").write_text(json.dumps({"paper": {"test": sdd["paper"]["val"]}}))
    return scratch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", default=["cvm", "cvm_s", "pf", "pf_inertial", "pf_no_social", "pf_stagewise"])
    parser.add_argument("--trained", nargs="+", choices=["trajnet", "eth"], default=["trajnet", "eth"],
                        help="whose networks: trajnet on the ETH/UCY recordings, eth on SDD raw's validation videos")
    args = parser.parse_args()
    params = load_params()
    pairs = [("trajnet", "sdd", "sdd_trajnet", f"val_{name}", "eth_ucy", "eth_ucy") for name in NEVER_TESTED]
    pairs.append(("eth", "eth_ucy", "eth_ucy", "paper", "sdd", "sdd_raw"))
    pairs = [pair for pair in pairs if pair[0] in args.trained]
    with tempfile.TemporaryDirectory() as tmp:
        root = validation_root(Path("data"), Path(tmp))
        for train, train_benchmark, train_dataset, test, benchmark, dataset in pairs:
            results = evaluate_split(benchmark=benchmark, fold=test, dataset=dataset, params=params, data_root=root,
                                     models_dir=Path("models") / train_benchmark / train, model_dataset=train_dataset,
                                     methods=args.methods, samplers={})  # fmt: skip
            scores = {method: {k: round(v, 4) for k, v in values.items() if k in KEYS} for method, values in results.items()}
            print(json.dumps({"pair": f"{train}-to-{test}", **scores}), flush=True)


if __name__ == "__main__":
    main()
