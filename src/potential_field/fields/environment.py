"""Environment-field training set: trajectory pieces crossing rotated scene patches left -> right.

Patch (p, r) is the agent-frame patch (`geometry.frames`) anchored at centre p (placed at
geometry.agent_col_row, the patch centre for a centred geometry) whose +u axis points along the
world angle r · 360° / n_rotations (from world +x towards +y).

Crossing rule: a piece is a maximal run of consecutive present points of one track that lie
inside the patch ([0, W) x [0, H) in cells), extended by the present point just before and the
one just after it when they exist (those lie outside, so the polyline spans the patch edge to
edge). It is kept when
  * it has at least `min_inside_points` inside points,
  * with `require_entry_exit`, both outside points exist (the track enters and leaves the patch,
    it does not start, end or lose tracking inside it), and
  * its net displacement (last minus first point, in the patch frame) runs left -> right: an
    angle to +u of at most `max_angle_deg`, and a u component of at least `min_net_u_fraction`
    of the patch width (so a U-turn or a corner clip does not count as traversing the patch).
With 8 rotations and 45°, every piece with enough motion is kept in one or two rotations.
Each kept piece is labelled with Eq. 7 over its own points and rasterised (`fields.raster`).
"""

from dataclasses import dataclass

import numpy as np

from potential_field.fields.potential import potential_values_batch
from potential_field.fields.raster import rasterize_potentials
from potential_field.geometry.frames import PatchGeometry, transform_points, world_to_cell_matrices


@dataclass(frozen=True)
class EnvironmentSamples:
    """Q kept pieces over P centres x R rotations.

    world_to_cell: (P, R, 3, 3) float64, world meters -> cells of every patch (for the image warp).
    patch_index, rotation_index, track_index: (Q,) int, which centre, rotation and track.
    first_step, last_step: (Q,) int, the piece's steps in its track (inclusive, with the outside
        end points).
    field, visited: (Q, H, W) float32 / bool, the piece's dense potential field and mask.
    """

    world_to_cell: np.ndarray
    patch_index: np.ndarray
    rotation_index: np.ndarray
    track_index: np.ndarray
    first_step: np.ndarray
    last_step: np.ndarray
    field: np.ndarray
    visited: np.ndarray


def environment_samples(
    xy_world: np.ndarray,
    present: np.ndarray,
    centres_xy_world: np.ndarray,
    geometry: PatchGeometry,
    width_cells: float,
    n_rotations: int = 8,
    max_angle_deg: float = 45.0,
    require_entry_exit: bool = True,
    min_inside_points: int = 2,
    min_net_u_fraction: float = 0.25,
    pair_chunk: int = 1024,
) -> EnvironmentSamples:
    """Every left -> right crossing piece of every (centre, rotation) patch, rasterised.

    xy_world: (S, L, 2) world meters, a scene's tracks padded to L steps (any value where absent).
    present: (S, L) bool. centres_xy_world: (P, 2) world meters.
    width_cells: trajectory width w in cells. pair_chunk: (centre, track) pairs per vectorised
    chunk (bounds memory, roughly 100 bytes per pair, step and rotation, plus the kept fields).
    Returns EnvironmentSamples ordered by centre, track, rotation, step.
    """
    xy_world = np.asarray(xy_world, dtype=np.float64)
    present = np.asarray(present, dtype=bool)
    centres_xy_world = np.asarray(centres_xy_world, dtype=np.float64).reshape(-1, 2)
    if xy_world.ndim != 3 or xy_world.shape[2] != 2 or present.shape != xy_world.shape[:2]:
        raise ValueError(f"need xy_world (S, L, 2), present (S, L); got {xy_world.shape}, {present.shape}")
    heading = np.arange(n_rotations) * (2.0 * np.pi / n_rotations)
    world_to_cell = world_to_cell_matrices(
        np.repeat(centres_xy_world, n_rotations, axis=0),
        np.tile(heading, len(centres_xy_world)), geometry,
    ).reshape(len(centres_xy_world), n_rotations, 3, 3)

    # A point can only be inside some rotation's patch if it is this close to the centre.
    anchor = np.asarray(geometry.agent_col_row)
    corners = np.array([[0, 0], [geometry.width_cells, 0], [0, geometry.height_cells],
                        [geometry.width_cells, geometry.height_cells]])
    reach_m = np.linalg.norm(corners - anchor, axis=1).max() * geometry.metres_per_cell
    centre_idx, track_idx = _candidate_pairs(xy_world, present, centres_xy_world, reach_m)

    max_angle_rad = np.deg2rad(max_angle_deg)
    parts = []
    for i in range(0, max(len(centre_idx), 1), pair_chunk):
        chunk = slice(i, i + pair_chunk)
        pair, *rest = _pieces(
            xy_world[track_idx[chunk]], present[track_idx[chunk]], world_to_cell[centre_idx[chunk]],
            geometry, width_cells, max_angle_rad, require_entry_exit, min_inside_points,
            min_net_u_fraction * geometry.width_cells,
        )
        parts.append((pair + i, *rest))
    pair, rotation, first, last, field, visited = (np.concatenate(column) for column in zip(*parts))
    return EnvironmentSamples(
        world_to_cell=world_to_cell,
        patch_index=centre_idx[pair],
        rotation_index=rotation,
        track_index=track_idx[pair],
        first_step=first,
        last_step=last,
        field=field,
        visited=visited,
    )


def propose_patch_centres(
    xy_world: np.ndarray,
    present: np.ndarray,
    grid_m: float,
    min_points: int,
    max_count: int,
    seed: int,
) -> np.ndarray:
    """Patch centres over the walked area of a scene.

    Grid the world into grid_m x grid_m squares; the centre of every square holding at least
    min_points present track points is a candidate; keep at most max_count of them, drawn
    without replacement with np.random.default_rng(seed).
    xy_world: (S, L, 2) world meters. present: (S, L) bool.
    Returns (P, 2) float64 world meters, sorted by square (x first, then y).
    """
    points = np.asarray(xy_world, dtype=np.float64)[np.asarray(present, dtype=bool)]
    squares, counts = np.unique(np.floor(points / grid_m).astype(np.int64), axis=0, return_counts=True)
    squares = squares[counts >= min_points]
    if len(squares) > max_count:
        squares = squares[np.sort(np.random.default_rng(seed).choice(len(squares), max_count, replace=False))]
    return (squares + 0.5) * grid_m


def _candidate_pairs(
    xy_world: np.ndarray, present: np.ndarray, centres_xy_world: np.ndarray, reach_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """(centre, track) pairs with a present point within reach_m of the centre; (Q0,) int each."""
    # Per-track bounding box distance first, so the dense point test runs on few pairs.
    xy_masked = np.where(present[..., None], xy_world, np.nan)
    has_points = present.any(axis=1)
    lo = np.nanmin(np.where(has_points[:, None, None], xy_masked, 0.0), axis=1)
    hi = np.nanmax(np.where(has_points[:, None, None], xy_masked, 0.0), axis=1)
    centres = centres_xy_world[:, None]
    box_gap = np.maximum(np.maximum(lo[None] - centres, centres - hi[None]), 0.0)
    centre_idx, track_idx = np.nonzero((np.linalg.norm(box_gap, axis=2) <= reach_m) & has_points[None])
    near = np.zeros(len(centre_idx), dtype=bool)
    for i in range(0, len(centre_idx), 4096):
        c, s = centre_idx[i:i + 4096], track_idx[i:i + 4096]
        dist = np.linalg.norm(xy_world[s] - centres_xy_world[c][:, None], axis=2)
        near[i:i + 4096] = (present[s] & (dist <= reach_m)).any(axis=1)
    return centre_idx[near], track_idx[near]


def _pieces(
    xy_world: np.ndarray,
    present: np.ndarray,
    world_to_cell: np.ndarray,
    geometry: PatchGeometry,
    width_cells: float,
    max_angle_rad: float,
    require_entry_exit: bool,
    min_inside_points: int,
    min_net_u_cells: float,
) -> tuple[np.ndarray, ...]:
    """Kept pieces of n (track, centre) pairs over all R rotations.

    xy_world: (n, L, 2), present: (n, L), world_to_cell: (n, R, 3, 3).
    Returns (pair (Q,), rotation (Q,), first_step (Q,), last_step (Q,), field (Q, H, W),
    visited (Q, H, W)) with pair indexing into the n pairs.
    """
    n, n_steps = present.shape
    n_rot = world_to_cell.shape[1]
    cells = transform_points(
        world_to_cell.reshape(-1, 3, 3), np.repeat(np.nan_to_num(xy_world), n_rot, axis=0)
    )  # (n * R, L, 2), row = pair * R + rotation
    present_rows = np.repeat(present, n_rot, axis=0)
    inside = present_rows & (cells[..., 0] >= 0) & (cells[..., 0] < geometry.width_cells) \
        & (cells[..., 1] >= 0) & (cells[..., 1] < geometry.height_cells)

    padded = np.pad(inside, ((0, 0), (1, 1)))
    row, start = np.nonzero(padded[:, 1:-1] & ~padded[:, :-2])
    _, stop = np.nonzero(padded[:, 1:-1] & ~padded[:, 2:])  # same order: one stop per start
    present_padded = np.pad(present_rows, ((0, 0), (1, 1)))
    enters = present_padded[row, start]  # present point just before the run (step start - 1)
    leaves = present_padded[row, stop + 2]  # present point just after it (step stop + 1)
    first, last = start - enters, stop + leaves

    net = cells[row, last] - cells[row, first]
    left_to_right = (net[:, 0] > 0) & (net[:, 0] >= min_net_u_cells) & (
        np.arctan2(np.abs(net[:, 1]), net[:, 0]) <= max_angle_rad
    )
    keep = left_to_right & (stop - start + 1 >= min_inside_points)
    if require_entry_exit:
        keep &= enters & leaves
    row, first, last = row[keep], first[keep], last[keep]

    span = int((last - first).max()) + 1 if len(row) else 1
    steps = first[:, None] + np.arange(span)
    piece_valid = steps <= last[:, None]
    piece_cells = cells[row[:, None], np.minimum(steps, n_steps - 1)]
    field, visited = rasterize_potentials(
        piece_cells, potential_values_batch(piece_cells, piece_valid), piece_valid,
        geometry.hw, width_cells,
    )
    return row // n_rot, row % n_rot, first, last, field, visited
