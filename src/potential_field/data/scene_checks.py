"""Scene geometry that cannot be right: an image too small for a patch or cut short, a homography that
leaves a file's tracks outside its image, maps them across the horizon, or squeezes them into a spot.

Every patch is warped from the scene image through the image->world homography H ([x, y, 1] ~ H [u, v, 1]),
so a wrong image or H moves every prediction without any error (issue 17, class 6). The real data's share
of track points inside the image is 97.5-100 % per file (RELIABILITY.md); an inverted, degenerate or
horizon-crossing H leaves 0-13 %.

The horizon: H's projective denominator w(u, v) = H[2] . [u, v, 1] is affine in (u, v), so it has one sign
over the whole image exactly when it has that sign at the four corners. A world point p maps to the pixel
inv(H) p, whose denominator is 1 / w at that pixel; a track point whose denominator has the other sign lies
behind the camera and would be drawn mirrored into the image.

The squeeze: inside the image is not enough. An inverted H (image<-world given for image->world) maps the
15 m of Zara's walkway into less than a pixel at the image's corner, and the identity into 15 pixels, all
of them inside; so the points' spread in the image is checked against their spread in the world
(`check_spread`).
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

MIN_PX_PER_M = 2.0
"""The least spread of a file's points in its image per meter of their spread in the world (the diagonals
of their bounding boxes, over the points inside the image). The bundled files have 17.7 (TrajNet hyang_3)
to 50.5 px/m (ETH/UCY hotel); with univ's or Zara's homography inverted 0.022, with the identity 1 (ETH's
and hotel's inverses put the horizon across the image). At 2 px/m a cell of the 0.75 m field grid still
spans 1.5 pixels of the image it is warped from. A module constant, not a ``scene_checks`` key: it tells a
plausible camera from a wrong map for any dataset, not one dataset's files."""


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


def inside_image(uv: np.ndarray, height_width: tuple[int, int]) -> np.ndarray:
    """(R,) bool: the pixel points (R, 2) with ``0 <= u < width`` and ``0 <= v < height``."""
    height, width = height_width
    return (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)


def _whose(source: Path, tracks: Path) -> str:
    return "its" if source == tracks else f"{tracks}'s"


def check_share_in_image(
    uv: np.ndarray, height_width: tuple[int, int], limits: SceneLimits, source: Path, tracks: Path, image: Path,
    in_front: np.ndarray | None = None,
) -> float:  # fmt: skip
    """The share of pixel points (R, 2) inside the image (and in front of the camera where ``in_front``
    says so); an error naming ``source`` (the file that maps them) when it is below the limit."""
    inside = inside_image(uv, height_width)
    if in_front is not None:
        inside &= in_front
    share = float(inside.mean()) if len(inside) else 1.0
    if share < limits.min_share_in_image:
        raise InputError(
            source,
            f"only {_percent(share)} of {_whose(source, tracks)} points map into {image} "
            f"(at least {round(limits.min_share_in_image * 100, 6):g}% required: {limits.key}.min_share_in_image)",
        )
    return share


def check_spread(uv: np.ndarray, xy: np.ndarray, height_width: tuple[int, int], source: Path, tracks: Path, image: Path) -> None:
    """The pixel points (R, 2) inside the image spread over at least `MIN_PX_PER_M` pixels per meter of
    their world points' (R, 2) spread, or an error naming ``source`` (the file that maps them): a map that
    squeezes the tracks into a spot (an inverted homography, a scale far too small) is wrong however many
    of them land inside. Points without a spread in the world (one standing agent) have nothing to judge."""
    inside = inside_image(uv, height_width)
    if inside.sum() < 2:
        return
    pixels, metres = (float(np.hypot(*np.ptp(points[inside], axis=0))) for points in (uv, xy))
    if pixels < MIN_PX_PER_M * metres:
        raise InputError(
            source,
            f"squeezes {_whose(source, tracks)} points into {pixels:.3g} px of {image} for {metres:.3g} m in the world "
            f"({pixels / metres:.3g} px per m, at least {MIN_PX_PER_M:g} required: a wrong scale or an inverted homography)",
        )


def check_world_tracks(
    xy: np.ndarray, homography: np.ndarray, homography_file: Path, image: Path, height_width: tuple[int, int],
    tracks: Path, limits: SceneLimits,
) -> float:  # fmt: skip
    """World tracks (R, 2) against their image through H: no horizon across the image or between the
    points, enough of them inside the image, not squeezed into a spot (`check_spread`). Returns the share
    inside."""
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
    share = check_share_in_image(uv, height_width, limits, homography_file, tracks, image, in_front)
    check_spread(uv, xy, height_width, homography_file, tracks, image)
    return share
