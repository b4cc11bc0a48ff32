"""Forward shapes, output ranges, bad inputs and state_dict round trips of the six networks."""

import io
import math
from collections.abc import Callable

import pytest
import torch
from torch import nn

from potential_field.fields.observed import column_names
from potential_field.geometry.frames import least_squares_weights
from potential_field.models import (
    EnvironmentNet,
    FusionNet,
    InertialNet,
    MotionField,
    MotionNet,
    SocialNet,
    SpeedNet,
    count_parameters,
    fuse_motion,
)
from potential_field.models.blocks import MLP, UNetEncoder
from potential_field.models.environment import INSTANCE_EPS, standardise_patches
from potential_field.models.motion import signed_angle, unit_vectors
from potential_field.models.speed import base_speed, inverse_softplus, last_step_speed

N, H, W = 3, 64, 64


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """Small batches gain nothing from a second intra-op thread, which on a busy 2-core machine
    only adds contention (20x slower here)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def random_motion(n: int = N, height: int = H, width: int = W) -> MotionField:
    return MotionField(
        nn.functional.normalize(torch.randn(n, 2, height, width), dim=1),
        torch.rand(n, 1, height, width) + 0.01,
    )


def random_past(n: int = N) -> torch.Tensor:
    """(n, 8, 2) tracks ending at the patch centre, moving along +u about one cell per step."""
    steps = torch.stack([1.0 + 0.2 * torch.randn(n, 8), 0.2 * torch.randn(n, 8)], dim=-1)
    still_to_go = steps.flip(1).cumsum(1).flip(1) - steps  # Σ of the steps after step i
    return torch.tensor([W / 2, H / 2]) - still_to_go


def test_environment_net_is_bounded() -> None:
    torch.manual_seed(0)
    field = EnvironmentNet()(torch.rand(N, 3, H, W))
    assert field.shape == (N, 1, H, W)
    assert field.abs().max() <= 1.0


def test_environment_net_instance_input_ignores_brightness_and_contrast() -> None:
    """input_norm=instance: a patch and the same patch at another gain and offset per channel (another
    camera's exposure) give the same field; without it they do not."""
    torch.manual_seed(0)
    image = torch.rand(N, 3, H, W) * 0.5
    exposed = image * torch.tensor([1.6, 1.3, 1.9]).view(1, 3, 1, 1) + torch.tensor([0.1, 0.2, 0.05]).view(1, 3, 1, 1)
    normed, plain = EnvironmentNet(input_norm="instance").eval(), EnvironmentNet().eval()
    torch.testing.assert_close(normed(exposed), normed(image), atol=2e-3, rtol=0)
    assert (plain(exposed) - plain(image)).abs().max() > 1e-3


def test_instance_input_norm_by_hand() -> None:
    """One channel [0, 1, 2, 3]: mean 1.5, biased variance 1.25, so (x - 1.5) / sqrt(1.25 + eps)."""
    x = torch.tensor([0.0, 1.0, 2.0, 3.0]).view(1, 1, 2, 2)
    expected = (x - 1.5) / (1.25 + INSTANCE_EPS) ** 0.5
    torch.testing.assert_close(standardise_patches(x), expected)
    assert standardise_patches(torch.full((1, 3, 4, 4), 0.7)).abs().max() < 1e-6  # a blank patch: zeros


def test_inertial_net_is_bounded() -> None:
    torch.manual_seed(0)
    field = InertialNet(obs_len=8, height=H, width=W)(random_past())
    assert field.shape == (N, 1, H, W)
    assert field.abs().max() <= 1.0


def test_inertial_net_non_square_patch() -> None:
    torch.manual_seed(0)
    field = InertialNet(obs_len=8, height=32, width=48, n_up=3)(random_past())
    assert field.shape == (N, 1, 32, 48)


@pytest.mark.parametrize("in_channels", [1, 2])
def test_motion_net_unit_directions_positive_variance(in_channels: int) -> None:
    torch.manual_seed(0)
    direction, angle_var = MotionNet(in_channels=in_channels)(torch.rand(N, in_channels, H, W) * 2 - 1)
    assert direction.shape == (N, 2, H, W)
    assert angle_var.shape == (N, 1, H, W)
    torch.testing.assert_close(direction.norm(dim=1), torch.ones(N, H, W), atol=1e-5, rtol=0)
    assert (angle_var >= 1e-3).all()


def test_fusion_net_weight_in_unit_interval() -> None:
    torch.manual_seed(0)
    inertial, environment = random_motion(), random_motion()
    fused = FusionNet()(inertial, environment)
    assert fused.weight.shape == (N, 1, H, W)
    assert ((fused.weight >= 0) & (fused.weight <= 1)).all()
    torch.testing.assert_close(fused.direction.norm(dim=1), torch.ones(N, H, W), atol=1e-5, rtol=0)
    lower = torch.minimum(inertial.angle_var, environment.angle_var)
    assert (fused.angle_var >= lower - 1e-6).all()


def test_fuse_motion_hand_case() -> None:
    """O_X = +u, O_I = +v, Y = 1/2: the bisector and Y·σ²_X + (1−Y)·σ²_I + Y(1−Y)(π/2)²."""
    inertial = MotionField(torch.tensor([1.0, 0.0]).view(1, 2, 1, 1), torch.full((1, 1, 1, 1), 0.1))
    environment = MotionField(torch.tensor([0.0, 1.0]).view(1, 2, 1, 1), torch.full((1, 1, 1, 1), 0.3))
    fused = fuse_motion(inertial, environment, torch.full((1, 1, 1, 1), 0.5))
    torch.testing.assert_close(fused.direction.flatten(), torch.tensor([1.0, 1.0]) / math.sqrt(2))
    expected_var = 0.5 * 0.1 + 0.5 * 0.3 + 0.25 * (math.pi / 2) ** 2
    torch.testing.assert_close(fused.angle_var.item(), expected_var)


@pytest.mark.parametrize("weight", [0.0, 1.0])
def test_fuse_motion_extreme_weights_select_one_field(weight: float) -> None:
    torch.manual_seed(0)
    inertial, environment = random_motion(), random_motion()
    fused = fuse_motion(inertial, environment, torch.full((N, 1, H, W), weight))
    chosen = inertial if weight == 1.0 else environment
    torch.testing.assert_close(fused.direction, chosen.direction)
    torch.testing.assert_close(fused.angle_var, chosen.angle_var)


def test_unit_vectors_match_normalize_and_are_safe_at_zero() -> None:
    torch.manual_seed(0)
    vectors = torch.randn(2, 2, 4, 4)
    torch.testing.assert_close(unit_vectors(vectors), nn.functional.normalize(vectors, dim=1))
    zero = torch.zeros(1, 2, 1, 1, requires_grad=True)
    unit_vectors(zero).sum().backward()
    assert torch.isfinite(zero.grad).all()


def test_signed_angle_hand_cases() -> None:
    from_dir = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    to_dir = torch.tensor([[0.0, 1.0], [0.0, -3.0], [-1.0, 0.0], [1.0, 1.0]])
    expected = torch.tensor([math.pi / 2, -math.pi / 2, math.pi / 2, 0.0])
    torch.testing.assert_close(signed_angle(from_dir, to_dir), expected)


@pytest.mark.parametrize("relative", [True, False])
def test_speed_net_shapes_and_ranges(relative: bool) -> None:
    torch.manual_seed(0)
    mean, var = SpeedNet(pred_len=12, relative_to_last_speed=relative)(torch.rand(N, 1, H, W) * 2 - 1, random_past())
    assert mean.shape == var.shape == (N, 12)
    assert (mean >= 0).all()
    assert (var > 0).all()


def test_speed_net_zero_output_keeps_the_last_observed_speed() -> None:
    """raw 0 -> mean = the last step's length: 5 (3-4-5 step), 0.5, and the 1e-4 floor for a standing agent."""
    net = SpeedNet(pred_len=4).eval()
    last_layer = net.head[-1]
    nn.init.zeros_(last_layer.weight)
    nn.init.zeros_(last_layer.bias)
    past = torch.zeros(3, 8, 2)
    past[0, -1] = torch.tensor([3.0, 4.0])
    past[1, -1] = torch.tensor([-0.3, 0.4])
    mean, var = net(torch.rand(3, 1, H, W), past)
    torch.testing.assert_close(mean, torch.tensor([5.0, 0.5, 1e-4]).view(3, 1).expand(3, 4), rtol=1e-5, atol=1e-7)
    torch.testing.assert_close(var, torch.full((3, 4), math.log(2.0) + 1e-3))
    absolute = SpeedNet(pred_len=4, relative_to_last_speed=False).eval()
    nn.init.zeros_(absolute.head[-1].weight)
    nn.init.zeros_(absolute.head[-1].bias)
    torch.testing.assert_close(absolute(torch.rand(3, 1, H, W), past).mean, torch.full((3, 4), math.log(2.0)))


def test_speed_net_without_features_is_the_field_only_architecture() -> None:
    """features () is the old network: encoder, 2 x 2 pool, MLP(64 * 2 * 2 -> 64 -> 2 T); the observed
    array, if given, is ignored."""
    net = SpeedNet(pred_len=12, pooled_size=2, features=())
    encoder = UNetEncoder(1, 8, 3, None, 2, "batch")
    assert count_parameters(net) == count_parameters(encoder) + count_parameters(MLP(64 * 4, (64,), 24))
    assert count_parameters(MLP(64 * 4, (64,), 24)) == (256 + 1) * 64 + (64 + 1) * 24
    net.eval()
    field, past = torch.rand(2, 1, 32, 32), random_past(2)
    torch.testing.assert_close(net(field, past).mean, net(field, past, torch.rand(2, 19)).mean, rtol=0, atol=0)


def test_speed_net_reads_its_configured_observed_columns() -> None:
    """stopped and nearest_ahead: stored columns 13 and 15..17 of 19 (obs_len 8), ahead_distance as log1p."""
    torch.manual_seed(0)
    net = SpeedNet(pred_len=4, features=("nearest_ahead", "stopped"), obs_len=8, grid_hw=(32, 32)).eval()
    assert net.columns.tolist() == [13, 15, 16, 17]
    assert net.head[0].in_features == 64 * 2 * 2 + 4
    assert count_parameters(net) == count_parameters(SpeedNet(pred_len=4)) + 4 * 64
    observed = torch.rand(3, len(column_names(8))) * 5
    torch.testing.assert_close(net.observed_inputs(observed), torch.stack(
        [observed[:, 13], observed[:, 15].log1p(), observed[:, 16], observed[:, 17]], dim=1))  # fmt: skip
    field, past = torch.rand(3, 1, 32, 32), random_past()
    mean = net(field, past, observed).mean
    unused = observed.clone()
    unused[:, [0, 7, 14, 18]] += 1.0  # a step speed, a speed change, the neighbour count, the scene speed
    torch.testing.assert_close(net(field, past, unused).mean, mean, rtol=0, atol=0)
    used = observed.clone()
    used[:, 16] += 1.0  # the closing speed
    assert not torch.allclose(net(field, past, used).mean, mean)
    with pytest.raises(ValueError, match="observed_features"):
        net(field, past)
    with pytest.raises(ValueError, match=r"\(N, 19\)"):
        net(field, past, observed[:, :18])


def test_speed_net_pool_must_fit_the_deepest_map() -> None:
    """32 x 32 at stem_stride 2, depth 3: the deepest map is 2 x 2; a 4 x 4 pool would only copy it."""
    with pytest.raises(ValueError, match="pooled_size 4 exceeds the deepest map's side 2"):
        SpeedNet(pooled_size=4, grid_hw=(32, 32))
    SpeedNet(pooled_size=2, grid_hw=(32, 32))
    with pytest.raises(ValueError, match="pooled_size 4 exceeds"):
        SpeedNet(pooled_size=4)(torch.rand(1, 1, 32, 32), random_past(1))


def test_speed_net_base_speed_is_the_least_squares_velocity() -> None:
    """Last three positions (0, 0), (1, 0), (3, 0): k = 2 -> 2 cells/step (the last step, bit for bit);
    k = 3 -> (p2 - p0) / 2 = 1.5. A zero head keeps the base speed."""
    past = torch.zeros(2, 8, 2)
    past[:, -2, 0], past[:, -1, 0] = 1.0, 3.0
    past[1] = past[1] * 0.7 + torch.tensor([0.3, -0.2])
    past[1, :, 1] += torch.linspace(0, 1, 8)
    weights = lambda k: torch.from_numpy(least_squares_weights(k)).float()  # noqa: E731
    assert torch.equal(base_speed(past, weights(2)), last_step_speed(past))
    torch.testing.assert_close(base_speed(past[:1], weights(3)), torch.tensor([1.5]))
    net = SpeedNet(pred_len=3, base_speed_steps=3).eval()
    nn.init.zeros_(net.head[-1].weight)
    nn.init.zeros_(net.head[-1].bias)
    torch.testing.assert_close(net(torch.rand(1, 1, H, W), past[:1]).mean, torch.full((1, 3), 1.5))
    with pytest.raises(ValueError, match="base_speed_steps"):
        SpeedNet(base_speed_steps=9, obs_len=8)
    with pytest.raises(ValueError, match="base_speed_steps"):
        SpeedNet(base_speed_steps=1)


def test_inverse_softplus_round_trip() -> None:
    speeds = torch.tensor([1e-4, 0.01, 0.5, 1.0, 3.0, 40.0])
    torch.testing.assert_close(nn.functional.softplus(inverse_softplus(speeds)), speeds, rtol=1e-5, atol=0.0)
    assert inverse_softplus(torch.tensor([0.0])).item() == inverse_softplus(torch.tensor([1e-4])).item()  # the floor


@pytest.mark.parametrize("max_force_cells", [None, 2.0])
def test_social_net_shape_and_bound(max_force_cells: float | None) -> None:
    torch.manual_seed(0)
    net = SocialNet(pred_len=12, max_force_cells=max_force_cells)
    batch = {"neighbour_field": torch.rand(N, 1, H, W), "neighbour_present": torch.ones(N, 3, dtype=torch.bool)}
    assert torch.equal(net(batch), torch.zeros(N, 2, H, W))  # zero head at init
    nn.init.normal_(net.unet.head.weight, std=10.0)
    force = net(batch | {"neighbour_field": batch["neighbour_field"] * 5})  # B is a sum of fields: beyond [-1, 1]
    assert force.shape == (N, 2, H, W)
    if max_force_cells is not None:
        assert force.abs().max() <= max_force_cells


def test_bad_inputs_raise() -> None:
    with pytest.raises(ValueError, match="divisible"):
        EnvironmentNet()(torch.rand(1, 3, 60, 60))
    with pytest.raises(ValueError, match="past_cr"):
        InertialNet(obs_len=8)(torch.rand(1, 7, 2))
    with pytest.raises(ValueError, match="divisible"):
        InertialNet(height=40, width=40, n_up=4)
    with pytest.raises(ValueError, match="min_variance"):
        MotionNet(min_variance=0.0)


# (name, constructor, input maker): the net is called as net(*inputs()).
NETWORKS: list[tuple[str, Callable[[], nn.Module], Callable[[], tuple]]] = [
    ("environment", EnvironmentNet, lambda: (torch.rand(N, 3, H, W),)),
    ("inertial", InertialNet, lambda: (random_past(),)),
    ("motion", MotionNet, lambda: (torch.rand(N, 1, H, W),)),
    ("fusion", FusionNet, lambda: (random_motion(), random_motion())),
    ("speed", SpeedNet, lambda: (torch.rand(N, 1, H, W), random_past())),
    ("social", lambda: SocialNet(pred_len=12), lambda: ({"neighbour_field": torch.rand(N, 1, H, W), "neighbour_present": torch.ones(N, 2, dtype=torch.bool)},)),
]


def flat_outputs(outputs: torch.Tensor | tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, ...]:
    return (outputs,) if isinstance(outputs, torch.Tensor) else tuple(outputs)


@pytest.mark.parametrize(("name", "build", "inputs"), NETWORKS, ids=[n[0] for n in NETWORKS])
def test_state_dict_round_trip_reproduces_outputs(name: str, build, inputs) -> None:
    torch.manual_seed(0)
    net = build()
    for p in net.parameters():  # away from the init (e.g. the zero head of ρ)
        p.data.add_(0.05 * torch.randn_like(p))
    x = inputs()
    net.train()
    net(*x)  # moves BatchNorm running statistics away from their initial values
    net.eval()
    buffer = io.BytesIO()
    torch.save(net.state_dict(), buffer)
    buffer.seek(0)
    torch.manual_seed(1)
    fresh = build()
    fresh.load_state_dict(torch.load(buffer, weights_only=True))
    fresh.eval()
    with torch.no_grad():
        for a, b in zip(flat_outputs(net(*x)), flat_outputs(fresh(*x)), strict=True):
            assert torch.equal(a, b)


@pytest.mark.parametrize(("name", "build", "inputs"), NETWORKS, ids=[n[0] for n in NETWORKS])
def test_default_sizes_stay_small(name: str, build, inputs) -> None:
    """Defaults sized for a leave-one-out run on a laptop CPU (see benchmarks/bench_models.py)."""
    assert 0 < count_parameters(build()) <= 300_000


def test_count_parameters_hand_case() -> None:
    layer = nn.Linear(3, 2)
    layer.bias.requires_grad_(False)
    assert count_parameters(layer) == 8
    assert count_parameters(layer, trainable_only=True) == 6


def test_speed_net_reads_the_smoothed_speeds_it_is_given() -> None:
    """Last four positions 0, 1, 2, 4 along +col: k = 2 -> the last step, 2; k = 4 -> the least-squares
    slope over t = 0..3, Σ(t - 1.5)(x - 1.75) / Σ(t - 1.5)² = 6.5 / 5 = 1.3. They join the head's
    input after the pooled field."""
    torch.manual_seed(0)
    net = SpeedNet(pred_len=3, smoothed_speed_steps=(2, 4), grid_hw=(32, 32)).eval()
    assert net.head[0].in_features == 64 * 2 * 2 + 2
    assert count_parameters(net) == count_parameters(SpeedNet(pred_len=3)) + 2 * 64
    past = torch.zeros(1, 8, 2)
    past[0, -4:, 0] = torch.tensor([0.0, 1.0, 2.0, 4.0])
    seen = []
    net.head.register_forward_hook(lambda module, inputs, output: seen.append(inputs[0]))
    net(torch.rand(1, 1, 32, 32), past)
    torch.testing.assert_close(seen[0][0, -2:], torch.tensor([2.0, 1.3]))
    with pytest.raises(ValueError, match="smoothed_speed_steps"):
        SpeedNet(smoothed_speed_steps=(9,), obs_len=8)
