"""Kinematic baselines that every evaluation runs beside the model, on the same targets.

Input: observed positions ``(N, T_obs, 2)`` at a fixed time step. Output: ``(N, T_pred, 2)`` for a
single prediction or ``(N, K, T_pred, 2)`` for K samples, in the same units as the input.
"""

from __future__ import annotations

import numpy as np
import torch

from potential_field.geometry.frames import constant_velocity_path
from potential_field.prediction.samplers import qmc_noise

CVM_S_SAMPLERS = ("iid", "qmc")  # the samplers (conf/sampler names) whose heading noise CVM-S can take: one angle per sample


def linear(observed: np.ndarray, pred_len: int) -> np.ndarray:
    """Least-squares straight line through all observed positions (position linear in time), extrapolated."""
    obs_len = observed.shape[1]
    time = np.arange(obs_len, dtype=np.float64)
    design = np.stack([np.ones_like(time), time], axis=1)  # (T_obs, 2)
    # One least-squares solve for every agent and both coordinates at once.
    coeffs, *_ = np.linalg.lstsq(design, observed.transpose(1, 0, 2).reshape(obs_len, -1), rcond=None)
    future_time = np.arange(obs_len, obs_len + pred_len, dtype=np.float64)
    future_design = np.stack([np.ones_like(future_time), future_time], axis=1)
    return (future_design @ coeffs).reshape(pred_len, -1, 2).transpose(1, 0, 2)


def cvm(observed: np.ndarray, pred_len: int) -> np.ndarray:
    """Constant velocity: the last observed displacement repeated ``pred_len`` times."""
    return constant_velocity_path(observed[:, -1], observed[:, -1] - observed[:, -2], pred_len)


def cvm_s(observed: np.ndarray, pred_len: int, heading_normals: np.ndarray, heading_sigma_deg: float) -> np.ndarray:
    """CVM-S (Schoeller et al., 2020): per sample, the last velocity rotated by one angle sigma · z,
    z the sample's standard normal draw (``heading_normals``, (N, K): ``cvm_s_heading_normals``)."""
    velocity = observed[:, -1] - observed[:, -2]  # (N, 2)
    angle = np.deg2rad(heading_sigma_deg) * heading_normals  # (N, K)
    cos, sin = np.cos(angle), np.sin(angle)
    rotated = np.stack(
        [cos * velocity[:, None, 0] - sin * velocity[:, None, 1], sin * velocity[:, None, 0] + cos * velocity[:, None, 1]],
        axis=-1,
    )  # (N, K, 2)
    return constant_velocity_path(observed[:, None, -1], rotated, pred_len)


def cvm_s_heading_normals(sampler: str, n: int, k: int, seed: int) -> np.ndarray:
    """(N, K) standard normals for CVM-S, drawn by ``sampler``: ``iid`` independent draws (numpy,
    seeded with ``seed``), ``qmc`` the heading component of the potential-field methods' qmc noise
    (``prediction.samplers.qmc_noise``: K scrambled Sobol points shifted per agent), so a qmc CVM-S
    isolates what the sampler alone gains."""
    if sampler == "iid":
        return np.random.default_rng(seed).standard_normal((n, k))
    if sampler == "qmc":
        return qmc_noise(n, k, torch.Generator().manual_seed(seed), dtype=torch.float64)[0].numpy()
    raise ValueError(f"CVM-S takes the samplers {', '.join(CVM_S_SAMPLERS)}, not {sampler!r}")
