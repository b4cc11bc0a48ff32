"""Reading the composed ``params.yaml`` and running stage entry points with clean error reporting."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from potential_field.errors import InputError

PARAMS_FILE = Path("params.yaml")


def load_params(path: Path = PARAMS_FILE) -> dict[str, Any]:
    """The composed configuration as plain containers (``dvc exp run`` writes it from ``conf/``)."""
    if not path.is_file():
        raise InputError(path, "params file is missing (run `dvc exp run` or copy it from git)")
    config = OmegaConf.load(path)
    if not isinstance(config, DictConfig):
        raise InputError(path, "params file must be a mapping")
    return OmegaConf.to_container(config, resolve=True)  # type: ignore[return-value]


def section(params: dict[str, Any], dotted: str, source: Path = PARAMS_FILE) -> Any:
    """``params["a"]["b"]`` for ``"a.b"``, with a clear error naming the missing key."""
    node: Any = params
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise InputError(source, f"missing key {dotted!r}")
        node = node[part]
    return node


def run_stage(main: Callable[[list[str] | None], None], argv: list[str] | None = None) -> None:
    """Run a stage's ``main``; bad input becomes one ``error: <file>:<line>: ...`` line and exit code 2."""
    try:
        main(argv)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
