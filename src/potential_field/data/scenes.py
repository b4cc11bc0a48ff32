"""Scene image and image->world homography of any source file (what patch extraction warps from)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from potential_field.data.checks import check_image, load_homography
from potential_field.data.eth_ucy import scene_of
from potential_field.data.generic import generic_scene_view
from potential_field.data.scene_checks import scene_limits
from potential_field.data.sdd import read_estimated_scales, read_ratios, video_image


def scene_view(dataset: str, cfg: Mapping[str, Any], source_file: str, scene: str) -> tuple[Path, np.ndarray]:
    """(reference image path, H with [x, y, 1] ~ H [u, v, 1]) for a source file of ``dataset``.

    ETH/UCY: the configured view's image and ``H_img2world_uv.txt``. SDD TrajNet: the video's image,
    and H = diag(Ratio, Ratio, 1) since its meters are pixels x Ratio. SDD raw: the same with the
    video's scale from ``estimated_scales.yaml``. The image is checked as at ingest (`check_image`):
    the patches are warped from it. A generic dataset (``format: generic``): the recording's image and
    homography named in its dataset.yaml.
    """
    if cfg.get("format") == "generic":
        return generic_scene_view(cfg, source_file, dataset)
    root = Path(cfg["root"])
    if dataset == "eth_ucy":
        _, view = scene_of(source_file, cfg["scenes"], root / source_file)
        image = root / view / cfg["image"]
        check_image(image, scene_limits(cfg, dataset))
        return image, load_homography(root / view / cfg["homography"])
    if dataset == "sdd_trajnet":
        ratio = read_ratios(root / cfg["ratio_file"], cfg["ratio_version"])[scene]
        return video_image(root, cfg, scene, root / source_file, scene_limits(cfg, dataset))[0], np.diag([ratio, ratio, 1.0])
    if dataset == "sdd_raw":
        scale = read_estimated_scales(root / cfg["scales_file"])[scene]
        return video_image(root, cfg, scene, root / source_file, scene_limits(cfg, dataset))[0], np.diag([scale, scale, 1.0])
    raise ValueError(f"no scene views for dataset {dataset!r}")
