"""The agent frame: a similarity transform from world meters to patch cells (paper §3.2).

Patch cells use the cell convention of `potential_field.fields.raster`: continuous (col, row),
cell (r, c) centred at (c + 0.5, r + 0.5), the patch spanning [0, W) x [0, H).

World -> cell for an agent with origin o (world meters, the last observed position) and
heading θ (radians, world angle from +x towards +y):
    col = col_0 + ( cos θ (x - o_x) + sin θ (y - o_y)) / metres_per_cell
    row = row_0 + (-sin θ (x - o_x) + cos θ (y - o_y)) / metres_per_cell
so the heading points along +u (+col, left -> right) and +v (+row) is the heading turned by
+90° (from world +x towards world +y). The linear part is a rotation times a positive scale
(determinant > 0): the map keeps the world's handedness. In a y-up world (x right, y up seen from
above: ETH/UCY's meters) +90° is a left turn, so +row is the agent's left. In a y-down world (y
pointing down the image: SDD's meters = pixels x ratio) +90° is a right turn; ``world_y: down``
(``fields.<dataset>.geometry.world_y``) then negates the row, a mirror (determinant < 0), so that
+row is the agent's left in every dataset: the same left/right asymmetries (passing side, keeping
to one side, scene layout) look the same to the networks whatever dataset they come from. Every
map from and back to the world goes through these matrices, so predictions mirror back exactly.

The heading θ of an agent is, by default (``heading: last_step``), the direction of its last
observed step: +u is then exactly the constant-velocity direction, and the networks learn the
deviations from it. ``net_past`` (last minus first observed position, this project's first choice)
stays available for comparison: with it the five ETH/UCY test scenes' mean single ADE/FDE was
0.73/1.48 m, with ``last_step`` 0.67/1.34 m (retrained together with the rollout-based checkpoint
selection of motion and speed; README "The representation").
``least_squares`` takes the least-squares velocity over the last ``heading_steps`` = k observed
positions (`least_squares_velocity`; k = 2 is exactly the last step), a smoothed constant-velocity
direction; constant velocity with that velocity was best at k = 2 on every ETH/UCY fold's
validation files (zara1: ADE 0.457 m at k = 2, 0.479 m at k = 3, 0.579 m at k = 8), so it stays an
option to measure.

Matrices are (N, 3, 3) float64 acting on homogeneous column vectors [x, y, 1] so they compose
with image homographies.
"""

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

# How the agent frame's heading (+u) is taken from the observed past (see `past_heading_rad`).
HEADINGS = ("last_step", "net_past", "least_squares")
# The world's y axis seen from above: up (right-handed with x to the right: +90° turns left) or down.
WORLD_Y = ("up", "down")


@dataclass(frozen=True)
class PatchGeometry:
    """Patch size and scale, and where the agent sits in the patch.

    height_cells, width_cells: patch size H x W in cells. metres_per_cell: cell side in meters.
    agent_col_row: continuous cell coordinates (col, row) of the agent's last observed position,
    e.g. (W / 2, H / 2) for the patch centre (see `centred`), or a smaller col to leave room ahead.
    heading: which past motion points along +u, one of `HEADINGS` (see `past_heading_rad`).
    heading_steps: k, the observed positions the ``least_squares`` heading fits (>= 2; 2 = the last step).
    world_y: ``up`` or ``down``, the direction of the world's y axis seen from above (`WORLD_Y`):
    ``down`` mirrors the row so that +v is the agent's left (module docstring).
    """

    height_cells: int
    width_cells: int
    metres_per_cell: float
    agent_col_row: tuple[float, float]
    heading: str = "last_step"
    heading_steps: int = 2
    world_y: str = "up"

    def __post_init__(self) -> None:
        if self.heading not in HEADINGS:
            raise ValueError(f"heading must be one of {HEADINGS}, got {self.heading!r}")
        if self.heading_steps < 2:
            raise ValueError(f"heading_steps must be >= 2, got {self.heading_steps}")
        if self.world_y not in WORLD_Y:
            raise ValueError(f"world_y must be one of {WORLD_Y}, got {self.world_y!r}")

    @property
    def hw(self) -> tuple[int, int]:
        """The patch grid (H, W) in cells, as image shapes and the networks take it."""
        return self.height_cells, self.width_cells

    @classmethod
    def centred(cls, height_cells: int, width_cells: int, metres_per_cell: float) -> "PatchGeometry":
        """Geometry with the agent at the patch centre (W / 2, H / 2)."""
        return cls(height_cells, width_cells, metres_per_cell, (width_cells / 2, height_cells / 2))


def geometry_of(cfg: Mapping[str, Any]) -> PatchGeometry:
    """Patch geometry from a ``fields.<dataset>`` config (its ``geometry`` mapping)."""
    g = cfg["geometry"]
    return PatchGeometry(
        int(g["height_cells"]), int(g["width_cells"]), float(g["metres_per_cell"]),
        (float(g["agent_col"]), float(g["agent_row"])), str(g["heading"]), int(g["heading_steps"]), str(g.get("world_y", "up")),
    )  # fmt: skip


def least_squares_weights(steps: int) -> np.ndarray:
    """(steps,) float64 w with Σ_i w_i p_i the least-squares slope (per step) of the positions
    p_0 .. p_{k-1} at steps 0 .. k-1: w_i = (i - ī) / Σ_j (j - ī)². k = 2: [-1, 1], exactly the last
    step; k = 3: [-1/2, 0, 1/2]."""
    if steps < 2:
        raise ValueError(f"a least-squares velocity needs >= 2 positions, got {steps}")
    centred = np.arange(steps) - (steps - 1) / 2
    return centred / np.sum(centred**2)


def least_squares_velocity(past: np.ndarray, steps: int) -> np.ndarray:
    """Least-squares velocity over the last ``steps`` positions of each track, per step:
    (N, T, 2) -> (N, 2) (any length unit), needs T >= steps."""
    past = np.asarray(past, dtype=np.float64)
    if past.ndim != 3 or past.shape[1] < steps:
        raise ValueError(f"need (N, T >= {steps}, 2) positions, got {past.shape}")
    return (least_squares_weights(steps)[:, None] * past[:, -steps:]).sum(axis=1)


def constant_velocity_path(position: np.ndarray, velocity: np.ndarray, steps: int, first: int = 1) -> np.ndarray:
    """The one numpy constant-velocity path: position + s · velocity for s = first, ..., first + steps - 1,
    (..., 2) each -> (..., steps, 2) (any length unit per step)."""
    s = np.arange(first, first + steps, dtype=np.float64)
    return position[..., None, :] + s[:, None] * velocity[..., None, :]


def past_heading_rad(
    past_xy_world: np.ndarray, min_displacement_m: float = 1e-3, heading: str = "last_step", heading_steps: int = 2
) -> np.ndarray:
    """Heading of each agent's past motion, world radians.

    past_xy_world: (N, t_obs, 2) float, world meters, all steps present.
    ``last_step``: the direction of the latest observed step at least min_displacement_m long
    (an agent that stopped keeps the heading it had when it last moved). ``net_past``: the
    direction of last minus first observed position; ``least_squares``: of the least-squares
    velocity over the last ``heading_steps`` positions (k = 2: the last step). Both fall back to
    ``last_step`` when shorter than min_displacement_m (an agent standing still or returning).
    In every case an agent that never moved gets 0 (world +x).
    Returns (N,) float64 in (-π, π].
    """
    if heading not in HEADINGS:
        raise ValueError(f"heading must be one of {HEADINGS}, got {heading!r}")
    past_xy_world = np.asarray(past_xy_world, dtype=np.float64)
    if past_xy_world.ndim != 3 or past_xy_world.shape[2] != 2 or past_xy_world.shape[1] < 1:
        raise ValueError(f"past_xy_world must be (N, t_obs >= 1, 2), got {past_xy_world.shape}")
    if heading == "least_squares" and not 2 <= heading_steps <= past_xy_world.shape[1]:
        raise ValueError(f"heading_steps must be in [2, t_obs = {past_xy_world.shape[1]}], got {heading_steps}")
    n_agents = past_xy_world.shape[0]
    latest_first_steps = np.diff(past_xy_world, axis=1)[:, ::-1]
    plus_x = np.broadcast_to([[[1.0, 0.0]]], (n_agents, 1, 2))
    # Candidates in order of preference; the first one long enough wins (+x always does).
    preferred: list[np.ndarray] = []
    if heading == "net_past":
        preferred = [past_xy_world[:, -1:] - past_xy_world[:, :1]]
    elif heading == "least_squares":
        preferred = [least_squares_velocity(past_xy_world, heading_steps)[:, None]]
    candidates = np.concatenate([*preferred, latest_first_steps, plus_x], axis=1)
    long_enough = np.linalg.norm(candidates, axis=2) >= min_displacement_m
    long_enough[:, -1] = True
    direction = candidates[np.arange(n_agents), np.argmax(long_enough, axis=1)]
    return np.arctan2(direction[:, 1], direction[:, 0])


def world_to_cell_matrices(
    origin_xy_world: np.ndarray, heading_rad: np.ndarray, geometry: PatchGeometry
) -> np.ndarray:
    """Similarity transforms placing each origin at geometry.agent_col_row, heading along +u (and,
    in a ``world_y: down`` world, mirrored so that +v is the agent's left).

    origin_xy_world: (N, 2) world meters. heading_rad: (N,) world radians.
    Returns (N, 3, 3) float64 world meters -> patch cells (col, row).
    """
    origin_xy_world = np.asarray(origin_xy_world, dtype=np.float64)
    heading_rad = np.asarray(heading_rad, dtype=np.float64)
    if origin_xy_world.ndim != 2 or origin_xy_world.shape[1] != 2:
        raise ValueError(f"origin_xy_world must be (N, 2), got {origin_xy_world.shape}")
    if heading_rad.shape != origin_xy_world.shape[:1]:
        raise ValueError(f"heading_rad must be ({len(origin_xy_world)},), got {heading_rad.shape}")
    if geometry.metres_per_cell <= 0:
        raise ValueError("metres_per_cell must be positive")
    scale = 1.0 / geometry.metres_per_cell
    cos, sin = np.cos(heading_rad) * scale, np.sin(heading_rad) * scale
    linear = np.stack([np.stack([cos, sin], -1), np.stack([-sin, cos], -1)], -2)  # (N, 2, 2)
    if geometry.world_y == "down":
        linear[:, 1] = -linear[:, 1]
    matrices = np.zeros((len(heading_rad), 3, 3))
    matrices[:, :2, :2] = linear
    matrices[:, :2, 2] = np.asarray(geometry.agent_col_row) - np.einsum(
        "nij,nj->ni", linear, origin_xy_world
    )
    matrices[:, 2, 2] = 1.0
    return matrices


def agent_world_to_cell(
    past_xy_world: np.ndarray, geometry: PatchGeometry, min_displacement_m: float = 1e-3
) -> np.ndarray:
    """Agent frames from observed pasts: origin at the last observed position, past motion
    (``geometry.heading``, ``geometry.heading_steps``) along +u.

    past_xy_world: (N, t_obs, 2) world meters, all steps present.
    Returns (N, 3, 3) float64 world meters -> patch cells (col, row).
    """
    past_xy_world = np.asarray(past_xy_world, dtype=np.float64)
    heading = past_heading_rad(past_xy_world, min_displacement_m, geometry.heading, geometry.heading_steps)
    return world_to_cell_matrices(past_xy_world[:, -1], heading, geometry)


def cell_to_world_matrices(world_to_cell: np.ndarray) -> np.ndarray:
    """Inverse transforms, patch cells -> world meters.

    world_to_cell: (N, 3, 3) invertible. Returns (N, 3, 3) float64.
    """
    return np.linalg.inv(np.asarray(world_to_cell, dtype=np.float64))


def transform_points(matrices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply one homogeneous 3 x 3 transform per batch item to its points.

    matrices: (N, 3, 3). points: (N, ..., 2) in the matrices' source frame.
    Returns (N, ..., 2) float64 in the target frame (divided by the homogeneous coordinate, so
    perspective matrices work too).
    """
    matrices = np.asarray(matrices, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64)
    if matrices.ndim != 3 or matrices.shape[1:] != (3, 3):
        raise ValueError(f"matrices must be (N, 3, 3), got {matrices.shape}")
    if points.ndim < 2 or points.shape[-1] != 2 or points.shape[0] != matrices.shape[0]:
        raise ValueError(f"points must be ({matrices.shape[0]}, ..., 2), got {points.shape}")
    flat = points.reshape(points.shape[0], int(np.prod(points.shape[1:-1])), 2)
    x, y = flat[..., 0], flat[..., 1]
    m = matrices[:, :, :, None]  # (N, 3, 3, 1): broadcast over each item's points (einsum is slow here)
    w = m[:, 2, 0] * x + m[:, 2, 1] * y + m[:, 2, 2]
    out = np.stack([(m[:, 0, 0] * x + m[:, 0, 1] * y + m[:, 0, 2]) / w, (m[:, 1, 0] * x + m[:, 1, 1] * y + m[:, 1, 2]) / w], axis=-1)
    return out.reshape(points.shape)
