"""ρ's input channels, its masked and time-indexed force, and the rollout and loss reading it (hand-computed)."""

import math

import pytest
import torch
from torch import nn

from potential_field.models.losses import social_loss
from potential_field.models.social import SOCIAL_INPUTS, SocialNet, input_channels, social_channels, splat
from potential_field.params_schema import SocialInput
from potential_field.prediction.rollout import Fields, rollout

H = W = 16


def social_batch(n: int = 3, m: int = 4, seed: int = 0) -> dict[str, torch.Tensor]:
    """Random social inputs of n targets with m neighbour slots; target 0 has no neighbour."""
    g = torch.Generator().manual_seed(seed)
    present = torch.rand(n, m, generator=g) > 0.3
    present[0] = False
    present[1:, 0] = True
    return {
        "neighbour_field": torch.randn(n, 1, H, W, generator=g),
        "neighbour_visited": torch.rand(n, 1, H, W, generator=g) > 0.5,
        "neighbour_states": torch.cat([torch.rand(n, m, 2, generator=g) * W, torch.randn(n, m, 2, generator=g) * 0.5], dim=-1),
        "neighbour_present": present,
        "past_cells": torch.cumsum(torch.rand(n, 8, 2, generator=g), dim=1),
    }


def test_the_schema_names_every_input_family() -> None:
    assert set(SocialInput.__args__) == set(SOCIAL_INPUTS)


def test_splat_is_a_unit_gaussian_at_the_neighbour() -> None:
    # A neighbour on the centre of cell (row 1, col 2) = (2.5, 1.5): 1 there, exp(-1/2σ²) one cell away,
    # exp(-2/2σ²) one cell away diagonally; weight 3 scales it.
    sigma = 1.5
    value = splat(torch.tensor([[[2.5, 1.5]]]), torch.tensor([[[3.0]]]), (4, 5), sigma)[0, 0]
    assert value[1, 2].item() == pytest.approx(3.0)
    assert value[1, 3].item() == pytest.approx(3.0 * math.exp(-1 / (2 * sigma**2)))
    assert value[2, 3].item() == pytest.approx(3.0 * math.exp(-2 / (2 * sigma**2)))
    assert value[3, 0].item() == pytest.approx(3.0 * math.exp(-(2**2 + 2**2) / (2 * sigma**2)), rel=1e-5)  # centre (0.5, 3.5)


def test_channels_draw_velocities_future_occupancy_and_own_velocity() -> None:
    batch = social_batch(n=1, m=2)
    batch["neighbour_states"] = torch.tensor([[[4.5, 5.5, 1.0, -0.5], [10.5, 10.5, 0.0, 0.0]]])
    batch["neighbour_present"] = torch.tensor([[True, False]])  # the second slot is empty: it draws nothing
    batch["past_cells"] = torch.tensor([[[0.0, 0.0]] * 6 + [[3.0, 4.0], [3.5, 4.25]]])
    channels = social_channels(batch, ["field", "mask", "velocity", "occupancy", "own_velocity"], [0, 2], sigma_cells=0.5)
    assert channels.shape == (1, input_channels(SOCIAL_INPUTS, [0, 2]), H, W) == (1, 8, H, W)
    torch.testing.assert_close(channels[0, 0], batch["neighbour_field"][0, 0])
    torch.testing.assert_close(channels[0, 1], batch["neighbour_visited"][0, 0].float())
    assert channels[0, 2, 5, 4].item() == pytest.approx(1.0) and channels[0, 3, 5, 4].item() == pytest.approx(-0.5)
    assert channels[0, 4, 5, 4].item() == pytest.approx(1.0)  # now: at (4.5, 5.5)
    assert channels[0, 5, 4, 6].item() == pytest.approx(1.0)  # in 2 steps: at (6.5, 4.5)
    assert channels[0, 4, 10, 10].item() == pytest.approx(0.0, abs=1e-12)  # the empty slot
    assert torch.all(channels[0, 6] == 0.5) and torch.all(channels[0, 7] == 0.25)  # own last step, cells per step


def test_force_is_exactly_zero_without_a_neighbour_and_has_one_map_pair_per_group() -> None:
    torch.manual_seed(0)
    net = SocialNet(pred_len=12, inputs=SOCIAL_INPUTS, future_steps=(0, 3), force_groups=3, base_width=4, depth=2).eval()
    batch = social_batch()
    assert torch.equal(net(batch), torch.zeros(3, 6, H, W))  # zero head at init
    nn.init.normal_(net.unet.head.weight, std=10.0)
    nn.init.constant_(net.unet.head.bias, 5.0)  # a learned bias cannot leak into a target without neighbours
    force = net(batch)
    assert force.shape == (3, 6, H, W)
    assert torch.equal(force[0], torch.zeros(6, H, W))
    assert force[1].abs().sum() > 0


def test_bad_social_settings_raise() -> None:
    with pytest.raises(ValueError, match="force_groups"):
        SocialNet(pred_len=12, force_groups=13)
    with pytest.raises(ValueError, match="inputs"):
        SocialNet(pred_len=12, inputs=("speed",))


def test_rollout_reads_each_step_s_force_group() -> None:
    # No motion, G = 2 constant forces (+1 col) and (+1 row) over T = 4 steps: steps 0-1 read the first, 2-3 the second.
    force = torch.zeros(1, 4, H, W)
    force[0, 0], force[0, 3] = 1.0, 1.0
    fields = Fields(torch.zeros(1, 2, H, W), torch.zeros(1, 1, H, W), torch.zeros(1, 4), torch.zeros(1, 4), force)
    path = rollout(fields, torch.tensor([[5.0, 5.0]]))
    torch.testing.assert_close(path[0], torch.tensor([[6.0, 5.0], [7.0, 5.0], [7.0, 6.0], [7.0, 7.0]]))


def test_social_loss_fits_each_step_against_its_group() -> None:
    # Group 0 is (1, 0) and group 1 (0, 2) everywhere; residuals equal to them fit exactly, swapped they miss by 1 + 4 per step.
    force = torch.zeros(1, 4, H, W)
    force[0, 0], force[0, 3] = 1.0, 2.0
    starts = torch.full((1, 4, 2), 5.0)
    right = torch.tensor([[[1.0, 0.0], [1.0, 0.0], [0.0, 2.0], [0.0, 2.0]]])
    assert social_loss(force, starts, right, smoothness_weight=0.0).item() == pytest.approx(0.0)
    assert social_loss(force, starts, right.flip(1), smoothness_weight=0.0).item() == pytest.approx(5.0)


def test_channels_skip_the_empty_slots_without_changing_a_value() -> None:
    # The direct sum over every slot (the einsum of the definition) against the channels, which drop
    # the trailing slots no target fills and splat each future step on its own.
    batch = social_batch(n=4, m=6, seed=3)
    batch["neighbour_present"][:, 4:] = False  # two trailing slots empty everywhere, holes before them
    families, steps, sigma = ["velocity", "occupancy"], [0, 2, 5], 0.8
    states, present = batch["neighbour_states"], batch["neighbour_present"].float()[..., None]
    grid = torch.arange(W) + 0.5

    def direct(positions: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
        along_col = torch.exp(-((grid - positions[..., 0:1]) ** 2) / (2 * sigma**2))
        along_row = torch.exp(-((grid - positions[..., 1:2]) ** 2) / (2 * sigma**2))
        return torch.einsum("nmc,nmh,nmw->nchw", weights, along_row, along_col)

    expected = torch.cat(
        [direct(states[..., :2], states[..., 2:] * present)]
        + [direct(states[..., :2] + step * states[..., 2:], present) for step in steps],
        dim=1,
    )
    torch.testing.assert_close(social_channels(batch, families, steps, sigma), expected)
    empty = {**batch, "neighbour_present": torch.zeros_like(batch["neighbour_present"])}
    assert torch.equal(social_channels(empty, families, steps, sigma), torch.zeros(4, 5, H, W))
