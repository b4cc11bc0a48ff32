"""Baselines: linear least squares, constant velocity, CVM-S."""

import numpy as np
import pytest
from scipy.stats import chi2

from potential_field.prediction import baselines


def test_linear_recovers_an_exact_line_and_fits_noise_in_least_squares() -> None:
    t = np.arange(8.0)
    observed = np.stack([2.0 + 0.5 * t, -1.0 + 0.25 * t], axis=-1)[None]
    future = baselines.linear(observed, 3)
    t_future = np.arange(8.0, 11.0)
    np.testing.assert_allclose(future[0], np.stack([2.0 + 0.5 * t_future, -1.0 + 0.25 * t_future], -1))
    # Zig-zag y = 0,1,0,1,... over t = 0..7: slope = sum((t-3.5)(y-0.5)) / sum((t-3.5)^2) = 2/42 = 1/21,
    # intercept = 0.5 - 3.5/21 = 1/3, so at t = 8: 1/3 + 8/21 = 5/7 (not the last-step value 0 or 1).
    zigzag = np.stack([t, t % 2], axis=-1)[None]
    assert baselines.linear(zigzag, 1)[0, 0, 1] == pytest.approx(5 / 7)


def test_cvm_repeats_last_displacement() -> None:
    observed = np.array([[[0.0, 0.0], [5.0, 5.0], [1.0, 1.0], [2.0, 3.0]]])
    np.testing.assert_allclose(baselines.cvm(observed, 3)[0], [[3.0, 5.0], [4.0, 7.0], [5.0, 9.0]])


def test_cvm_s_is_seeded_rotation_of_cvm() -> None:
    observed = np.array([[[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [0.0, 2.0]]])
    samples = baselines.cvm_s(observed, 4, baselines.cvm_s_heading_normals("iid", 2, 20, 0), 25.0)
    assert samples.shape == (2, 20, 4, 2)
    again = baselines.cvm_s(observed, 4, baselines.cvm_s_heading_normals("iid", 2, 20, 0), 25.0)
    np.testing.assert_array_equal(samples, again)
    steps = np.linalg.norm(np.diff(samples, axis=2), axis=-1)
    np.testing.assert_allclose(steps[0], 1.0)  # speed kept, heading changed
    np.testing.assert_allclose(steps[1], 2.0)
    zero_noise = baselines.cvm_s(observed, 4, baselines.cvm_s_heading_normals("iid", 2, 3, 1), 0.0)
    np.testing.assert_allclose(zero_noise, np.repeat(baselines.cvm(observed, 4)[:, None], 3, axis=1))


def test_cvm_s_rotation_has_the_configured_sigma() -> None:
    # The rotations are N(0, σ) and known to be centred, so n · rms² / σ² ~ χ²(n). With n = 2 agents × 2,000
    # samples, a one-in-a-million two-sided χ² interval keeps the rms within 25° · (0.946, 1.055), 23.6°–26.4°:
    # σ = 23° or 27° fails, where 20 samples alone would only allow 8.6°–45.9°.
    observed = np.array([[[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [0.0, 2.0]]])
    samples = baselines.cvm_s(observed, 4, baselines.cvm_s_heading_normals("iid", 2, 2000, 0), 25.0)
    velocity, step = observed[:, None, -1] - observed[:, None, -2], samples[:, :, 0] - observed[:, None, -1]
    cross, dot = velocity[..., 0] * step[..., 1] - velocity[..., 1] * step[..., 0], (velocity * step).sum(-1)
    rotations = np.degrees(np.arctan2(cross, dot)).ravel()  # each sample's angle from its agent's last velocity
    low, high = np.sqrt(chi2.ppf([5e-7, 1 - 5e-7], rotations.size) / rotations.size)
    assert 25.0 * low < np.sqrt(np.mean(rotations**2)) < 25.0 * high
    assert abs(rotations.mean()) < 5.0 * 25.0 / np.sqrt(rotations.size)  # centred: within 5 standard errors


def test_cvm_s_rotates_by_sigma_times_each_draw() -> None:
    # Hand-computed: velocity (1, 0), σ = 90°, z = 1 turns it to (0, 1); z = -0.5 to 45° clockwise.
    observed = np.array([[[0.0, 0.0], [1.0, 0.0]]])
    samples = baselines.cvm_s(observed, 2, np.array([[1.0, -0.5]]), 90.0)
    np.testing.assert_allclose(samples[0, 0], [[1.0, 1.0], [1.0, 2.0]], atol=1e-12)
    h = np.sqrt(0.5)
    np.testing.assert_allclose(samples[0, 1], [[1.0 + h, -h], [1.0 + 2 * h, -2 * h]], atol=1e-12)


def test_qmc_heading_normals_are_evenly_spread_and_seeded() -> None:
    # The qmc draws are scrambled Sobol points, shifted per agent, through the normal quantile. Their first
    # 16 lie one in each sixteenth of [0, 1) before the shift, so after it every fixed sixteenth of the CDF
    # holds at most 2 of them, by construction; over 500 agents iid draws put 4 or more into some sixteenth.
    from scipy.stats import norm

    def most_in_a_sixteenth(z: np.ndarray) -> int:
        cells = np.minimum((norm.cdf(z[:, :16]) * 16).astype(int), 15)
        return int(max(np.bincount(row, minlength=16).max() for row in cells))

    qmc = baselines.cvm_s_heading_normals("qmc", 500, 20, 0)
    np.testing.assert_array_equal(qmc, baselines.cvm_s_heading_normals("qmc", 500, 20, 0))
    assert qmc.shape == (500, 20) and qmc.dtype == np.float64
    assert most_in_a_sixteenth(qmc) <= 2
    assert most_in_a_sixteenth(baselines.cvm_s_heading_normals("iid", 500, 20, 0)) >= 4
    with pytest.raises(ValueError, match="CVM-S takes the samplers"):
        baselines.cvm_s_heading_normals("mixture", 1, 2, 0)
