"""Rollout against hand-computed cases: uniform fields, a force, border behaviour, sampling noise."""

import math

import torch

from potential_field.prediction.rollout import Fields, rollout, sample_rollouts


def uniform(n: int, direction: tuple[float, float], speed: float, steps: int = 3, var: float = 0.0, force=None) -> Fields:
    d = torch.tensor(direction).view(1, 2, 1, 1).expand(n, 2, 16, 16).clone()
    return Fields(
        direction=d, angle_var=torch.full((n, 1, 16, 16), var), speed_mean=torch.full((n, steps), speed),
        speed_var=torch.full((n, steps), var), force=force,
    )  # fmt: skip


def test_uniform_field_moves_in_a_straight_line() -> None:
    path = rollout(uniform(1, (1.0, 0.0), 2.0), torch.tensor([[4.0, 8.0]]))
    torch.testing.assert_close(path[0], torch.tensor([[6.0, 8.0], [8.0, 8.0], [10.0, 8.0]]))


def test_force_adds_to_the_displacement() -> None:
    force = torch.zeros(1, 2, 16, 16)
    force[:, 1] = 0.5  # +0.5 cells per step along +row
    path = rollout(uniform(1, (1.0, 0.0), 1.0, force=force), torch.tensor([[2.0, 2.0]]))
    torch.testing.assert_close(path[0, -1], torch.tensor([5.0, 3.5]))


def test_direction_is_read_where_the_agent_is() -> None:
    fields = uniform(1, (1.0, 0.0), 1.0, steps=4)
    fields.direction[:, :, :, 8:] = torch.tensor([0.0, 1.0]).view(1, 2, 1, 1)  # columns >= 8 point down (+row)
    path = rollout(fields, torch.tensor([[6.0, 4.5]]))
    # cols 6.0 and 7.0 read only rightward cells (centres 5.5-7.5): +1 each; at col 8.0 the read is
    # half cell 7 (right) and half cell 8 (down): (0.5, 0.5); at (8.5, 5.0) only cell 8: straight down.
    torch.testing.assert_close(path[0], torch.tensor([[7.0, 4.5], [8.0, 4.5], [8.5, 5.0], [8.5, 6.0]]))


def test_unit_directions_read_at_unit_length() -> None:
    # Columns < 8 point right, columns >= 8 down. At col 8.0 the bilinear read is (0.5, 0.5), of length
    # 1/√2: the plain rollout steps 1/√2 cells there, the unit one 1 cell along (1, 1)/√2.
    fields = uniform(1, (1.0, 0.0), 1.0, steps=3)
    fields.direction[:, :, :, 8:] = torch.tensor([0.0, 1.0]).view(1, 2, 1, 1)
    unit = Fields(fields.direction, fields.angle_var, fields.speed_mean, fields.speed_var, unit_directions=True)
    plain_path, unit_path = rollout(fields, torch.tensor([[7.0, 4.5]])), rollout(unit, torch.tensor([[7.0, 4.5]]))
    torch.testing.assert_close(plain_path[0, 1], torch.tensor([8.5, 5.0]))
    half = 1.0 / math.sqrt(2.0)
    torch.testing.assert_close(unit_path[0, 1], torch.tensor([8.0 + half, 4.5 + half]))
    torch.testing.assert_close(unit_path[0, 0], plain_path[0, 0])  # a unit read (cell 6.5-7.5, rightward) is unchanged
    assert unit.map(torch.Tensor.double).unit_directions


def test_positions_outside_the_patch_read_the_border() -> None:
    path = rollout(uniform(1, (0.0, -1.0), 3.0, steps=4), torch.tensor([[8.0, 2.0]]))
    torch.testing.assert_close(path[0, :, 1], torch.tensor([-1.0, -4.0, -7.0, -10.0]))  # keeps going with the border value


def test_samples_spread_with_variance_and_collapse_without() -> None:
    generator = torch.Generator().manual_seed(0)
    sharp = sample_rollouts(uniform(2, (1.0, 0.0), 1.0), torch.tensor([[4.0, 8.0], [4.0, 8.0]]), 20, generator)
    assert sharp.shape == (2, 20, 3, 2)
    torch.testing.assert_close(sharp, sharp[:, :1].expand_as(sharp))  # zero variance: all samples = the mean
    spread = sample_rollouts(uniform(1, (1.0, 0.0), 1.0, var=0.1), torch.tensor([[4.0, 8.0]]), 200, generator)
    headings = torch.atan2(spread[0, :, 0, 1] - 8.0, spread[0, :, 0, 0] - 4.0)
    assert abs(headings.std().item() - math.sqrt(0.1)) < 0.08  # first-step heading ~ N(0, sigma^2)


def test_sampled_speed_is_truncated_at_zero() -> None:
    """Speed 0.5 ± 1 cell per step, speed draws -2, -0.5, 0, 1: speeds max(0, 0.5 + z) = 0, 0, 0.5, 1.5
    (untruncated, the first two would walk backwards at 1.5 and 0 cells per step)."""
    fields = uniform(1, (1.0, 0.0), 0.5)
    fields.speed_var.fill_(1.0)  # angle variance stays 0: the heading draws do not matter
    noise = torch.tensor([[[0.0, 0.0, 0.0, 0.0]], [[-2.0, -0.5, 0.0, 1.0]]])
    paths = sample_rollouts(fields, torch.tensor([[4.0, 8.0]]), 4, None, noise)
    speeds = torch.tensor([0.0, 0.0, 0.5, 1.5])
    expected_col = 4.0 + speeds[:, None] * torch.arange(1, 4)
    torch.testing.assert_close(paths[0], torch.stack([expected_col, torch.full_like(expected_col, 8.0)], dim=-1))


def test_each_sample_is_its_agents_rollout_with_its_own_noise() -> None:
    """Samples read their agent's maps in place: the same as rolling out a copy of the maps per sample."""
    gen = torch.Generator().manual_seed(3)
    n, k, steps = 3, 5, 4
    fields = Fields(
        direction=torch.nn.functional.normalize(torch.randn((n, 2, 16, 16), generator=gen), dim=1),
        angle_var=torch.rand((n, 1, 16, 16), generator=gen), speed_mean=torch.rand((n, steps), generator=gen) * 2,
        speed_var=torch.rand((n, steps), generator=gen), force=0.3 * torch.randn((n, 2, 16, 16), generator=gen),
    )  # fmt: skip
    start = torch.rand((n, 2), generator=gen) * 16
    samples = sample_rollouts(fields, start, k, torch.Generator().manual_seed(7))
    noise = torch.randn((2, n * k), generator=torch.Generator().manual_seed(7))  # agent-major, sample-minor
    copies = fields.map(lambda t: t.repeat_interleave(k, dim=0))
    expected = rollout(copies, start.repeat_interleave(k, dim=0), noise[0], noise[1]).reshape(n, k, steps, 2)
    torch.testing.assert_close(samples, expected, rtol=0, atol=1e-5)
    certain = Fields(fields.direction, torch.zeros_like(fields.angle_var), fields.speed_mean, torch.zeros_like(fields.speed_var), fields.force)
    torch.testing.assert_close(sample_rollouts(certain, start, 2, gen)[:, 0], rollout(fields, start))  # no variance: the mean


def test_the_fold_networks_pass_the_unit_read_to_their_fields() -> None:
    from potential_field.models.motion import FusedMotion, MotionField
    from potential_field.models.speed import SpeedDistribution
    from potential_field.prediction.predictor import FoldNetworks, _Parts

    field = MotionField(torch.ones(1, 2, 4, 4), torch.ones(1, 1, 4, 4))
    parts = _Parts(field, field, FusedMotion(field.direction, field.angle_var, torch.ones(1, 1, 4, 4)), SpeedDistribution(torch.ones(1, 3), torch.ones(1, 3)), None, None)
    assert FoldNetworks({}, unit_directions=True)._assemble(parts, True, False).unit_directions
    assert not FoldNetworks({})._assemble(parts, True, False).unit_directions
