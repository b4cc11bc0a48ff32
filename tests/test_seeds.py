"""The training-seed pipeline (training.seeded, evaluation.seeds, seeds/dvc.yaml): the seed is the only
change, nothing of the default pipeline is touched, and the spread is computed as stated."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from conftest import compose_params
from pipeline.seeds_report import seed_metric_files
from potential_field.config import validate_params
from potential_field.errors import InputError
from potential_field.evaluation.evaluate import evaluate_stage
from potential_field.evaluation.seeds import evaluate_seed_fold, load_per_seed, spread, summarise, verdict
from potential_field.evaluation.seeds_report import seeds_markdown
from potential_field.training.seeded import SeedRoots, finetune_seed_fold, seed_roots, seeded_params, train_seed_fold


def test_spread_is_the_mean_and_the_sample_sd() -> None:
    # Hand-computed: mean (0.4 + 0.5 + 0.9) / 3 = 0.6; squared deviations 0.04 + 0.01 + 0.09 = 0.14, / (3 - 1) -> sd √0.07.
    assert spread([0.4, 0.5, 0.9]) == {"values": [0.4, 0.5, 0.9], "mean": 0.6, "sd": round(0.07**0.5, 6)}
    assert spread([0.3]) == {"values": [0.3], "mean": 0.3, "sd": 0.0}


def test_a_win_needs_the_same_sign_on_every_seed() -> None:
    assert verdict([-0.01, -0.02, -0.001]) == "a"
    assert verdict([0.01, 0.02, 0.03]) == "b"
    assert verdict([-0.05, -0.04, 0.001]) == "tie"
    assert verdict([-0.05, 0.0, -0.04]) == "tie"


def _scores(ade: float, fde: float) -> dict:
    return {"ADE": ade, "FDE": fde, "minADE_20": ade / 2, "minFDE_20": fde / 2, "collision_rate": 0.1}


def test_the_summary_spreads_each_fold_and_the_fold_mean_taken_per_seed() -> None:
    sampled = {"minADE_20": 0.5, "minFDE_20": 1.0}  # a sampled baseline (cvm_s): no single prediction
    per_seed = {
        0: {"eth": {"pf": _scores(1.0, 2.0), "cvm": _scores(1.1, 2.2), "cvm_s": sampled}, "hotel": {"pf": _scores(0.2, 0.4), "cvm": _scores(0.3, 0.5), "cvm_s": sampled}},
        1: {"eth": {"pf": _scores(1.2, 2.4), "cvm": _scores(1.1, 2.2), "cvm_s": sampled}, "hotel": {"pf": _scores(0.4, 0.6), "cvm": _scores(0.3, 0.5), "cvm_s": sampled}},
    }
    summary = summarise(per_seed, ["pf", "cvm", "cvm_s"], [["pf", "cvm"]])
    assert set(summary["methods"]["cvm_s"]["mean"]) == {"minADE_20", "minFDE_20"}
    assert summary["seeds"] == [0, 1] and summary["folds"] == ["eth", "hotel"]
    assert summary["methods"]["pf"]["eth"]["ADE"] == {"values": [1.0, 1.2], "mean": 1.1, "sd": round(0.02**0.5, 6)}
    # Fold means per seed: pf ADE (1.0 + 0.2) / 2 = 0.6 and (1.2 + 0.4) / 2 = 0.8, FDE 1.2 and 1.5; cvm 0.7 both times.
    assert summary["methods"]["pf"]["mean"]["ADE"]["values"] == [0.6, 0.8]
    assert summary["methods"]["cvm"]["mean"]["ADE"] == {"values": [0.7, 0.7], "mean": 0.7, "sd": 0.0}
    gap = summary["compare"]["pf - cvm"]["ADE"]
    assert gap["values"] == [-0.1, 0.1] and gap["mean"] == 0.0 and gap["verdict"] == "tie"
    text = seeds_markdown(summary, "eth_ucy")
    assert "| pf | 1.100 ± 0.141 / 2.200 ± 0.283 | 0.300 ± 0.141 / 0.500 ± 0.141 | 0.700 ± 0.141 / 1.350 ± 0.212 |" in text
    assert "| pf − cvm | ADE | -0.100, +0.100 | +0.000 ± 0.141 | tie (the sign differs between seeds) |" in text
    assert "| cvm_s | 0.500 ± 0.000 / 1.000 ± 0.000 | 0.500 ± 0.000 / 1.000 ± 0.000 | 0.500 ± 0.000 / 1.000 ± 0.000 |" in text
    assert "| cvm_s | – |" not in text and "| cvm_s | 0.500 / 1.000" not in text  # in the best-of-K table only
    with pytest.raises(ValueError, match="seed 1 has the folds"):
        summarise({**per_seed, 1: {"eth": per_seed[1]["eth"]}}, ["pf"], [])


def test_a_seed_run_changes_only_the_seed_and_writes_under_its_own_roots() -> None:
    params = compose_params()
    seeded = seeded_params(params, 2)
    assert seeded["train"]["common"]["seed"] == 2 and params["train"]["common"]["seed"] == 0
    seeded["train"]["common"]["seed"] = 0
    assert seeded == params
    assert seed_roots(params, 2, "hotel") == SeedRoots(2, "eth_ucy", "hotel")
    assert SeedRoots(2, "eth_ucy", "hotel").models_dir == Path("seeds/models/2/eth_ucy/hotel")
    assert SeedRoots(2, "eth_ucy", "hotel").evaluation_path == Path("seeds/metrics/2/eth_ucy/hotel.json")
    files = seed_metric_files(params)
    assert sorted(files) == [0, 1, 2] and files[0]["eth"] == Path("metrics/eth_ucy/eth.json")
    assert files[1]["zara2"] == Path("seeds/metrics/1/eth_ucy/zara2.json")
    with pytest.raises(InputError, match="--seed: seed 0 is not one of seeds.training"):
        seeded_params(params, 0)
    with pytest.raises(InputError, match="--fold: fold 'trajnet' is not one of seeds.folds"):
        seed_roots(params, 1, "trajnet")


@pytest.mark.parametrize(("argv", "expected"), [
    (["--seed", "0", "--fold", "eth"], "error: --seed: seed 0 is not one of seeds.training (1, 2)"),
    (["--seed", "1", "--fold", "trajnet"], "error: --fold: fold 'trajnet' is not one of seeds.folds (eth, hotel, univ, zara1, zara2)"),
])  # fmt: skip
def test_a_seed_stage_given_a_seed_or_fold_outside_the_seeds_config_stops_with_one_error_line(
    argv: list[str], expected: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import pipeline.seed_evaluate
    import pipeline.seed_finetune
    import pipeline.seed_train
    from potential_field.config import run_stage

    for stage in (pipeline.seed_train, pipeline.seed_finetune, pipeline.seed_evaluate):
        monkeypatch.setattr(stage, "load_params", lambda: compose_params())
        with pytest.raises(SystemExit) as stopped:
            run_stage(stage.main, argv)
        assert stopped.value.code == 2
        assert capsys.readouterr().err.strip().splitlines() == [expected]


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["seeds.training=[0,1]"], "seeds.training: 0 is train.common.seed"),
        (["seeds.training=[1,1]"], "seeds.training: an entry appears twice"),
        (["seeds.folds=[eth,trajnet]"], "seeds.folds: 'trajnet' is a fold of sdd"),
        (["seeds.folds=[eth,nowhere]"], "seeds.folds: 'nowhere' is not a key of evaluations"),
        (["seeds.compare=[[pf,linear]]"], "seeds.compare: 'linear' is not one of seeds.methods"),
    ],
)
def test_a_wrong_seeds_config_is_refused_naming_the_key(overrides: list[str], message: str, tmp_path: Path) -> None:
    with pytest.raises(InputError, match=message):
        validate_params(compose_params(overrides), tmp_path / "params.yaml")


def _digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(root.rglob("*")) if p.is_file()}


def test_a_seed_is_trained_evaluated_and_summarised_beside_the_default_run(trained_fold: dict) -> None:
    params = trained_fold | {"seeds": trained_fold["seeds"] | {"training": [1], "methods": ["cvm", "pf"], "compare": [["pf", "cvm"]]}}
    default_models = _digest(Path("models/eth_ucy/eth"))
    default = evaluate_stage(benchmark="eth_ucy", fold="eth", dataset="eth_ucy", params=params, data_root=Path("data"),
                             models_dir=Path("models/eth_ucy/eth"), out_path=Path("metrics/eth_ucy/eth.json"))  # fmt: skip
    trained = train_seed_fold(params, 1, "eth")
    finetune_seed_fold(params, 1, "eth")
    roots = seed_roots(params, 1, "eth")
    seeded = evaluate_seed_fold(seeded_params(params, 1), "eth", roots.models_dir, roots.evaluation_path)
    assert set(trained) == {"env", "inertial", "motion", "speed", "social"}
    assert {p.name for p in roots.models_dir.glob("*.ckpt")} == {f"{net}.ckpt" for net in trained}
    assert json.loads(roots.evaluation_path.read_text()) == seeded and list(seeded) == ["cvm", "pf", "pf:iid", "pf:qmc", "pf:qmc_narrow", "pf:mixture", "pf:endpoint", "pf:modes"]
    assert _digest(Path("models/eth_ucy/eth")) == default_models  # the default run is untouched
    assert (roots.models_dir / "env.ckpt").read_bytes() != Path("models/eth_ucy/eth/env.ckpt").read_bytes()  # the seed changed the training
    assert seeded["cvm"] == default["cvm"]  # the same targets and sampling seed: a baseline does not move
    summary = summarise(load_per_seed(seed_metric_files(params)), ["cvm", "pf"], [["pf", "cvm"]])
    assert summary["methods"]["pf"]["eth"]["ADE"]["values"] == [default["pf"]["ADE"], seeded["pf"]["ADE"]]
