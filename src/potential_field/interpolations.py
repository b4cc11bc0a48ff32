"""OmegaConf interpolations counted before anything resolves them (``make params`` and every reader of
``params.yaml``).

A few lines of interpolations can stand for exponentially many values: ten lists, each listing the one
above ten times (``l1: ['${l0}', '${l0}', ...]``), are 10^9 values once resolved, and ten strings, each
the one above written ten times (``s1: '${s0}${s0}...'``), are a string of 10^9 characters. OmegaConf
builds them while resolving, for ever. `expanded_nodes` counts them first, in time linear in the
unresolved config, and stops past a limit; then `dereference_every_interpolation` names an interpolation
that cannot be resolved (a cycle, a missing key, an unknown resolver) by its key, which OmegaConf's own
message does not.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import Container, DictConfig, ListConfig, Node
from omegaconf.errors import OmegaConfBaseException
from omegaconf.grammar.gen.OmegaConfGrammarParser import OmegaConfGrammarParser
from omegaconf.grammar_parser import parse

from potential_field.errors import InputError


class TooManyNodes(Exception):
    """The count passed the limit."""


def _children(node: Node) -> list[Node]:
    """A container's own nodes, unresolved (none for a value, None or ``???``)."""
    if isinstance(node, DictConfig) and not (node._is_none() or node._is_missing()):
        return [node._get_node(key) for key in node.keys()]
    if isinstance(node, ListConfig) and not (node._is_none() or node._is_missing()):
        return [node._get_node(index) for index in range(len(node))]
    return []


def _references(tree: object) -> list[str]:
    """The keys of the node interpolations (``${a.b}``, ``${..c}``) in a parsed value, resolver arguments
    included; a key built by an interpolation of its own (``${a.${b}}``) is left out, its inner ones kept."""
    keys: list[str] = []
    stack = [tree]
    while stack:
        context = stack.pop()
        if isinstance(context, OmegaConfGrammarParser.InterpolationNodeContext):
            text = context.getText()[2:-1]
            if "${" not in text:
                keys.append(text)
                continue
        stack.extend(context.getChild(i) for i in range(getattr(context, "getChildCount", lambda: 0)()))
    return keys


def _lookup(node: Node, key: str) -> Node | None:
    """The node ``key`` names from ``node``'s place (absolute, or relative with leading dots), found
    without resolving anything: a container on the way that is itself an interpolation is followed to
    what it names. None where the path leads nowhere."""
    depth = len(key) - len(key.lstrip("."))
    target: Node | None = node._get_root() if depth == 0 else node
    for _ in range(depth):
        target = target._get_parent() if target is not None else None
    for part in [part for part in key.lstrip(".").replace("[", ".").replace("]", "").split(".") if part]:
        target = _followed(target)
        try:
            if isinstance(target, DictConfig) and not target._is_none():
                target = target._get_node(part)
            elif isinstance(target, ListConfig) and not target._is_none() and part.isdigit() and int(part) < len(target):
                target = target._get_node(int(part))
            else:
                return None
        except OmegaConfBaseException:  # a key the struct config does not have
            return None
    return target


def _followed(node: Node | None, hops: int = 1000) -> Node | None:
    """``node``, or where the chain of interpolations that are each one reference (``${a}``) leads."""
    for _ in range(hops):
        if node is None or not node._is_interpolation():
            return node
        value = str(node._value())
        try:
            keys = _references(parse(value))
        except OmegaConfBaseException:
            return None
        if len(keys) != 1 or value != "${" + keys[0] + "}":
            return None
        node = _lookup(node, keys[0])
    return None


def expanded_nodes(config: Container, limit: int) -> int:
    """The number of nodes (containers and values) of ``config`` once every interpolation is replaced by
    what it names; a string's interpolations count the nodes of what they name, as many times as they
    stand in it. Each node's count is kept, so ten references to one list count its nodes ten times but
    walk it once. Raises `TooManyNodes` at the first node whose count passes ``limit``. What it cannot
    follow (a missing key, a cycle, a key built by interpolation) counts one, and is left to OmegaConf."""
    counted: dict[int, tuple[Node, int | None]] = {}  # id -> (the node, kept so its id is not reused; None while counted)

    def count(node: Node) -> int:
        if id(node) in counted:
            return counted[id(node)][1] or 1  # a cycle counts one here; resolving it is an error
        counted[id(node)] = (node, None)
        if node._is_interpolation():
            try:
                keys = _references(parse(node._value()))
            except OmegaConfBaseException:  # a malformed interpolation: OmegaConf names it later
                keys = []
            targets = [target for key in keys if (target := _lookup(node, key)) is not None]
            total = 1 + sum(count(target) for target in targets)
        else:
            total = 1 + sum(count(child) for child in _children(node))
        if total > limit:
            raise TooManyNodes
        counted[id(node)] = (node, total)
        return total

    try:
        return count(config)
    except RecursionError:  # a chain too deep to follow: `dereference_every_interpolation` says so
        return 0


def dereference_every_interpolation(config: Container, source: str | Path) -> None:
    """Resolve what every node interpolation names (its target, not the target's own contents), so
    that one that cannot be resolved is an InputError naming ``source`` and its key."""
    seen: set[int] = set()
    stack: list[Node] = [config]
    while stack:
        node = stack.pop()
        if node._is_interpolation():
            try:
                node = node._dereference_node()
            except OmegaConfBaseException as exc:  # Python's recursion message differs with the stack it is hit at: one line of our own
                deep = isinstance(exc.__cause__, RecursionError) or "RecursionError" in str(exc)
                reason = "interpolations nested too deep to resolve (a chain past Python's recursion limit)" if deep else str(exc).splitlines()[0]
                raise InputError(source, f"{node._get_full_key(None)}: {reason}") from None
        if id(node) not in seen:
            seen.add(id(node))
            stack.extend(reversed(_children(node)))  # in the config's order, as OmegaConf reports the first


def check_interpolations(config: Container, source: str | Path, limit: int, what: str) -> None:
    """``config`` is safe to resolve: at most ``limit`` nodes with its interpolations expanded (else one
    InputError: ``<what> has more than <limit> nodes ...``), and every interpolation names something."""
    try:
        expanded_nodes(config, limit)
    except TooManyNodes:
        raise InputError(source, f"{what}has more than {limit} nodes with its interpolations expanded "
                         "(potential_field.config.MAX_YAML_NODES)") from None  # fmt: skip
    dereference_every_interpolation(config, source)

