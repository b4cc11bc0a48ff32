"""Reading the composed ``params.yaml`` and running stage entry points with clean error reporting."""

from __future__ import annotations

import re
import sys
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from pydantic import BaseModel, ValidationError

from potential_field.errors import InputError, PipelineError
from potential_field.params_schema import Params
from potential_field.paths import readable_file

PARAMS_FILE = Path("params.yaml")


def load_params(path: Path = PARAMS_FILE) -> dict[str, Any]:
    """The composed configuration (``dvc exp run`` writes it from ``conf/``), checked against the schema.

    A YAML error is ``<path>:<line>: <why>``; an unresolvable interpolation or a value outside the
    schema (`potential_field.params_schema`) is ``<path>: <key>: <why>``. The values are returned as
    the file holds them (the strict schema accepts no value it would have to convert).
    """
    readable_file(path, "params file is missing (run `dvc exp run` or copy it from git)")
    params = read_params(path)
    validate_params(params, path)
    return params


def read_params(path: Path) -> dict[str, Any]:
    """``path`` parsed as YAML, its interpolations resolved, as plain containers."""
    try:
        config = OmegaConf.load(path)
        if not isinstance(config, DictConfig) or not config:
            raise InputError(path, "params file must be a non-empty mapping")
        return OmegaConf.to_container(config, resolve=True)  # type: ignore[return-value]
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        raise InputError(path, _yaml_reason(exc), None if mark is None else mark.line + 1) from None
    except yaml.YAMLError as exc:
        raise InputError(path, f"not valid YAML: {exc}") from None
    except OmegaConfBaseException as exc:  # an interpolation: malformed, of a missing key, of an unknown resolver
        raise InputError(path, f"{exc.full_key or '<top>'}: {str(exc).splitlines()[0]}") from None


def _yaml_reason(exc: yaml.MarkedYAMLError) -> str:
    """PyYAML's problem in words; a tab says so (YAML indents with spaces only)."""
    if exc.problem and "'\\t'" in exc.problem:
        return "a tab character where YAML needs spaces (indent with spaces only)"
    return " ".join(part for part in (exc.problem, f"({exc.context})" if exc.context else None) if part)


def validate_params(params: dict[str, Any], source: str | Path) -> None:
    """``params`` against `params_schema.Params`: the first problem as ``<key>: <why>``."""
    try:
        Params.model_validate(params)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise InputError(source, describe_error(errors[0]) + more) from None


def describe_error(error: Mapping[str, Any]) -> str:
    """One pydantic error as ``<dotted key>: <why>[, found <value>]``."""
    loc = [f"[{part}]" if isinstance(part, int) else part for part in error["loc"] if part != "[key]"]
    why = str(error["msg"]).removeprefix("Value error, ")
    if blamed := re.match(r"^([\w.\[\]-]+): ", why):  # a cross-field rule names the key it blames first
        loc, why = [*loc, blamed.group(1)], why[blamed.end() :]
    elif error["type"] == "missing":
        why = "missing key"
    elif error["type"] == "extra_forbidden":
        known = known_keys(error["loc"][:-1])
        why = "unknown key" + (f" (known: {', '.join(known)})" if known else "")
    elif error["type"] != "value_error":
        found = repr(error["input"])
        why = re.sub(r"^(Input|String|List|Dictionary) should", "must", why).replace(" after validation", "")
        why = re.sub(r", not \d+$", "", why) + f", found {found[:60]}"
        why = f"the key {why}" if "[key]" in error["loc"] else why
    return f"{'.'.join(loc).replace('.[', '[') or '<top>'}: {why}"


def known_keys(loc: Sequence[str | int]) -> list[str]:
    """The keys the schema allows at ``loc`` (a closed mapping), for an unknown key's message."""
    node: Any = Params
    for part in loc:
        if isinstance(node, type) and issubclass(node, BaseModel):
            node = node.model_fields[str(part)].annotation if str(part) in node.model_fields else None
        elif typing.get_origin(node) in (dict, list):
            node = typing.get_args(node)[-1]
        else:
            return []
        while typing.get_origin(node) in (typing.Union, types.UnionType, typing.Annotated):
            node = next((a for a in typing.get_args(node) if a is not type(None)), None)
    return list(node.model_fields) if isinstance(node, type) and issubclass(node, BaseModel) else []


def section(params: Mapping[str, Any], dotted: str, source: Path = PARAMS_FILE) -> Any:
    """``params["a"]["b"]`` for ``"a.b"``, with a clear error naming the missing key."""
    node: Any = params
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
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
