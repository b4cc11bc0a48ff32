"""How the K sampled futures are drawn from the fields (config group ``conf/sampler``).

Every sampler rolls trajectories through the same fields (``prediction.rollout``); they differ in
the noise that drives them and in what is kept:

- ``iid``: one heading and one speed draw per sample, independent standard normals shared over
  cells and steps (DESIGN A7, the paper's sampler).
- ``qmc``: the same distribution, drawn with scrambled Sobol points over (heading, speed) noise
  (``torch.quasirandom.SobolEngine``), each agent's K points shifted by its own uniform draw
  (Cranley-Patterson rotation) and mapped through the normal quantile: the K samples cover the
  noise space evenly instead of clumping (the idea of Bae et al., CVPR 2022). Both noises are
  multiplied by ``temperature`` (1: the model's distribution; below 1 a narrower one, whose
  samples are still its draws, so its likelihood and calibration are measured on them).
- ``profile``: ``qmc``'s construction over four dimensions: a heading and a speed offset as ``qmc``,
  a turn rate and a speed profile. Sample j's heading at step τ is rotated by
  σ_O(x_τ) · (ε_j + ``turn_scale`` · ω_j · (τ + 1) / T), a turn that starts at the current heading and
  grows linearly over the T steps (a constant turn rate); its speed is
  max(0, S(τ) + σ_S(τ) · (ε'_j + ``accel_scale`` · a_j · (2τ + 1 − T) / T)), a tilt of the speed
  profile around its middle (speeding up or slowing down, a stop). The scales are in units of the
  networks' own standard deviations; both 0 give ``qmc``'s distribution (with other points).
- ``modes``: the model's M learned modes (``models.modes``: points of the profile noise space, one
  set per agent), each rolled out K / M times, around it by ``spread`` times four Sobol dimensions
  of ``qmc_noise`` (0: each mode K / M times as it is).
- ``mixture``: each sample first draws the field that drives it: the fused O with probability
  1 - ``component_share``, else O_X or O_I in the proportion of χ's weight Y at the agent (where
  the two disagree there is more than one way to go). Its heading noise is a stationary AR(1)
  walk over the steps, ε_τ = ρ ε_{τ-1} + √(1 - ρ²) η_τ with ρ = ``heading_correlation`` (ρ = 1: one
  constant angle, as ``iid``).
- ``endpoint``: ``candidates`` samples of the ``profile`` construction (its ``turn_scale`` and
  ``accel_scale``; both 0: ``qmc``'s noise), every noise dimension widened by ``temperature``,
  reduced to K by k-means on their endpoints (batched over agents; farthest-point initialisation
  from the candidate nearest the mean endpoint, then ``iterations`` Lloyd steps; 0 iterations with
  ``medoid``: farthest-point selection); each cluster is represented by its member nearest the
  centre (``medoid``) or its members' mean path (``mean``). The reduction is part of the method:
  the K paths are no longer draws of the model's distribution, so the likelihood and calibration
  of this sampler are measured on the first K candidates at temperature 1 (``SampleSet.density``).

Every sampler's ``social_force`` says whether the social force F drives its samples (the single
prediction is the method's: ``pf`` with F, ``pf_no_social`` without).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import torch
import torch.nn.functional as F

from potential_field.models.sampling import read_at
from potential_field.prediction.rollout import Fields, rollouts, sample_noise

SAMPLERS = ("iid", "qmc", "profile", "modes", "mixture", "endpoint")
UNIFORM_EPS = 1e-6  # uniform draws are clamped to [eps, 1 - eps] before the normal quantile


@dataclass(frozen=True)
class SampleSet:
    """K futures per agent (N, K, T, 2) cells, and the draws of the model's distribution that its
    likelihood and calibration are measured on (the futures themselves, except for ``endpoint``)."""

    futures: torch.Tensor
    density: torch.Tensor


@dataclass(frozen=True)
class SamplerNoise:
    """A sampler's random draws for N agents, drawn before the fields so that a slice of the agents
    (``rows``) gets the same samples whatever the batching. heading: (N, P) or (N, P, T) standard
    normals (P = K, or the endpoint sampler's candidates); speed: (N, P) or (N, P, T); uniform: (N, P) in [0, 1),
    the mixture sampler's field choice, and points: (N, P, 4) standard normals of the profile noise
    space, the modes sampler's (None for the others)."""

    heading: torch.Tensor
    speed: torch.Tensor
    uniform: torch.Tensor | None = None
    points: torch.Tensor | None = None

    def rows(self, index: slice | torch.Tensor) -> SamplerNoise:
        """The draws of the agents ``index``."""
        pick = lambda t: None if t is None else t[index]  # noqa: E731
        return SamplerNoise(self.heading[index], self.speed[index], pick(self.uniform), pick(self.points))


def qmc_noise(n: int, k: int, generator: torch.Generator, dtype: torch.dtype = torch.float32, dimensions: int = 2) -> torch.Tensor:
    """(D, N, K) standard normals from K scrambled Sobol points in D dimensions, shifted per agent
    (default D = 2: ``qmc``'s heading and speed noise)."""
    seed = int(torch.randint(0, 2**31 - 1, (1,), generator=generator))
    points = torch.quasirandom.SobolEngine(dimension=dimensions, scramble=True, seed=seed).draw(k, dtype=torch.float64)  # (K, D)
    shift = torch.rand((n, 1, dimensions), generator=generator, dtype=torch.float64)
    uniform = torch.remainder(points[None] + shift, 1.0).clamp(UNIFORM_EPS, 1.0 - UNIFORM_EPS)  # (N, K, D)
    return torch.special.ndtri(uniform).permute(2, 0, 1).to(dtype)


def profile_steps(points: torch.Tensor, steps: int, turn_scale: float = 1.0, accel_scale: float = 1.0) -> SamplerNoise:
    """Per-step (N, P, T) heading and speed noise of points (N, P, 4) of the profile noise space
    (heading offset, speed offset, turn rate, speed tilt; module docstring)."""
    heading, speed, turn, tilt = points.unbind(dim=-1)
    tau = torch.arange(steps, dtype=points.dtype, device=points.device)
    growing = (tau + 1.0) / steps  # 1/T .. 1: the turn's share reached at step τ
    centred = (2.0 * tau + 1.0 - steps) / steps  # -(T-1)/T .. (T-1)/T: the speed profile's tilt
    return SamplerNoise(heading[..., None] + turn_scale * turn[..., None] * growing, speed[..., None] + accel_scale * tilt[..., None] * centred)


def profile_noise(n: int, k: int, steps: int, turn_scale: float, accel_scale: float, generator: torch.Generator) -> SamplerNoise:
    """The ``profile`` sampler's (N, K, T) heading and speed noise from four ``qmc_noise`` dimensions."""
    return profile_steps(qmc_noise(n, k, generator, dimensions=4).permute(1, 2, 0), steps, turn_scale, accel_scale)


def heading_walk(innovations: torch.Tensor, correlation: float) -> torch.Tensor:
    """(N, P, T) stationary AR(1) walks ε_τ = ρ ε_{τ-1} + √(1 - ρ²) η_τ from innovations η (T, N, P)."""
    walk = [innovations[0]]
    keep = (1.0 - correlation**2) ** 0.5
    for tau in range(1, len(innovations)):  # a loop over the predicted steps; agents and samples are batched
        walk.append(correlation * walk[-1] + keep * innovations[tau])
    return torch.stack(walk, dim=-1)


def draw_noise(cfg: Mapping[str, Any], n: int, k: int, steps: int, generator: torch.Generator) -> SamplerNoise:
    """The random draws of the sampler ``cfg`` (a ``conf/sampler`` entry) for N agents, K samples and T steps."""
    name = cfg["name"]
    if name == "iid":
        return SamplerNoise(*sample_noise(n, k, generator))
    if name == "qmc":
        return SamplerNoise(*qmc_noise(n, k, generator))
    if name == "profile":
        return profile_noise(n, k, steps, float(cfg["turn_scale"]), float(cfg["accel_scale"]), generator)
    if name == "modes":
        points = qmc_noise(n, k, generator, dimensions=4).permute(1, 2, 0)
        return SamplerNoise(points[..., 0], points[..., 1], None, points)
    if name == "mixture":
        uniform = torch.rand((n, k), generator=generator)
        innovations = torch.randn((steps, n, k), generator=generator)
        return SamplerNoise(heading_walk(innovations, float(cfg["heading_correlation"])), torch.randn((n, k), generator=generator), uniform)
    if name == "endpoint":
        return profile_noise(n, int(cfg["candidates"]), steps, float(cfg["turn_scale"]), float(cfg["accel_scale"]), generator)
    raise ValueError(f"unknown sampler {name!r} (known: {', '.join(SAMPLERS)})")


def mixture_components(fields: Fields, start_cr: torch.Tensor, uniform: torch.Tensor, component_share: float) -> torch.Tensor:
    """Each sample's field (N, K) long (0: O, 1: O_X, 2: O_I) from its uniform draw (N, K): O with
    probability 1 - share, O_X with share · Y and O_I with share · (1 - Y), Y = χ's weight at the agent."""
    if fields.components is None:
        raise ValueError("the mixture sampler needs the fields' components (a model with the environment field)")
    weight_x = read_at(fields.components[2], start_cr[:, None])[:, 0, 0].clamp(0.0, 1.0)  # (N,)
    cumulative = torch.stack([torch.full_like(weight_x, 1.0 - component_share), 1.0 - component_share * (1.0 - weight_x)], dim=1)
    return (uniform[..., None] >= cumulative[:, None, :]).sum(dim=-1)


def mode_steps(fields: Fields, k: int, spread: float, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The modes sampler's per-step (N, K, T) heading and speed noise: sample j at mode j mod M, plus
    ``spread`` times its points (N, K, 4)."""
    if fields.modes is None:
        raise ValueError("the modes sampler needs a model with learned modes (model.modes.count > 0)")
    m = fields.modes.shape[1]
    if k % m:
        raise ValueError(f"the modes sampler needs K a multiple of the model's {m} modes, got K = {k}")
    centres = fields.modes[:, torch.arange(k, device=points.device) % m]  # (N, K, 4)
    per_step = profile_steps(centres + spread * points, fields.speed_mean.shape[1])
    return per_step.heading, per_step.speed


def endpoint_clusters(candidates: torch.Tensor, k: int, iterations: int, representative: str) -> torch.Tensor:
    """K paths (N, K, T, 2) from ``candidates`` (N, M, T, 2), M >= K: k-means on the endpoints (module docstring)."""
    n, m = candidates.shape[:2]
    if m < k:
        raise ValueError(f"need at least K = {k} candidates, got {m}")
    ends = candidates[:, :, -1].double()  # (N, M, 2)
    rows = torch.arange(n)
    nearest = (ends - ends.mean(dim=1, keepdim=True)).square().sum(-1).argmin(dim=1)
    chosen, gap = [], torch.full((n, m), float("inf"), dtype=ends.dtype)
    for _ in range(k):  # farthest-point initialisation: a loop over the K clusters, agents batched
        chosen.append(nearest)
        gap = torch.minimum(gap, (ends - ends[rows, nearest][:, None]).square().sum(-1))
        nearest = gap.argmax(dim=1)
    centres = ends[rows[:, None], torch.stack(chosen, dim=1)]  # (N, K, 2)
    for _ in range(iterations):  # Lloyd steps; an empty cluster keeps its centre
        members = F.one_hot(torch.cdist(ends, centres).argmin(dim=2), k).to(ends.dtype)  # (N, M, K)
        counts = members.sum(dim=1)[..., None]
        centres = torch.where(counts > 0, members.transpose(1, 2) @ ends / counts.clamp(min=1.0), centres)
    medoids = candidates[rows[:, None], torch.cdist(centres, ends).argmin(dim=2)]  # (N, K, T, 2)
    if representative == "medoid":
        return medoids
    if representative != "mean":
        raise ValueError(f"representative must be medoid or mean, got {representative!r}")
    members = F.one_hot(torch.cdist(ends, centres).argmin(dim=2), k).to(candidates.dtype)  # (N, M, K)
    counts = members.sum(dim=1)[..., None, None]
    means = torch.einsum("nmk,nmtc->nktc", members, candidates) / counts.clamp(min=1.0)
    return torch.where(counts > 0, means, medoids)


def draw_samples(fields: Fields, start_cr: torch.Tensor, k: int, cfg: Mapping[str, Any], noise: SamplerNoise) -> SampleSet:
    """K futures per agent from ``start_cr`` (N, 2) with the sampler ``cfg`` and its draws ``noise`` (``draw_noise``)."""
    name = cfg["name"]
    if not cfg["social_force"]:
        fields = replace(fields, force=None)
    n, p = start_cr.shape[0], noise.speed.shape[1]
    start = start_cr[:, None].expand(n, p, 2)
    heading, speed = noise.heading.to(start_cr.dtype), noise.speed.to(start_cr.dtype)
    if name == "qmc":
        heading, speed = float(cfg["temperature"]) * heading, float(cfg["temperature"]) * speed
    if name in ("iid", "qmc", "profile"):
        futures = rollouts(fields, start, heading, speed)
        return SampleSet(futures, futures)
    if name == "modes":
        futures = rollouts(fields, start, *mode_steps(fields, k, float(cfg["spread"]), noise.points.to(start_cr.dtype)))
        return SampleSet(futures, futures)
    if name == "mixture":
        component = mixture_components(fields, start_cr, noise.uniform, float(cfg["component_share"]))
        futures = rollouts(fields, start, heading, speed, component)
        return SampleSet(futures, futures)
    if name == "endpoint":
        temperature = float(cfg["temperature"])
        candidates = rollouts(fields, start, temperature * heading, temperature * speed)
        density = candidates[:, :k] if temperature == 1.0 else rollouts(fields, start[:, :k], heading[:, :k], speed[:, :k])
        return SampleSet(endpoint_clusters(candidates, k, int(cfg["iterations"]), str(cfg["representative"])), density)
    raise ValueError(f"unknown sampler {name!r} (known: {', '.join(SAMPLERS)})")


def sample_futures(fields: Fields, start_cr: torch.Tensor, k: int, cfg: Mapping[str, Any], generator: torch.Generator) -> SampleSet:
    """``draw_samples`` with this batch's draws from ``generator``."""
    return draw_samples(fields, start_cr, k, cfg, draw_noise(cfg, start_cr.shape[0], k, fields.speed_mean.shape[1], generator))
