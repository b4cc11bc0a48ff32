"""Reading the composed ``params.yaml`` and running stage entry points with clean error reporting."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from potential_field.errors import InputError, PipelineError

PARAMS_FILE = Path("params.yaml")
CONF_DIR = "conf"  # beside params.yaml: the reference for the type of every configured value


def load_params(path: Path = PARAMS_FILE) -> dict[str, Any]:
    """The composed configuration as plain containers (``dvc exp run`` writes it from ``conf/``)."""
    if not path.is_file():
        raise InputError(path, "params file is missing (run `dvc exp run` or copy it from git)")
    config = OmegaConf.load(path)
    if not isinstance(config, DictConfig):
        raise InputError(path, "params file must be a mapping")
    params: dict[str, Any] = OmegaConf.to_container(config, resolve=True)  # type: ignore[assignment]
    conf_dir = path.parent / CONF_DIR
    if (conf_dir / "config.yaml").is_file():
        check_types(params, conf_defaults(conf_dir), path)
    return params


def conf_defaults(conf_dir: Path) -> dict[str, Any]:
    """``conf/`` composed with its default choices (what ``dvc exp run`` starts from)."""
    from hydra import compose, initialize_config_dir  # only where a conf/ is there to check against

    with initialize_config_dir(config_dir=str(conf_dir.resolve()), version_base=None):
        return OmegaConf.to_container(compose(config_name="config"), resolve=True)  # type: ignore[return-value]


def _kind(value: Any) -> str:
    """The kind of a config value as a message says it; ints and floats are both "a number"."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return "null" if value is None else type(value).__name__


def check_types(params: dict[str, Any], reference: dict[str, Any], source: Path, prefix: str = "") -> None:
    """Every value whose key ``reference`` also has is of the same kind (number, string, list, ...).

    ``dvc exp run -S key=value`` takes any value (conf/ has no schema), so a wrong type would
    otherwise surface as a traceback deep in a stage. Keys only one side has are not checked: group
    options and open maps (folds, examples) add keys, and removing one fails at its use.
    """
    for key, value in params.items():
        if key not in reference or reference[key] is None:
            continue
        expected, dotted = reference[key], f"{prefix}{key}"
        if isinstance(expected, dict) and isinstance(value, dict):
            check_types(value, expected, source, f"{dotted}.")
        elif _kind(value) != _kind(expected):
            raise InputError(source, f"config value {dotted} must be {_kind(expected)}, found {value!r} ({_kind(value)})")


def section(params: dict[str, Any], dotted: str, source: Path = PARAMS_FILE) -> Any:
    """``params["a"]["b"]`` for ``"a.b"``, with a clear error naming the missing key."""
    node: Any = params
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise InputError(source, f"missing key {dotted!r}")
        node = node[part]
    return node


def run_stage(main: Callable[[list[str] | None], None], argv: list[str] | None = None) -> None:
    """Run a stage's ``main``; bad input or a full disk becomes one ``error: <file>:<line>: ...`` line and exit code 2."""
    try:
        main(argv)
    except PipelineError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
