"""Which row key finds test rows a fold's networks trained on, on the bundled data (docs/experiments.md).

Ingests the bundled datasets into a temporary folder and counts, per fold, the test keys that are also
keys of the same fold's train/val files (there should be none), and per transfer pair the test keys the
training fold holds, for two keys: the agent step (`row_hashes`, adopted) and a lone position rounded to
the same precision (the rejected alternative: chance coincidences).

    .venv/bin/python benchmarks/overlap_keys.py            # ETH/UCY and the Zara example (seconds)
    .venv/bin/python benchmarks/overlap_keys.py --sdd      # and SDD's two readings (about a minute)
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from potential_field.config import load_params, read_yaml
from potential_field.data.ingest import ingest
from potential_field.data.overlap import learned_files
from potential_field.data.row_hashes import PRECISION_M, hashes_of, read_row_hashes, rows_path

# (train dataset, train fold, test dataset, test fold): the default and smoke profiles' pairs, and three more
PAIRS = [
    ("eth_ucy", "eth", "zara_generic", "zara_generic"),
    ("eth_ucy", "zara1", "zara_generic", "zara_generic"),
    ("zara_generic", "zara_generic", "eth_ucy", "zara1"),
    ("zara_generic", "zara_generic", "eth_ucy", "zara2"),
]
SDD_PAIRS = [
    ("eth_ucy", "eth", "sdd_raw", "paper"),
    *(("sdd_trajnet", "trajnet", "eth_ucy", fold) for fold in ("eth", "hotel", "univ", "zara1", "zara2")),
    ("sdd_raw", "paper", "sdd_trajnet", "trajnet"),
    ("sdd_trajnet", "trajnet", "sdd_raw", "paper"),
]


def position_keys(out: Path, dataset: str) -> pd.DataFrame:
    """source_file and a lone position's hash (x, y rounded to PRECISION_M) of every row."""
    table = pq.read_table(out / f"{dataset}.parquet", columns=["source_file", "x", "y"]).to_pandas()
    rounded = pd.DataFrame({axis: np.rint(table[axis].to_numpy() / PRECISION_M).astype(np.int64) for axis in ("x", "y")})
    return pd.DataFrame({"source_file": table["source_file"], "key": pd.util.hash_pandas_object(rounded, index=False).to_numpy()})


def shared(test: tuple, seen: tuple) -> tuple[int, int, int, int]:
    """(shared step keys, test step keys, shared position keys, test position keys) of test files vs seen files."""
    (test_steps, test_positions, test_files), (seen_steps, seen_positions, seen_files) = test, seen
    steps, seen_keys = hashes_of(test_steps, test_files), hashes_of(seen_steps, seen_files)
    positions = np.unique(test_positions.key[test_positions.source_file.isin(test_files)])
    seen_pos = np.unique(seen_positions.key[seen_positions.source_file.isin(seen_files)])
    return int(np.isin(steps, seen_keys).sum()), len(steps), int(np.isin(positions, seen_pos).sum()), len(positions)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sdd", action="store_true", help="also SDD TrajNet and SDD raw")
    args = parser.parse_args()
    data = load_params()["data"] | read_yaml(Path("conf/data/zara_generic.yaml")).value()["data"]
    names = ["eth_ucy", "zara_generic", *(["sdd_trajnet", "sdd_raw"] if args.sdd else [])]
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        keys, splits = {}, {}
        for name in names:
            ingest(name, data[name], out)
            keys[name] = (read_row_hashes(rows_path(out, name)), position_keys(out, name))
            splits[name] = json.loads((out / f"{name}_splits.json").read_text())
        print("within a fold: test keys also in its train/val files (step: shared/total, position: shared/total)")
        for name in names:
            for fold, split in splits[name].items():
                counts = shared((*keys[name], split["test"]), (*keys[name], learned_files(split)))
                print(f"  {name}/{fold}: step {counts[0]}/{counts[1]}, position {counts[2]}/{counts[3]}")
        original, copy = hashes_of(keys["eth_ucy"][0], ["crowds_zara01.txt"]), hashes_of(keys["zara_generic"][0], ["zara01/tracks.csv"])
        print(f"crowds_zara01.txt's step keys in its 6-decimal copy zara01/tracks.csv: {int(np.isin(original, copy).sum())}/{len(original)}")
        print("transfer pairs: test keys the training fold holds (step: shared/total, position: shared/total)")
        for train_ds, train, test_ds, test in PAIRS + (SDD_PAIRS if args.sdd else []):
            counts = shared((*keys[test_ds], splits[test_ds][test]["test"]), (*keys[train_ds], learned_files(splits[train_ds][train])))
            print(f"  {train}-to-{test}: step {counts[0]}/{counts[1]}, position {counts[2]}/{counts[3]}")


if __name__ == "__main__":
    main()
