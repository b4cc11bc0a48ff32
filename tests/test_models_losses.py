"""Each loss against a number computed by hand on a tiny case."""

import math

import pytest
import torch

from potential_field.models.losses import (
    beta_weighted,
    direction_nll,
    force_smoothness,
    masked_field_loss,
    relative_field_loss,
    social_loss,
    speed_nll,
)

LOG_2PI = math.log(2 * math.pi)


def gaussian_nll(x: float, mean: float, var: float) -> float:
    return 0.5 * (math.log(var) + (x - mean) ** 2 / var + LOG_2PI)


def field(*rows: list[float]) -> torch.Tensor:
    """(1, 1, H, W) from nested rows."""
    return torch.tensor(rows, dtype=torch.float32)[None, None]


def mask(*rows: list[bool]) -> torch.Tensor:
    return torch.tensor(rows)[None, None]


def test_masked_field_loss_hand_case() -> None:
    # Sample 1: squared errors [[0.25, 0], [1, 0]], visited on the diagonal -> 0.25 + 0.01·1.
    # Sample 2: error 1 on all four cells, all visited -> 4. Batch mean (0.26 + 4) / 2.
    pred = torch.cat([field([0.5, 0.0], [1.0, -1.0]), field([0.0, 0.0], [0.0, 0.0])])
    target = torch.cat([field([1.0, 0.0], [0.0, -1.0]), field([1.0, 1.0], [1.0, 1.0])])
    visited = torch.cat([mask([True, False], [False, True]), mask([True, True], [True, True])])
    loss = masked_field_loss(pred, target, visited, unvisited_weight=0.01)
    assert loss.item() == pytest.approx((0.25 + 0.01 + 4.0) / 2)
    assert masked_field_loss(pred, target, visited, unvisited_weight=0.0).item() == pytest.approx(
        (0.25 + 4.0) / 2
    )


def test_relative_field_loss_hand_case() -> None:
    # Visited cells 0-2 of one row, target [1, 0, -1]: centred it stays so, its spread is sqrt(2/3),
    # rescaled to the even ramp's 1/sqrt(3) it is [1, 0, -1]/sqrt(2). The prediction [3, 2, 2] loses
    # its mean 7/3: [2/3, -1/3, -1/3]. Cell 3 is unvisited: 0.01·(0.5 − 0)².
    pred, target = field([3.0, 2.0, 2.0, 0.5]), field([1.0, 0.0, -1.0, 0.0])
    visited = mask([True, True, True, False])
    r = 1 / math.sqrt(2)
    expected = (2 / 3 - r) ** 2 + (1 / 3) ** 2 + (-1 / 3 + r) ** 2 + 0.01 * 0.25
    assert relative_field_loss(pred, target, visited, 0.01).item() == pytest.approx(expected, rel=1e-6)
    # An offset of the prediction, and an offset and positive scale of the target, on the visited cells change nothing.
    shifted = torch.where(visited, pred + 5.0, pred)
    rescaled = torch.where(visited, 3.0 * target - 0.4, target)
    assert relative_field_loss(shifted, rescaled, visited, 0.01).item() == pytest.approx(expected, rel=1e-6)
    # A reversed piece (the same cells walked the other way) is a different target.
    reversed_target = torch.where(visited, -target, target)
    assert relative_field_loss(pred, reversed_target, visited, 0.01).item() > expected + 0.5
    # A constant target: only the prediction's spread on the visited cells, and no division by zero.
    flat = relative_field_loss(pred, torch.where(visited, 0.7, 0.0), visited, 0.0)
    assert flat.item() == pytest.approx((2 / 3) ** 2 + 2 * (1 / 3) ** 2, rel=1e-6)


def test_masked_field_loss_accepts_float16_targets() -> None:
    pred = field([0.5, 0.0], [1.0, -1.0]).requires_grad_(True)
    target = field([1.0, 0.0], [0.0, -1.0]).half()
    loss = masked_field_loss(pred, target, mask([True, False], [False, True]))
    assert loss.dtype == torch.float32
    assert loss.item() == pytest.approx(0.25 + 0.01)


def test_field_loss_bad_inputs_raise() -> None:
    pred = torch.zeros(1, 1, 2, 2)
    with pytest.raises(TypeError, match="bool"):
        masked_field_loss(pred, pred, torch.ones(1, 1, 2, 2))
    with pytest.raises(ValueError, match="same shape"):
        masked_field_loss(pred, torch.zeros(1, 1, 2, 3), torch.ones(1, 1, 2, 2, dtype=torch.bool))


def test_direction_nll_exact_direction_is_nll_of_angle_zero() -> None:
    theta = 0.7
    unit = torch.tensor([math.cos(theta), math.sin(theta)])
    direction = unit.view(1, 2, 1, 1).expand(2, 2, 4, 4)
    angle_var = torch.full((2, 1, 4, 4), 0.2)
    starts = torch.rand(2, 5, 2) * 4
    moving = torch.ones(2, 5, dtype=torch.bool)
    loss = direction_nll(direction, angle_var, starts, unit.expand(2, 5, 2), moving)
    assert loss.item() == pytest.approx(gaussian_nll(0.0, 0.0, 0.2), rel=1e-5)


def test_direction_nll_reads_at_the_step_start_and_skips_still_steps() -> None:
    # 2x2 grid, direction +u everywhere, variance [[0.1, 0.2], [0.3, 0.4]].
    direction = torch.tensor([1.0, 0.0]).view(1, 2, 1, 1).expand(1, 2, 2, 2).clone().requires_grad_(True)
    angle_var = field([0.1, 0.2], [0.3, 0.4]).requires_grad_(True)
    # Step 0 starts at the centre of cell (row 1, col 0), heading 0.3 rad; step 1 ends half-way
    # between cells (0, 0) and (0, 1) heading -2.0 rad; step 2 does not move (zero direction).
    starts = torch.tensor([[[0.5, 1.5], [1.0, 0.5], [1.5, 0.5]]])
    true_dir = torch.tensor(
        [[[math.cos(0.3), math.sin(0.3)], [math.cos(-2.0), math.sin(-2.0)], [0.0, 0.0]]]
    )
    moving = torch.tensor([[True, True, False]])
    loss = direction_nll(direction, angle_var, starts, true_dir, moving)
    expected = (gaussian_nll(0.3, 0.0, 0.3) + gaussian_nll(-2.0, 0.0, 0.15)) / 2
    assert loss.item() == pytest.approx(expected, rel=1e-5)
    loss.backward()
    assert torch.isfinite(direction.grad).all() and torch.isfinite(angle_var.grad).all()
    assert angle_var.grad[0, 0, 1, 1] == 0.0  # no step reads cell (1, 1)


def test_direction_nll_wraps_the_angle() -> None:
    # Predicted heading 3.0 rad, true heading -3.0 rad: the residual is 2π − 6, not 6.
    pred = torch.tensor([math.cos(3.0), math.sin(3.0)]).view(1, 2, 1, 1)
    true_dir = torch.tensor([[[math.cos(-3.0), math.sin(-3.0)]]])
    angle_var = torch.full((1, 1, 1, 1), 0.5)
    start = torch.tensor([[[0.5, 0.5]]])
    loss = direction_nll(pred, angle_var, start, true_dir, torch.tensor([[True]]))
    assert loss.item() == pytest.approx(gaussian_nll(2 * math.pi - 6.0, 0.0, 0.5), rel=1e-5)


def test_direction_nll_without_moving_steps_is_zero() -> None:
    direction = torch.randn(1, 2, 2, 2).requires_grad_(True)
    loss = direction_nll(
        direction,
        torch.ones(1, 1, 2, 2),
        torch.ones(1, 3, 2),
        torch.zeros(1, 3, 2),
        torch.zeros(1, 3, dtype=torch.bool),
    )
    loss.backward()
    assert loss.item() == 0.0
    assert torch.equal(direction.grad, torch.zeros_like(direction))


def test_speed_nll_closed_form() -> None:
    mean = torch.tensor([[1.0, 2.0]])
    var = torch.tensor([[0.25, 1.0]])
    true_speed = torch.tensor([[1.5, 0.0]], dtype=torch.float64)
    expected_each = [0.5 * (math.log(0.25) + 0.25 / 0.25 + math.log(2 * math.pi)),
                     0.5 * (math.log(1.0) + 4.0 / 1.0 + math.log(2 * math.pi))]
    assert speed_nll(mean, var, true_speed).item() == pytest.approx(sum(expected_each) / 2)
    valid = torch.tensor([[False, True]])
    assert speed_nll(mean, var, true_speed, valid).item() == pytest.approx(expected_each[1])


def test_beta_nll_weights_each_term_by_its_detached_variance() -> None:
    mean = torch.tensor([[1.0, 2.0]], requires_grad=True)
    var = torch.tensor([[0.25, 4.0]], requires_grad=True)
    true_speed = torch.tensor([[1.5, 0.0]])
    each = [gaussian_nll(1.5, 1.0, 0.25), gaussian_nll(0.0, 2.0, 4.0)]
    # beta = 0.5: terms times sigma = sqrt(var): 0.5 and 2.
    loss = speed_nll(mean, var, true_speed, beta=0.5)
    assert loss.item() == pytest.approx((0.5 * each[0] + 2.0 * each[1]) / 2)
    loss.backward()
    # d/dmean of 0.5 (x - mu)^2 / var, times sigma, over 2 terms: the second term's mean gradient
    # is -(0 - 2) / 4 * 2 / 2 = 0.5 (plain NLL: 0.25); the weight itself gets no gradient.
    assert mean.grad[0, 1].item() == pytest.approx(0.5)
    plain = torch.tensor([[0.3, 1.2]])
    assert torch.equal(beta_weighted(plain, torch.tensor([[9.0, 9.0]]), 0.0), plain)
    with pytest.raises(ValueError, match="beta"):
        beta_weighted(plain, plain, -0.5)


def test_force_smoothness_hand_case() -> None:
    # Channel 0 = [[0, 1], [0, 1]]: column differences 1, 1, row differences 0, 0; channel 1 = 0.
    force = torch.cat([field([0.0, 1.0], [0.0, 1.0]), torch.zeros(1, 1, 2, 2)], dim=1)
    assert force_smoothness(force).item() == pytest.approx(2 / 4 + 0.0)


def test_social_loss_hand_case() -> None:
    force = torch.cat([field([0.0, 1.0], [0.0, 1.0]), torch.zeros(1, 1, 2, 2)], dim=1)
    # Read at the centre of cell (0, 1): F = (1, 0); residual (1, 1) -> squared error 1.
    # Read half-way between the columns of row 1: F = (0.5, 0); residual (0, 0) -> 0.25.
    starts = torch.tensor([[[1.5, 0.5], [1.0, 1.5]]])
    residual = torch.tensor([[[1.0, 1.0], [0.0, 0.0]]])
    loss = social_loss(force, starts, residual, smoothness_weight=0.1)
    assert loss.item() == pytest.approx((1.0 + 0.25) / 2 + 0.1 * 0.5)
    valid = torch.tensor([[True, False]])
    assert social_loss(force, starts, residual, 0.0, valid).item() == pytest.approx(1.0)


def test_social_loss_constant_force_has_no_smoothness_cost() -> None:
    force = torch.tensor([0.5, -0.25]).view(1, 2, 1, 1).expand(2, 2, 8, 8)
    residual = torch.tensor([1.0, 0.0]).expand(2, 4, 2)
    loss = social_loss(force, torch.rand(2, 4, 2) * 8, residual, smoothness_weight=10.0)
    assert loss.item() == pytest.approx(0.25 + 0.0625)
