"""The samplers of conf/sampler (prediction.samplers) and the calibration share, on hand-made fields."""

import math

import numpy as np
import pytest
import torch

from potential_field.evaluation.evaluate import Protocol
from potential_field.evaluation.likelihood import hdr_inside
from potential_field.params_schema import SamplerName
from potential_field.prediction.rollout import Fields, rollouts, sample_rollouts
from potential_field.prediction.samplers import (
    SAMPLERS,
    draw_noise,
    endpoint_clusters,
    heading_walk,
    mixture_components,
    profile_noise,
    profile_steps,
    qmc_noise,
    sample_futures,
)

H = W = 16


def uniform_fields(n: int = 3, steps: int = 4, weight: float = 0.5) -> Fields:
    """O along +col, O_X along +row, O_I along -col; angle sd 0.2 rad everywhere, speed 1 ± 0.1 cells per step."""
    def along(col: float, row: float) -> torch.Tensor:
        return torch.tensor([col, row]).view(1, 2, 1, 1).expand(n, 2, H, W)

    variance = torch.full((n, 1, H, W), 0.04)
    components = (torch.cat([along(0.0, 1.0), along(-1.0, 0.0)], dim=1), torch.cat([variance, variance], dim=1), torch.full((n, 1, H, W), weight))
    return Fields(along(1.0, 0.0), variance, torch.ones(n, steps), torch.full((n, steps), 0.01), None, components)


def test_the_schema_names_every_sampler() -> None:
    assert set(SamplerName.__args__) == set(SAMPLERS)


def test_iid_is_the_paper_sampler() -> None:
    fields, start = uniform_fields(), torch.full((3, 2), 8.0)
    drawn = sample_futures(fields, start, 5, {"name": "iid", "social_force": True}, torch.Generator().manual_seed(3))
    torch.testing.assert_close(drawn.futures, sample_rollouts(fields, start, 5, torch.Generator().manual_seed(3)), rtol=0, atol=0)
    assert drawn.density is drawn.futures


def largest_cdf_gap(uniform: torch.Tensor) -> torch.Tensor:
    """Per row of the last axis: sup_x |F(x) - x|, F the empirical CDF of its K uniforms (Kolmogorov-Smirnov)."""
    k = uniform.shape[-1]
    ordered, rank = uniform.sort(dim=-1).values, torch.arange(1, k + 1, dtype=uniform.dtype)
    return torch.maximum(rank / k - ordered, ordered - (rank - 1) / k).amax(dim=-1)


@pytest.mark.parametrize("dimensions", [2, 4])
def test_qmc_points_are_standard_normal_and_evenly_spread_per_agent(dimensions: int) -> None:
    # K = 20 (eval.k_samples) is no power of two: in each dimension the first 16 scrambled Sobol points hold
    # one point per 1/16 interval and the next 4 one per 1/4 interval. Any interval of length L then holds
    # 16 L ± <2 of the 16 (whole cells inside, two partial end cells) and 4 L ± <2 of the 4, so 20 L ± <4 in
    # all; the agent's shift mod 1 turns [0, x) into such an interval, so every agent's empirical CDF stays
    # within 4/20 = 0.2 of the uniform one. 20 iid uniforms pass that bound only two times in three.
    k = 20
    # The bound holds in each dimension of a Sobol sequence (every one-dimensional projection is such a net).
    noise = qmc_noise(500, k, torch.Generator().manual_seed(0), torch.float64, dimensions)
    assert noise.shape == (dimensions, 500, k)
    uniform = torch.special.ndtr(noise)
    assert largest_cdf_gap(uniform).max() < 4 / k
    iid = torch.rand((dimensions, 500, k), generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    assert (largest_cdf_gap(iid) >= 4 / k).float().mean() > 0.25  # the bound tells the two apart
    assert abs(noise.mean().item()) < 0.02 and abs(noise.std().item() - 1.0) < 0.02
    assert not torch.equal(noise[:, 0], noise[:, 1])  # each agent its own shift


def test_profile_noise_adds_a_growing_turn_and_a_centred_speed_tilt() -> None:
    # T = 4: the turn reaches 1/4, 2/4, 3/4, 4/4 of omega; the tilt runs -3/4, -1/4, 1/4, 3/4 of a.
    heading, speed, turn, tilt = qmc_noise(3, 5, torch.Generator().manual_seed(7), dimensions=4)
    noise = profile_noise(3, 5, 4, 2.0, 0.5, torch.Generator().manual_seed(7))
    assert noise.heading.shape == noise.speed.shape == (3, 5, 4)
    for tau, (grow, centre) in enumerate(zip([0.25, 0.5, 0.75, 1.0], [-0.75, -0.25, 0.25, 0.75])):
        torch.testing.assert_close(noise.heading[..., tau], heading + 2.0 * turn * grow)
        torch.testing.assert_close(noise.speed[..., tau], speed + 0.5 * tilt * centre)
    flat = profile_noise(3, 5, 4, 0.0, 0.0, torch.Generator().manual_seed(7))
    assert torch.equal(flat.heading, heading[..., None].expand(3, 5, 4)) and torch.equal(flat.speed, speed[..., None].expand(3, 5, 4))


def test_a_profile_sample_turns_at_a_constant_rate_and_tilts_its_speed() -> None:
    # O along +col with angle sd 0.2 rad, speed 1 ± 0.1 cells per step (uniform_fields). Heading offset
    # h = 0, turn omega = 1, scale 1: the heading at step tau is 0.2 * (tau + 1) / T rad; speed offset 0,
    # tilt a = 2, scale 1: step tau's length is 1 + 0.1 * 2 * (2 tau + 1 - T) / T.
    steps = 4
    fields = uniform_fields(1, steps)
    tau = torch.arange(steps, dtype=torch.float32)
    heading = (0.0 + 1.0 * 1.0 * (tau + 1) / steps)[None, None]
    speed = (0.0 + 1.0 * 2.0 * (2 * tau + 1 - steps) / steps)[None, None]
    path = rollouts(fields, torch.full((1, 1, 2), 8.0), heading, speed)[0, 0]
    angle = 0.2 * (tau + 1) / steps
    length = 1.0 + 0.1 * 2.0 * (2 * tau + 1 - steps) / steps
    expected = 8.0 + torch.cumsum(torch.stack([length * angle.cos(), length * angle.sin()], dim=1), dim=0)
    torch.testing.assert_close(path, expected)


def test_the_profile_sampler_rolls_its_noise() -> None:
    fields, start = uniform_fields(), torch.full((3, 2), 8.0)
    cfg = {"name": "profile", "social_force": True, "turn_scale": 1.5, "accel_scale": 0.5}
    drawn = sample_futures(fields, start, 5, cfg, torch.Generator().manual_seed(2))
    noise = profile_noise(3, 5, 4, 1.5, 0.5, torch.Generator().manual_seed(2))
    torch.testing.assert_close(drawn.futures, rollouts(fields, start[:, None].expand(3, 5, 2), noise.heading, noise.speed), rtol=0, atol=0)
    assert drawn.density is drawn.futures


def test_the_modes_sampler_rolls_each_mode_k_over_m_times() -> None:
    plain = uniform_fields(2)
    modes = torch.tensor([[0.0, 0.0, 0.0, 0.0], [1.0, -1.0, 2.0, 0.5]]).expand(2, 2, 4)
    fields = Fields(plain.direction, plain.angle_var, plain.speed_mean, plain.speed_var, None, plain.components, modes=modes)
    start = torch.full((2, 2), 8.0)
    drawn = sample_futures(fields, start, 4, {"name": "modes", "social_force": True, "spread": 0.0}, torch.Generator().manual_seed(0))
    per_mode = profile_steps(modes, 4)
    torch.testing.assert_close(drawn.futures[:, [0, 1]], rollouts(fields, start[:, None].expand(2, 2, 2), per_mode.heading, per_mode.speed), rtol=0, atol=0)
    assert torch.equal(drawn.futures[:, [0, 1]], drawn.futures[:, [2, 3]])  # spread 0: each mode K / M = 2 times as it is
    spread = sample_futures(fields, start, 4, {"name": "modes", "social_force": True, "spread": 0.5}, torch.Generator().manual_seed(0))
    assert not torch.equal(spread.futures[:, 0], spread.futures[:, 2])
    with pytest.raises(ValueError, match="multiple of the model's 2 modes"):
        sample_futures(fields, start, 3, {"name": "modes", "social_force": True, "spread": 0.0}, torch.Generator())
    with pytest.raises(ValueError, match="needs a model with learned modes"):
        sample_futures(plain, start, 4, {"name": "modes", "social_force": True, "spread": 0.0}, torch.Generator())


def test_the_heading_walk_is_an_ar1_process() -> None:
    walk = heading_walk(torch.tensor([1.0, 2.0, 3.0]).view(3, 1, 1), 0.5)[0, 0]
    keep = math.sqrt(0.75)
    first = 0.5 * 1.0 + keep * 2.0
    torch.testing.assert_close(walk, torch.tensor([1.0, first, 0.5 * first + keep * 3.0]))
    constant = heading_walk(torch.randn(12, 4, 5, generator=torch.Generator().manual_seed(0)), 1.0)
    assert torch.equal(constant, constant[..., :1].expand_as(constant))  # rho = 1: one angle, as iid


def test_mixture_picks_the_field_by_the_fusion_weight() -> None:
    # share 0.5: u < 0.5 follows O; above, O_X with probability Y (the rest O_I).
    uniform = torch.tensor([[0.2, 0.6, 0.9]])
    start = torch.full((1, 2), 8.0)
    assert mixture_components(uniform_fields(1, weight=1.0), start, uniform, 0.5).tolist() == [[0, 1, 1]]
    assert mixture_components(uniform_fields(1, weight=0.0), start, uniform, 0.5).tolist() == [[0, 2, 2]]
    assert mixture_components(uniform_fields(1, weight=0.6), start, uniform, 0.5).tolist() == [[0, 1, 2]]  # 0.5 + 0.5 * 0.6 = 0.8


def test_each_sample_follows_its_field() -> None:
    fields = uniform_fields(1, steps=3)
    zero = torch.zeros(1, 3)
    paths = rollouts(fields, torch.full((1, 3, 2), 8.0), zero, zero, torch.tensor([[0, 1, 2]]))[0]
    torch.testing.assert_close(paths[:, -1], torch.tensor([[11.0, 8.0], [8.0, 11.0], [5.0, 8.0]]))  # +col, +row, -col


def test_endpoint_reduction_finds_the_groups() -> None:
    # Two groups of endpoints, around (0, 0) and (10, 0); K = 2 keeps one path of each.
    ends = torch.tensor([[0.0, 0.0], [0.2, 0.0], [0.0, 0.2], [10.0, 0.0], [10.2, 0.0], [10.0, 0.4]])
    candidates = torch.stack([ends * 0.5, ends], dim=1)[None]  # (1, 6, 2 steps, 2)
    medoids = endpoint_clusters(candidates, 2, 5, "medoid")[0, :, -1]
    assert sorted(medoids[:, 0].tolist()) == pytest.approx([0.0, 10.0])
    means = endpoint_clusters(candidates, 2, 5, "mean")[0, :, -1]
    order = means[:, 0].argsort()
    torch.testing.assert_close(means[order], torch.stack([ends[:3].mean(0), ends[3:].mean(0)]))
    with pytest.raises(ValueError, match="candidates"):
        endpoint_clusters(candidates, 7, 5, "mean")


@pytest.mark.parametrize("temperature", [1.0, 2.0])
def test_endpoint_density_is_its_first_candidates_at_temperature_one(temperature: float) -> None:
    fields, start = uniform_fields(), torch.full((3, 2), 8.0)
    cfg = {"name": "endpoint", "social_force": True, "candidates": 30, "iterations": 3, "representative": "mean",
           "temperature": temperature, "turn_scale": 0.5, "accel_scale": 0.0}  # fmt: skip
    drawn = sample_futures(fields, start, 4, cfg, torch.Generator().manual_seed(1))
    noise = profile_noise(3, 30, 4, 0.5, 0.0, torch.Generator().manual_seed(1))
    first = rollouts(fields, start[:, None].expand(3, 4, 2), noise.heading[:, :4], noise.speed[:, :4])
    assert drawn.futures.shape == (3, 4, 4, 2)
    torch.testing.assert_close(drawn.density, first, rtol=0, atol=0)
    reduced_from = rollouts(fields, start[:, None].expand(3, 30, 2), temperature * noise.heading, temperature * noise.speed)
    torch.testing.assert_close(drawn.futures, endpoint_clusters(reduced_from, 4, 3, "mean"), rtol=0, atol=0)


@pytest.mark.parametrize("temperature", [1.0, 0.5])
def test_qmc_temperature_narrows_the_heading_and_speed_noise_and_measures_its_own_samples(temperature: float) -> None:
    # Uniform fields: sample j keeps the angle 0.2 t ε_j off +col and the speed 1 + 0.1 t ε'_j cells per step,
    # so after 4 steps it is 4 (1 + 0.1 t ε') (cos 0.2 t ε, sin 0.2 t ε) cells from the start.
    fields, start = uniform_fields(), torch.full((3, 2), 8.0)
    cfg = {"name": "qmc", "social_force": True, "temperature": temperature}
    drawn = sample_futures(fields, start, 5, cfg, torch.Generator().manual_seed(2))
    heading, speed = qmc_noise(3, 5, torch.Generator().manual_seed(2), dtype=torch.float64)
    angle, length = 0.2 * temperature * heading, 4.0 * (1.0 + 0.1 * temperature * speed)
    expected = torch.stack([8.0 + length * torch.cos(angle), 8.0 + length * torch.sin(angle)], dim=-1)
    torch.testing.assert_close(drawn.futures[:, :, -1].double(), expected, rtol=0, atol=1e-4)
    assert drawn.density is drawn.futures


def test_a_sampler_without_the_social_force_rolls_its_samples_without_it() -> None:
    # A force of +1 row per step: the samples of social_force false follow the fields without it.
    plain = uniform_fields()
    pushed = Fields(plain.direction, plain.angle_var, plain.speed_mean, plain.speed_var, torch.zeros(3, 2, H, W).index_fill_(1, torch.tensor([1]), 1.0), plain.components)
    start = torch.full((3, 2), 8.0)
    without = sample_futures(pushed, start, 5, {"name": "qmc", "social_force": False, "temperature": 1.0}, torch.Generator().manual_seed(4))
    reference = sample_futures(plain, start, 5, {"name": "qmc", "social_force": True, "temperature": 1.0}, torch.Generator().manual_seed(4))
    with_force = sample_futures(pushed, start, 5, {"name": "qmc", "social_force": True, "temperature": 1.0}, torch.Generator().manual_seed(4))
    torch.testing.assert_close(without.futures, reference.futures, rtol=0, atol=0)
    torch.testing.assert_close(with_force.futures[..., -1, 1] - reference.futures[..., -1, 1], torch.full((3, 5), 4.0))


def test_noise_drawn_for_all_agents_slices_into_batches() -> None:
    cfg = {"name": "mixture", "social_force": True, "component_share": 0.5, "heading_correlation": 0.9}
    noise = draw_noise(cfg, 6, 5, 4, torch.Generator().manual_seed(0))
    assert noise.heading.shape == (6, 5, 4) and noise.speed.shape == (6, 5) and noise.uniform.shape == (6, 5)
    part = noise.rows(slice(2, 4))
    assert torch.equal(part.heading, noise.heading[2:4]) and torch.equal(part.uniform, noise.uniform[2:4])
    with pytest.raises(ValueError, match="unknown sampler"):
        draw_noise({"name": "best"}, 6, 5, 4, torch.Generator())


def test_hdr_inside_by_hand() -> None:
    # 20 samples on a ring of radius 1 at one step: the KDE peaks on the ring, so a truth on it is inside
    # both regions, one at the centre is below every sample's density (inside neither), one far away too.
    angle = torch.linspace(0, 2 * math.pi, 21)[:-1]
    ring = torch.stack([angle.cos(), angle.sin()], dim=1).double().numpy()
    samples = np.repeat(ring[None, :, None], 3, axis=0)  # (3 targets, K = 20, T = 1, 2)
    truth = np.array([[[1.0, 0.0]], [[0.0, 0.0]], [[5.0, 5.0]]])
    inside = hdr_inside(samples, truth, (0.5, 0.9))
    assert inside.shape == (3, 1, 2)
    assert inside[:, 0].tolist() == [[True, True], [False, False], [False, False]]


def test_coverage_steps_of_the_protocol() -> None:
    protocol = Protocol(seconds_per_step=0.4, coverage_horizons_s=(1.2, 2.4, 4.8))
    assert protocol.coverage_steps(12) == {"@1.2s": 2, "@2.4s": 5, "@4.8s": 11, "": 11}
    assert protocol.coverage_steps(10) == {"@1.2s": 2, "@2.4s": 5, "": 9}  # 4.8 s is beyond 10 steps; the last is 4 s
    assert Protocol().coverage_steps(12) == {}
