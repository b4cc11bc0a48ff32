"""KDE negative log-likelihood of the ground truth under K predicted samples (Trajectron++'s metric).

Per agent and future step, a Gaussian kernel density over the K sampled positions (bandwidth by
Scott's rule: the samples' covariance times K^(-2/(d+4)), d = 2, plus a small isotropic floor so
identical samples stay a proper density); the log-density of the true position is clipped below
at ``log_floor`` (-20 as in Trajectron++), averaged over steps and agents, and negated.

The same density gives the calibration share (``hdr_inside``): whether the truth lies in the
samples' 50 % / 90 % highest-density region.
"""

from __future__ import annotations

import math

import numpy as np
import torch


def _log_kde(samples: torch.Tensor, points: torch.Tensor, min_variance: float) -> torch.Tensor:
    """log density (n, T, P) at ``points`` (n, T, P, 2) of each target's and step's Gaussian KDE over its
    K samples (n, T, K, 2). Every kernel of a (target, step) shares one 2 x 2 bandwidth, so its inverse
    and determinant are written out (no per-kernel Cholesky, which dominated the evaluation's time)."""
    k, dim = samples.shape[2], samples.shape[3]
    centred = samples - samples.mean(dim=2, keepdim=True)
    covariance = centred.transpose(-1, -2) @ centred / max(k - 1, 1)  # (n, T, 2, 2)
    bandwidth = covariance * k ** (-2.0 / (dim + 4)) + min_variance * torch.eye(dim, dtype=samples.dtype)
    var_col, cov, var_row = bandwidth[..., 0, 0, None, None], bandwidth[..., 0, 1, None, None], bandwidth[..., 1, 1, None, None]
    det = var_col * var_row - cov * cov  # (n, T, 1, 1)
    gap = points[:, :, :, None, :] - samples[:, :, None, :, :]  # (n, T, P, K, 2)
    d_col, d_row = gap[..., 0], gap[..., 1]
    mahalanobis = (var_row * d_col * d_col - 2.0 * cov * d_col * d_row + var_col * d_row * d_row) / det
    log_kernel = -0.5 * mahalanobis - math.log(2.0 * math.pi) - 0.5 * torch.log(det)
    return torch.logsumexp(log_kernel, dim=-1) - math.log(k)


def kde_nll_per_target(
    samples: np.ndarray, truth: np.ndarray, log_floor: float = -20.0, min_variance: float = 1e-6, chunk: int = 4096
) -> np.ndarray:
    """(N,) each target's NLL (its clipped log-densities averaged over steps, negated); samples (N, K, T, 2),
    truth (N, T, 2), same units (the NLL depends on them). A subset's KDE NLL is the mean over its rows."""
    n = samples.shape[0]
    out = np.empty(n)
    for start in range(0, n, chunk):
        x = torch.from_numpy(samples[start : start + chunk]).double().permute(0, 2, 1, 3)  # (n, T, K, 2)
        at_truth = torch.from_numpy(truth[start : start + chunk]).double()[:, :, None]  # (n, T, 1, 2)
        log_density = _log_kde(x, at_truth, min_variance)[..., 0]  # (n, T)
        out[start : start + chunk] = -log_density.clamp(min=log_floor).mean(dim=1).numpy()
    return out


def hdr_inside(
    samples: np.ndarray, truth: np.ndarray, levels: tuple[float, ...], min_variance: float = 1e-6, chunk: int = 2048
) -> np.ndarray:
    """(N, T, L) whether each true position lies in the samples' highest-density region of each level.

    Per target and step the density is the KDE of ``kde_nll_per_target``; its α-HDR is {x: f(x) >= f_α}
    with f_α the (1 - α)-quantile of the density at the K samples themselves (Hyndman 1996), so the
    truth is inside when f(truth) >= f_α. samples (N, K, T, 2), truth (N, T, 2). A calibrated model's
    truths are inside the α-HDR at a rate α.
    """
    n, steps = samples.shape[0], samples.shape[2]
    out = np.empty((n, steps, len(levels)), bool)
    quantiles = torch.tensor([1.0 - level for level in levels], dtype=torch.float64)
    for start in range(0, n, chunk):
        x = torch.from_numpy(samples[start : start + chunk]).double().permute(0, 2, 1, 3)  # (n, T, K, 2)
        at_truth = _log_kde(x, torch.from_numpy(truth[start : start + chunk]).double()[:, :, None], min_variance)[..., 0]  # (n, T)
        at_samples = _log_kde(x, x, min_variance)  # (n, T, K)
        thresholds = torch.quantile(at_samples, quantiles, dim=-1)  # (L, n, T)
        out[start : start + chunk] = (at_truth[None] >= thresholds).permute(1, 2, 0).numpy()
    return out


def kde_nll(samples: np.ndarray, truth: np.ndarray, log_floor: float = -20.0, min_variance: float = 1e-6) -> float:
    """The KDE NLL of all targets: the mean of ``kde_nll_per_target``."""
    return float(kde_nll_per_target(samples, truth, log_floor, min_variance).mean())
