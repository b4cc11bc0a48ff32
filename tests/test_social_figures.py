"""The social figure (stage ``social_figure``): the meeting/following rules on hand-made neighbours,
the distance binning and the force read along the prediction against hand-computed values, and the
figure on random networks and on the tiny trained fold, byte-identical on a second run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from potential_field.models.build import NETWORKS, build_network
from potential_field.plotting.fields import save
from potential_field.evaluation.field_measures import bin_sums, step_force_and_distance
from potential_field.plotting.social_figures import (
    Statistics, case_masks, case_view, choose, nearest_ahead, nearest_distance_map, social_figure, social_figures, split_channels,
    statistics,
)  # fmt: skip
from potential_field.prediction.predictor import FoldNetworks

AGENT = np.array([12.0, 16.0])
PAST = np.stack([AGENT + (step - 7) * np.array([1.0, 0.0]) for step in range(8)])  # walking +col at 1 cell per step


def states_of(*neighbours: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """One target's neighbour states (1, 4, 4) and presence (1, 4) from up to 4 (col, row, v_col, v_row)."""
    states, present = np.zeros((1, 4, 4)), np.zeros((1, 4), bool)
    states[0, : len(neighbours)] = np.reshape(neighbours, (-1, 4))
    present[0, : len(neighbours)] = True
    return states, present


@pytest.mark.parametrize(
    ("neighbour", "meeting", "following"),
    [
        ((15.0, 16.0, -1.0, 0.0), True, False),  # 3 cells = 2.25 m ahead, walking towards the target
        ((15.0, 16.0, 0.9, 0.1), False, True),  # ahead, 6.3 degrees off the target's heading, speed ratio 0.91
        ((9.0, 16.0, 1.0, 0.0), False, False),  # behind
        ((9.0, 16.0, -1.0, 0.0), False, False),  # behind, walking away
        ((13.0, 16.0, -1.0, 0.0), False, False),  # ahead but 0.75 m: closer than 1 m
        ((15.0, 16.0, 0.0, 1.0), False, False),  # ahead, crossing at 90 degrees
        ((15.0, 16.0, 2.0, 0.0), False, False),  # ahead, same way at twice the speed
    ],
)
def test_case_rules(neighbour: tuple[float, float, float, float], meeting: bool, following: bool) -> None:
    states, present = states_of(neighbour)
    masks = case_masks(states, present, PAST[None], 0.75)
    assert (masks["meeting"][0], masks["following"][0]) == (meeting, following)


def test_rules_read_the_nearest_neighbour_ahead_and_need_a_walking_target() -> None:
    # slot 0 behind (nearest overall), slot 1 ahead 4 cells towards, slot 2 ahead 5 cells same way
    states, present = states_of((11.0, 16.0, 0.0, 0.0), (16.0, 16.0, -1.0, 0.0), (17.0, 16.0, 1.0, 0.0))
    slot, distance = nearest_ahead(states, present, AGENT[None])
    assert (slot[0], distance[0]) == (1, 4.0)
    assert case_masks(states, present, PAST[None], 0.75)["meeting"][0]
    standing = np.repeat(AGENT[None], 8, axis=0)
    assert not case_masks(states, present, standing[None], 0.75)["meeting"][0]
    nobody = states_of()
    assert nearest_ahead(*nobody, AGENT[None])[0][0] == -1
    assert not any(mask[0] for mask in case_masks(*nobody, PAST[None], 0.75).values())


def test_bin_sums_and_means() -> None:
    distance = np.array([0.1, 0.2, 0.3, 0.6, 1.0, 5.0, np.inf])
    total, count = bin_sums(distance, np.arange(1.0, 8.0), 0.25, 1.0)
    assert total.tolist() == [3.0, 3.0, 4.0, 0.0] and count.tolist() == [2.0, 1.0, 1.0, 0.0]  # 1.0 m and beyond left out
    stats = Statistics(total, count, total, count, {}, np.zeros(0), np.zeros(0, bool))
    np.testing.assert_equal(stats.mean("field"), [1.5, 3.0, 4.0, np.nan])


def test_nearest_distance_map() -> None:
    states, present = np.zeros((1, 2, 4)), np.array([[True, False]])
    states[0, 0, :2], states[0, 1, :2] = (1.5, 0.5), (0.5, 1.5)  # the second is absent
    distance = nearest_distance_map(states, present, (2, 3))
    np.testing.assert_allclose(distance[0], [[1.0, 0.0, 1.0], [np.sqrt(2.0), 1.0, np.sqrt(2.0)]])
    present[0, 1] = True
    assert nearest_distance_map(states, present, (2, 3))[0, 1, 0] == 0.0
    assert np.isinf(nearest_distance_map(states, np.zeros((1, 2), bool), (2, 3))).all()


def test_force_and_distance_along_the_prediction() -> None:
    """G = 2 constant maps over 4 steps: steps 1-2 read (3, 4) (|F| 5), steps 3-4 read (0, 1); the
    target is at x_0 = (5, 5), then (6, 5), (7, 5), (8, 5); the neighbour starts at (5, 8) and walks
    (1, -1) per step: at step τ it is at (5 + τ, 8 - τ), 3 - τ cells from the target's row."""
    force = np.zeros((1, 4, 10, 10), np.float32)
    force[0, 0], force[0, 1], force[0, 3] = 3.0, 4.0, 1.0
    mean = np.array([[[6.0, 5.0], [7.0, 5.0], [8.0, 5.0], [9.0, 5.0]]])
    states, present = np.array([[[5.0, 8.0, 1.0, -1.0]]]), np.array([[True]])
    magnitude, distance = step_force_and_distance(force, mean, np.array([[5.0, 5.0]]), states, present)
    np.testing.assert_allclose(magnitude[0], [5.0, 5.0, 1.0, 1.0], rtol=1e-6)
    np.testing.assert_allclose(distance[0], [3.0, 2.0, 1.0, 0.0])


def test_split_channels_follow_the_family_order() -> None:
    channels = np.arange(9)[:, None, None] * np.ones((9, 2, 2))
    split = split_channels(channels, ("mask", "occupancy", "own_velocity", "field"), (0, 3, 6, 12))
    assert {name: values[:, 0, 0].tolist() for name, values in split.items()} == {
        "mask": [0.0], "occupancy": [1.0, 2.0, 3.0, 4.0], "own_velocity": [5.0, 6.0], "field": [7.0]}  # fmt: skip


def test_choose_takes_the_candidate_f_moves_most_else_none() -> None:
    stats = Statistics(*[np.zeros(2)] * 4, cases={"meeting": np.array([True, False, True, True]), "following": np.zeros(4, bool)},
                       moved=np.array([0.2, 9.0, 0.5, 0.5]), with_neighbour=np.ones(4, bool))  # fmt: skip
    assert choose(stats) == {"meeting": 2, "following": None}  # the first of the two at 0.5; target 1 is no candidate


def random_networks(hw: tuple[int, int]) -> FoldNetworks:
    """Untrained networks of the default config, ρ's zero head replaced by random weights (F != 0)."""
    from conftest import compose_params

    params = compose_params()
    torch.manual_seed(0)
    nets = {name: build_network(name, params["model"], hw, 8, 12).eval() for name in NETWORKS}
    torch.nn.init.normal_(nets["social"].unet.head.weight, std=0.5)
    return FoldNetworks(nets)


def random_batch(n: int, hw: tuple[int, int]) -> dict[str, torch.Tensor]:
    """n targets walking +col to (12, 16); target 0 has a head-on neighbour 3 cells ahead, the last none."""
    generator = torch.Generator().manual_seed(0)
    past = torch.from_numpy(PAST).float().expand(n, 8, 2).clone()
    states = torch.rand((n, 4, 4), generator=generator) * torch.tensor([32.0, 32.0, 2.0, 2.0]) - torch.tensor([0.0, 0.0, 1.0, 1.0])
    states[0, 0] = torch.tensor([15.0, 16.0, -1.0, 0.0])
    present = torch.ones((n, 4), dtype=torch.bool)
    present[-1] = False
    return {"past_cells": past, "future_cells": past[:, -1:] + torch.arange(1, 13)[None, :, None] * torch.tensor([1.0, 0.0]),
            "image": torch.rand((n, 3, *hw), generator=generator), "neighbour_field": torch.randn((n, 1, *hw), generator=generator),
            "neighbour_visited": torch.rand((n, 1, *hw), generator=generator) > 0.5, "neighbour_states": states,
            "neighbour_present": present, "observed_features": torch.zeros(n, 19)}  # fmt: skip


def test_figure_renders_on_random_networks(tmp_path: Path) -> None:
    hw = (32, 32)
    networks, batch = random_networks(hw), random_batch(5, hw)
    stats = statistics(networks, [batch], 0.75, 0.25, 5.0)
    assert stats.cases["meeting"][0] and stats.with_neighbour.tolist() == [True] * 4 + [False]
    assert stats.moved[-1] == 0.0  # no neighbour: F is 0, the predictions agree
    assert stats.field_count.sum() > 0 and np.nanmax(stats.mean("field")) > 0
    view = case_view(networks, {key: value[:1] for key, value in batch.items()})
    assert view["force"].shape == (1, 2, *hw) and set(view["channels"]) == set(networks.nets["social"].inputs)
    views = {"meeting": (view, "meeting: target 0"), "following": (None, "following: no candidate among the 5 test targets")}
    written = []
    for name in ("a", "b"):
        save(social_figure(views, stats, "random", 0.25, 0.75, (12.0, 16.0)), tmp_path / f"{name}.png")
        written.append((tmp_path / f"{name}.png").read_bytes())
    assert written[0].startswith(b"\x89PNG") and written[0] == written[1]


def test_stage_function_on_the_tiny_trained_fold(trained_fold: dict) -> None:
    cfg = {"fold": "eth", "model": "full", "max_targets": 40, "bin_m": 0.5, "max_distance_m": 5.0}
    first, second = social_figures(trained_fold, cfg, Path("a")), social_figures(trained_fold, cfg, Path("b"))
    assert first == [Path("a/social_eth.png")]
    data = first[0].read_bytes()
    assert data.startswith(b"\x89PNG") and len(data) > 20_000 and data == second[0].read_bytes()
