"""Reading YAML (every YAML file the project reads) and the composed ``params.yaml``, and running stage
entry points with clean error reporting."""

from __future__ import annotations

import io
import math
import re
import sys
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from pydantic import BaseModel, ValidationError

from potential_field.errors import InputError, PipelineError
from potential_field.interpolations import check_interpolations
from potential_field.params_schema import Params
from potential_field.paths import read_text

PARAMS_FILE = Path("params.yaml")
MAX_YAML_NODES = 100_000
"""The most nodes a YAML document may hold with its aliases expanded: 92 times the composed params.yaml
(1,084). Anchors and aliases let a few lines stand for exponentially many values (the "billion laughs":
nine lines, each listing the one above ten times, are 10^9 strings), which OmegaConf, pydantic or any
loop over the values would then walk for ever; the document is composed and counted first."""
LINE_BREAKS = {"\x85": "U+0085 (next line)", "\u2028": "U+2028 (line separator)", "\u2029": "U+2029 (paragraph separator)"}
"""The characters PyYAML (YAML 1.1) ends a line at besides "\n" and "\r", where editors and ``wc -l`` do not (nor
YAML 1.2): inside a comment, PyYAML would read the rest of the line as YAML, and count the lines after it apart."""


class _TooManyNodes(yaml.YAMLError):
    """Composing stopped at `MAX_YAML_NODES` nodes."""


class _RepeatedKey(yaml.YAMLError):
    """A mapping gives ``key`` twice: first at ``first``, again at ``again`` (PyYAML would keep the last)."""

    def __init__(self, key: str, first: yaml.Mark, again: yaml.Mark) -> None:
        super().__init__(key)
        self.key, self.first, self.again = key, first, again


class _CountingLoader(yaml.SafeLoader):
    """PyYAML's safe loader that stops composing after `MAX_YAML_NODES` nodes (an alias counts once),
    so a long document costs bounded time too, and refuses an explicit tag (``!!python/object``, ``!foo``:
    the project's files hold plain values) and a key given twice in one mapping."""

    composed = 0

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node:
        self.composed += 1
        if self.composed > MAX_YAML_NODES:
            raise _TooManyNodes()
        event = self.peek_event()
        if getattr(event, "tag", None) is not None:  # an alias has no tag; an untagged value's is resolved later
            tag = re.sub(r"^tag:yaml\.org,2002:", "!!", event.tag)
            raise yaml.composer.ComposerError(None, None, f"a YAML tag ({tag}): project YAML files hold plain values, no tags", event.start_mark)
        return super().compose_node(parent, index)

    def compose_mapping_node(self, anchor: str | None) -> yaml.MappingNode:
        node = super().compose_mapping_node(anchor)
        first: dict[tuple[str, str], yaml.Node] = {}
        for key, _ in node.value:
            if isinstance(key, yaml.ScalarNode) and first.setdefault((key.tag, key.value), key) is not key:
                raise _RepeatedKey(key.value, first[(key.tag, key.value)].start_mark, key.start_mark)
        return node


_TOO_MANY_NODES = f"has more than {MAX_YAML_NODES} YAML nodes with its aliases expanded (potential_field.config.MAX_YAML_NODES)"


@dataclass(frozen=True)
class YamlText:
    """A YAML document: its text and its composed root node (None for an empty document), whose nodes,
    with every alias expanded, number at most `MAX_YAML_NODES`."""

    source: str
    text: str
    root: yaml.Node | None

    def line(self, index: int) -> int:
        """The 1-based line of the character at ``index``, counted on "\\n" only, as editors and ``wc -l``
        count them (PyYAML's marks also end a line at "\\r", "\\x85", "\\u2028" and "\\u2029")."""
        return self.text.count("\n", 0, index) + 1

    def error(self, exc: yaml.YAMLError) -> InputError:
        """PyYAML's error as ``<source>:<line>: <why>``."""
        if isinstance(exc, yaml.MarkedYAMLError):
            mark = exc.problem_mark or exc.context_mark
            return InputError(self.source, _yaml_reason(exc), None if mark is None else self.line(mark.index))
        if isinstance(exc, yaml.reader.ReaderError):  # a character YAML does not allow (a control character)
            return InputError(self.source, f"unacceptable character #x{exc.character:04x} ({exc.reason})", self.line(exc.position))
        return InputError(self.source, f"not valid YAML: {exc}")

    def value(self, node: yaml.Node | None = None) -> Any:
        """The Python value of ``node`` (default: the whole document), as ``yaml.safe_load`` builds it."""
        node = self.root if node is None else node
        return None if node is None else yaml.SafeLoader("").construct_document(node)

    def entries(self, node: yaml.MappingNode) -> list[tuple[Any, yaml.Node]]:
        """A mapping's (key, value node) pairs, its merge keys (``<<: *anchor``) applied."""
        loader = yaml.SafeLoader("")
        loader.flatten_mapping(node)
        return [(loader.construct_object(key, deep=True), value) for key, value in node.value]


def parse_yaml(text: str, source: str | Path) -> YamlText:
    """``text`` composed as YAML (``source`` names it in errors), refused when it holds more than
    `MAX_YAML_NODES` nodes with its aliases expanded, an alias inside the node it names, a tag, a key
    given twice in one mapping, or one of the `LINE_BREAKS` (every line named is counted on "\n"). Every
    YAML file the project reads comes through here (`read_yaml`)."""
    document = YamlText(str(source), text, None)
    if found := re.search(f"[{''.join(LINE_BREAKS)}]", text):
        raise InputError(source, f"a {LINE_BREAKS[found.group()]}, which PyYAML reads as a line end (the rest of a comment as YAML) and "
                                 "editors do not; remove it, or write it escaped in a double-quoted string", document.line(found.start()))  # fmt: skip
    try:
        root = _compose(text)
    except _TooManyNodes:
        raise InputError(source, _TOO_MANY_NODES) from None
    except _RepeatedKey as exc:
        raise InputError(source, f"key {exc.key!r} is given twice in one mapping (first on line {document.line(exc.first.index)})",
                         document.line(exc.again.index)) from None  # fmt: skip
    except RecursionError:
        raise InputError(source, "nested too deeply to read") from None
    except yaml.YAMLError as exc:
        raise document.error(exc) from None
    document = YamlText(str(source), text, root)
    if root is not None:
        _check_expansion(document, root)
    return document


def _compose(text: str) -> yaml.Node | None:
    """The root node of ``text`` through `_CountingLoader` (whose reader already refuses characters YAML
    does not allow)."""
    loader = _CountingLoader(text)
    try:
        return loader.get_single_node()
    finally:
        loader.dispose()


def read_yaml(path: Path, missing: str = "file is missing") -> YamlText:
    """The YAML file ``path`` (`read_text`: a readable UTF-8 file, `parse_yaml`)."""
    return parse_yaml(read_text(path, missing), path)


def is_finite_number(value: object) -> bool:
    """A YAML value that is a finite int or float; a boolean is not a number (YAML's ``true`` would read as 1)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an integer beyond float
        return False


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    return list(node.value) if isinstance(node, yaml.SequenceNode) else []


def _check_expansion(document: YamlText, root: yaml.Node) -> None:
    """Count the nodes of ``root`` with every alias expanded (an alias is the anchored node itself, so a
    shared node is counted once per place it stands, each node's count computed once); stop at the first
    node past `MAX_YAML_NODES`, or at an alias inside the node it names (a document without end)."""
    expanded: dict[int, int] = {}
    started: set[int] = set()  # the nodes on the path from the root to the one being counted
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_counted = stack.pop()
        if children_counted:
            started.discard(id(node))
            expanded[id(node)] = 1 + sum(expanded[id(child)] for child in _children(node))
            if expanded[id(node)] > MAX_YAML_NODES:
                raise InputError(document.source, _TOO_MANY_NODES, document.line(node.start_mark.index))
        elif id(node) not in expanded:
            if id(node) in started:
                raise InputError(document.source, "an alias names a node that contains it (the document would never end)",
                                 document.line(node.start_mark.index))  # fmt: skip
            started.add(id(node))
            stack.append((node, True))
            stack.extend((child, False) for child in _children(node))


def load_params(path: Path = PARAMS_FILE) -> dict[str, Any]:
    """The composed configuration (``dvc exp run`` writes it from ``conf/``), checked against the schema.

    A YAML error is ``<path>:<line>: <why>``; an unresolvable interpolation or a value outside the
    schema (`potential_field.params_schema`) is ``<path>: <key>: <why>``. The values are returned as
    the file holds them (the strict schema accepts no value it would have to convert).
    """
    params = read_params(path, "params file is missing (run `dvc exp run` or copy it from git)")
    validate_params(params, path)
    return params


def read_params(path: Path, missing: str = "file is missing") -> dict[str, Any]:
    """``path`` parsed as YAML (`read_yaml`), its interpolations resolved, as plain containers."""
    document = read_yaml(path, missing)
    try:
        config = OmegaConf.load(io.StringIO(document.text)) if isinstance(document.root, yaml.MappingNode) else None
        if not isinstance(config, DictConfig) or not config:
            raise InputError(path, "params file must be a non-empty mapping")
        check_interpolations(config, path, MAX_YAML_NODES, "")  # resolving a bomb of interpolations would never end
        return OmegaConf.to_container(config, resolve=True)  # type: ignore[return-value]
    except yaml.YAMLError as exc:
        raise document.error(exc) from None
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
