"""KDE negative log-likelihood of the ground truth under K predicted samples (Trajectron++'s metric).

Per agent and future step, a Gaussian kernel density over the K sampled positions (bandwidth by
Scott's rule: the samples' covariance times K^(-2/(d+4)), d = 2, plus a small isotropic floor so
identical samples stay a proper density); the log-density of the true position is clipped below
at ``log_floor`` (-20 as in Trajectron++), averaged over steps and agents, and negated.
"""

from __future__ import annotations

import numpy as np
import torch
from torch.distributions import Categorical, MixtureSameFamily, MultivariateNormal


def kde_nll_per_target(
    samples: np.ndarray, truth: np.ndarray, log_floor: float = -20.0, min_variance: float = 1e-6, chunk: int = 4096
) -> np.ndarray:
    """(N,) each target's NLL (its clipped log-densities averaged over steps, negated); samples (N, K, T, 2),
    truth (N, T, 2), same units (the NLL depends on them). A subset's KDE NLL is the mean over its rows."""
    n, k, steps, dim = samples.shape
    out = np.empty(n)
    for start in range(0, n, chunk):
        x = torch.from_numpy(samples[start : start + chunk]).double().permute(0, 2, 1, 3)  # (n, T, K, 2)
        centred = x - x.mean(dim=2, keepdim=True)
        covariance = centred.transpose(-1, -2) @ centred / max(k - 1, 1)  # (n, T, 2, 2)
        bandwidth = covariance * k ** (-2.0 / (dim + 4)) + min_variance * torch.eye(dim, dtype=x.dtype)
        kernels = MultivariateNormal(loc=x, covariance_matrix=bandwidth[:, :, None].expand(-1, -1, k, -1, -1))
        mixture = MixtureSameFamily(Categorical(logits=torch.zeros(x.shape[:3], dtype=x.dtype)), kernels)
        log_density = mixture.log_prob(torch.from_numpy(truth[start : start + chunk]).double())  # (n, T)
        out[start : start + chunk] = -log_density.clamp(min=log_floor).mean(dim=1).numpy()
    return out


def kde_nll(samples: np.ndarray, truth: np.ndarray, log_floor: float = -20.0, min_variance: float = 1e-6) -> float:
    """The KDE NLL of all targets: the mean of ``kde_nll_per_target``."""
    return float(kde_nll_per_target(samples, truth, log_floor, min_variance).mean())
