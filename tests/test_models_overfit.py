"""Each network, with small widths, fits a tiny fixed batch within a few dozen Adam steps.

Targets are structured so the input determines them (a trajectory band in the image, a ramp
field whose gradient gives the direction, ...): the test checks that network + loss + optimiser
can learn, not that they generalise. NLL losses can be negative, so those are judged by the
fitted quantity (angle or speed error) falling by a factor and the NLL dropping by >= 1 nat
(judged on the median of the last 5 losses: Adam on a Gaussian NLL spikes now and then once
the variances are small).
"""

import statistics
from collections.abc import Callable

import pytest
import torch
from torch import nn

from potential_field.models import (
    EnvironmentNet,
    FusionNet,
    InertialNet,
    MotionField,
    MotionNet,
    SocialNet,
    SpeedNet,
)
from potential_field.models.losses import (
    direction_nll,
    masked_field_loss,
    social_loss,
    speed_nll,
)
from potential_field.models.motion import signed_angle
from potential_field.models.sampling import read_at

S = 32  # grid size of every overfit test
SMALL = {"base_width": 4, "depth": 2}


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """Tiny tensors gain nothing from a second intra-op thread, which on a busy 2-core machine
    only adds contention (20x slower here)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def train(net: nn.Module, loss_fn: Callable[[], torch.Tensor], steps: int, lr: float) -> list[float]:
    """Adam on loss_fn; returns the loss before each step and after the last one."""
    optimiser = torch.optim.Adam(net.parameters(), lr=lr)
    losses = []
    for _ in range(steps):
        optimiser.zero_grad()
        loss = loss_fn()
        loss.backward()
        optimiser.step()
        losses.append(loss.item())
    with torch.no_grad():
        losses.append(loss_fn().item())
    return losses


def tail(losses: list[float]) -> float:
    return statistics.median(losses[-5:])


def band_batch(n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """n left-to-right trajectory bands: (band rows (n,), field (n, 1, S, S), visited mask).

    Band k covers 4 rows starting at a per-sample row; its potential falls linearly from +1 at
    the left edge to -1 at the right edge; the field is 0 and unvisited elsewhere.
    """
    rows = torch.linspace(4, S - 8, n).round().long()
    row_index = torch.arange(S).view(1, S, 1)
    visited = (row_index >= rows.view(n, 1, 1)) & (row_index < rows.view(n, 1, 1) + 4)
    ramp = (1.0 - 2.0 * (torch.arange(S) + 0.5) / S).view(1, 1, S)
    field = torch.where(visited, ramp, 0.0)
    return rows, field.unsqueeze(1), visited.expand(n, S, S).unsqueeze(1)


def test_environment_net_overfits() -> None:
    torch.manual_seed(0)
    _, target, visited = band_batch(4)
    columns = ((torch.arange(S) + 0.5) / S).expand(4, 1, S, S)
    image = torch.cat([visited.float(), columns, torch.full_like(columns, 0.5)], dim=1)
    net = EnvironmentNet(**SMALL)
    losses = train(net, lambda: masked_field_loss(net(image), target, visited), steps=60, lr=1e-2)
    assert losses[-1] < losses[0] / 10


def test_inertial_net_overfits() -> None:
    torch.manual_seed(0)
    rows, target, visited = band_batch(6)
    cols = torch.arange(8.0) + S / 2 - 7.5
    past = torch.stack([cols.expand(6, 8), (rows.float() + 2.0).view(6, 1).expand(6, 8)], dim=-1)
    net = InertialNet(obs_len=8, height=S, width=S, hidden=(64,), start_channels=16, n_up=3, min_width=4)
    losses = train(net, lambda: masked_field_loss(net(past), target, visited), steps=60, lr=1e-2)
    assert losses[-1] < losses[0] / 10


def ramp_fields(n: int) -> tuple[torch.Tensor, torch.Tensor]:
    """n linear potential fields falling along a per-sample heading: (field (n,1,S,S), heading (n,))."""
    heading = torch.linspace(-2.5, 2.5, n)
    unit = torch.stack([heading.cos(), heading.sin()], dim=-1)
    rows, cols = torch.meshgrid(torch.arange(S) + 0.5, torch.arange(S) + 0.5, indexing="ij")
    centred = torch.stack([cols, rows], dim=0) - S / 2  # (2, S, S) (col, row)
    field = -(unit.view(n, 2, 1, 1) * centred).sum(1, keepdim=True) / S
    return field, heading


def mean_abs_angle(direction: torch.Tensor, starts: torch.Tensor, true_dir: torch.Tensor) -> float:
    return signed_angle(read_at(direction, starts), true_dir).abs().mean().item()


def test_motion_net_overfits() -> None:
    torch.manual_seed(0)
    field, heading = ramp_fields(6)
    true_dir = torch.stack([heading.cos(), heading.sin()], dim=-1).view(6, 1, 2).expand(6, 10, 2)
    starts = 4 + torch.rand(6, 10, 2) * (S - 8)
    moving = torch.ones(6, 10, dtype=torch.bool)
    net = MotionNet(**SMALL)

    def loss() -> torch.Tensor:
        return direction_nll(*net(field), starts, true_dir, moving)

    error_before = mean_abs_angle(net(field).direction, starts, true_dir)
    losses = train(net, loss, steps=100, lr=1e-2)
    error_after = mean_abs_angle(net(field).direction, starts, true_dir)
    assert error_after < error_before / 5
    assert tail(losses) < losses[0] - 1.0


def test_fusion_net_overfits() -> None:
    """Truth follows O_X where σ²_X is small (left half), O_I where σ²_I is small (right half)."""
    torch.manual_seed(0)
    n = 4
    left = (torch.arange(S) < S // 2).view(1, 1, 1, S).expand(n, 1, S, S)
    random_unit = lambda: nn.functional.normalize(torch.randn(n, 2, S, S), dim=1)  # noqa: E731
    inertial = MotionField(random_unit(), torch.where(left, 0.01, 1.0))
    environment = MotionField(random_unit(), torch.where(left, 1.0, 0.01))
    truth_field = torch.where(left, inertial.direction, environment.direction)
    starts = torch.rand(n, 40, 2) * S
    true_dir = read_at(truth_field, starts)
    true_dir = true_dir / true_dir.norm(dim=-1, keepdim=True)
    moving = torch.ones(n, 40, dtype=torch.bool)
    net = FusionNet(hidden=8)

    def loss() -> torch.Tensor:
        fused = net(inertial, environment)
        return direction_nll(fused.direction, fused.angle_var, starts, true_dir, moving)

    losses = train(net, loss, steps=60, lr=3e-2)
    weight = net(inertial, environment).weight
    assert weight[left].mean() > 0.9 and weight[~left].mean() < 0.1
    assert tail(losses) < losses[0] - 1.0


def test_speed_net_overfits() -> None:
    torch.manual_seed(0)
    field, _ = ramp_fields(6)
    true_speed = torch.linspace(0.3, 2.0, 6).view(6, 1) * torch.linspace(0.8, 1.2, 5).view(1, 5)
    net = SpeedNet(pred_len=5, pooled_size=2, hidden=(32,), **SMALL)
    past = torch.cumsum(torch.full((6, 8, 2), 0.5), dim=1)  # every agent's last step: 0.71 cells

    def speed_error() -> float:
        return (net(field, past).mean - true_speed).abs().mean().item()

    error_before = speed_error()
    losses = train(net, lambda: speed_nll(*net(field, past), true_speed), steps=100, lr=3e-3)
    assert speed_error() < error_before / 10
    assert tail(losses) < losses[0] - 1.0


def test_social_net_overfits() -> None:
    """Repulsion from a per-sample neighbour blob, read along a line passing near it."""
    torch.manual_seed(0)
    n = 4
    centre = torch.stack([torch.full((n,), S / 2), torch.linspace(10, 22, n)], dim=-1)  # (col, row)
    rows, cols = torch.meshgrid(torch.arange(S) + 0.5, torch.arange(S) + 0.5, indexing="ij")
    offset = torch.stack([cols, rows], dim=0) - centre.view(n, 2, 1, 1)  # (n, 2, S, S)
    blob = torch.exp(-offset.square().sum(1, keepdim=True) / 18.0)
    neighbour_field = 2.0 * blob  # a sum of fields exceeds [-1, 1]
    repulsion = offset / 3.0 * blob  # cells per step, pointing away from the neighbour
    starts = torch.stack(
        [torch.linspace(6, S - 6, 12).expand(n, 12), (centre[:, 1:] + 2.0).expand(n, 12)], dim=-1
    )
    residual = read_at(repulsion, starts)
    net = SocialNet(pred_len=12, **SMALL)
    inputs = {"neighbour_field": neighbour_field, "neighbour_present": torch.ones(n, 1, dtype=torch.bool)}

    def loss() -> torch.Tensor:
        return social_loss(net(inputs), starts, residual, smoothness_weight=0.01)

    losses = train(net, loss, steps=60, lr=1e-2)
    assert losses[-1] < losses[0] / 10
