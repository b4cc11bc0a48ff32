"""Stage ``fields_report``: every measure against a hand-computed value, the stage on the tiny trained
fold, its MLflow metrics and its errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from potential_field.errors import InputError
from potential_field.evaluation.dashboard import committed_records, log_committed_field_measures
from potential_field.evaluation.field_measures import (
    angular_errors, auc, constant_velocity_direction, descent_along_u, masked_squared_error, net_turn, rank_correlation, within_sigmas,
)  # fmt: skip
from potential_field.evaluation.fields_report import (
    constant_velocity_field, direction_summary, fields_report, force_summary, inertial_summary,
)  # fmt: skip
from potential_field.evaluation.fields_tables import FIELDS_PREFIX, fields_markdown, log_field_metrics, log_fields_report, scalar_metrics
from potential_field.fields.occupancy import walked_cells
from potential_field.fields.potential import potential_values_batch
from potential_field.fields.raster import rasterize_potentials
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell, transform_points
from potential_field.plotting.fields_metrics_figures import FAMILIES, fields_metrics_figures
from potential_field.tracking import evaluation_metrics

HW = (32, 32)


def test_masked_squared_error_pools_the_masked_cells() -> None:
    pred, target = np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[0.0, 2.0], [1.0, -4.0]])
    mask = np.array([[True, True], [True, False]])
    assert masked_squared_error(pred, target, mask) == (1.0 + 0.0 + 4.0, 3)


def test_auc_perfect_flat_reversed_and_ties() -> None:
    positive = np.array([False, False, True, True])
    assert auc(np.array([0.1, 0.2, 0.8, 0.9]), positive) == 1.0  # a field that is the truth
    assert auc(np.full(4, 0.3), positive) == 0.5  # a flat field
    assert auc(np.array([0.9, 0.8, 0.2, 0.1]), positive) == 0.0
    # positives {2, 3} against negatives {1, 2}: 2 > 1, 2 = 2 (one half), 3 > 1, 3 > 2 -> 3.5 of 4 pairs
    assert auc(np.array([1.0, 2.0, 2.0, 3.0]), np.array([False, True, False, True])) == 0.875
    assert np.isnan(auc(np.ones(3), np.ones(3, bool)))


def test_descent_of_a_left_to_right_potential_is_its_slope() -> None:
    cols = np.arange(32, dtype=np.float64)
    field = np.broadcast_to(1.0 - 2.0 * cols / 31.0, (4, 32))  # +1 at the left edge, -1 at the right (Eq. 7, uniform steps)
    np.testing.assert_allclose(descent_along_u(field), 2.0 / 31.0)
    assert not descent_along_u(np.zeros((4, 32))).any()


def _constant_field(direction: tuple[float, float], n: int = 1) -> torch.Tensor:
    return torch.tensor(direction, dtype=torch.float32).view(1, 2, 1, 1).expand(n, 2, *HW).contiguous()


def test_angular_error_is_zero_for_the_truth_and_the_angle_otherwise() -> None:
    positions = torch.tensor([[[12.0, 16.0], [13.5, 16.2], [20.0, 5.0]]])
    truth = torch.tensor([[[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]]])
    assert angular_errors(_constant_field((1.0, 0.0)), positions, truth).abs().max() == 0.0
    np.testing.assert_allclose(angular_errors(_constant_field((0.0, 1.0)), positions, truth).numpy(), np.pi / 2, rtol=1e-6)
    np.testing.assert_allclose(angular_errors(_constant_field((-1.0, 1.0)), positions, truth).numpy(), 3 * np.pi / 4, rtol=1e-6)


def test_constant_velocity_heading_and_its_fallback() -> None:
    past = torch.tensor([[[0.0, 0.0], [3.0, 4.0]], [[2.0, 2.0], [2.0, 2.0]]])
    np.testing.assert_allclose(constant_velocity_direction(past).numpy(), [[0.6, 0.8], [1.0, 0.0]])


def test_within_sigmas() -> None:
    hits = within_sigmas(np.array([0.5, -1.5, 2.5, 4.0]), np.array([1.0, 1.0, 1.0, 4.0]))
    assert hits.tolist() == [[True, False, False, False], [True, True, False, True]]  # sigma 1, 1, 1, 2


def test_net_turn() -> None:
    past = np.array([[[0.0, 0.0], [1.0, 0.0]]] * 4)
    future = np.array([[[2.0, 0.0], [5.0, 0.0]], [[1.0, 1.0], [1.0, 3.0]], [[0.0, 0.0], [-3.0, 0.0]], [[1.0, 0.1], [1.0, 0.1]]])
    turn = net_turn(past, future, min_step=0.5, min_moved=1.0)
    np.testing.assert_allclose(turn[:3], [0.0, np.pi / 2, np.pi])
    assert np.isnan(turn[3])  # it hardly moves: no turn to measure


def test_rank_correlation() -> None:
    x = np.array([1.0, 2.0, 3.0, 4.0, np.nan])
    assert rank_correlation(x, np.array([10.0, 20.0, 25.0, 90.0, 1.0])) == pytest.approx(1.0)
    assert rank_correlation(x, -x) == pytest.approx(-1.0)
    assert np.isnan(rank_correlation(x, np.ones(5)))


def test_walked_cells_follow_the_label_rasters_visited_rule() -> None:
    """A track along a row boundary: the walked cells are the ones the label raster marks visited."""
    geometry = PatchGeometry.centred(32, 32, 0.75)
    track = np.stack([np.linspace(-20.0, 20.0, 81), np.full(81, 0.3)], axis=1)[None]  # world meters, across the whole patch
    world_to_cell = agent_world_to_cell(track[:, 32:40], geometry)  # the track runs along row 16.0, a cell boundary
    cells = transform_points(world_to_cell, track)
    _, visited = rasterize_potentials(cells, potential_values_batch(cells), np.ones((1, 81), bool), geometry.hw, 1.5)
    walked = walked_cells(track, np.ones((1, 81), bool), world_to_cell, geometry.hw, 1.5, geometry.metres_per_cell)
    assert walked.sum() == 2 * 32 and np.array_equal(walked, visited)  # rows 15 and 16, every column
    gap = np.ones((1, 81), bool)
    gap[0, 38:41] = False  # three lost points: two polylines 2 m apart, the middle of the gap is not walked
    assert walked_cells(track, gap, world_to_cell, geometry.hw, 1.5, geometry.metres_per_cell).sum() < walked.sum()


def test_a_constant_velocity_walker_has_the_constant_velocity_field() -> None:
    """The full-sample label of an agent walking at constant velocity is its constant-velocity field: error 0."""
    cells = np.stack([np.arange(20) * 0.8 + 4.0, np.full(20, 16.2)], axis=1)[None]
    label, visited = rasterize_potentials(cells, potential_values_batch(cells), np.ones((1, 20), bool), HW, 1.5)
    field = constant_velocity_field(cells[:, :8], 12, HW, 1.5)
    assert masked_squared_error(field, label, visited) == (0.0, int(visited.sum()))


def _arrays() -> dict[str, np.ndarray]:
    """Two targets, three steps, hand-made: errors in radians, the second target's last step standing."""
    deg = np.radians
    return {
        "moving": np.array([[True, True, True], [True, True, False]]),
        "step_m": np.array([[0.5, 0.05, 0.4], [0.3, 0.2, 0.0]]),
        "error_O_I": deg(np.array([[10.0, 20.0, 30.0], [40.0, 50.0, 0.0]])),
        "error_O_X": deg(np.array([[5.0, 5.0, 5.0], [60.0, 5.0, 0.0]])),
        "error_O": deg(np.array([[6.0, 4.0, 10.0], [45.0, 4.0, 0.0]])),
        "error_cvm": deg(np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 0.0]])),
        "var_O_I": np.full((2, 3), deg(25.0) ** 2), "var_O_X": np.full((2, 3), deg(5.0) ** 2), "var_O": np.full((2, 3), deg(5.0) ** 2),
        "speed_residual": np.array([[0.5, 1.5, 0.0], [3.0, -0.5, 0.1]]), "speed_var": np.ones((2, 3)),
        "weight": np.array([[0.2, 0.4, 0.6], [0.9, 0.7, 0.0]]), "turn": deg(np.array([45.0, 5.0])),
        "visited_cells": np.array([4, 6]), "se_phi": np.array([1.0, 2.0]), "se_cvm": np.array([4.0, 1.0]),
        "has_neighbour": np.array([True, False]),
        "force_m": np.array([[0.2, 0.4, 0.0], [0.0, 0.0, 0.0]]), "neighbour_m": np.array([[0.3, 1.2, 9.0], [np.inf, np.inf, np.inf]]),
        "force_cells_mean_m": np.array([0.1, 0.0]), "force_cells_max_m": np.array([0.5, 0.0]),
    }  # fmt: skip


def test_direction_summary_by_hand() -> None:
    out = direction_summary(_arrays(), walking_step_m=0.1)
    assert out["steps"] == 5
    # walking (>= 0.1 m): four steps, the first target's second (0.05 m) left out: O_I 10 30 40 50 (median 35), O 6 10 45 4 (8)
    assert out["walking_steps"] == 4 and out["walking_step_m"] == 0.1
    assert out["angular_error_median_deg_walking"]["O_I"] == pytest.approx(35.0)
    assert out["angular_error_median_deg_walking"]["O"] == pytest.approx(8.0)
    # five moving steps each: O_I 10 20 30 40 50 (median 30), O 4 4 6 10 45 (median 6)
    assert out["angular_error_median_deg"]["O_I"] == pytest.approx(30.0)
    assert out["angular_error_median_deg"]["O"] == pytest.approx(6.0)
    assert out["angular_error_median_deg"]["cvm"] == pytest.approx(1.0)
    # O 6 4 10 45 4 beats O_X 5 5 5 60 5 on 3 of 5 steps, and O_I 10 20 30 40 50 on 4 of 5
    assert out["fused_closer_than"] == {"O_X": pytest.approx(0.6), "O_I": pytest.approx(0.8)}
    # within 1σ = 5° of O: 4, 4 -> 2 of 5 ; within 2σ = 10°: 6, 4, 10, 4 -> 4 of 5
    assert out["angle_coverage"]["O"] == {"1sigma": pytest.approx(0.4), "2sigma": pytest.approx(0.8)}
    assert out["angle_coverage_1sigma"] == out["angle_coverage"]["O"]["1sigma"]
    # speeds (every step): |r| <= 1 at 0.5, 0, 0.5, 0.1 -> 4 of 6; <= 2 adds 1.5 -> 5 of 6; per step 1σ: [1/2, 1/2, 1]
    assert out["speed_coverage_1sigma"] == pytest.approx(4 / 6) and out["speed_coverage_2sigma"] == pytest.approx(5 / 6)
    assert out["speed_coverage_per_step"]["1sigma"] == pytest.approx([0.5, 0.5, 1.0])
    assert out["fusion_weight_mean"] == pytest.approx((0.2 + 0.4 + 0.6 + 0.9 + 0.7) / 5)
    assert out["fusion_weight_turn_spearman"] is None  # two agents: no rank correlation
    assert out["fusion_weight_by_turn"]["agents"] == [1, 0, 1, 0]  # 5° and 45°
    assert out["fusion_weight_by_turn"]["mean"] == [pytest.approx(0.8), None, pytest.approx(0.4), None]


def test_inertial_and_force_summaries_by_hand() -> None:
    arrays = _arrays()
    assert inertial_summary(arrays) == {"cells": 10, "mse": {"phi": pytest.approx(0.3), "cvm": pytest.approx(0.5)}}
    force = force_summary(arrays, 0.5, 2.0)
    assert force["mean_by_distance_m"] == [pytest.approx(0.2), None, pytest.approx(0.4), None] and force["steps_by_distance"] == [1, 0, 1, 0]
    assert force["with_neighbours_mean_m"] == pytest.approx(0.2)  # (0.2 + 0.4 + 0) / 3
    assert force["without_neighbours"] == {"targets": 1, "mean_m": 0.0, "max_m": 0.0}


def test_tables_and_mlflow_names() -> None:
    measures = {"targets": 3, "angular_error_median_deg": {"O": 6.0, "cvm": None}, "force": {"mean_by_distance_m": [0.1]}, "ok": True}
    assert scalar_metrics(measures) == {"targets": 3.0, "angular_error_median_deg/O": 6.0}


@pytest.fixture
def one_fold(trained_fold: dict) -> dict:
    """The tiny trained project's params with the trained fold (eth) as its only evaluation."""
    trained_fold["evaluations"] = {"eth": trained_fold["evaluations"]["eth"]}
    return trained_fold


def test_stage_on_the_tiny_trained_fold(one_fold: dict, tmp_path: Path) -> None:
    report, agents = fields_report(one_fold, Path("data"), Path("models"))
    measures = report["eth_ucy"]["eth"]
    for key in ("walkability_auc", "angular_error_median_deg", "angle_coverage_1sigma", "angle_coverage_2sigma", "targets"):
        assert key in measures
    assert set(measures["angular_error_median_deg"]) == {"O_I", "O_X", "O", "cvm"}
    assert measures["targets"] > 0 and 0.0 <= measures["walkability_auc"] <= 1.0
    assert measures["environment"]["pieces"] > 0 and measures["environment"]["mse"]["flat"] > 0
    assert 0.0 <= measures["angle_coverage_1sigma"] <= measures["angle_coverage_2sigma"] <= 1.0
    assert measures["force"]["without_neighbours"]["max_m"] in (None, 0.0)  # ρ masks F where no neighbour is
    assert json.loads(json.dumps(report)) == report  # plain JSON: no NaN, no numpy scalars
    again, _ = fields_report(one_fold, Path("data"), Path("models"))
    assert again == report
    markdown = fields_markdown(report, "Reproduce: `dvc repro fields_report`.")
    assert "| κ: walkability AUC, −∂P̂_I/∂col (headline) | 0.5 | " in markdown and "## eth_ucy" in markdown
    written = fields_metrics_figures(report, agents, tmp_path / "figures")
    assert [p.name for p in written] == [f"{name}.png" for name in FAMILIES]
    assert all(p.read_bytes().startswith(b"\x89PNG") for p in written)


def test_measures_go_onto_the_folds_pf_run(one_fold: dict) -> None:
    import mlflow

    pf = {"targets": 5, "ADE": 0.5, "FDE": 1.0, "subsets": {"near_2m": {"targets": 2, "ADE": 0.4}}}
    Path("metrics/eth_ucy").mkdir(parents=True, exist_ok=True)
    Path("metrics/eth_ucy/eth.json").write_text(json.dumps({"pf": pf, "cvm": {"targets": 5, "ADE": 0.6}}))
    report = {"eth_ucy": {"eth": {"targets": 5, "walkability_auc": 0.6, "angular_error_median_deg": {"O": 6.0}}}}
    first = log_fields_report(report, one_fold, Path("metrics"))  # no evaluate run yet: it is logged first
    second = log_fields_report(report, one_fold, Path("metrics"))
    assert first == second
    run = mlflow.get_run(first[0])
    assert run.data.metrics[f"{FIELDS_PREFIX}walkability_auc"] == 0.6 and run.data.metrics["test/ADE"] == 0.5
    assert run.data.metrics[f"{FIELDS_PREFIX}angular_error_median_deg/O"] == 6.0 and run.data.tags["method"] == "pf"
    kept = log_field_metrics("eth_ucy", "eth", "eth_ucy", evaluation_metrics(pf), {"walkability_auc": 0.9}, only_missing=True)
    assert kept == first[0] and mlflow.get_run(kept).data.metrics[f"{FIELDS_PREFIX}walkability_auc"] == 0.6
    Path("metrics/eth_ucy/eth.json").write_text(json.dumps({"cvm": {"targets": 5, "ADE": 0.6}}))
    with pytest.raises(InputError, match=r"metrics/eth_ucy/eth.json: no `pf` metrics to attach the field measures of fold 'eth' to"):
        log_fields_report(report, one_fold, Path("metrics"))
    Path("metrics/eth_ucy/eth.json").unlink()
    with pytest.raises(InputError, match=r"the evaluation of fold 'eth' is missing \(written by stage evaluate@eth; rerun it: dvc repro evaluate@eth\)"):
        log_fields_report(report, one_fold, Path("metrics"))


def test_the_dashboard_adds_the_committed_measures_once(one_fold: dict) -> None:
    import mlflow

    pf = {"targets": 5, "ADE": 0.5}
    Path("metrics/eth_ucy").mkdir(parents=True, exist_ok=True)
    Path("metrics/eth_ucy/eth.json").write_text(json.dumps({"pf": pf}))
    Path("reports").mkdir(exist_ok=True)
    Path("reports/fields.json").write_text(json.dumps({"eth_ucy": {"eth": {"walkability_auc": 0.7}}}))
    records = committed_records(Path.cwd(), one_fold)
    first = log_committed_field_measures(Path.cwd(), one_fold, records)
    assert mlflow.get_run(first[0]).data.metrics[f"{FIELDS_PREFIX}walkability_auc"] == 0.7
    assert log_committed_field_measures(Path.cwd(), one_fold, records) == first
    Path("reports/fields.json").write_text('{"eth_ucy": ')
    with pytest.raises(InputError, match="reports/fields.json:1: not valid JSON"):
        log_committed_field_measures(Path.cwd(), one_fold, records)


def test_a_fold_without_a_network_or_a_scene_image_stops_naming_it(one_fold: dict) -> None:
    image = Path(one_fold["data"]["eth_ucy"]["root"]) / "eth" / one_fold["data"]["eth_ucy"]["image"]
    moved = image.with_suffix(".moved")
    shutil.move(image, moved)
    with pytest.raises(InputError, match=str(image)):
        fields_report(one_fold, Path("data"), Path("models"))
    shutil.move(moved, image)
    Path("models/eth_ucy/eth/finetuned/full.ckpt").unlink()
    with pytest.raises(InputError, match=r"fold 'eth' has no fine-tuned 'full' model \(run stage finetune@eth\)"):
        fields_report(one_fold, Path("data"), Path("models"))
    Path("models/eth_ucy/eth/speed.ckpt").unlink()
    with pytest.raises(InputError, match=r"fold 'eth' has no trained speed network \(run stage train@eth\)"):
        fields_report(one_fold, Path("data"), Path("models"))
