"""conf/ is the single source: params.yaml must equal its composition, and dvc.yaml's params keys exist."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from omegaconf import OmegaConf

from conftest import REPO, compose_params
from potential_field.config import load_params, section
from potential_field.errors import InputError


def test_params_yaml_matches_conf() -> None:
    committed = OmegaConf.to_container(OmegaConf.load(REPO / "params.yaml"))
    assert committed == compose_params(), "params.yaml drifted from conf/: run `make params` (or `dvc exp run`)"


def _declared_params(stage: dict, item: object, key: str | None, params: dict) -> list[str]:
    """The stage's params keys with ``${item...}``, ``${key}`` and any other ``${a.b}`` (a value of
    params.yaml, e.g. ``${robustness.dataset}``) filled in, as DVC fills them."""
    names = []
    for entry in stage.get("params", []):
        text = str(entry)
        if isinstance(item, dict):
            for field, value in item.items():
                text = text.replace(f"${{item.{field}}}", str(value))
        text = text.replace("${item}", str(item)).replace("${key}", str(key))
        names.append(re.sub(r"\$\{([^}]+)\}", lambda match: str(section(params, match.group(1))), text))
    return names


def test_every_declared_param_key_exists() -> None:
    params = compose_params()
    pipeline = yaml.safe_load((REPO / "dvc.yaml").read_text())
    checked = 0
    for name, stage in pipeline["stages"].items():
        if "foreach" in stage:
            items = stage["foreach"]
            if isinstance(items, str):  # ${evaluations}
                items = section(params, items.strip("${}"))
            pairs = items.items() if isinstance(items, dict) else [(None, i) for i in items]
            for key, item in pairs:
                for dotted in _declared_params(stage["do"], item, key, params):
                    section(params, dotted)
                    checked += 1
        else:
            for dotted in _declared_params(stage, None, None, params):
                section(params, dotted)
                checked += 1
    assert checked > 20


def test_missing_key_is_named() -> None:
    """`section` looks up keys a command line names (a fold, an example), which the schema cannot know."""
    params = load_params(REPO / "params.yaml")
    assert section(params, "evaluations.zara1.dataset") == "eth_ucy"
    with pytest.raises(InputError, match="missing key 'evaluations.mars'"):
        section(params, "evaluations.mars", Path("params.yaml"))
