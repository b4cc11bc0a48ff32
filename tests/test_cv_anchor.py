"""Heads anchored on constant velocity (issue 34, cause 4): with ``model.motion.zeta.heading=angle`` and
``model.speed.zero_head=true`` an untrained model predicts exactly the constant-velocity baseline, in
world coordinates, through the same networks, frame and rollout as ``evaluate``."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from conftest import compose_params
from potential_field.geometry.frames import agent_world_to_cell, geometry_of, transform_points
from potential_field.models.build import NETWORKS, build_network
from potential_field.models.motion import MotionNet
from potential_field.prediction import baselines
from potential_field.prediction.predictor import FoldNetworks, to_world
from potential_field.prediction.rollout import rollout
from potential_field.training.modules import direction_target_steps

ANCHORED = ["+model.motion.zeta.heading=angle", "+model.speed.zero_head=true"]


def _observed_world(n: int, obs_len: int, generator: np.random.Generator) -> np.ndarray:
    """(N, obs_len, 2) meters: random walks with headings and speeds of every kind, a standing agent among them."""
    steps = generator.normal(0.0, 0.3, (n, obs_len - 1, 2)) + generator.normal(0.0, 0.5, (n, 1, 2))
    steps[0] = 0.0  # standing still: constant velocity stays put
    return np.concatenate([generator.uniform(-20, 20, (n, 1, 2)), steps], axis=1).cumsum(axis=1)


@pytest.mark.parametrize("dataset", ["eth_ucy", "sdd_raw"])
def test_an_untrained_anchored_model_predicts_exactly_constant_velocity(dataset: str) -> None:
    params = compose_params(ANCHORED)
    geometry = geometry_of(params["fields"][dataset])
    obs_len, pred_len = int(params["windows"][dataset]["obs_len"]), int(params["windows"][dataset]["pred_len"])
    torch.manual_seed(0)
    nets = {name: build_network(name, params["model"], geometry.hw, obs_len, pred_len) for name in NETWORKS}
    observed = _observed_world(6, obs_len, np.random.default_rng(0))
    world_to_cell = agent_world_to_cell(observed, geometry)
    past_cells = torch.from_numpy(transform_points(world_to_cell, observed)).float()
    n, (height, width) = len(observed), geometry.hw
    batch = {"past_cells": past_cells, "image": torch.rand(n, 3, height, width), "neighbour_field": torch.randn(n, 1, height, width),
             "observed_features": torch.rand(n, 19), "neighbour_visited": torch.rand(n, 1, height, width) > 0.5,
             "neighbour_states": torch.rand(n, 4, 4) * 30, "neighbour_present": torch.rand(n, 4) > 0.3}  # fmt: skip
    networks = FoldNetworks(nets)
    for environment, social in [(True, True), (False, False)]:  # pf and the inertial-only ablation
        fields = networks.fields(batch, environment, social)
        predicted = to_world(rollout(fields, past_cells[:, -1]).double().numpy(), world_to_cell)
        expected = baselines.cvm(observed, pred_len)
        np.testing.assert_allclose(predicted[1:], expected[1:], atol=1e-4)  # float32 cells
        # The standing agent: ψ's speed floor (inverse_softplus's 1e-4 cells per step) moves it by under a millimetre.
        np.testing.assert_allclose(predicted[0], expected[0], atol=1e-3)


def test_the_default_heads_are_not_constant_velocity() -> None:
    # The check above can fail: the unanchored default ζ points its cells in random directions.
    torch.manual_seed(0)
    direction = MotionNet().eval()(torch.randn(2, 1, 32, 32)).direction
    assert (direction - torch.tensor([1.0, 0.0])[:, None, None]).abs().amax() > 0.05
    anchored = MotionNet(heading="angle").eval()(torch.randn(2, 1, 32, 32)).direction
    assert torch.equal(anchored[:, 0], torch.ones_like(anchored[:, 0])) and torch.equal(anchored[:, 1], torch.zeros_like(anchored[:, 1]))


def test_steps_shorter_than_direction_min_step_m_are_no_direction_target() -> None:
    # Hand-computed: 0.75 m per cell; steps of 0.03, 0.075, 0.3 m and an undefined (zero) one.
    batch = {"step_moving": torch.tensor([[True, True, True, False]]), "step_speed_cells": torch.tensor([[0.04, 0.1, 0.4, 0.0]])}
    assert direction_target_steps(batch, {}, 0.75).tolist() == [[True, True, True, False]]
    assert direction_target_steps(batch, {"direction_min_step_m": 0.075}, 0.75).tolist() == [[False, True, True, False]]
    assert direction_target_steps(batch, {"direction_min_step_m": 0.1}, 0.75).tolist() == [[False, False, True, False]]
