"""Stage ``training_curves``: a fold's learning curves from fixture training metrics, byte-reproducible,
and every missing or malformed history stopped with one error naming the file."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import pipeline.training_curves as stage
from conftest import compose_params
from potential_field.config import run_stage
from potential_field.errors import InputError
from potential_field.plotting.training_curves import NETWORKS, log_scale_helps, parse_curves, read_fold, training_curves


def record(epochs: int = 4, monitor: str = "val/loss", extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """A training record as the trainer writes it: losses falling by half per epoch, the last one best."""
    history = [
        {"epoch": e, "train/loss": 2.0 * 0.5**e, "val/loss": 3.0 * 0.5**e, **{key: (1.0 + k) * 0.9**e for k, key in enumerate(extra)}}
        for e in range(epochs)
    ]  # fmt: skip
    return {"monitor": monitor, "best_val": history[-1].get(monitor, 0.4), "best_epoch": epochs - 1, "epochs": epochs,
            "parameters": 10, "train_samples": 100, "val_samples": 20, "history": history}  # fmt: skip


def write_fold(metrics_dir: Path, fold: str) -> Path:
    """``metrics_dir/<fold>/``: the five networks and three fine-tuned variants."""
    folder = metrics_dir / fold
    folder.mkdir(parents=True)
    for net in NETWORKS:
        extra = ("val/ade_m", "val/fde_m", "val/rollout_ade") if net in ("motion", "speed", "social") else ()
        monitor = "val/rollout_ade" if extra else "val/loss"
        (folder / f"{net}.json").write_text(json.dumps(record(4, monitor, extra)))
    variants = {name: record(3 + i, "val/ade_m", ("val/ade_m", "val/fde_m")) for i, name in enumerate(("full", "inertial", "no_social"))}
    (folder / "finetune.json").write_text(json.dumps(variants))
    return folder


def test_a_fold_figure_is_written_and_byte_identical_on_a_second_call(tmp_path: Path) -> None:
    write_fold(tmp_path / "metrics", "zara1")
    first = training_curves(tmp_path / "metrics", ["zara1"], tmp_path / "a")
    second = training_curves(tmp_path / "metrics", ["zara1"], tmp_path / "b")
    assert first == [tmp_path / "a" / "zara1.png"]
    data = first[0].read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 20_000
    assert data == second[0].read_bytes()
    assert b"Software" not in data  # no matplotlib version stamp in the bytes


def test_parse_curves_keeps_every_logged_number_nan_where_an_epoch_lacks_it() -> None:
    run = record(3, "val/loss")
    run["history"][1]["val/ade_m"] = 0.7
    curves = parse_curves(run, Path("m.json"))
    assert curves.epochs.tolist() == [0, 1, 2]
    assert list(curves.series) == ["train/loss", "val/loss", "val/ade_m"]
    np.testing.assert_array_equal(curves.series["val/loss"], [3.0, 1.5, 0.75])
    np.testing.assert_array_equal(curves.series["val/ade_m"], [math.nan, 0.7, math.nan])
    assert (curves.best_epoch, curves.monitor, curves.best_val) == (2, "val/loss", 0.75)


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        ([1.0, 0.5, 0.1], True),  # 1.0 >= 10 x 0.1
        ([1.0, 0.5, 0.11], False),  # less than a decade
        ([-1.0, 50.0], False),  # a negative NLL: linear
        ([math.nan, 2.0, 20.0], True),  # a diverged epoch is ignored
        ([math.nan], False),
    ],
)
def test_log_scale_only_for_positive_losses_over_a_decade(values: list[float], expected: bool) -> None:
    assert log_scale_helps(np.array(values)) is expected


def _break(folder: Path, name: str, change) -> None:
    path = folder / name
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


@pytest.mark.parametrize(
    ("name", "change", "message"),
    [
        ("env.json", lambda d: d.pop("history"), "env.json: history: missing or empty"),
        ("env.json", lambda d: d.update(history=[]), "env.json: history: missing or empty"),
        ("inertial.json", lambda d: d["history"][2].pop("val/loss"), "inertial.json: history[2].val/loss: missing"),
        ("motion.json", lambda d: d["history"][1].update({"val/ade_m": "0.4"}), "motion.json: history[1].val/ade_m: must be a number, found '0.4'"),
        ("speed.json", lambda d: d["history"][3].update(epoch=4), "speed.json: history[3].epoch: expected 3 (epochs count from 0, one entry each), found 4"),
        ("speed.json", lambda d: d["history"][0].update(epoch=0.0), "speed.json: history[0].epoch: expected 0"),
        ("social.json", lambda d: d.update(best_epoch=4), "social.json: best_epoch: must be an epoch of the history (0 to 3), found 4"),
        ("social.json", lambda d: d.pop("monitor"), "social.json: monitor: must be the name"),
        ("finetune.json", lambda d: d["no_social"].pop("history"), "finetune.json: no_social.history: missing or empty"),
        ("finetune.json", lambda d: d["full"]["history"].__setitem__(0, [1]), "finetune.json: full.history[0]: expected an object"),
    ],
)
def test_a_missing_or_malformed_history_names_the_file_and_key(tmp_path: Path, name: str, change, message: str) -> None:
    folder = write_fold(tmp_path / "metrics", "zara1")
    _break(folder, name, change)
    with pytest.raises(InputError, match="^" + str(folder).replace("\\", "\\\\") + "/") as error:
        read_fold(folder)
    assert message in str(error.value)


def test_missing_and_unparsable_files_are_named(tmp_path: Path) -> None:
    folder = write_fold(tmp_path / "metrics", "zara1")
    (folder / "finetune.json").unlink()
    with pytest.raises(InputError, match="finetune.json: training metrics are missing"):
        read_fold(folder)
    (folder / "finetune.json").write_text("{}")
    with pytest.raises(InputError, match="finetune.json: expected a non-empty object"):
        read_fold(folder)
    (folder / "env.json").write_text('{"history": [\n  {"epoch": 0,}\n]}')
    with pytest.raises(InputError, match=r"env.json:2: not valid JSON"):
        read_fold(folder)


def test_the_stage_draws_each_fold_of_evaluations_and_a_bad_fold_writes_nothing(tmp_path: Path, monkeypatch, capsys) -> None:
    """Through the entry point, in a scratch directory: a figure per fold of ``evaluations``, nothing
    logged to MLflow (the dashboard logs the pictures); then one malformed file: one ``error:`` line
    naming it, exit code 2, no figure."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    params = compose_params(["profile=smoke"])
    Path("params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    folds = list(params["evaluations"])
    for fold in folds:
        write_fold(Path("metrics/train"), fold)
    run_stage(stage.main, [])
    expected = [Path("docs/figures/training") / f"{fold}.png" for fold in folds]
    assert capsys.readouterr().out == "training curves: " + ", ".join(map(str, expected)) + "\n"
    assert all(p.is_file() for p in expected) and not Path("mlflow.db").exists()
    for path in expected:
        path.unlink()
    _break(Path("metrics/train") / folds[-1], "env.json", lambda d: d.pop("history"))
    with pytest.raises(SystemExit) as exit_info:
        run_stage(stage.main, [])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: metrics/train/{folds[-1]}/env.json: history: missing")
    assert not any(p.exists() for p in expected)
