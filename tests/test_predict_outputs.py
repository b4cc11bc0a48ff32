"""`potential-field predict` writes all of its outputs or none, checks them before the networks load,
never writes onto an input, and bounds K and the agents of one call (issue 17, classes 2 and 5)."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import synthetic
from potential_field.cli import main
from potential_field.data.atomic import atomic_paths
from potential_field.errors import OutputError


@pytest.fixture
def untrained(tiny_project: Path) -> Path:
    """tracks.csv of 4 walkers and no trained networks: an error about anything else than a missing
    checkpoint proves that the check ran before the networks load."""
    rows = synthetic.walkers(4, 12, 0, 10, seed=7)
    pd.DataFrame(rows, columns=["frame", "agent_id", "x", "y"]).to_csv("tracks.csv", index=False)
    return tiny_project


def fails(capsys: pytest.CaptureFixture, args: list[str], where: str, message: str) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["predict", "--tracks", "tracks.csv", "--scene", "eth", *args])
    assert exit_info.value.code == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and errors[0].startswith(f"error: {where}") and message in errors[0], errors


def leftovers(folder: Path = Path(".")) -> list[str]:
    """Outputs or temporaries of a predict call in ``folder`` (the test project's own files excluded)."""
    suffixes = {".parquet", ".csv", ".png", ".pdf", ".tmp", ".txt"}
    return sorted(p.name for p in folder.iterdir() if p.suffix in suffixes and p.is_file() and p.name != "tracks.csv")


BAD_OUTPUTS = [
    # (id, arguments, where, message)
    ("out_unknown_extension", ["--out", "pred.txt"], "--out:", "pred.txt: unknown format ('.txt'); use one of .parquet, .csv"),
    ("out_no_extension", ["--out", "pred"], "--out:", "unknown format (no extension)"),
    ("plot_unknown_extension", ["--out", "p.parquet", "--plot", "p.xyz"], "--plot:", "p.xyz: unknown format ('.xyz')"),
    ("plot_pgf_needs_latex", ["--out", "p.parquet", "--plot", "p.pgf"], "--plot:", "unknown format ('.pgf')"),
    ("out_is_a_folder", ["--out", "folder.parquet"], "--out:", "folder.parquet is a folder"),
    ("out_is_the_tracks", ["--out", "./tracks.csv"], "--out:", "is the input file tracks.csv"),
    ("out_is_params", ["--out", "params.yaml.csv", "--params", "params.yaml.csv"], "--out:", "is the input file params.yaml.csv"),
    ("plot_is_the_scene_image", ["--out", "p.parquet", "--plot", "data/raw/eth_ucy/eth/reference.png"], "--plot:", "is the input file data/raw/eth_ucy/eth/reference.png"),
    ("plot_is_out", ["--out", "p.csv", "--plot", "./p.csv"], "--plot:", "unknown format ('.csv')"),
    ("plot_under_a_file", ["--out", "p.parquet", "--plot", "tracks.csv/p.png"], "tracks.csv/p.png:", "cannot write output here: not a directory"),
    ("out_under_a_file", ["--out", "tracks.csv/p.parquet"], "tracks.csv/p.parquet:", "cannot write output here: not a directory"),
    ("out_unwritable_even_for_root", ["--out", "/sys/p.parquet"], "/sys/p.parquet:", "cannot write output here"),  # sysfs: EACCES/EROFS
    ("k_beyond_max_k", ["--out", "p.parquet", "--k", "51"], "--k:", "51 samples per agent, more than predict.max_k=50"),
    ("seed_beyond_64_bits", ["--out", "p.parquet", "--seed", str(2**64)], "--seed:", "must be in [0, 2^64)"),
    ("seed_negative", ["--out", "p.parquet", "--seed", "-1"], "--seed:", "must be in [0, 2^64)"),
]


@pytest.mark.parametrize(("args", "where", "message"), [c[1:] for c in BAD_OUTPUTS], ids=[c[0] for c in BAD_OUTPUTS])
def test_bad_output_stops_before_the_networks_load(untrained: Path, capsys, args, where, message) -> None:
    Path("folder.parquet").mkdir()
    if "params.yaml.csv" in args:
        Path("params.yaml.csv").write_text(Path("params.yaml").read_text())
    before = {p: p.read_bytes() for p in (Path("tracks.csv"), Path("params.yaml"))}
    fails(capsys, args, where, message)
    assert leftovers() == (["params.yaml.csv"] if "params.yaml.csv" in args else [])
    assert all(p.read_bytes() == data for p, data in before.items())


def test_links_to_inputs_are_inputs(untrained: Path, capsys) -> None:
    """A symlink or a hard link that resolves to an input file is that input (os.path.realpath / samefile)."""
    os.symlink("tracks.csv", "soft.csv")
    os.link("tracks.csv", "hard.csv")
    fails(capsys, ["--out", "soft.csv"], "--out:", "soft.csv is the input file tracks.csv")
    fails(capsys, ["--out", "hard.csv"], "--out:", "hard.csv is the input file tracks.csv")
    os.symlink(Path("data/raw/eth_ucy/eth/H_img2world_uv.txt").resolve(), "h.pdf")
    fails(capsys, ["--out", "p.parquet", "--plot", "h.pdf"], "--plot:", "h.pdf is the input file data/raw/eth_ucy/eth/H_img2world_uv.txt")
    checkpoint = Path("models/eth_ucy/eth/env.ckpt")
    checkpoint.parent.mkdir(parents=True)
    checkpoint.write_bytes(b"weights")
    fails(capsys, ["--out", "models/eth_ucy/eth/../eth/env.ckpt"], "--out:", "unknown format ('.ckpt')")
    os.symlink(checkpoint.resolve(), "ckpt.parquet")
    fails(capsys, ["--out", "ckpt.parquet"], "--out:", "ckpt.parquet is the input file models/eth_ucy/eth/env.ckpt")
    assert checkpoint.read_bytes() == b"weights" and Path("tracks.csv").stat().st_nlink == 2


def test_too_many_agents_in_one_call(untrained: Path, capsys) -> None:
    params = yaml.safe_load(Path("params.yaml").read_text())
    params["predict"]["max_agents"] = 3
    Path("params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    fails(capsys, ["--out", "p.parquet"], "tracks.csv:", "4 agents, more than predict.max_agents=3")
    assert leftovers() == []


def test_a_missing_output_folder_is_made_and_removed_again_on_failure(untrained: Path, capsys) -> None:
    """Outputs are created (as temporaries) before the networks load; a failure later removes them and
    the folders made for them: here the checkpoints are missing."""
    fails(capsys, ["--out", "new/deeper/p.csv", "--plot", "new/p.svg"], "models/eth_ucy/eth/env.ckpt:", "checkpoint of the env network is missing")
    assert not Path("new").exists()


def test_atomic_paths_all_or_none(tmp_path: Path) -> None:
    first, second = tmp_path / "a.csv", tmp_path / "sub" / "b.png"
    first.write_text("old")
    with pytest.raises(RuntimeError), atomic_paths([first, second]) as temporaries:
        assert [t.parent for t in temporaries] == [first.parent, second.parent] and all(t.exists() for t in temporaries)
        temporaries[0].write_text("new")
        raise RuntimeError("the second output failed")
    assert first.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    with atomic_paths([first, second]) as temporaries:
        temporaries[0].write_text("new")
        temporaries[1].write_text("plot")
    assert first.read_text() == "new" and second.read_text() == "plot"
    assert sorted(p.name for p in second.parent.iterdir()) == ["b.png"]
    with pytest.raises(OutputError, match="cannot write output here: not a directory"), atomic_paths([first / "c.csv"]):
        pass


def test_csv_and_pdf_outputs_and_a_failed_plot_writes_nothing(trained_fold: dict, capsys, monkeypatch: pytest.MonkeyPatch) -> None:
    rows = synthetic.walkers(4, 12, 0, 10, seed=7)
    pd.DataFrame(rows, columns=["frame", "agent_id", "x", "y"]).to_csv("tracks.csv", index=False)
    main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "p.parquet", "--k", "3", "--sampler", "iid"])
    main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "p.CSV", "--plot", "p.pdf", "--k", "3", "--sampler", "iid"])
    parquet, csv = pd.read_parquet("p.parquet"), pd.read_csv("p.CSV")
    assert list(csv.columns) == ["agent_id", "sample", "step", "frame", "x", "y"] and len(csv) == len(parquet) > 0
    np.testing.assert_allclose(csv[["x", "y"]].to_numpy(), parquet[["x", "y"]].to_numpy(), rtol=0, atol=1e-12)
    assert Path("p.pdf").read_bytes().startswith(b"%PDF")

    import potential_field.cli as cli

    def disk_full(*_args: object) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(cli, "save_figure", disk_full)
    fails(capsys, ["--out", "q.parquet", "--plot", "q.png", "--k", "3", "--sampler", "iid"], "q.png:", "no space left on device")
    assert not Path("q.parquet").exists() and not Path("q.png").exists() and not list(Path(".").glob(".q.*"))


def test_batches_do_not_change_the_predictions(trained_fold: dict) -> None:
    """Agents go through the networks eval.batch_size at a time with noise drawn once for all: batch 1
    gives batch 256's predictions (float rounding of the batched convolutions aside)."""
    rows = pd.DataFrame(synthetic.walkers(6, 8, 0, 10, seed=3), columns=["frame", "agent_id", "x", "y"])
    rows["frame"] = rows.groupby("agent_id").cumcount() * 10  # all 6 agents on frames 0..70: all predicted
    rows.to_csv("tracks.csv", index=False)
    main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "big.parquet", "--k", "4", "--sampler", "iid"])
    params = yaml.safe_load(Path("params.yaml").read_text())
    params["eval"]["batch_size"] = 1
    Path("params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "one.parquet", "--k", "4", "--sampler", "iid"])
    big, one = pd.read_parquet("big.parquet"), pd.read_parquet("one.parquet")
    assert big.agent_id.nunique() == 6
    assert big[["agent_id", "sample", "step", "frame"]].equals(one[["agent_id", "sample", "step", "frame"]])
    np.testing.assert_allclose(one[["x", "y"]].to_numpy(), big[["x", "y"]].to_numpy(), atol=1e-4)
