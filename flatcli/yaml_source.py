"""Model files as located YAML: the text is *composed* (not constructed) with PyYAML's safe
loader, so every value keeps its line and column; plain values are built from the nodes here.
Aliases, anchors and non-standard tags are refused outright: they are the usual vehicles of YAML
bombs and object-construction exploits, and a model file never needs them.  Sizes are bounded
(``MAX_FILE_SIZE``, ``MAX_YAML_NODES``, ``MAX_YAML_DEPTH``).  Every problem is a located
:class:`~flatcli.model.ModelError`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Dict, Mapping, Optional, Tuple, Union

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import Resolver
from yaml.scanner import Scanner

try:
    from yaml.cyaml import CParser
except ImportError:  # pragma: no cover - PyYAML built without libyaml
    CParser = None

from flatcli.model import Location, ModelError

MAX_FILE_SIZE = 1_000_000          # bytes
MAX_YAML_NODES = 10_000            # scalars, lists and mappings in one file
MAX_YAML_DEPTH = 50                # nesting of lists and mappings
_YAML_TAG = "tag:yaml.org,2002:"
_SCALAR_TAGS = {_YAML_TAG + t for t in ("str", "int", "float", "bool", "null", "timestamp")}
_SEQ_TAG = _YAML_TAG + "seq"
_MAP_TAG = _YAML_TAG + "map"


# -- located YAML values ---------------------------------------------------------

@dataclass(frozen=True)
class Scalar:
    """A YAML scalar: its Python value and where it is.

    ``expr_loc`` is the location of the first character of the *value* (inside
    the quotes); ``exact`` says whether the value appears verbatim in the file,
    so that column offsets inside an expression are meaningful.
    """
    value: object
    loc: Location
    expr_loc: Location
    exact: bool


@dataclass(frozen=True)
class Seq:
    """A located YAML sequence."""
    items: Tuple["Node", ...]
    loc: Location


@dataclass(frozen=True)
class Map:
    """A located YAML mapping: key -> (key node, value node) in file order."""
    entries: Mapping[str, Tuple[Scalar, "Node"]]    # key -> (key node, value node), file order
    loc: Location


Node = Union[Scalar, Seq, Map]


def type_name(node: Node) -> str:
    """Human name of the type of a located value, for error messages."""
    if isinstance(node, Seq):
        return "a list"
    if isinstance(node, Map):
        return "a mapping"
    value = node.value
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    return "a string"


def _show_tag(tag: str) -> str:
    return "!!" + tag[len(_YAML_TAG):] if tag.startswith(_YAML_TAG) else tag


class _StrictComposer(Composer):
    """Composer that refuses anchors and aliases and bounds the size of the tree.

    Refusing anchors while composing (before any node is shared) is what makes
    "billion laughs" documents harmless; the node and depth budgets keep any
    1 MB document fast to compose.
    """

    def init_strict(self, path: str) -> None:
        """Initialize the composer for the file ``path`` with the node and depth counters at zero."""
        Composer.__init__(self)
        self.model_path = path
        self.node_count = 0
        self.depth = 0

    def compose_node(self, parent, index):
        """Compose a node, refusing aliases and anchors, more than MAX_YAML_NODES values and nesting past
        MAX_YAML_DEPTH.
        """
        event = self.peek_event()
        where = mark_location(self.model_path, event.start_mark)
        if isinstance(event, yaml.AliasEvent):
            raise ModelError(f"YAML aliases are not allowed (found alias *{event.anchor})", where)
        anchor = getattr(event, "anchor", None)
        if anchor is not None:
            raise ModelError(f"YAML aliases are not allowed (found anchor &{anchor})", where)
        self.node_count += 1
        if self.node_count > MAX_YAML_NODES:
            raise ModelError(f"YAML document too large (more than {MAX_YAML_NODES} values)",
                             where)
        if self.depth >= MAX_YAML_DEPTH:
            raise ModelError(f"YAML nested too deeply (limit {MAX_YAML_DEPTH})", where)
        self.depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


class _StrictResolver(Resolver):
    """The safe resolver, also reading ``1e5`` (no dot) as a float."""


_StrictResolver.add_implicit_resolver(
    _YAML_TAG + "float", re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"), list("-+0123456789"))


class PyStrictLoader(_StrictComposer, Reader, Scanner, Parser, _StrictResolver):
    """Pure-Python event parser (used when PyYAML has no libyaml)."""

    def __init__(self, stream: str, path: str):
        Reader.__init__(self, stream)
        Scanner.__init__(self)
        Parser.__init__(self)
        _StrictResolver.__init__(self)
        self.init_strict(path)


if CParser is not None:
    class _CStrictLoader(_StrictComposer, CParser, _StrictResolver):
        """libyaml event parser (fast), with the composition done by _StrictComposer."""

        def __init__(self, stream: str, path: str):
            CParser.__init__(self, stream)
            _StrictResolver.__init__(self)
            self.init_strict(path)

    StrictLoader = _CStrictLoader
else:  # pragma: no cover - depends on how PyYAML was built
    StrictLoader = PyStrictLoader


_CONSTRUCTOR = SafeConstructor()


def mark_location(path: str, mark) -> Location:
    """The 1-based Location of a YAML mark (line 1, column 1 without one)."""
    if mark is None:
        return Location(path, 1, 1)
    return Location(path, mark.line + 1, mark.column + 1)


def offset_location(path: str, text: str, index: int) -> Location:
    """Location of character ``index`` of ``text``."""
    index = max(0, min(index, len(text)))
    line = text.count("\n", 0, index)
    col = index - (text.rfind("\n", 0, index) + 1)
    return Location(path, line + 1, col + 1)


class Builder:
    """Turns composed YAML nodes into located values (Scalar, Seq, Map)."""

    def __init__(self, path: str, text: str):
        self.path = path
        self.text = text

    def loc(self, node: yaml.Node) -> Location:
        """The location of ``node``'s start."""
        return mark_location(self.path, node.start_mark)

    def build(self, node: yaml.Node) -> Node:
        """Located value of ``node`` (recursion depth is that of the YAML nesting)."""
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node)
        if isinstance(node, yaml.SequenceNode):
            self.check_tag(node, _SEQ_TAG)
            return Seq(tuple(self.build(item) for item in node.value), self.loc(node))
        if isinstance(node, yaml.MappingNode):
            self.check_tag(node, _MAP_TAG)
            return self.mapping(node)
        raise ModelError("unsupported YAML node", self.loc(node))  # pragma: no cover

    def check_tag(self, node: yaml.Node, expected: str) -> None:
        """ModelError unless ``node`` has the tag ``expected``."""
        if node.tag != expected:
            raise ModelError(f"unsupported YAML tag '{_show_tag(node.tag)}'", self.loc(node))

    def scalar(self, node: yaml.ScalarNode) -> Scalar:
        """A located scalar of a supported tag, its value constructed safely, with the location of its
        expression text.
        """
        if node.tag not in _SCALAR_TAGS:
            raise ModelError(f"unsupported YAML tag '{_show_tag(node.tag)}'", self.loc(node))
        kind = node.tag[len(_YAML_TAG):]
        if kind in ("str", "timestamp"):
            value: object = node.value
        else:
            try:
                value = getattr(_CONSTRUCTOR, "construct_yaml_" + kind)(node)
            except (ValueError, TypeError, ArithmeticError, yaml.YAMLError):
                raise ModelError(f"invalid {kind} value {node.value!r}", self.loc(node)) from None
        expr_loc, exact = self.value_location(node)
        return Scalar(value, self.loc(node), expr_loc, exact)

    def value_location(self, node: yaml.ScalarNode) -> Tuple[Location, bool]:
        """Where the scalar's value starts, and whether it is verbatim in the file."""
        start, end = node.start_mark, node.end_mark
        loc = mark_location(self.path, start)
        style = node.style or None          # libyaml reports plain scalars as ''
        if start.line != end.line or style not in (None, "'", '"'):
            return loc, False
        raw = self.text[start.index:end.index]
        if style is None:
            return loc, raw == node.value
        quote = node.style
        inner = Location(self.path, loc.line, loc.col + 1)
        return inner, raw == quote + node.value + quote

    def mapping(self, node: yaml.MappingNode) -> Map:
        """A located mapping (keys plain strings, no duplicates)."""
        entries: Dict[str, Tuple[Scalar, Node]] = {}
        for key_node, value_node in node.value:
            key = self.key(key_node)
            if key.value in entries:
                first = entries[key.value][0].loc
                raise ModelError(f"duplicate key '{key.value}' (first at line {first.line})",
                                 key.loc)
            entries[key.value] = (key, self.build(value_node))
        return Map(entries, self.loc(node))

    def key(self, node: yaml.Node) -> Scalar:
        """A mapping key: a plain string scalar."""
        if not isinstance(node, yaml.ScalarNode):
            raise ModelError("mapping keys must be plain names", self.loc(node))
        key = self.scalar(node)
        if not isinstance(key.value, str):
            raise ModelError(f"mapping key must be a string, got {type_name(key)} "
                             f"({node.value!r}; quote it)", key.loc)
        return key


# -- reading the file ------------------------------------------------------------

def read_source(path: str) -> Tuple[bytes, str]:
    """Raw bytes and decoded text of ``path`` (size-limited, UTF-8)."""
    start = Location(path, 1, 1)
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_SIZE + 1)
    except IsADirectoryError:
        raise ModelError("is a directory, not a model file", start) from None
    except FileNotFoundError:
        raise ModelError("no such file", start) from None
    except OSError as exc:
        raise ModelError(f"cannot read file: {exc.strerror or exc}", start) from None
    if len(data) > MAX_FILE_SIZE:
        raise ModelError(f"file too large (limit {MAX_FILE_SIZE} bytes)", start)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        prefix = data[:exc.start].decode("utf-8", errors="replace")
        raise ModelError("file is not valid UTF-8 text",
                         offset_location(path, prefix, len(prefix))) from None
    if text.startswith("\ufeff"):
        text = text[1:]
    return data, text


def compose(path: str, text: str) -> Optional[yaml.Node]:
    """Compose the single YAML document of ``text`` into a node tree."""
    loader = None
    try:
        loader = StrictLoader(text, path)
        return loader.get_single_node()
    except ModelError:
        raise
    except yaml.reader.ReaderError as exc:
        raise ModelError(f"invalid character in YAML: {exc.reason}",
                         offset_location(path, text, exc.position)) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = ", ".join(p for p in (exc.context, exc.problem) if p) or "invalid YAML"
        raise ModelError(f"YAML syntax error: {problem}", mark_location(path, mark)) from None
    except yaml.YAMLError as exc:
        raise ModelError(f"YAML error: {exc}", Location(path, 1, 1)) from None
    except RecursionError:
        raise ModelError("YAML nested too deeply", Location(path, 1, 1)) from None
    finally:
        if loader is not None:
            loader.dispose()


