"""ADE/FDE and best-of-K against hand-computed values."""

import numpy as np
import pytest

from potential_field.evaluation import metrics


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
