"""The values of ``params.yaml``'s optional keys where it leaves them out: one table, read by the schema
(`params_schema`, which declares them as its fields' defaults) and by the code that uses them
(`optional`), so each default is written once. The schema only validates, so it is no stage's code
dependency; this table is one wherever a stage reads an optional key."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

DEFAULTS: dict[str, dict[str, Any]] = {
    "model.motion": {"unit_directions": False},
    "train.common": {
        "direction_min_step_m": 0.0, "time_scales": [], "lr_schedule": "constant", "ema_decay": None,
        "val_epoch_samples": None, "final_candidates": 2, "env_dropout": 0.0,
    },  # fmt: skip
    "train.env": {"piece_target": "absolute"},
}


def optional(cfg: Mapping[str, Any], section: str, key: str) -> Any:
    """``cfg[key]`` of the params section ``section`` (a key of `DEFAULTS`), or its default where absent."""
    return cfg[key] if key in cfg else DEFAULTS[section][key]
