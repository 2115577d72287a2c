"""YAML from untrusted files, with limits: size, nesting, alias expansion, duplicate keys.

PyYAML's safe loader refuses tags that build Python objects, but it expands
aliases without limit (a 1 KB "billion laughs" file grows past 1 GB), recurses
once per nesting level (deep nesting ends in RecursionError), takes anything
in size, and lets a repeated key silently replace the first (a second
``waypoints:`` drops the first list). :func:`load_yaml` composes the document
once, checks it, and constructs it from the checked node graph:

- at most ``MAX_BYTES`` of text (a mission is a few KB; the largest example is 3 KB);
- at most ``MAX_DEPTH`` levels of nesting (missions use 4);
- at most ``MAX_VALUES`` values once every alias is expanded, and no alias
  that refers to its own ancestor;
- no key twice in one mapping (both lines are named).

Every refusal is a :class:`MissionError` with the line where it applies.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from .errors import MissionError, Problem

MAX_BYTES = 1_000_000
MAX_DEPTH = 32
MAX_VALUES = 200_000
# libyaml's parser where PyYAML was built with it (about 20x faster on a city of buildings;
# the same nodes, with the same line marks), else PyYAML's own
LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Loader(LOADER):  # type: ignore[misc, valid-type]
    """The safe loader with its implicit tags remembered per scalar: a city repeats the same
    keys and numbers thousands of times, and PyYAML matches each one's regular expressions
    again (the composer asks the Python resolver once per scalar)."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._tags: dict[tuple[str, Any], str] = {}

    def resolve(self, kind, value, implicit):
        if kind is not yaml.ScalarNode:
            return super().resolve(kind, value, implicit)
        key = (value, implicit)
        tag = self._tags.get(key)
        if tag is None:
            tag = self._tags[key] = super().resolve(kind, value, implicit)
        return tag

_OPEN = (yaml.BlockMappingStartToken, yaml.BlockSequenceStartToken,
         yaml.FlowMappingStartToken, yaml.FlowSequenceStartToken)
_CLOSE = (yaml.BlockEndToken, yaml.FlowMappingEndToken, yaml.FlowSequenceEndToken)


def load_yaml(text: str, file: Path | str | None = None) -> tuple[Any, yaml.Node | None]:
    """(data, root node) of one YAML document, within the limits above."""
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > MAX_BYTES:
        _fail(file, f"the file is {size:,} bytes; at most {MAX_BYTES:,} are read", None)
    try:
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            if node is not None and _check_tree(node, file):
                _check_expansion(node, file)
            data = _construct(loader, node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = " ".join(s for s in (exc.context, exc.problem) if s)
        if "nesting depth" in what:          # libyaml's own limit, met before ours
            _fail(file, f"nesting deeper than {MAX_DEPTH} levels", mark.line + 1 if mark else None)
        _fail(file, f"YAML syntax error: {what}", mark.line + 1 if mark else None)
    except yaml.YAMLError as exc:
        _fail(file, f"YAML error: {exc}", None)
    except RecursionError:                   # PyYAML's own composer, without libyaml
        _fail(file, f"nesting deeper than {MAX_DEPTH} levels", None)
    return data, node


_TAG = "tag:yaml.org,2002:"
_STR, _INT, _FLOAT, _MAP, _SEQ = (_TAG + t for t in ("str", "int", "float", "map", "seq"))
_OTHER_SCALARS = {_TAG + "bool", _TAG + "null", _INT, _FLOAT}
_PLAIN_INT = re.compile(r"[-+]?(?:0|[1-9][0-9]*)\Z")
_PLAIN_FLOAT = re.compile(r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?\Z")


class _NotPlain(Exception):
    """A node the direct construction leaves to PyYAML's (a merge key, a timestamp, ...)."""


def _construct(loader: Any, root: yaml.Node) -> Any:
    """The document's data from its checked node graph: strings, plain decimal numbers,
    mappings and lists built directly (the same values PyYAML's safe constructor gives;
    other scalars through its own rules), anything else (merge keys, timestamps, sets,
    binary) by PyYAML's constructor. Depth is bounded by :data:`MAX_DEPTH` already."""
    try:
        return _plain(loader, root, {})
    except _NotPlain:
        return loader.construct_document(root)


def _plain(loader: Any, node: yaml.Node, memo: dict[int, Any]) -> Any:
    key = id(node)
    if key in memo:                       # an alias: the same object, as PyYAML gives
        return memo[key]
    tag = node.tag
    out: Any
    if isinstance(node, yaml.ScalarNode):
        v = node.value
        if tag == _STR:
            out = v
        elif tag == _INT and _PLAIN_INT.match(v):
            out = int(v)
        elif tag == _FLOAT and _PLAIN_FLOAT.match(v):
            out = float(v)
        elif tag in _OTHER_SCALARS:
            out = loader.construct_object(node)
        else:
            raise _NotPlain
    elif isinstance(node, yaml.SequenceNode) and tag == _SEQ:
        out = memo[key] = []
        out.extend(_plain(loader, c, memo) for c in node.value)
    elif isinstance(node, yaml.MappingNode) and tag == _MAP:
        out = memo[key] = {}
        for k, v in node.value:
            if not isinstance(k, yaml.ScalarNode) or k.tag == _TAG + "merge":
                raise _NotPlain
            out[_plain(loader, k, memo)] = _plain(loader, v, memo)
    else:
        raise _NotPlain
    memo[key] = out
    return out


def _fail(file: Path | str | None, message: str, line: int | None) -> None:
    raise MissionError(file, [Problem("", message, line)]) from None


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _check_expansion(root: yaml.Node, file: Path | str | None) -> None:
    """Count the values of the fully expanded document without expanding it (post-order DFS)."""
    size: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            active.discard(key)
            size[key] = 1 + sum(size[id(c)] for c in _children(node))
            if size[key] > MAX_VALUES:
                _fail(file, f"the document expands to more than {MAX_VALUES:,} values "
                      "(YAML aliases repeat what they refer to)", node.start_mark.line + 1)
            continue
        if key in size:
            continue
        active.add(key)
        stack.append((node, True))
        for child in _children(node):
            if id(child) in active:
                _fail(file, "an alias refers to the item that contains it (a recursive "
                      "structure)", child.start_mark.line + 1)
            if id(child) not in size:
                stack.append((child, False))


def _check_tree(root: yaml.Node, file: Path | str | None) -> bool:
    """One walk over the node graph: nesting depth, duplicate keys and, without aliases, the
    number of values. True when a node is reached twice (aliases): the expansion is then
    counted by :func:`_check_expansion`."""
    seen: set[int] = set()
    aliased, count = False, 0
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        if id(node) in seen:
            aliased = True
            continue
        seen.add(id(node))
        count += 1
        if count > MAX_VALUES and not aliased:
            _fail(file, f"the document holds more than {MAX_VALUES:,} values", node.start_mark.line + 1)
        if isinstance(node, yaml.ScalarNode):
            continue
        if depth > MAX_DEPTH:
            _fail(file, f"nesting deeper than {MAX_DEPTH} levels", node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            _check_keys(node, file)
        stack.extend((c, depth + 1) for c in _children(node))
    return aliased


def _check_keys(node: yaml.MappingNode, file: Path | str | None) -> None:
    first: dict[tuple[str, str], int] = {}
    for k, _ in node.value:
        if not isinstance(k, yaml.ScalarNode) or k.tag == "tag:yaml.org,2002:merge":
            continue
        ident = (k.tag, k.value)
        if ident in first:
            _fail(file, f"duplicate key {k.value!r} (first on line {first[ident]}); "
                  "a second one would silently replace the first", k.start_mark.line + 1)
        first[ident] = k.start_mark.line + 1
