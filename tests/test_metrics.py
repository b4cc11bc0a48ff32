"""ADE/FDE and best-of-K against hand-computed values, and the torch twin validation logs against them."""

import numpy as np
import pytest
import torch

from potential_field.evaluation import metrics
from potential_field.training.modules import displacement_errors_m


def test_ade_fde_hand_computed() -> None:
    truth = np.zeros((2, 3, 2))
    pred = np.array(
        [
            [[3.0, 4.0], [0.0, 0.0], [0.0, 1.0]],  # errors 5, 0, 1
            [[0.0, 2.0], [0.0, 2.0], [6.0, 8.0]],  # errors 2, 2, 10
        ]
    )
    assert metrics.ade(pred, truth) == pytest.approx(((5 + 0 + 1) / 3 + (2 + 2 + 10) / 3) / 2)
    assert metrics.fde(pred, truth) == pytest.approx((1 + 10) / 2)


def test_min_over_samples_per_agent_for_ade_and_fde_independently() -> None:
    truth = np.zeros((1, 2, 2))
    samples = np.array(
        [
            [
                [[1.0, 0.0], [9.0, 0.0]],  # ADE 5, FDE 9
                [[4.0, 0.0], [4.0, 0.0]],  # ADE 4, FDE 4
                [[0.0, 0.0], [12.0, 0.0]],  # ADE 6, FDE 12
                [[8.0, 0.0], [3.0, 0.0]],  # ADE 5.5, FDE 3
            ]
        ]
    )
    assert metrics.min_ade(samples, truth) == pytest.approx(4.0)
    assert metrics.min_fde(samples, truth) == pytest.approx(3.0)  # a different sample than the min ADE


def test_min_is_per_agent_then_mean() -> None:
    truth = np.zeros((2, 1, 2))
    samples = np.array([[[[1.0, 0.0]], [[3.0, 0.0]]], [[[5.0, 0.0]], [[2.0, 0.0]]]])  # agent 0: 1,3; agent 1: 5,2
    assert metrics.min_ade(samples, truth) == pytest.approx((1 + 2) / 2)


def test_up_to_horizon_interpolates_between_steps() -> None:
    # 0.4 s per step: 1 s is halfway between the 2nd (0.8 s) and 3rd (1.2 s) future steps.
    future = np.array([[[1.0, 0.0], [2.0, 0.0], [4.0, 2.0], [8.0, 0.0], [9.0, 0.0]]])
    np.testing.assert_allclose(
        metrics.up_to_horizon(future, 1.0, 0.4), [[[1.0, 0.0], [2.0, 0.0], [3.0, 1.0]]]
    )
    np.testing.assert_allclose(metrics.up_to_horizon(future, 2.0, 0.4), future)  # exactly step 5
    np.testing.assert_allclose(metrics.up_to_horizon(future, 0.4, 0.4), future[:, :1])


def test_errors_at_horizons_by_hand() -> None:
    # Truth at rest at the origin; prediction drifts 1 px per step along x.
    truth = np.zeros((1, 10, 2))
    pred = np.zeros((1, 10, 2))
    pred[0, :, 0] = np.arange(1, 11)
    at_1s_pred = metrics.up_to_horizon(pred, 1.0, 0.4)  # errors 1, 2, 2.5
    at_1s_truth = metrics.up_to_horizon(truth, 1.0, 0.4)
    assert metrics.ade(at_1s_pred, at_1s_truth) == pytest.approx((1 + 2 + 2.5) / 3)
    assert metrics.fde(at_1s_pred, at_1s_truth) == pytest.approx(2.5)
    assert metrics.fde(metrics.up_to_horizon(pred, 3.0, 0.4), metrics.up_to_horizon(truth, 3.0, 0.4)) == pytest.approx(7.5)


def test_horizon_beyond_the_prediction_is_refused() -> None:
    with pytest.raises(ValueError, match="outside"):
        metrics.up_to_horizon(np.zeros((1, 10, 2)), 4.4, 0.4)


def test_validation_and_report_give_the_same_errors_on_the_same_predictions() -> None:
    """The torch ADE/FDE that validation logs (agent-frame cells times meters per cell) and the numpy
    ones the report's metrics come from (meters) agree on the same predictions, single and best-of-K."""
    rng = np.random.default_rng(3)
    truth_cells, single_cells, samples_cells = rng.normal(size=(5, 12, 2)), rng.normal(size=(5, 12, 2)), rng.normal(size=(5, 20, 12, 2))
    metres_per_cell = 0.25  # a power of two: cells -> meters is exact, so the errors must agree to rounding of the means
    truth_m, single_m, samples_m = (a * metres_per_cell for a in (truth_cells, single_cells, samples_cells))
    single = displacement_errors_m(torch.from_numpy(single_cells), torch.from_numpy(truth_cells), metres_per_cell)
    best = displacement_errors_m(torch.from_numpy(samples_cells), torch.from_numpy(truth_cells)[:, None], metres_per_cell)
    assert single["ade_m"].item() == pytest.approx(metrics.ade(single_m, truth_m), rel=1e-12)
    assert single["fde_m"].item() == pytest.approx(metrics.fde(single_m, truth_m), rel=1e-12)
    assert best["min_ade_m"].item() == pytest.approx(metrics.min_ade(samples_m, truth_m), rel=1e-12)
    assert best["min_fde_m"].item() == pytest.approx(metrics.min_fde(samples_m, truth_m), rel=1e-12)
    assert single["ade_m"].item() != pytest.approx(best["min_ade_m"].item())  # the two branches are different numbers
