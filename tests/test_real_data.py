"""The bundled data through ingest and windows: counts match data/raw/README.md, docs/protocols.md and the SGAN loader."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from conftest import REPO, compose_params
from potential_field.data.ingest import ingest
from potential_field.windows.stage import make_windows

# data/raw/README.md, "Row counts per fold (train / val / test)".
FOLD_ROWS = {
    "eth": (56842, 12094, 5492),
    "hotel": (55562, 12323, 6543),
    "univ": (26514, 8148, 39766),
    "zara1": (56201, 13074, 5153),
    "zara2": (52887, 11819, 9722),
}


def sgan_target_count(path: Path, seq_len: int = 20) -> int:
    """The Social-GAN loader's count (windows over consecutive frames, >= 2 agents present throughout)."""
    data = np.loadtxt(path)
    frames = np.unique(data[:, 0])
    total = 0
    for start in range(len(frames) - seq_len + 1):
        window = data[np.isin(data[:, 0], frames[start : start + seq_len])]
        _, counts = np.unique(window[:, 1], return_counts=True)
        full = int((counts == seq_len).sum())
        total += full if full >= 2 else 0
    return total


@pytest.fixture(scope="module")
def real(tmp_path_factory: pytest.TempPathFactory) -> dict:
    params = compose_params()
    out = tmp_path_factory.mktemp("real")
    for name in ("eth_ucy", "sdd_trajnet"):
        params["data"][name]["root"] = str(REPO / params["data"][name]["root"])
        ingest(name, params["data"][name], out)
        make_windows(out / f"{name}.parquet", params["windows"][name], params["data"][name], out / f"windows_{name}.parquet")
    return {"params": params, "out": out}


def test_fold_row_counts_match_the_data_readme(real: dict) -> None:
    table = pq.read_table(real["out"] / "eth_ucy.parquet", columns=["source_file"])
    rows_per_file = dict(zip(*np.unique(table["source_file"].to_numpy(zero_copy_only=False), return_counts=True)))
    folds = json.loads((real["out"] / "eth_ucy_splits.json").read_text())
    for fold, expected in FOLD_ROWS.items():
        got = tuple(sum(rows_per_file[f] for f in folds[fold][split]) for split in ("train", "val", "test"))
        assert got == expected, fold


# docs/protocols.md, "Target agents" (their sum is README.md's "33,654 targets").
TEST_TARGETS = {"eth": 181, "hotel": 1053, "univ": 24334, "zara1": 2253, "zara2": 5833}


@pytest.mark.parametrize("fold", sorted(TEST_TARGETS))
def test_target_counts_match_the_sgan_loader_and_the_docs(real: dict, fold: str) -> None:
    """A fold's test targets (over all its test files: univ has two) = the Social-GAN loader's = the stated count."""
    windows = pq.read_table(real["out"] / "windows_eth_ucy.parquet", columns=["source_file", "is_target"])
    test_files = json.loads((real["out"] / "eth_ucy_splits.json").read_text())[fold]["test"]
    ours = int(pc.sum(windows.filter(pc.is_in(windows["source_file"], pa.array(test_files)))["is_target"]).as_py())
    sgan_files = sorted((REPO / "data/raw/eth_ucy/sgan_splits" / fold / "test").glob("*.txt"))
    assert [f.name for f in sgan_files] == sorted(test_files)
    assert ours == sum(map(sgan_target_count, sgan_files)) == TEST_TARGETS[fold]


def test_the_docs_state_these_target_counts() -> None:
    protocols = " ".join((REPO / "docs/protocols.md").read_text().split())
    stated = ", ".join(f"{fold} {count:,}" for fold, count in TEST_TARGETS.items())
    assert f"Target agents**: {stated}," in protocols
    assert f"the same {sum(TEST_TARGETS.values()):,} targets" in " ".join((REPO / "README.md").read_text().split())


def test_trajnet_segment_counts(real: dict) -> None:
    windows = pq.read_table(real["out"] / "windows_sdd_trajnet.parquet", columns=["source_file", "is_target"])
    targets = windows.filter(windows["is_target"])["source_file"].to_numpy(zero_copy_only=False)
    # data/raw/README.md: 8,494 train and 2,829 test segments.
    assert (np.char.startswith(targets.astype(str), "train/").sum(), np.char.startswith(targets.astype(str), "test/").sum()) == (8494, 2829)
