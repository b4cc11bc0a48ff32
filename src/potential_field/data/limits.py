"""Plausible positions: inside a world bound, steps below a maximum speed, pixels finite in float32.

A coordinate far outside any scene (1e19 m, 1e300 m) is not a trajectory; it would become inf in
the float32 windows, or send the numeric core far off its grids. Each dataset's
``data.<dataset>.limits`` sets ``world_bound_m`` (|x|, |y| in meters) and ``max_speed_mps``
(meters per second between consecutive rows of one agent); the first row beyond either stops
with ``<file>:<line>: ...``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from potential_field.errors import InputError

FLOAT32_MAX = float(np.finfo(np.float32).max)


def line_of(lines: np.ndarray | None, row: int) -> int | None:
    """The file line of row ``row``, or None for a table without lines (Parquet)."""
    return None if lines is None else int(lines[row])


def check_world_bound(
    source: Path, lines: np.ndarray | None, values: np.ndarray, names: Sequence[str], bound_m: float, key: str,
    metres_per_unit: float = 1.0,
) -> None:  # fmt: skip
    """Every ``values[r, c] * metres_per_unit`` (meters) within ±``bound_m``; ``names[c]`` names column c.

    ``key`` is the config key of the bound, for the message. ``metres_per_unit`` scales pixel
    columns (SDD boxes) to meters; the message then shows both.
    """
    values = np.asarray(values, dtype=np.float64).reshape(len(values), len(names))
    with np.errstate(over="ignore", invalid="ignore"):
        metres = values * metres_per_unit
        outside = ~(np.abs(metres) <= bound_m)  # NaN is outside too
    if outside.any():
        row, column = (int(i[0]) for i in np.nonzero(outside))
        value, metre = float(values[row, column]), float(metres[row, column])
        shown = f"{value!r} m" if metres_per_unit == 1.0 else f"{value!r} px ({metre!r} m)"  # repr: every digit that matters
        raise InputError(source, f"{names[column]} {shown} is outside the world bound of ±{bound_m:g} m ({key})", line_of(lines, row))


def check_speeds(
    source: Path, lines: np.ndarray | None, frame: np.ndarray, agent_id: np.ndarray, xy: np.ndarray,
    seconds_per_frame: float, max_speed_mps: float, key: str,
) -> None:  # fmt: skip
    """Each step between an agent's consecutive rows (by frame) at most ``max_speed_mps``.

    frame, agent_id: (R,) int; xy: (R, 2) meters, already within the world bound (so no step
    overflows); no (frame, agent) twice. The later row of the first too fast step (in file order) is named,
    and the line of the row before it.
    """
    order = np.lexsort((frame, agent_id))
    same_agent = np.diff(agent_id[order]) == 0
    seconds = np.diff(frame[order].astype(np.float64)) * seconds_per_frame  # float: no int64 overflow
    metres = np.linalg.norm(np.diff(xy[order], axis=0), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(same_agent & (seconds > 0), metres / seconds, 0.0)
    too_fast = np.flatnonzero(speed > max_speed_mps)
    if len(too_fast):
        step = too_fast[np.argmin(order[1:][too_fast])]
        row, before = int(order[1:][step]), int(order[step])
        since = "" if lines is None else f" since line {lines[before]}"
        raise InputError(
            source,
            f"agent {agent_id[row]} moves {metres[step]:.1f} m in {seconds[step]:.3g} s{since} ({speed[step]:.1f} m/s), "
            f"faster than {key}.max_speed_mps = {max_speed_mps:g}",
            line_of(lines, row),
        )


def check_float32(source: Path, lines: np.ndarray | None, values: np.ndarray, names: Sequence[str], unit: str) -> None:
    """Every value finite in float32 (the windows store float32): a pixel coordinate computed from
    a bounded world position can still overflow through a tiny scale."""
    values = np.asarray(values, dtype=np.float64).reshape(len(values), len(names))
    outside = ~(np.abs(values) <= FLOAT32_MAX)
    if outside.any():
        row, column = (int(i[0]) for i in np.nonzero(outside))
        raise InputError(source, f"{names[column]} {float(values[row, column])!r} {unit} does not fit float32", line_of(lines, row))


def check_frame_span(source: Path, lines: np.ndarray | None, frame: np.ndarray) -> None:
    """The frames of one file differ by less than 2**63, so a frame difference is an int64.

    Each frame is an int64 already (`exact_integers`); two of them 2**63 or more apart would make
    ``frame - frame.min()`` wrap around and put a row on the wrong step.
    """
    low = int(np.argmin(frame))
    span = frame.astype(np.float64) - float(frame[low])
    if span.max() >= 2.0**63:
        row = int(np.argmax(span))
        raise InputError(source, f"frame {frame[row]} is too far from frame {frame[low]} (a difference beyond int64)", line_of(lines, row))


def check_positions(
    source: Path, lines: np.ndarray | None, frame: np.ndarray, agent_id: np.ndarray, xy: np.ndarray,
    seconds_per_frame: float, limits: Mapping[str, Any], key: str,
) -> None:  # fmt: skip
    """World bound, then speed, of one file's rows (``limits``: ``data.<dataset>.limits``, named ``key``)."""
    check_world_bound(source, lines, xy, ("x", "y"), float(limits["world_bound_m"]), f"{key}.world_bound_m")
    check_float32(source, lines, xy, ("x", "y"), "m")  # whatever the configured bound
    check_speeds(source, lines, frame, agent_id, xy, seconds_per_frame, float(limits["max_speed_mps"]), key)
