"""Cross-dataset evaluation: a fold's networks on another dataset's test targets (stage transfer@<pair>),
and reports/transfer.{json,md}."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from potential_field.errors import InputError
from potential_field.evaluation.evaluate import evaluate_split, model_context, potential_field_predictions
from potential_field.evaluation.transfer import transfer_stage
from potential_field.evaluation.transfer_report import transfer_markdown, transfer_report, transfer_scores


def _pair(train: str, train_benchmark: str, train_dataset: str, test: str, test_benchmark: str, test_dataset: str) -> dict:
    return {"train": train, "train_benchmark": train_benchmark, "train_dataset": train_dataset,
            "test": test, "test_benchmark": test_benchmark, "test_dataset": test_dataset}  # fmt: skip


def test_eth_networks_on_sdd_are_scored_on_the_sdd_targets_and_protocol(trained_fold: dict) -> None:
    """ETH/UCY networks (12 steps) on SDD's paper protocol (10 steps, 1/5-resolution pixels): the baselines
    are exactly those of the SDD fold's own evaluation (the same targets, the same protocol), and pf is
    scored on its first 10 steps."""
    params = trained_fold
    params["transfer"]["pairs"] = {"eth-to-paper": _pair("eth", "eth_ucy", "eth_ucy", "paper", "sdd", "sdd_raw")}
    results = transfer_stage("eth-to-paper", params, Path("data"), Path("models"), Path("metrics/transfer/eth-to-paper.json"))
    assert list(results) == params["transfer"]["methods"]  # the headline sampler only: no pf:<sampler> rows
    own = evaluate_split(benchmark="sdd", fold="paper", dataset="sdd_raw", split="test", params=params, data_root=Path("data"),
                         models_dir=Path("models/eth_ucy/eth"), model_dataset="eth_ucy", methods=["linear", "cvm", "cvm_s"])  # fmt: skip
    for baseline in ("linear", "cvm", "cvm_s"):
        assert results[baseline] == own[baseline]
    assert {"ADE@4s", "FDE@4s", "minADE_20@4s"} <= set(results["pf"])  # the SDD paper protocol's horizons
    assert "ADE@4.8s" not in results["pf"] and np.isfinite(results["pf"]["ADE"])
    assert results["pf"]["targets"] == results["cvm"]["targets"] > 0
    assert json.loads(Path("metrics/transfer/eth-to-paper.json").read_text()) == results


def test_a_shorter_horizon_scores_the_first_steps_of_the_same_rollout(trained_fold: dict) -> None:
    params = trained_fold
    files = json.loads(Path("data/trajectories/sdd_raw_splits.json").read_text())["paper"]["test"]
    dirs = [Path("data") / part / "sdd_raw" for part in ("fields", "patches", "neighbours")]
    context = model_context(Path("models/eth_ucy/eth"), *dirs, files, params, "sdd_raw", models=("full",), model_dataset="eth_ucy")
    assert context.steps == params["windows"]["sdd_raw"]["pred_len"] == 10
    scored = potential_field_predictions(context, {"pf": {"pf": params["sampler"]}}, 20, 0)["pf"]
    context.steps = None  # the networks' whole rollout
    whole = potential_field_predictions(context, {"pf": {"pf": params["sampler"]}}, 20, 0)["pf"]
    assert whole[0].shape[1] == params["windows"]["eth_ucy"]["pred_len"] == 12
    np.testing.assert_array_equal(scored[0], whole[0][:, :10])
    np.testing.assert_array_equal(scored[1]["pf"][0], whole[1]["pf"][0][:, :, :10])


def _metrics(tmp_path: Path, pair: str, methods: dict, own: dict, benchmark: str, fold: str) -> None:
    (tmp_path / "transfer").mkdir(parents=True, exist_ok=True)
    (tmp_path / "transfer" / f"{pair}.json").write_text(json.dumps(methods))
    (tmp_path / benchmark).mkdir(exist_ok=True)
    (tmp_path / benchmark / f"{fold}.json").write_text(json.dumps(own))


def test_the_report_says_whether_pf_beats_both_constant_velocity_baselines(tmp_path: Path) -> None:
    pairs = {"a-to-b": _pair("a", "x", "dx", "b", "y", "dy"), "b-to-a": _pair("b", "y", "dy", "a", "x", "dx")}
    single = lambda ade, fde: {"ADE": ade, "FDE": fde, "targets": 7}  # noqa: E731
    sampled = lambda ade, fde: {"minADE_20": ade, "minFDE_20": fde, "targets": 7}  # noqa: E731
    _metrics(tmp_path / "metrics", "a-to-b", {"cvm": single(1.0, 2.0), "cvm_s": sampled(0.5, 1.0), "pf": {**single(0.9, 1.9), **sampled(0.4, 1.1)}},
             {"pf": {**single(0.8, 1.5), **sampled(0.3, 0.6), "subsets": {}}}, "y", "b")  # fmt: skip
    _metrics(tmp_path / "metrics", "b-to-a", {"cvm": single(1.0, 2.0), "cvm_s": sampled(0.5, 1.0), "pf": {**single(1.1, 1.9), **sampled(0.4, 0.9)}},
             {"pf": {**single(0.8, 1.5), **sampled(0.3, 0.6)}}, "x", "a")  # fmt: skip
    scores = transfer_scores(pairs, tmp_path / "metrics", 20)
    assert list(scores) == ["a-to-b", "b-to-a"]
    assert scores["a-to-b"]["pf_beats_cvm"] is True and scores["a-to-b"]["pf_beats_cvm_s"] is False  # minFDE 1.1 > 1.0
    assert scores["b-to-a"]["pf_beats_cvm"] is False and scores["b-to-a"]["pf_beats_cvm_s"] is True  # ADE 1.1 > 1.0
    assert scores["a-to-b"]["methods"]["in_domain_pf"] == {"ADE": 0.8, "FDE": 1.5, "minADE_20": 0.3, "minFDE_20": 0.6, "targets": 7}
    markdown = transfer_markdown(scores, {"a-to-b": "m", "b-to-a": "px x 0.2"}, 20)
    assert "| a-to-b | dx -> dy | m | 7 | – | 1.00/2.00 | 0.90/1.90 | – | 0.80/1.50 | yes |" in markdown
    assert "| b-to-a | dy -> dx | px x 0.2 | 7 | – | 1.00/2.00 | 1.10/1.90 | – | 0.80/1.50 | **no** |" in markdown
    assert "| b-to-a | dy -> dx | px x 0.2 | 0.50/1.00 | 0.40/0.90 | – | 0.30/0.60 | yes |" in markdown
    assert "| a-to-b | dx -> dy | m | 0.50/1.00 | 0.40/1.10 | – | 0.30/0.60 | **no** |" in markdown
    transfer_report(pairs, tmp_path / "metrics", tmp_path / "reports", {"a-to-b": "m", "b-to-a": "px"}, 20)
    assert json.loads((tmp_path / "reports" / "transfer.json").read_text()) == json.loads(json.dumps(scores))
    assert "No transfer pair" in transfer_markdown({}, {}, 20)


def test_a_pair_without_its_metrics_names_the_stage_to_run(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"transfer/a-to-b.json: pair a-to-b's metrics \(run stage transfer@a-to-b\) is missing"):
        transfer_scores({"a-to-b": _pair("a", "x", "dx", "b", "y", "dy")}, tmp_path, 20)
