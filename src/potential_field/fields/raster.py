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

Speed: one compiled kernel (numba) walks each trajectory's segments in order and, for each, only
the cells of the segment's bounding box widened by w/2, keeping per cell the nearest segment so far
(a strict comparison, so the earliest of equidistant segments stays). Arrays of candidate cells
over overlapping windows, as vectorised tensor code needs them, cost several times more work
than the cells a polyline actually visits; no library rasterises distances to a polyline with
interpolated values. Arithmetic is float32, operation by operation as written (no fused
multiply-adds, no fast-math), the same operations in the same order as the vectorised torch raster
it replaced, whose stored fields it reproduces bit for bit.

Any finite input is safe: a segment with an end farther than `FAR_CELLS` from the origin (a value
no scene gives: 10 km at 0.75 m per cell is 13,000 cells) is first clipped, in float64, to the grid
widened by w/2 + 1 cell, with its potentials interpolated to the clipped ends. That is exact: every
cell within w/2 of the segment has its nearest point inside that box. Float32 arithmetic then never
overflows, and the cell range of each segment is clamped to the grid before it becomes an integer,
so a huge coordinate can neither index out of range nor loop for long.
"""

import numba
import numpy as np

# Segments with an end beyond this many cells (either axis) are clipped to the grid first (module doc).
FAR_CELLS = 65536.0


def rasterize_potentials(
    points_cr: np.ndarray,
    potentials: np.ndarray,
    valid: np.ndarray,
    grid_hw: tuple[int, int],
    width_cells: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Dense field and visited mask of each trajectory.

    points_cr: (N, T, 2) float, continuous cell coordinates (col, row); ignored where invalid.
    potentials: (N, T) float, e.g. Eq. 7 labels. valid: (N, T) bool.
    grid_hw: (H, W) cells. width_cells: trajectory width w in cells (cells within w/2 are visited).
    Returns (field (N, H, W) float32, visited (N, H, W) bool).
    """
    points, pots, val = _checked_arrays(points_cr, potentials, valid)
    return _rasterize(points, pots, val, np.arange(len(points)), len(points), grid_hw, width_cells, summed=False)


def rasterize_potentials_summed(
    points_cr: np.ndarray,
    potentials: np.ndarray,
    valid: np.ndarray,
    group_index: np.ndarray,
    n_groups: int,
    grid_hw: tuple[int, int],
    width_cells: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Sum of the dense fields of the trajectories in each group, and the union of their masks.

    This is the neighbours' field B = Σ_c P_{X_past^c} (paper §4.3) without materialising one
    (H, W) field per trajectory. Arguments as `rasterize_potentials`, plus
    group_index: (N,) int in [0, n_groups), the group each trajectory is summed into. Each group's
    sum is taken in trajectory order (float addition is not associative).
    Returns (field_sum (G, H, W) float32, visited_any (G, H, W) bool); an empty group is all 0/False.
    """
    points, pots, val = _checked_arrays(points_cr, potentials, valid)
    groups = np.asarray(group_index)
    if groups.shape != points.shape[:1]:
        raise ValueError(f"group_index must be ({points.shape[0]},), got {groups.shape}")
    if groups.size and (groups.min() < 0 or groups.max() >= n_groups):
        raise ValueError("group_index out of range")
    return _rasterize(points, pots, val, groups.astype(np.int64), n_groups, grid_hw, width_cells, summed=True)


def _checked_arrays(
    points_cr: np.ndarray, potentials: np.ndarray, valid: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate shapes and convert to C-contiguous float64/float32/bool arrays (N, T, 2), (N, T), (N, T).

    Points stay float64 (the kernel rounds each to float32 as it reads it, the same value a cast
    gives), so a coordinate beyond float32's range is clipped, not turned into inf.
    """
    points = np.ascontiguousarray(points_cr, dtype=np.float64)
    pots = np.ascontiguousarray(potentials, dtype=np.float64)
    val = np.ascontiguousarray(valid, dtype=bool)
    if points.ndim != 3 or points.shape[2] != 2:
        raise ValueError(f"points_cr must be (N, T, 2), got {points.shape}")
    if pots.shape != points.shape[:2] or val.shape != points.shape[:2]:
        raise ValueError("potentials and valid must be (N, T) like points_cr")
    if not np.isfinite(points[val]).all() or not (np.abs(pots[val]) <= np.finfo(np.float32).max).all():
        raise ValueError("valid points must be finite and their potentials finite in float32")
    return points, pots.astype(np.float32), val


def _rasterize(
    points: np.ndarray, pots: np.ndarray, val: np.ndarray, out_grid: np.ndarray, n_grids: int,
    grid_hw: tuple[int, int], width_cells: float, summed: bool,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Allocate the (n_grids, H, W) outputs and run the kernel; trajectory i goes to grid out_grid[i]."""
    height, width = grid_hw
    radius = 0.5 * width_cells
    field = np.zeros((n_grids, height, width), np.float32)
    visited = np.zeros((n_grids, height, width), bool)
    _rasterize_kernel(
        points, pots, val, out_grid, height, width, np.float32(radius), np.float32(radius * radius),
        summed, field.reshape(n_grids, height * width), visited.reshape(n_grids, height * width), FAR_CELLS,
    )  # fmt: skip
    return field, visited


@numba.njit(cache=True, nogil=True)
def _clip_to_box(a_x, a_y, b_x, b_y, lo_x, hi_x, lo_y, hi_y):  # noqa: ANN001, ANN202
    """Liang-Barsky in float64: (inside, t0, t1), the part [t0, t1] of segment a -> b in the box.

    Works on half-coordinates so that no difference of two finite values overflows.
    """
    t0, t1 = 0.0, 1.0
    for a, b, lo, hi in ((a_x, b_x, lo_x, hi_x), (a_y, b_y, lo_y, hi_y)):
        half_delta = 0.5 * b - 0.5 * a
        if half_delta == 0.0:
            if a < lo or a > hi:
                return False, t0, t1
            continue
        t_lo = (0.5 * lo - 0.5 * a) / half_delta
        t_hi = (0.5 * hi - 0.5 * a) / half_delta
        if t_lo > t_hi:
            t_lo, t_hi = t_hi, t_lo
        t0, t1 = max(t0, t_lo), min(t1, t_hi)
    return t0 <= t1, t0, t1


@numba.njit(cache=True, nogil=True)
def _rasterize_kernel(points, pots, val, out_grid, height, width, radius, radius_sq, summed, field, visited, far):  # noqa: ANN001, ANN202
    """Nearest-segment potentials of every trajectory, written (or added) into field[out_grid[i]].

    Segment k joins valid point k to valid point k + 1; an isolated valid point (no valid
    neighbour) is a zero-length segment. Per cell the nearest segment wins, the earliest on a tie.
    points is float64, rounded to float32 per value; a segment with an end beyond ``far`` cells is
    clipped to the grid widened by radius + 1 cell first (module doc).
    """
    n, n_points = val.shape
    cells = height * width
    best_dist = np.full(cells, np.inf, np.float32)
    best_value = np.zeros(cells, np.float32)
    touched = np.empty(cells, np.int64)
    half, one, zero = np.float32(0.5), np.float32(1.0), np.float32(0.0)
    f_width, f_height = np.float32(width), np.float32(height)
    reach = radius + half + np.float32(1e-3)  # centre c + 0.5 within [lo - radius, hi + radius]
    for i in range(n):
        n_touched = 0
        for k in range(n_points):
            if not val[i, k]:
                continue
            if k + 1 < n_points and val[i, k + 1]:
                j = k + 1
            elif k > 0 and val[i, k - 1]:
                continue  # the end of segment k - 1, not a segment of its own
            else:
                j = k  # isolated point
            a64_x, a64_y, b64_x, b64_y = points[i, k, 0], points[i, k, 1], points[i, j, 0], points[i, j, 1]
            pot_a, pot_b = pots[i, k], pots[i, j]
            if max(abs(a64_x), abs(a64_y), abs(b64_x), abs(b64_y)) > far:
                margin = np.float64(radius) + 1.0
                inside, t0, t1 = _clip_to_box(a64_x, a64_y, b64_x, b64_y, -margin, width + margin, -margin, height + margin)
                if not inside:
                    continue
                a64_x, a64_y, b64_x, b64_y = (
                    (1.0 - t0) * a64_x + t0 * b64_x, (1.0 - t0) * a64_y + t0 * b64_y,
                    (1.0 - t1) * a64_x + t1 * b64_x, (1.0 - t1) * a64_y + t1 * b64_y,
                )  # fmt: skip
                pot_a, pot_b = (
                    np.float32((1.0 - t0) * np.float64(pot_a) + t0 * np.float64(pot_b)),
                    np.float32((1.0 - t1) * np.float64(pot_a) + t1 * np.float64(pot_b)),
                )  # fmt: skip
            a_x, a_y = np.float32(a64_x), np.float32(a64_y)
            ab_x, ab_y = np.float32(b64_x) - a_x, np.float32(b64_y) - a_y
            ab_sq = ab_x * ab_x + ab_y * ab_y
            denominator = ab_sq if ab_sq > zero else one  # ab = 0: t = 0, the distance to the point
            pot_start = pot_a
            rise = pot_b - pot_start
            # Cells whose centre (index + 0.5) lies in the segment's box widened by w/2 (and by
            # 1e-3 cells against rounding: the distance test decides), clamped to the grid before
            # the integer conversion (an empty range when the box misses the grid).
            col_lo = int(np.ceil(min(max(min(a_x, a_x + ab_x) - reach, zero), f_width)))
            col_hi = int(np.floor(max(min(max(a_x, a_x + ab_x) + reach - one, f_width - one), -one)))
            row_lo = int(np.ceil(min(max(min(a_y, a_y + ab_y) - reach, zero), f_height)))
            row_hi = int(np.floor(max(min(max(a_y, a_y + ab_y) + reach - one, f_height - one), -one)))
            for row in range(row_lo, row_hi + 1):
                ap_y = (np.float32(row) + half) - a_y
                for col in range(col_lo, col_hi + 1):
                    ap_x = (np.float32(col) + half) - a_x
                    t = (ap_x * ab_x + ap_y * ab_y) / denominator
                    t = min(max(t, zero), one)
                    gap_x = ap_x - t * ab_x
                    gap_y = ap_y - t * ab_y
                    dist_sq = gap_x * gap_x + gap_y * gap_y
                    cell = row * width + col
                    if dist_sq <= radius_sq and dist_sq < best_dist[cell]:
                        if best_dist[cell] == np.inf:
                            touched[n_touched] = cell
                            n_touched += 1
                        best_dist[cell] = dist_sq
                        best_value[cell] = pot_start + t * rise
        grid = out_grid[i]
        for q in range(n_touched):
            cell = touched[q]
            if summed:
                field[grid, cell] += best_value[cell]
            else:
                field[grid, cell] = best_value[cell]
            visited[grid, cell] = True
            best_dist[cell] = np.inf
