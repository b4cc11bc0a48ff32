"""Training losses of the five networks (paper Eqs. of Secs. 3.2–4.3, DESIGN A6).

Likelihoods are torch's `F.gaussian_nll_loss(..., full=True)`, i.e. the exact negative log
density 0.5·(log σ² + (x − μ)²/σ² + log 2π), and every read of a dense output at a true
position is the bilinear `read_at`. Positions are (col, row) cells of the agent-frame grid.
"""

import torch
import torch.nn.functional as F

from potential_field.models.motion import signed_angle
from potential_field.models.sampling import read_at


def _masked_mean(values: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    """Mean of values over mask (all when None); 0 (still differentiable) when mask is empty.

    Masked-out values must still be finite: their gradient is zero only if they are.
    """
    if mask is None:
        return values.mean()
    if mask.shape != values.shape:
        raise ValueError(f"mask {tuple(mask.shape)} does not match values {tuple(values.shape)}")
    return torch.where(mask, values, 0.0).sum() / mask.sum().clamp(min=1)


def _check_field_inputs(pred: torch.Tensor, target: torch.Tensor, visited: torch.Tensor) -> None:
    """A field loss's inputs: one shape for all three, and a bool mask."""
    if not pred.shape == target.shape == visited.shape:
        raise ValueError(
            f"pred {tuple(pred.shape)}, target {tuple(target.shape)} and visited "
            f"{tuple(visited.shape)} must have the same shape"
        )
    if visited.dtype != torch.bool:
        raise TypeError(f"visited must be a bool mask, got {visited.dtype}")


def _weighted_squared_error(
    pred: torch.Tensor, target: torch.Tensor, visited: torch.Tensor, unvisited_weight: float
) -> torch.Tensor:
    """Per sample Σ_cells w·(pred − target)², w = 1 on visited, unvisited_weight elsewhere: (S,)."""
    _check_field_inputs(pred, target, visited)
    weight = torch.where(visited, 1.0, unvisited_weight)
    # Targets may be stored as float16 (CONVENTIONS: float16 fields); compare in pred's dtype.
    squared_error = F.mse_loss(pred, target.to(pred.dtype), reduction="none")
    return (weight * squared_error).flatten(1).sum(dim=1)


def masked_field_loss(
    pred: torch.Tensor,
    target: torch.Tensor,
    visited: torch.Tensor,
    unvisited_weight: float = 0.01,
) -> torch.Tensor:
    """L_X: per sample Σ_cells w·(P̂ − P)², averaged over the batch.

    pred, target: (N, 1, H, W) float; visited: (N, 1, H, W) bool. w = 1 on visited cells and
    λ = unvisited_weight elsewhere. The paper writes ‖M·(P − P̂)‖ with M ∈ {1, λ}; we use the
    squared norm and put λ on the squared error (the literal M inside the norm would be λ²).
    """
    return _weighted_squared_error(pred, target, visited, unvisited_weight).mean()


RAMP_SPREAD = 3**-0.5  # standard deviation of a potential falling evenly from +1 to -1 (uniform on [-1, 1])


def relative_field_loss(
    pred: torch.Tensor,
    target: torch.Tensor,
    visited: torch.Tensor,
    unvisited_weight: float = 0.01,
) -> torch.Tensor:
    """L_X with each sample's potential compared up to its offset and scale, averaged over the batch.

    Eq. 7 pins each piece at +1 where it starts and −1 where it ends, so a cell gets contradictory
    targets from pieces that start or end at different places, and a short or fast piece falls more
    steeply than a long one. Only the potential's gradient drives the motion. So, on each sample's
    visited cells, both the prediction and the target lose their mean, and the target is rescaled to
    the spread of an even ramp from +1 to −1 (``RAMP_SPREAD``). What remains is the potential's shape
    along the piece: Σ_visited ((P̂ − mean P̂) − s·(P − mean P))² with s = RAMP_SPREAD / std(P),
    plus λ·(P̂ − P)² on the unvisited cells, as in `masked_field_loss`. A sample whose target is
    constant on its visited cells (std 0) contributes only the spread of P̂ there.
    """
    _check_field_inputs(pred, target, visited)
    target = target.to(pred.dtype)
    weight = visited.to(pred.dtype)
    count = weight.flatten(1).sum(dim=1).clamp(min=1)[:, None, None, None]
    centred = lambda x: (x - (x * weight).flatten(1).sum(dim=1)[:, None, None, None] / count) * weight  # noqa: E731
    target_centred = centred(target)
    spread = (target_centred.square().flatten(1).sum(dim=1)[:, None, None, None] / count).sqrt()
    scaled = target_centred * (RAMP_SPREAD / spread.clamp(min=1e-6))
    visited_error = (centred(pred) - scaled).square()
    unvisited_error = unvisited_weight * (pred - target).square()
    return torch.where(visited, visited_error, unvisited_error).flatten(1).sum(dim=1).mean()


def beta_weighted(nll: torch.Tensor, var: torch.Tensor, beta: float) -> torch.Tensor:
    """β-NLL (Seitzer et al., ICLR 2022): each term times σ^(2β), the variance detached.

    With β = 0 this is the plain NLL, whose gradient on the mean is scaled by 1/σ²: where the
    network raises σ² it stops fitting the mean, and a lower NLL can come with worse means (the
    rollout follows the means). β = 1 gives the mean the gradient of a squared error; β = 0.5 is
    the paper's recommended compromise. The variance stays a likelihood estimate at any β.
    """
    if beta < 0:
        raise ValueError(f"beta must be >= 0, got {beta}")
    return nll if beta == 0 else nll * var.detach() ** beta


def direction_nll(
    direction: torch.Tensor,
    angle_var: torch.Tensor,
    step_start_cr: torch.Tensor,
    true_dir: torch.Tensor,
    moving: torch.Tensor,
    beta: float = 0.0,
) -> torch.Tensor:
    """L_O: Gaussian NLL of the true step directions under N(angle(O(x_τ)), σ²(x_τ)).

    direction: (N, 2, H, W) (unit) field; angle_var: (N, 1, H, W) rad². step_start_cr:
    (N, T, 2) where each true step starts; true_dir: (N, T, 2) unit (col, row) step directions;
    moving: (N, T) bool, steps with a defined direction. Both maps are read bilinearly at the
    step starts; the residual is the wrapped angle from the read direction to the true one, in
    [-π, π]. Mean over moving steps (0 if there are none). ``beta``: see `beta_weighted`.
    """
    pred_dir = read_at(direction, step_start_cr)
    var = read_at(angle_var, step_start_cr)[..., 0]
    # Undefined (zero) true directions make atan2(0, 0), whose gradient is NaN even when masked.
    safe_dir = torch.where(moving.unsqueeze(-1), true_dir.to(pred_dir.dtype), pred_dir.detach())
    angle = signed_angle(pred_dir, safe_dir)
    nll = F.gaussian_nll_loss(angle, torch.zeros_like(angle), var, full=True, reduction="none")
    return _masked_mean(beta_weighted(nll, var, beta), moving)


def speed_nll(
    mean: torch.Tensor,
    var: torch.Tensor,
    true_speed: torch.Tensor,
    valid: torch.Tensor | None = None,
    beta: float = 0.0,
) -> torch.Tensor:
    """L_S: Gaussian NLL of the true speeds |v_τ| under N(S(τ), Σ_S(τ)), mean over steps.

    mean, var, true_speed: (N, T) (cells per step; var in its square). valid: optional (N, T)
    bool, steps to count (all by default). ``beta``: see `beta_weighted`.
    """
    nll = F.gaussian_nll_loss(mean, true_speed.to(mean.dtype), var, full=True, reduction="none")
    return _masked_mean(beta_weighted(nll, var, beta), valid)


def force_smoothness(force: torch.Tensor) -> torch.Tensor:
    """Mean squared finite difference of F between neighbouring cells, columns plus rows.

    force: (N, 2, H, W) -> scalar, (cells per step)² per cell².
    """
    return force.diff(dim=-1).square().mean() + force.diff(dim=-2).square().mean()


def social_loss(
    force: torch.Tensor,
    step_start_cr: torch.Tensor,
    residual: torch.Tensor,
    smoothness_weight: float = 0.1,
    valid: torch.Tensor | None = None,
) -> torch.Tensor:
    """L_F (A6): mean ‖F(x_τ) − r_τ‖² over steps + smoothness_weight · force_smoothness(F).

    force: (N, 2G, H, W) cells per step, G maps in step order (step τ reads map ⌊τ·G / T⌋, as the
    rollout does), read bilinearly at step_start_cr (N, T, 2), the true step starts (teacher forcing). residual: (N, T, 2), the true displacement minus the
    non-social one O(x_τ)·S(τ) of the frozen upstream nets, computed by the caller.
    valid: optional (N, T) bool, steps to count in the fit term (all by default).
    """
    n, steps = step_start_cr.shape[:2]
    groups = force.shape[1] // 2
    group_of_step = torch.arange(steps, device=force.device) * groups // steps
    fitted = read_at(force, step_start_cr).reshape(n, steps, groups, 2)[:, torch.arange(steps, device=force.device), group_of_step]
    squared_error = F.mse_loss(fitted, residual.to(fitted.dtype), reduction="none").sum(dim=-1)
    return _masked_mean(squared_error, valid) + smoothness_weight * force_smoothness(force)
