"""docs/configuration.md, generated from the schema (`potential_field.params_schema`) and conf/'s defaults.

    python -m potential_field.params_docs > docs/configuration.md

Every key of ``params.yaml`` gets a row: its type, its range (from the schema's constraints), its
default (conf/ composed with its default choices) and its description (``params_descriptions.yaml``,
by schema class and field: kept out of the schema's code, so editing one reruns no stage). Rules that
tie keys together are the docstrings of the schema's validators. A test fails when the committed file
differs from what this writes.
"""

from __future__ import annotations

import inspect
import sys
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import annotated_types as at
import yaml
from omegaconf import OmegaConf
from pydantic import BaseModel, StringConstraints
from pydantic.fields import FieldInfo

from potential_field.config import read_yaml
from potential_field.params_schema import Data, DatasetKey, GenericData, Params, PerDataset

CONF_DIR = Path("conf")  # run from the repository root, as every stage is
DESCRIPTIONS_FILE = Path(__file__).with_name("params_descriptions.yaml")
PLACEHOLDER = "<name>"


def conf_defaults(conf_dir: Path = CONF_DIR) -> dict[str, Any]:
    """``conf/`` composed with its default choices (what ``dvc exp run`` starts from)."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(conf_dir.resolve()), version_base=None):
        return OmegaConf.to_container(compose(config_name="config"), resolve=True)  # type: ignore[return-value]


@dataclass(frozen=True)
class Row:
    """One documented key: its dotted path (``<name>`` for a key of an open map), its field and its text."""

    path: tuple[str, ...]
    info: FieldInfo
    annotation: Any
    description: str


def descriptions(path: Path | None = None) -> dict[str, dict[str, str]]:
    """Schema class name -> field name -> the field's description (``DESCRIPTIONS_FILE`` by default)."""
    return read_yaml(path or DESCRIPTIONS_FILE).value()


def description_of(model: type[BaseModel], field: str, texts: dict[str, dict[str, str]]) -> str:
    """The description of ``model``'s ``field``, from the class that defines it (base classes too)."""
    return next((texts[c.__name__][field] for c in model.__mro__ if field in texts.get(c.__name__, {})), "")


def _strip(annotation: Any) -> tuple[Any, list[Any]]:
    """``annotation`` without Optional and Annotated, and the constraints Annotated carried."""
    metadata: list[Any] = []
    while True:
        origin = typing.get_origin(annotation)
        if origin is typing.Annotated:
            annotation, *extra = typing.get_args(annotation)
            metadata += extra
        elif origin in (typing.Union, types.UnionType):
            annotation = next(a for a in typing.get_args(annotation) if a is not type(None))
        else:
            return annotation, metadata


def _is_model(annotation: Any) -> bool:
    return inspect.isclass(annotation) and issubclass(annotation, BaseModel)


def rows(model: type[BaseModel] = Params, prefix: tuple[str, ...] = (), texts: dict[str, dict[str, str]] | None = None) -> Iterator[Row]:
    """Every field of ``model`` and of the models below it, depth first, in schema order."""
    texts = descriptions() if texts is None else texts
    for name, info in model.model_fields.items():
        annotation, _ = _strip(info.annotation)
        path = (*prefix, name)
        if per_dataset(annotation):
            yield from rows(per_dataset(annotation), (*path, "<dataset>"), texts)  # type: ignore[arg-type]
        elif _is_model(annotation):
            yield from rows(annotation, path, texts)
            if annotation is Data:  # every other key of data is a generic dataset
                yield from rows(GenericData, (*path, "<dataset>"), texts)
        elif typing.get_origin(annotation) is dict and _is_model(_strip(typing.get_args(annotation)[1])[0]):
            key, value = typing.get_args(annotation)
            yield Row(path, info, annotation, description_of(model, name, texts))
            yield from rows(_strip(value)[0], (*path, _placeholder(key)), texts)
        else:
            yield Row(path, info, annotation, description_of(model, name, texts))


def per_dataset(annotation: Any) -> type[BaseModel] | None:
    """``T`` of a ``PerDataset[T]`` annotation (the same settings per dataset), else None."""
    if _is_model(annotation) and issubclass(annotation, PerDataset):
        return annotation.__pydantic_generic_metadata__["args"][0]
    return None


def _placeholder(key: Any) -> str:
    return "<dataset>" if any(isinstance(m, DatasetKey) for m in _strip(key)[1]) else PLACEHOLDER


def type_text(annotation: Any) -> str:
    """The type of a field in words."""
    annotation, metadata = _strip(annotation)
    origin = typing.get_origin(annotation)
    if origin is Literal:
        return "one of " + ", ".join(f"`{choice}`" for choice in typing.get_args(annotation))
    if origin is list:
        return f"list of {_plural(type_text(typing.get_args(annotation)[0]))}"
    if origin is dict:
        key, value = typing.get_args(annotation)
        value_text = "mapping" if _is_model(_strip(value)[0]) else type_text(value)
        return f"mapping {type_text(key)} → {value_text}"
    if any(isinstance(m, StringConstraints) and m.pattern for m in metadata):
        return "name"
    return {int: "integer", float: "number", bool: "boolean", str: "string"}.get(annotation, getattr(annotation, "__name__", str(annotation)))


def _plural(text: str) -> str:
    return text if text.startswith(("one of", "list", "mapping")) else text + "s"


def range_text(row: Row) -> str:
    """The constraints of a field (and of a list's items) in words."""
    parts = _bounds([*row.info.metadata, *_strip(row.annotation)[1]])
    annotation = _strip(row.annotation)[0]
    if typing.get_origin(annotation) is list:
        item = _bounds(_strip(typing.get_args(annotation)[0])[1])
        parts += [f"items {p}" for p in item]
    return ", ".join(parts)


def _bounds(metadata: list[Any]) -> list[str]:
    symbols = {at.Gt: ("gt", ">"), at.Ge: ("ge", "≥"), at.Lt: ("lt", "<"), at.Le: ("le", "≤")}
    parts = []
    for item in metadata:
        if isinstance(item, FieldInfo):  # Annotated[int, Field(ge=1)]
            parts += _bounds(item.metadata)
        elif type(item) in symbols:
            attribute, symbol = symbols[type(item)]
            parts.append(f"{symbol} {getattr(item, attribute):g}")
        elif isinstance(item, at.MinLen):
            parts.append(f"at least {item.min_length} item{'s' if item.min_length > 1 else ''}" if item.min_length else "")
        elif isinstance(item, StringConstraints):
            if item.pattern:
                parts.append("letters, digits, `_`, `-`; starts with a letter or digit")
            elif item.min_length:
                parts.append("non-empty")
    return [p for p in parts if p]


def default_text(path: tuple[str, ...], defaults: dict[str, Any], info: FieldInfo) -> str:
    """conf/'s default at ``path``: one value, or one per key where the path crosses a ``<dataset>``."""
    values = dict(_values_at(path, defaults, ()))
    if not values:
        return "" if info.is_required() or info.default is None else f"{_inline(info.default)} (schema)"
    distinct = {_inline(v) for v in values.values()}
    if len(distinct) == 1 and (len(values) > 1 or next(iter(values)) == ()):
        return distinct.pop()
    text = "<br>".join(f"{'.'.join(where)}: {_inline(v)}" for where, v in values.items())
    return text if info.is_required() or info.default is None else f"{text}<br>others: {_inline(info.default)}"


def _values_at(path: tuple[str, ...], node: Any, where: tuple[str, ...]) -> Iterator[tuple[tuple[str, ...], Any]]:
    if not path:
        yield where, node
        return
    head, *rest = path
    if not isinstance(node, dict):
        return
    if head == "<dataset>":
        for key, value in node.items():
            yield from _values_at(tuple(rest), value, (*where, key))
    elif head != PLACEHOLDER and head in node:
        yield from _values_at(tuple(rest), node[head], where)


def _inline(value: Any) -> str:
    if isinstance(value, BaseModel):
        value = value.model_dump()
    if isinstance(value, dict):
        return f"`{{{', '.join(value)}}}`" if value else "`{}`"
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip().removesuffix("...").strip()
    return f"`{text}`"


def _rules(model: type[BaseModel], seen: set[type]) -> Iterator[str]:
    """The docstrings of the validators of ``model`` and of the models below it."""
    if model in seen:
        return
    seen.add(model)
    for decorator in model.__pydantic_decorators__.model_validators.values():
        if decorator.func.__doc__:
            yield " ".join(decorator.func.__doc__.split())
    below = [_strip(info.annotation)[0] for info in model.model_fields.values()] + ([GenericData] if model is Data else [])
    for annotation in below:
        for candidate in (annotation, *typing.get_args(annotation)):
            if _is_model(_strip(candidate)[0]):
                yield from _rules(_strip(candidate)[0], seen)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render(defaults: dict[str, Any]) -> str:
    """The whole of docs/configuration.md."""
    out = [
        "# Configuration",
        "",
        "<!-- Generated by `python -m potential_field.params_docs > docs/configuration.md` from",
        "     src/potential_field/params_schema.py, src/potential_field/params_descriptions.yaml and conf/;",
        "     edit those, not this file. -->",
        "",
        "`conf/` composes into `params.yaml` (`make params`, `dvc exp run`). Every stage and `make params` check it",
        "against the schema in `src/potential_field/params_schema.py` before any work: a value of the wrong type, out",
        "of its range, or a key the schema does not know stops with `error: params.yaml: <key>: <why>` (from `make",
        "params`: `error: conf: <key>: <why>`), exit code 2. Types are strict: `\"10\"` is not a number, `10.0` not an",
        "integer, `1` not a boolean; `inf` and `nan` are never accepted. `<dataset>` is a key of `data`: the",
        "built-in `eth_ucy`, `sdd_trajnet`, `sdd_raw`, or a generic dataset of your own (`data.<dataset>` rows with",
        "`format`: `conf/data/<name>.yaml`); `<name>` is a key of an open map. Defaults are conf/'s default composition.",
        "",
    ]
    seen: set[type] = set()
    all_rows = list(rows())
    for section, info in Params.model_fields.items():
        annotation = _strip(info.annotation)[0]
        model = annotation if _is_model(annotation) else None
        inner = per_dataset(annotation) or model
        doc = inspect.cleandoc(inner.__doc__ or "") if inner else description_of(Params, section, descriptions())
        out += [f"## `{section}`", "", " ".join(doc.split()) if doc else "", ""]
        out += ["| key | type | range | default | description |", "|---|---|---|---|---|"]
        for row in (row for row in all_rows if row.path[0] == section):
            out.append(
                "| " + " | ".join(_cell(c) for c in (
                    f"`{'.'.join(row.path)}`", type_text(row.annotation), range_text(row),
                    default_text(row.path, defaults, row.info), row.description,
                )) + " |"
            )  # fmt: skip
        rules = list(_rules(inner, seen)) if inner else []
        if rules:
            out += ["", "Rules across keys:", ""] + [f"- {rule}" for rule in rules]
        out.append("")
    rules = [" ".join(d.func.__doc__.split()) for d in Params.__pydantic_decorators__.model_validators.values() if d.func.__doc__]
    out += ["## Rules across sections", ""] + [f"- {rule}" for rule in rules] + [""]
    return "\n".join(line for line in out).replace("\n\n\n", "\n\n")


def main() -> None:
    sys.stdout.write(render(conf_defaults()))


if __name__ == "__main__":
    main()
