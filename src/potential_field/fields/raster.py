"""Dense rasterisation of trajectory potentials onto a grid of cells (paper §3, supp. A3).

Cell convention: points are continuous cell coordinates (col, row), floats. Cell (r, c)
(row r, column c of an (H, W) array) covers [c, c + 1) x [r, r + 1) and has its centre at
(c + 0.5, r + 0.5); the grid spans [0, W) x [0, H).

Every cell whose centre lies within w/2 (inclusive) of a trajectory's polyline gets the
potential of its nearest point on the polyline, linearly interpolated along that segment; it
is marked visited. Other cells hold 0 and are unvisited (0 is also a valid mid-path value, so
the mask is explicit). Ties between equidistant segments go to the earliest segment. A
trajectory whose valid points are isolated (no valid neighbour point) marks the disk of radius
w/2 around each such point with its potential.

Speed: each segment is split into sub-segments of at most `max_subsegment_cells`, each sub-segment
only visits a fixed K x K window of cells around itself (distances computed as (S, K, K) broadcasts
of per-sub-segment values, so only the kept candidates are gathered, with `index_select`), and per
cell the nearest candidate is chosen by one `scatter_reduce('amin')` over a packed int64 key
(float32 squared distance bits in the high word, candidate index in the low word). Distances are
always measured to the whole parent segment, so the split changes the work, not the result.
"""

import math

import numpy as np
import torch

_NO_CANDIDATE = torch.iinfo(torch.int64).max


def rasterize_potentials(
    points_cr: np.ndarray,
    potentials: np.ndarray,
    valid: np.ndarray,
    grid_hw: tuple[int, int],
    width_cells: float,
    chunk_size: int = 1024,
    max_subsegment_cells: float = 1.5,
) -> tuple[np.ndarray, np.ndarray]:
    """Dense field and visited mask of each trajectory.

    points_cr: (N, T, 2) float, continuous cell coordinates (col, row); ignored where invalid.
    potentials: (N, T) float, e.g. Eq. 7 labels. valid: (N, T) bool.
    grid_hw: (H, W) cells. width_cells: trajectory width w in cells (cells within w/2 are visited).
    chunk_size: trajectories per vectorised chunk (bounds memory, roughly 0.1 MB per trajectory at
        64 x 64 cells and T = 20).
    Returns (field (N, H, W) float32, visited (N, H, W) bool).
    """
    points, pots, val = _as_tensors(points_cr, potentials, valid)
    height, width = grid_hw
    field = torch.zeros(points.shape[0] * height * width, dtype=torch.float32)
    visited = torch.zeros(points.shape[0] * height * width, dtype=torch.bool)
    for start in range(0, points.shape[0], chunk_size):
        stop = min(start + chunk_size, points.shape[0])
        flat, value = _nearest_potentials(
            points[start:stop], pots[start:stop], val[start:stop], torch.arange(start, stop),
            grid_hw, width_cells, max_subsegment_cells,
        )
        field.index_copy_(0, flat, value)
        visited.index_fill_(0, flat, True)
    shape = (points.shape[0], height, width)
    return field.reshape(shape).numpy(), visited.reshape(shape).numpy()


def rasterize_potentials_summed(
    points_cr: np.ndarray,
    potentials: np.ndarray,
    valid: np.ndarray,
    group_index: np.ndarray,
    n_groups: int,
    grid_hw: tuple[int, int],
    width_cells: float,
    chunk_size: int = 1024,
    max_subsegment_cells: float = 1.5,
) -> tuple[np.ndarray, np.ndarray]:
    """Sum of the dense fields of the trajectories in each group, and the union of their masks.

    This is the neighbours' field B = Σ_c P_{X_past^c} (paper §4.3) without materialising one
    (H, W) field per trajectory. Arguments as `rasterize_potentials`, plus
    group_index: (N,) int in [0, n_groups), the group each trajectory is summed into.
    Returns (field_sum (G, H, W) float32, visited_any (G, H, W) bool); an empty group is all 0/False.
    """
    points, pots, val = _as_tensors(points_cr, potentials, valid)
    groups = torch.as_tensor(np.asarray(group_index), dtype=torch.int64)
    if groups.shape != points.shape[:1]:
        raise ValueError(f"group_index must be ({points.shape[0]},), got {tuple(groups.shape)}")
    if groups.numel() and (groups.min() < 0 or groups.max() >= n_groups):
        raise ValueError("group_index out of range")
    height, width = grid_hw
    cells = height * width
    field = torch.zeros(n_groups * cells, dtype=torch.float32)
    visited = torch.zeros(n_groups * cells, dtype=torch.bool)
    for start in range(0, points.shape[0], chunk_size):
        stop = min(start + chunk_size, points.shape[0])
        flat, value = _nearest_potentials(
            points[start:stop], pots[start:stop], val[start:stop], groups[start:stop],
            grid_hw, width_cells, max_subsegment_cells,
        )
        field.index_add_(0, flat, value)  # in trajectory order, so each group's sum is too
        visited.index_fill_(0, flat, True)
    shape = (n_groups, height, width)
    return field.reshape(shape).numpy(), visited.reshape(shape).numpy()


def _as_tensors(
    points_cr: np.ndarray, potentials: np.ndarray, valid: np.ndarray
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Validate shapes and convert to float32/bool torch tensors (N, T, 2), (N, T), (N, T)."""
    points = torch.as_tensor(np.asarray(points_cr, dtype=np.float32))
    pots = torch.as_tensor(np.asarray(potentials, dtype=np.float32))
    val = torch.as_tensor(np.asarray(valid, dtype=bool))
    if points.ndim != 3 or points.shape[2] != 2:
        raise ValueError(f"points_cr must be (N, T, 2), got {tuple(points.shape)}")
    if pots.shape != points.shape[:2] or val.shape != points.shape[:2]:
        raise ValueError("potentials and valid must be (N, T) like points_cr")
    if not torch.isfinite(points[val]).all() or not torch.isfinite(pots[val]).all():
        raise ValueError("valid points and their potentials must be finite")
    return points, pots, val


def _nearest_potentials(
    points: torch.Tensor,
    pots: torch.Tensor,
    val: torch.Tensor,
    out_grid: torch.Tensor,
    grid_hw: tuple[int, int],
    width_cells: float,
    max_subsegment_cells: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Visited cells of a chunk of n trajectories and their potentials.

    points (n, T, 2) float32 cells (col, row), pots (n, T) float32, val (n, T) bool. out_grid: (n,)
    int64, the output grid each trajectory is written into.
    Returns (flat (V,) int64 index into the flattened (grids, H, W) output, value (V,) float32), one
    entry per visited cell of each trajectory, in trajectory order.
    """
    height, width = grid_hw
    radius = 0.5 * width_cells
    n, n_points = val.shape

    # Segment k joins point k to k + 1; an isolated valid point is a zero-length segment.
    next_valid = torch.cat([val[:, 1:], torch.zeros_like(val[:, :1])], dim=1)
    prev_valid = torch.cat([torch.zeros_like(val[:, :1]), val[:, :-1]], dim=1)
    real = val & next_valid
    active = torch.nonzero((real | (val & ~prev_valid & ~next_valid)).reshape(-1)).squeeze(1)
    next_points = torch.cat([points[:, 1:], points[:, -1:]], dim=1)
    next_pots = torch.cat([pots[:, 1:], pots[:, -1:]], dim=1)
    start = points.reshape(-1, 2).index_select(0, active)
    end = torch.where(real[..., None], next_points, points).reshape(-1, 2).index_select(0, active)
    pot_start = pots.reshape(-1).index_select(0, active)
    pot_end = torch.where(real, next_pots, pots).reshape(-1).index_select(0, active)
    traj = active // n_points

    # Drop segments whose w/2-neighbourhood misses every cell centre of the grid.
    lo = torch.minimum(start, end) - radius
    hi = torch.maximum(start, end) + radius
    near = (hi[:, 0] >= 0.5) & (lo[:, 0] <= width - 0.5) & (hi[:, 1] >= 0.5) & (lo[:, 1] <= height - 0.5)
    near = torch.nonzero(near).squeeze(1)
    start, end, pot_start, pot_end, traj = (x.index_select(0, near) for x in (start, end, pot_start, pot_end, traj))

    # Split into sub-segments of at most max_subsegment_cells; each owns one K x K window.
    seg = end - start
    length = torch.linalg.vector_norm(seg, dim=1)
    n_sub = torch.clamp(torch.ceil(length / max_subsegment_cells), min=1).to(torch.int64)
    parent = torch.arange(n_sub.numel()).repeat_interleave(n_sub)
    first_sub = torch.cumsum(n_sub, 0) - n_sub
    sub = torch.arange(parent.numel()) - first_sub.index_select(0, parent)
    n_sub_of = n_sub.index_select(0, parent)
    frac0 = (sub / n_sub_of).to(torch.float32)
    frac1 = ((sub + 1) / n_sub_of).to(torch.float32)
    a, ab = start.index_select(0, parent), seg.index_select(0, parent)
    sub_lo = torch.minimum(a + frac0[:, None] * ab, a + frac1[:, None] * ab) - radius
    # First cell index whose centre (index + 0.5) is >= the window's low edge.
    origin = torch.ceil(sub_lo - 0.5).to(torch.int64)
    side = math.floor(max_subsegment_cells + 2.0 * radius + 1e-3) + 1
    offsets = torch.arange(side)
    col = origin[:, 0, None, None] + offsets[None, None, :]  # (S, 1, side): candidate cell columns
    row = origin[:, 1, None, None] + offsets[None, :, None]  # (S, side, 1): candidate cell rows

    # Distance from each candidate cell centre to its whole parent segment, as (S, side, side)
    # broadcasts of per-sub-segment values (no per-candidate gathers).
    ab_x, ab_y = ab[:, 0, None, None], ab[:, 1, None, None]
    ap_x = (col.to(torch.float32) + 0.5) - a[:, 0, None, None]
    ap_y = (row.to(torch.float32) + 0.5) - a[:, 1, None, None]
    ab_sq = ab_x * ab_x + ab_y * ab_y
    # A zero-length segment (an isolated point) has ab = 0, so its dot product and t are 0. The
    # (S, side, side) arrays are updated in place: three allocations instead of ten, same arithmetic.
    t = torch.add(ap_x * ab_x, ap_y * ab_y).div_(torch.where(ab_sq > 0, ab_sq, 1.0)).clamp_(0.0, 1.0)
    dist_sq = torch.mul(t, ab_x)
    torch.sub(ap_x, dist_sq, out=dist_sq).square_()  # (a_x - t * ab_x)^2
    gap_y = torch.mul(t, ab_y)
    dist_sq.add_(torch.sub(ap_y, gap_y, out=gap_y).square_())  # + (a_y - t * ab_y)^2
    near_cell = dist_sq <= radius * radius
    if origin.numel() and bool((origin.min() < 0) | (origin[:, 0].max() + side > width) | (origin[:, 1].max() + side > height)):
        near_cell &= ((col >= 0) & (col < width)) & ((row >= 0) & (row < height))  # some windows overhang the grid
    keep_idx = torch.nonzero(near_cell.reshape(-1)).squeeze(1)  # (sub, row, col) order
    sub_pot = pot_start.index_select(0, parent)
    sub_rise = pot_end.index_select(0, parent) - sub_pot
    sub_traj = traj.index_select(0, parent)
    window_corner = out_grid.index_select(0, sub_traj) * (height * width) + origin[:, 1] * width + origin[:, 0]
    window_cells = offsets[:, None] * width + offsets[None, :]  # (side, side) flat offsets within a window
    flat = (window_corner[:, None, None] + window_cells).reshape(-1).index_select(0, keep_idx)

    # Nearest candidate per cell; non-negative float32 bits order like the floats, and the low
    # word (candidate order = trajectory, segment, sub-segment) breaks ties towards earlier. The
    # per-cell minimum lives in a buffer over each trajectory's bounding box of candidate windows
    # (tens of cells for a neighbour's track, not the whole H x W grid).
    dist_bits = dist_sq.reshape(-1).index_select(0, keep_idx).view(torch.int32).to(torch.int64)
    key = (dist_bits << 32) | keep_idx
    local, cells = _box_cells(origin, sub_traj, n, side)
    local = local.reshape(-1).index_select(0, keep_idx)
    best = torch.full((cells,), _NO_CANDIDATE, dtype=torch.int64)
    best.scatter_reduce_(0, local, key, reduce="amin")
    wins = torch.nonzero(best.index_select(0, local) == key).squeeze(1)
    # Potentials of the winners only: the start of their segment plus t times its rise.
    win_candidate = keep_idx.index_select(0, wins)
    win_sub = win_candidate // (side * side)
    value = sub_pot.index_select(0, win_sub) + t.reshape(-1).index_select(0, win_candidate) * sub_rise.index_select(0, win_sub)
    return flat.index_select(0, wins), value


def _box_cells(origin: torch.Tensor, sub_traj: torch.Tensor, n: int, side: int) -> tuple[torch.Tensor, int]:
    """Index of every candidate cell in a buffer of the trajectories' bounding boxes, one after another.

    origin (S, 2) int64 (col, row) of each sub-segment's side x side window, sub_traj (S,) its
    trajectory in [0, n). Returns (index (S, side, side) int64, buffer size): distinct cells of the
    same trajectory get distinct indices, different trajectories never share one.
    """
    big = torch.iinfo(torch.int64).max
    low = torch.full((n, 2), big, dtype=torch.int64)
    high = torch.full((n, 2), -big, dtype=torch.int64)
    low.scatter_reduce_(0, sub_traj[:, None].expand(-1, 2), origin, reduce="amin")
    high.scatter_reduce_(0, sub_traj[:, None].expand(-1, 2), origin + (side - 1), reduce="amax")
    extent = torch.where(high >= low, high - low + 1, 0)  # (n, 2) box width, height; 0 without windows
    area = extent[:, 0] * extent[:, 1]
    base = torch.cumsum(area, 0) - area
    box_low, box_width = low.index_select(0, sub_traj), extent[:, 0].index_select(0, sub_traj)
    corner = base.index_select(0, sub_traj) + (origin[:, 1] - box_low[:, 1]) * box_width + (origin[:, 0] - box_low[:, 0])
    offsets = torch.arange(side)
    index = corner[:, None, None] + offsets[None, :, None] * box_width[:, None, None] + offsets[None, None, :]
    return index, int(area.sum())
