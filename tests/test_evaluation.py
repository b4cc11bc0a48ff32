"""Evaluation: collisions and KDE NLL against hand/scipy values, coordinates, and every method
(baselines and the potential-field ablations) on the same targets of a tiny trained fold."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import gaussian_kde

from potential_field.evaluation.collisions import WindowMembers, collided, collided_within
from potential_field.evaluation.evaluate import FoldTargets, Protocol, cvm_s_samples, evaluate_fold, evaluate_stage, sample_scores, score, to_eval_coordinates
from potential_field.evaluation.likelihood import kde_nll


def test_collision_needs_presence_and_the_radius() -> None:
    # Window 0: members 0 (target), 1, 2; window 1: member 3 (target) alone.
    member_window = np.array([0, 0, 0, 1])
    pairs = WindowMembers(np.array([0, 3]), member_window)
    member_xy = np.zeros((4, 2, 2))
    member_xy[1] = [[5.0, 5.0], [1.0, 0.15]]  # within 0.2 m of the target's step-1 prediction (1, 0)
    member_xy[2] = [[0.0, 0.1], [9.0, 9.0]]
    present = np.ones((4, 2), bool)
    predicted = np.array([[[0.5, 0.0], [1.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]]])
    assert collided(predicted, pairs, member_xy, present, 0.2).tolist() == [True, False]
    present[1, 1] = False  # member 1 is not there at that step; member 2 at step 0 is 0.5 m away
    assert collided(predicted, pairs, member_xy, present, 0.2).tolist() == [False, False]
    assert collided(predicted, pairs, member_xy, present, 0.6).tolist() == [True, False]
    assert collided_within(predicted, pairs, member_xy, present, [0.2, 0.6]).tolist() == [[False, False], [True, False]]  # one search


def test_the_group_radius_counts_what_the_collision_radius_misses() -> None:
    """Two targets walking +x at 1 m/s (CVM exact), 1 m apart in one window, and a neighbour standing
    0.3 m beside the first one's path: the first collides at 0.5 m, not at 0.2 m; the second (passing the
    neighbour 0.67 m off at most) is the one approaching it (1.83 m ahead, closing at 0.99 m/s, 0.3 m off)."""
    xy = np.zeros((3, 5, 2))
    xy[0, :, 0] = [-0.4, 0.0, 0.4, 0.8, 1.2]  # target 0
    xy[1] = [0.8, 0.3]  # the standing neighbour
    xy[2, :, 0] = xy[0, :, 0] - 1.0  # target 1
    targets = FoldTargets(
        xy=xy[[0, 2]], scene=np.array(["a", "a"]), members=WindowMembers(np.array([0, 2]), np.zeros(3, int)),
        member_future_xy=xy[:, 2:], member_future_present=np.ones((3, 3), bool),
        member_observed_xy=xy[:, :2], member_observed_present=np.ones((3, 2), bool), seconds_per_step=0.4,
    )  # fmt: skip
    cfg = {"methods": ["cvm"], "collision_radius_m": 0.2, "group_collision_radius_m": 0.5,
           "subsets": {"near_radius_m": 2.0, "approach_min_distance_m": 1.0, "closing_speed_mps": 0.2, "approach_radius_m": 1.0}}  # fmt: skip
    cvm = evaluate_fold(targets, 2, cfg, 0)["cvm"]
    assert (cvm["targets"], cvm["collision_rate"], cvm["collision_rate_group"]) == (2, 0.0, 0.5)
    assert cvm["subsets"]["near_2m"] == {key: value for key, value in cvm.items() if key != "subsets"}  # both targets, 1 m apart
    assert cvm["subsets"]["approaching"] == {"targets": 1, "collision_rate": 0.0, "collision_rate_group": 0.0, "ADE": 0.0, "FDE": 0.0}


def test_kde_nll_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    samples = rng.normal(size=(3, 20, 2, 2))
    truth = rng.normal(size=(3, 2, 2))
    expected = -np.mean([gaussian_kde(samples[n, :, t].T).logpdf(truth[n, t])[0] for n in range(3) for t in range(2)])
    assert kde_nll(samples, truth, min_variance=0.0) == pytest.approx(expected, rel=1e-9)


def test_kde_nll_is_floored_for_far_truth() -> None:
    samples = np.zeros((1, 20, 1, 2)) + np.random.default_rng(1).normal(scale=0.01, size=(1, 20, 1, 2))
    assert kde_nll(samples, np.full((1, 1, 2), 100.0)) == pytest.approx(20.0)


def test_pixels_through_inverse_homography() -> None:
    world = np.array([[[0.4, 0.8]], [[1.0, 1.0]]])
    to_px = {"a": np.diag([1 / 0.04, 1 / 0.04, 1.0]), "b": np.eye(3)}
    np.testing.assert_allclose(to_eval_coordinates(world, np.array(["a", "b"]), to_px), [[[10.0, 20.0]], [[1.0, 1.0]]])


def test_paper_protocol_scales_units_and_adds_horizons() -> None:
    np.testing.assert_allclose(to_eval_coordinates(np.array([[[10.0, 5.0]]]), np.array(["a"]), {"a": np.eye(3)}, 0.2), [[[2.0, 1.0]]])
    truth = np.zeros((1, 10, 2))
    single = truth.copy()
    single[0, :, 1] = np.arange(1, 11)  # 1 px off per step
    samples = np.stack([single, truth], axis=1)  # one exact sample
    scores = score(truth, single, samples, {"collision_rate": 0.0}, None, Protocol(horizons_s=(1.0, 4.0), seconds_per_step=0.4))
    assert scores["ADE@1s"] == pytest.approx((1 + 2 + 2.5) / 3) and scores["FDE@1s"] == pytest.approx(2.5)
    assert scores["FDE@4s"] == scores["FDE"] == pytest.approx(10.0)
    assert scores["minFDE_2@1s"] == 0.0 and scores["minADE_2@4s"] == 0.0
    assert Protocol.of({"datasets": {"sdd_raw": {"pixel_scale": 0.2, "horizons_s": [1, 2]}}}, "sdd_raw", 0.4) == Protocol(0.2, (1.0, 2.0), 0.4)
    assert Protocol.of({}, "eth_ucy", 0.4) == Protocol(1.0, (), 0.4)


def test_every_method_on_the_same_targets_of_a_trained_fold(trained_fold: dict) -> None:
    tensors = trained_fold
    results = evaluate_stage(benchmark="eth_ucy", fold="eth", dataset="eth_ucy", params=tensors, data_root=Path("data"),
                             models_dir=Path("models/eth_ucy/eth"), out_path=Path("metrics/eth_ucy/eth.json"))  # fmt: skip
    methods = tensors["eval"]["methods"]
    compared = [f"pf:{name}" for name in tensors["samplers"]]  # pf with each sampler, next to pf (the headline sampler)
    cvm_s_compared = [f"cvm_s:{name}" for name, cfg in tensors["samplers"].items() if cfg["name"] in ("iid", "qmc")]  # next to cvm_s
    assert cvm_s_compared == ["cvm_s:iid", "cvm_s:qmc", "cvm_s:qmc_narrow"]
    expected = [*methods[: methods.index("pf") + 1], *compared, *methods[methods.index("pf") + 1 :]]
    at = expected.index("cvm_s") + 1
    assert list(results) == [*expected[:at], *cvm_s_compared, *expected[at:]]
    assert len({r["targets"] for r in results.values()}) == 1
    for key in compared:
        assert {"minADE_20", "minFDE_20", "kde_nll", "coverage_50", "coverage_90"} <= set(results[key]) and "ADE" not in results[key]
        assert 0.0 <= results[key]["coverage_50"] <= results[key]["coverage_90"] <= 1.0
    headline = next(key for key, cfg in tensors["samplers"].items() if cfg == tensors["sampler"])  # the compared entry configured as the headline
    assert {k: v for k, v in results["pf"].items() if k.startswith(("min", "kde", "coverage"))} == {
        k: v for k, v in results[f"pf:{headline}"].items() if k.startswith(("min", "kde", "coverage"))
    }  # the same config draws the same samples under either name
    assert tensors["sampler"]["name"] == "modes"  # the headline: the stage-wise networks learn none, so pf_stagewise has no samples
    assert {"ADE", "FDE", "collision_rate"} <= set(results["pf_stagewise"]) and not any(k.startswith(("min", "kde", "coverage")) for k in results["pf_stagewise"])
    for method in ("pf", "pf_no_social", "pf_inertial", "pf_switch_no_social", "pf_switch_inertial"):
        assert {"ADE", "FDE", "minADE_20", "minFDE_20", "collision_rate", "collision_rate_group", "kde_nll"} <= set(results[method])
        assert 0.0 <= results[method]["collision_rate"] <= results[method]["collision_rate_group"] <= 1.0
        assert set(results[method]["subsets"]) == {"near_2m", "approaching"}
        for subset in results[method]["subsets"].values():
            assert subset == {"targets": 0} or set(subset) == set(results[method]) - {"subsets"}
    assert results["pf"]["ADE"] != results["pf_switch_no_social"]["ADE"]  # the social force moves the rollout
    assert results["pf"]["ADE"] != results["pf_stagewise"]["ADE"]  # fine-tuning changed the networks
    assert results["pf_no_social"]["ADE"] != results["pf_switch_no_social"]["ADE"]  # a model of its own, not a switch
    assert "kde_nll" not in results["cvm"] and "kde_nll" in results["cvm_s"]
    assert results["cvm_s:iid"] == sample_scores(results["cvm_s"])  # the headline cvm_s is iid: the same samples
    assert "ADE" not in results["cvm_s:qmc"] and results["cvm_s:qmc"]["minADE_20"] != results["cvm_s"]["minADE_20"]
    assert json.loads(Path("metrics/eth_ucy/eth.json").read_text()) == results


def test_cvm_s_with_qmc_takes_its_temperature() -> None:
    # Last velocity (1, 0): each sample's heading angle is sigma · t · z, so t = 0.5 halves every angle.
    observed = np.tile(np.array([[0.0, 0.0], [1.0, 0.0]]), (3, 1, 1))
    cfg = {"k_samples": 5, "cvm_s": {"heading_sigma_deg": 20.0}}
    angles = {t: (lambda s: np.arctan2(s[..., -1, 1], s[..., -1, 0] - 1.0))(cvm_s_samples(observed, 3, cfg, 0, {"name": "qmc", "social_force": True, "temperature": t}))
              for t in (1.0, 0.5)}  # fmt: skip
    assert np.abs(angles[1.0]).max() > 0.1
    np.testing.assert_allclose(angles[0.5], 0.5 * angles[1.0], rtol=1e-12, atol=1e-12)
