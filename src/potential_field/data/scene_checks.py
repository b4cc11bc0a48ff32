"""Scene geometry that cannot be right: an image too small for a patch or cut short, a homography that
leaves a file's tracks outside its image or maps them across the horizon.

Every patch is warped from the scene image through the image->world homography H ([x, y, 1] ~ H [u, v, 1]),
so a wrong image or H moves every prediction without any error (issue 17, class 6). The real data's share
of track points inside the image is 97.5-100 % per file (RELIABILITY.md); an inverted, degenerate or
horizon-crossing H leaves 0-13 %.

The horizon: H's projective denominator w(u, v) = H[2] . [u, v, 1] is affine in (u, v), so it has one sign
over the whole image exactly when it has that sign at the four corners. A world point p maps to the pixel
inv(H) p, whose denominator is 1 / w at that pixel; a track point whose denominator has the other sign lies
behind the camera and would be drawn mirrored into the image.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from potential_field.errors import InputError


@dataclass(frozen=True)
class SceneLimits:
    """A dataset's ``scene_checks``: the least share of each file's points inside its image, the least
    image side in pixels, and the config key they come from (named in every error)."""

    min_share_in_image: float
    min_image_px: int
    key: str


def scene_limits(cfg: Mapping[str, Any], dataset: str) -> SceneLimits:
    """The limits of ``data.<dataset>.scene_checks`` (``cfg`` is the ``data.<dataset>`` section)."""
    checks = cfg["scene_checks"]
    return SceneLimits(float(checks["min_share_in_image"]), int(checks["min_image_px"]), f"data.{dataset}.scene_checks")


def reject_truncated(path: Path) -> None:
    """Decode the whole file with PIL, where a cut-short image raises (OpenCV returns the part it read)."""
    try:
        with Image.open(path) as image:
            image.load()
    except Image.DecompressionBombError as exc:
        raise InputError(path, f"scene image is too large to decode safely ({exc})") from None
    except OSError as exc:
        if "truncated" in str(exc):
            raise InputError(path, "truncated image") from None
        raise InputError(path, "scene image cannot be decoded") from None


def check_image_size(path: Path, height_width: tuple[int, int], limits: SceneLimits) -> None:
    """Both sides at least ``min_image_px``: a patch of N x N cells needs N distinct pixels a side."""
    height, width = height_width
    if min(height, width) < limits.min_image_px:
        px = limits.min_image_px
        raise InputError(path, f"{width}x{height} pixels, smaller than {px}x{px} ({limits.key}.min_image_px)")


def world_to_image(homography: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World (R, 2) -> pixels (R, 2) through inv(H), and each point's projective denominator (R,)."""
    mapped = np.column_stack([xy, np.ones(len(xy))]) @ np.linalg.inv(homography).T
    with np.errstate(divide="ignore", invalid="ignore"):
        return mapped[:, :2] / mapped[:, 2:], mapped[:, 2]


def image_side(homography: np.ndarray, height_width: tuple[int, int], homography_file: Path, image: Path) -> float:
    """The sign (+1 or -1) of H's denominator over the whole image; an error if the horizon crosses it."""
    height, width = height_width
    corners = np.array([[0, 0, 1], [width, 0, 1], [0, height, 1], [width, height, 1]], dtype=np.float64)
    denominator = corners @ homography[2]
    if not (np.all(denominator > 0) or np.all(denominator < 0)):
        raise InputError(homography_file, f"the horizon crosses {image} (the projective denominator changes sign over it)")
    return float(np.sign(denominator[0]))


def _percent(share: float) -> str:
    """A share as a percentage rounded down, so a share below a limit never prints as the limit."""
    return f"{math.floor(share * 1000) / 10:g}%"


def check_share_in_image(
    uv: np.ndarray, height_width: tuple[int, int], limits: SceneLimits, source: Path, tracks: Path, image: Path,
    in_front: np.ndarray | None = None,
) -> float:  # fmt: skip
    """The share of pixel points (R, 2) inside the image (and in front of the camera where ``in_front``
    says so); an error naming ``source`` (the file that maps them) when it is below the limit."""
    height, width = height_width
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)
    if in_front is not None:
        inside &= in_front
    share = float(inside.mean()) if len(inside) else 1.0
    if share < limits.min_share_in_image:
        whose = "its" if source == tracks else f"{tracks}'s"
        raise InputError(
            source,
            f"only {_percent(share)} of {whose} points map into {image} "
            f"(at least {round(limits.min_share_in_image * 100, 6):g}% required: {limits.key}.min_share_in_image)",
        )
    return share


def check_world_tracks(
    xy: np.ndarray, homography: np.ndarray, homography_file: Path, image: Path, height_width: tuple[int, int],
    tracks: Path, limits: SceneLimits,
) -> float:  # fmt: skip
    """World tracks (R, 2) against their image through H: no horizon across the image or between the
    points, and enough of them inside the image. Returns the share inside."""
    side = image_side(homography, height_width, homography_file, image)
    uv, denominator = world_to_image(homography, xy)
    in_front = denominator * side > 0
    if in_front.any() and not in_front.all():
        behind = int((~in_front).sum())
        raise InputError(
            homography_file,
            f"maps {tracks}'s points across the horizon: {behind} of {len(xy)} lie behind the camera of {image} "
            "(the projective denominator changes sign over them)",
        )
    return check_share_in_image(uv, height_width, limits, homography_file, tracks, image, in_front)
