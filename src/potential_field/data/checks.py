"""Validation shared by every dataset reader: sampling grid, duplicates, order, images, homographies."""

from __future__ import annotations

from pathlib import Path

import cv2
import numba
import numpy as np
from numba.core import types
from numba.extending import intrinsic

from potential_field.data.limits import check_frame_span, line_of
from potential_field.data.scene_checks import SceneLimits, check_image_size, reject_truncated
from potential_field.data.text_table import TextTable
from potential_field.errors import InputError
from potential_field.paths import readable_file


def check_tracks(table: TextTable, frame: np.ndarray, agent_id: np.ndarray, frames_per_step: int) -> None:
    """Every frame on the file's sampling grid, no duplicate (frame, agent), each track in frame order."""
    check_track_rows(table.path, table.line, frame, agent_id, frames_per_step)


def check_track_rows(source: Path, lines: np.ndarray | None, frame: np.ndarray, agent_id: np.ndarray, frames_per_step: int) -> None:
    """`check_tracks` of any table: ``lines`` (R,) names each row's line, or None where rows have no
    lines (Parquet), and the errors then name the file only."""
    check_frame_span(source, lines, frame)
    off_grid = (frame - frame.min()) % frames_per_step != 0
    if off_grid.any():
        bad = int(np.flatnonzero(off_grid)[0])
        raise InputError(
            source,
            f"frame {frame[bad]} breaks the file's sampling of every {frames_per_step} frames",
            line_of(lines, bad),
        )
    by_key = np.lexsort((frame, agent_id))
    repeated = (np.diff(agent_id[by_key]) == 0) & (np.diff(frame[by_key]) == 0)
    if repeated.any():
        bad = int(by_key[1:][np.flatnonzero(repeated)].min())  # the later row of the first duplicate in file order
        raise InputError(source, f"duplicate row for frame {frame[bad]}, agent {agent_id[bad]}", line_of(lines, bad))
    # A stable sort by agent keeps file order within each agent, so a step back shows between neighbours.
    by_agent = np.argsort(agent_id, kind="stable")
    backwards = (np.diff(agent_id[by_agent]) == 0) & (np.diff(frame[by_agent]) < 0)
    if backwards.any():
        bad = int(by_agent[1:][np.flatnonzero(backwards)].min())
        raise InputError(source, f"frames out of order for agent {agent_id[bad]} (frame {frame[bad]})", line_of(lines, bad))


def load_homography(path: Path) -> np.ndarray:
    """Load an invertible 3x3 image->world homography (``#`` comment lines allowed)."""
    readable_file(path, "homography file is missing")
    try:
        matrix = np.loadtxt(path, comments="#", ndmin=2)
    except ValueError as exc:
        raise InputError(path, f"homography is not numeric ({exc})") from None
    if matrix.shape != (3, 3):
        raise InputError(path, f"homography must be 3x3, found shape {matrix.shape[0]}x{matrix.shape[1]}")
    if not np.isfinite(matrix).all():
        raise InputError(path, "homography contains NaN/inf")
    if np.linalg.cond(matrix) > 1e12:
        raise InputError(path, "homography is singular (not invertible)")
    return matrix


def check_image(path: Path, limits: SceneLimits) -> tuple[int, int]:
    """Check that a scene image exists, decodes to its end and is large enough for a patch; return its
    (height, width) in pixels as the patches stage reads it (OpenCV, EXIF orientation applied)."""
    readable_file(path, "scene image is missing")
    reject_truncated(path)
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None or image.size == 0:
        raise InputError(path, "scene image cannot be decoded")
    check_image_size(path, image.shape[:2], limits)
    return int(image.shape[0]), int(image.shape[1])


def apply_homography(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Map (R, 2) points through a 3x3 homography (with the perspective divide).

    The bits of OpenCV's ``cv2.perspectiveTransform`` as its AVX2 build computes them (which wrote the
    committed data), on any CPU: OpenCV's result depends on the build its CPU dispatch picks (the AVX2
    one fuses multiply-adds, the SSE one does not), so the arithmetic is spelled out here with explicit
    fused multiply-adds, correctly rounded everywhere (hardware FMA or libm's ``fma``).
    """
    flat = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    return _perspective_kernel(flat, np.ascontiguousarray(matrix, dtype=np.float64).reshape(9))


@intrinsic
def _fma(typingctx, a, b, c):  # noqa: ANN001, ANN202, ARG001
    """a * b + c rounded once (LLVM's llvm.fma: never split into a multiply and an add)."""
    return types.float64(types.float64, types.float64, types.float64), lambda context, builder, signature, args: builder.fma(*args)


@numba.njit(cache=True, nogil=True)
def _perspective_kernel(points, m):  # noqa: ANN001, ANN202
    """OpenCV's perspectiveTransform_64f as compiled with FMA: each row fma(x, m0, y * m1) + m2, the
    reciprocal of w multiplied in; (0, 0) where |w| <= DBL_EPSILON or w is NaN."""
    out = np.zeros_like(points)
    for i in range(len(points)):
        x, y = points[i, 0], points[i, 1]
        w = _fma(x, m[6], y * m[7]) + m[8]
        if abs(w) > 2.220446049250313e-16:
            w = 1.0 / w
            out[i, 0] = (_fma(x, m[0], y * m[1]) + m[2]) * w
            out[i, 1] = (_fma(x, m[3], y * m[4]) + m[5]) * w
    return out
