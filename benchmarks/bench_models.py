"""Parameter counts and training-step time (forward + loss + backward) of the six networks.

Default sizes from the constructors, a batch of realistic shape at 64 x 64 cells, the loss each
network is trained with. Reports the best of `repeats` timed steps after one warm-up step, and
what one epoch of `--samples` samples costs at that rate. --channels-last converts the network
(torch.channels_last): oneDNN's CPU convolutions are faster in that layout.

    .venv/bin/python benchmarks/bench_models.py [--batch 64] [--size 64] [--threads 2] [--repeats 5]
        [--channels-last]
"""

import argparse
import time
from collections.abc import Callable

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
    count_parameters,
)
from potential_field.models.losses import direction_nll, masked_field_loss, social_loss, speed_nll


def best_seconds(run: Callable[[], None], repeats: int) -> float:
    """Fastest of `repeats` timed calls of run(), after one warm-up call."""
    run()
    timings = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        timings.append(time.perf_counter() - start)
    return min(timings)


LossOf = Callable[[nn.Module], torch.Tensor]


def cases(n: int, size: int, pred_len: int) -> dict[str, tuple[nn.Module, LossOf]]:
    """name -> (network, loss of one batch given the network), on random data of realistic shape."""
    field = torch.rand(n, 1, size, size) * 2 - 1
    visited = torch.rand(n, 1, size, size) < 0.05
    starts = size / 2 + torch.rand(n, pred_len, 2) * size / 4
    true_dir = nn.functional.normalize(torch.randn(n, pred_len, 2), dim=-1)
    moving = torch.ones(n, pred_len, dtype=torch.bool)
    cols = torch.arange(8.0) + size / 2 - 7
    past = torch.stack([cols.expand(n, 8), torch.full((n, 8), size / 2)], dim=-1)
    inertial, environment = (
        MotionField(
            nn.functional.normalize(torch.randn(n, 2, size, size), dim=1),
            torch.rand(n, 1, size, size) + 0.01,
        )
        for _ in range(2)
    )

    def fused_nll(net: nn.Module) -> torch.Tensor:
        fused = net(inertial, environment)
        return direction_nll(fused.direction, fused.angle_var, starts, true_dir, moving)

    return {
        "environment (κ)": (
            EnvironmentNet(),
            lambda net: masked_field_loss(net(torch.rand(n, 3, size, size)), field, visited),
        ),
        "inertial (φ)": (
            InertialNet(height=size, width=size),
            lambda net: masked_field_loss(net(past), field, visited),
        ),
        "motion (ζ, each)": (
            MotionNet(),
            lambda net: direction_nll(*net(field), starts, true_dir, moving),
        ),
        "fusion (χ)": (FusionNet(), fused_nll),
        "speed (ψ)": (
            SpeedNet(pred_len=pred_len),
            lambda net: speed_nll(*net(field, past), torch.rand(n, pred_len) * 2),
        ),
        "social (ρ)": (
            SocialNet(pred_len=pred_len),
            lambda net: social_loss(net({"neighbour_field": field.abs() * 3, "neighbour_present": torch.ones(n, 1, dtype=torch.bool)}),
                                    starts, torch.randn(n, pred_len, 2) * 0.3),
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--pred-len", type=int, default=12)
    parser.add_argument("--threads", type=int, default=torch.get_num_threads())
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--samples", type=int, default=30_000, help="samples per epoch for the estimate")
    parser.add_argument("--channels-last", action="store_true")
    args = parser.parse_args()
    torch.manual_seed(0)
    torch.set_num_threads(args.threads)
    layout = "channels_last" if args.channels_last else "contiguous"
    print(
        f"batch {args.batch}, {args.size}x{args.size} cells, {args.threads} thread(s), {layout}, "
        f"torch {torch.__version__}"
    )
    print(f"{'network':<18}{'params':>9}{'fwd+bwd s':>11}{'fwd s':>8}{'epoch s':>9}")
    for name, (net, loss_of) in cases(args.batch, args.size, args.pred_len).items():
        net.train()
        if args.channels_last:
            net.to(memory_format=torch.channels_last)

        def step() -> None:
            net.zero_grad(set_to_none=True)
            loss_of(net).backward()

        def forward() -> None:
            with torch.no_grad():
                loss_of(net)

        seconds = best_seconds(step, args.repeats)
        forward_seconds = best_seconds(forward, args.repeats)
        epoch = seconds * args.samples / args.batch
        print(
            f"{name:<18}{count_parameters(net):>9,}{seconds:>11.3f}"
            f"{forward_seconds:>8.3f}{epoch:>9.0f}"
        )


if __name__ == "__main__":
    main()
