"""Read model files (format v1, ``DESIGN.md`` §3) into :class:`flatcli.model.Model`.

The YAML text is *composed* (not constructed) with PyYAML's safe loader, so we
get nodes with line and column marks; plain Python values are then built from
the nodes here, keeping the marks for error messages.  Aliases, anchors and
non-standard tags are refused outright: they are the usual vehicles of YAML
bombs and object-construction exploits, and a model file never needs them.

Every problem is reported as a :class:`~flatcli.model.ModelError` whose
location is ``path:line:col`` (1-based) -- no other exception escapes
:func:`load_model`.
"""
from __future__ import annotations

import hashlib
import keyword
import math
import os
import re
from dataclasses import dataclass, replace
from typing import Dict, List, Mapping, Optional, Sequence, Set, Tuple, Union

import sympy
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

from flatcli.mechanics import read_mechanics
from flatcli.model import (TEST_NAMES, VERDICTS, Candidate, Expect, Location, Model,
                           ModelError, Parameter)
from flatcli.parser import RESERVED_NAMES, is_valid_name, parse_expression

__all__ = ["MODEL_SCHEMA_PATH", "MAX_FILE_SIZE", "MAX_YAML_NODES", "MAX_YAML_DEPTH", "MAX_EXPRESSION_TEXT",
           "FORMAT_VERSION", "load_model", "discover"]

#: JSON Schema (draft 2020-12) of the model format, for editors; shipped as package data.
MODEL_SCHEMA_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "schema",
                                 "model-v1.schema.json")

MAX_FILE_SIZE = 1_000_000          # bytes
MAX_YAML_NODES = 10_000            # scalars, lists and mappings in one file
MAX_YAML_DEPTH = 50                # nesting of lists and mappings
MAX_EXPRESSION_TEXT = 20_000       # characters of all expressions of one file together
FORMAT_VERSION = 1

TOP_KEYS = ("flatcli", "name", "description", "source", "states", "inputs", "equations",
            "variables", "implicit", "parameters", "definitions", "candidates", "sweep",
            "expect", "mechanics")
EXPLICIT_KEYS = ("states", "inputs", "equations")
IMPLICIT_KEYS = ("variables", "implicit")
PARAMETER_KEYS = ("value", "assume")
ASSUMPTIONS = ("positive", "nonzero", "real")
CANDIDATE_KEYS = ("name", "outputs", "unknowns", "prolong")
EXPECT_KEYS = ("flat", "flat_output", "tests", "when")

_MODEL_NAME = re.compile(r"[A-Za-z0-9_.-]+\Z")
_LOOKS_NUMERIC = re.compile(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*\Z")
_YAML_TAG = "tag:yaml.org,2002:"
_SCALAR_TAGS = {_YAML_TAG + t for t in ("str", "int", "float", "bool", "null", "timestamp")}
_SEQ_TAG = _YAML_TAG + "seq"
_MAP_TAG = _YAML_TAG + "map"


# -- located YAML values ---------------------------------------------------------

@dataclass(frozen=True)
class _Scalar:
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
class _Seq:
    items: Tuple["_Node", ...]
    loc: Location


@dataclass(frozen=True)
class _Map:
    entries: Mapping[str, Tuple[_Scalar, "_Node"]]    # key -> (key node, value node), file order
    loc: Location


_Node = Union[_Scalar, _Seq, _Map]


def _type_name(node: _Node) -> str:
    """Human name of the type of a located value, for error messages."""
    if isinstance(node, _Seq):
        return "a list"
    if isinstance(node, _Map):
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
        Composer.__init__(self)
        self.model_path = path
        self.node_count = 0
        self.depth = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        where = _mark_location(self.model_path, event.start_mark)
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


class _PyStrictLoader(_StrictComposer, Reader, Scanner, Parser, _StrictResolver):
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

    _StrictLoader = _CStrictLoader
else:  # pragma: no cover - depends on how PyYAML was built
    _StrictLoader = _PyStrictLoader


_CONSTRUCTOR = SafeConstructor()


def _mark_location(path: str, mark) -> Location:
    if mark is None:
        return Location(path, 1, 1)
    return Location(path, mark.line + 1, mark.column + 1)


def _offset_location(path: str, text: str, index: int) -> Location:
    """Location of character ``index`` of ``text``."""
    index = max(0, min(index, len(text)))
    line = text.count("\n", 0, index)
    col = index - (text.rfind("\n", 0, index) + 1)
    return Location(path, line + 1, col + 1)


class _Builder:
    """Turns composed YAML nodes into located values (_Scalar, _Seq, _Map)."""

    def __init__(self, path: str, text: str):
        self.path = path
        self.text = text

    def loc(self, node: yaml.Node) -> Location:
        return _mark_location(self.path, node.start_mark)

    def build(self, node: yaml.Node) -> _Node:
        """Located value of ``node`` (recursion depth is that of the YAML nesting)."""
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node)
        if isinstance(node, yaml.SequenceNode):
            self.check_tag(node, _SEQ_TAG)
            return _Seq(tuple(self.build(item) for item in node.value), self.loc(node))
        if isinstance(node, yaml.MappingNode):
            self.check_tag(node, _MAP_TAG)
            return self.mapping(node)
        raise ModelError("unsupported YAML node", self.loc(node))  # pragma: no cover

    def check_tag(self, node: yaml.Node, expected: str) -> None:
        if node.tag != expected:
            raise ModelError(f"unsupported YAML tag '{_show_tag(node.tag)}'", self.loc(node))

    def scalar(self, node: yaml.ScalarNode) -> _Scalar:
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
        return _Scalar(value, self.loc(node), expr_loc, exact)

    def value_location(self, node: yaml.ScalarNode) -> Tuple[Location, bool]:
        """Where the scalar's value starts, and whether it is verbatim in the file."""
        start, end = node.start_mark, node.end_mark
        loc = _mark_location(self.path, start)
        style = node.style or None          # libyaml reports plain scalars as ''
        if start.line != end.line or style not in (None, "'", '"'):
            return loc, False
        raw = self.text[start.index:end.index]
        if style is None:
            return loc, raw == node.value
        quote = node.style
        inner = Location(self.path, loc.line, loc.col + 1)
        return inner, raw == quote + node.value + quote

    def mapping(self, node: yaml.MappingNode) -> _Map:
        entries: Dict[str, Tuple[_Scalar, _Node]] = {}
        for key_node, value_node in node.value:
            key = self.key(key_node)
            if key.value in entries:
                first = entries[key.value][0].loc
                raise ModelError(f"duplicate key '{key.value}' (first at line {first.line})",
                                 key.loc)
            entries[key.value] = (key, self.build(value_node))
        return _Map(entries, self.loc(node))

    def key(self, node: yaml.Node) -> _Scalar:
        if not isinstance(node, yaml.ScalarNode):
            raise ModelError("mapping keys must be plain names", self.loc(node))
        key = self.scalar(node)
        if not isinstance(key.value, str):
            raise ModelError(f"mapping key must be a string, got {_type_name(key)} "
                             f"({node.value!r}; quote it)", key.loc)
        return key


# -- reading the file ------------------------------------------------------------

def _read(path: str) -> Tuple[bytes, str]:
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
                         _offset_location(path, prefix, len(prefix))) from None
    if text.startswith("\ufeff"):
        text = text[1:]
    return data, text


def _compose(path: str, text: str) -> Optional[yaml.Node]:
    """Compose the single YAML document of ``text`` into a node tree."""
    loader = None
    try:
        loader = _StrictLoader(text, path)
        return loader.get_single_node()
    except ModelError:
        raise
    except yaml.reader.ReaderError as exc:
        raise ModelError(f"invalid character in YAML: {exc.reason}",
                         _offset_location(path, text, exc.position)) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = ", ".join(p for p in (exc.context, exc.problem) if p) or "invalid YAML"
        raise ModelError(f"YAML syntax error: {problem}", _mark_location(path, mark)) from None
    except yaml.YAMLError as exc:
        raise ModelError(f"YAML error: {exc}", Location(path, 1, 1)) from None
    except RecursionError:
        raise ModelError("YAML nested too deeply", Location(path, 1, 1)) from None
    finally:
        if loader is not None:
            loader.dispose()


# -- model validation --------------------------------------------------------------

class _ModelReader:
    """Validates the located YAML values of one file and builds the Model."""

    def __init__(self, path: str):
        self.path = path
        self.declared: Dict[str, Tuple[str, Location]] = {}   # name -> (kind, where)
        self.table: Dict[str, sympy.Symbol] = {}              # names usable in expressions
        self.definitions: Dict[sympy.Symbol, sympy.Expr] = {}  # dummy -> expression
        self.expression_text = 0                               # characters parsed so far

    # generic helpers --------------------------------------------------------
    def expect_map(self, node: _Node, what: str) -> _Map:
        if not isinstance(node, _Map):
            raise ModelError(f"{what} must be a mapping, got {_type_name(node)}", node.loc)
        return node

    def expect_list(self, node: _Node, what: str) -> _Seq:
        if not isinstance(node, _Seq):
            raise ModelError(f"{what} must be a list, got {_type_name(node)}", node.loc)
        return node

    def expect_string(self, node: _Node, what: str) -> str:
        if not isinstance(node, _Scalar) or not isinstance(node.value, str):
            raise ModelError(f"{what} must be a string, got {_type_name(node)}", node.loc)
        return node.value

    def check_keys(self, mapping: _Map, allowed: Sequence[str],
                   required: Sequence[str] = (), what: str = "") -> None:
        for key, (key_node, _) in mapping.entries.items():
            if key not in allowed:
                raise ModelError(f"unknown key '{key}' (allowed: {', '.join(allowed)})",
                                 key_node.loc)
        for key in required:
            if key not in mapping.entries:
                where = f" in {what}" if what else ""
                raise ModelError(f"missing key '{key}'{where}", mapping.loc)

    def get(self, mapping: _Map, key: str) -> Optional[_Node]:
        entry = mapping.entries.get(key)
        return None if entry is None else entry[1]

    def number(self, node: _Node, what: str) -> sympy.Rational:
        """An exact rational from a YAML int or float (never a bool or string)."""
        if isinstance(node, _Scalar):
            value = node.value
            if isinstance(value, bool):
                raise ModelError(f"{what} must be a number, got a boolean", node.loc)
            if isinstance(value, int):
                return sympy.Integer(value)
            if isinstance(value, float):
                if not math.isfinite(value):
                    raise ModelError(f"{what} must be a finite number, got {value}", node.loc)
                return sympy.Rational(str(value))
            if isinstance(value, str):
                hint = " (numbers must not be quoted)" if _LOOKS_NUMERIC.match(value) else ""
                raise ModelError(f"non-numeric value {value!r} for {what}{hint}", node.loc)
        raise ModelError(f"non-numeric value for {what}: got {_type_name(node)}", node.loc)

    # names ------------------------------------------------------------------
    def check_name(self, node: _Node, kind: str) -> str:
        """A syntactically valid, non-reserved name (not yet declared)."""
        if not isinstance(node, _Scalar) or not isinstance(node.value, str):
            raise ModelError(f"the name of {kind} must be a string, got {_type_name(node)}",
                             node.loc)
        name = node.value
        if not is_valid_name(name):
            raise ModelError(f"invalid name {name!r} for {kind}: names are ASCII letters, "
                             "digits and '_', starting with a letter", node.loc)
        if name in RESERVED_NAMES:
            raise ModelError(f"'{name}' cannot be used as the name of {kind}: it clashes with "
                             "a function or constant of the expression language", node.loc)
        if keyword.iskeyword(name):
            raise ModelError(f"'{name}' cannot be used as the name of {kind}: it is a reserved "
                             "word", node.loc)
        return name

    def declare(self, node: _Node, kind: str, scope: Optional[Dict[str, Tuple[str, Location]]]
                = None) -> str:
        """Check and record a new global (or candidate-local) name."""
        name = self.check_name(node, kind)
        for table in (self.declared, scope or {}):
            if name in table:
                other_kind, where = table[name]
                raise ModelError(f"duplicate name '{name}': already declared as {other_kind} "
                                 f"at {where}", node.loc)
        (self.declared if scope is None else scope)[name] = (kind, node.loc)
        return name

    def name_list(self, node: _Node, kind: str, what: str, minimum: int = 0) -> List[str]:
        items = self.expect_list(node, what).items
        if len(items) < minimum:
            raise ModelError(f"{what} needs at least {minimum} name"
                             f"{'s' if minimum > 1 else ''}", node.loc)
        return [self.declare(item, kind) for item in items]

    def real_symbols(self, names: Sequence[str]) -> Tuple[sympy.Symbol, ...]:
        symbols = tuple(sympy.Symbol(name, real=True) for name in names)
        self.table.update(zip(names, symbols))
        return symbols

    # expressions --------------------------------------------------------------
    def expression(self, node: _Node, what: str, table: Mapping[str, sympy.Symbol],
                   derivatives: bool = False, bases: Optional[Set[str]] = None) -> sympy.Expr:
        """Parse one expression (string or number) and substitute definitions."""
        if not isinstance(node, _Scalar) or node.value is None or isinstance(node.value, bool):
            raise ModelError(f"{what} must be an expression, got {_type_name(node)}", node.loc)
        if isinstance(node.value, (int, float)):
            return self.number(node, what)
        if not isinstance(node.value, str):
            raise ModelError(f"{what} must be an expression", node.loc)  # pragma: no cover
        self.expression_text += len(node.value)
        if self.expression_text > MAX_EXPRESSION_TEXT:
            raise ModelError(f"the expressions of this model are too long in total (limit "
                             f"{MAX_EXPRESSION_TEXT} characters)", node.loc)
        expr = parse_expression(node.value, table, node.expr_loc, allow_derivatives=derivatives,
                                bases=bases, shift_columns=node.exact)
        return expr.xreplace(self.definitions) if self.definitions else expr

    def expression_list(self, node: _Node, what: str, table: Mapping[str, sympy.Symbol],
                        derivatives: bool = False, bases: Optional[Set[str]] = None
                        ) -> Tuple[sympy.Expr, ...]:
        items = self.expect_list(node, what).items
        return tuple(self.expression(item, f"{what}[{i}]", table, derivatives, bases)
                     for i, item in enumerate(items))

    # sections -------------------------------------------------------------------
    def version(self, root: _Map) -> None:
        node = self.get(root, "flatcli")
        if node is None:
            raise ModelError(f"missing key 'flatcli' (the format version: flatcli: "
                             f"{FORMAT_VERSION})", root.loc)
        value = node.value if isinstance(node, _Scalar) else None
        if isinstance(value, bool) or not isinstance(value, int):
            raise ModelError(f"flatcli (format version) must be the integer {FORMAT_VERSION}, "
                             f"got {_type_name(node)}", node.loc)
        if value != FORMAT_VERSION:
            raise ModelError(f"unsupported format version {value} (this flatcli reads version "
                             f"{FORMAT_VERSION})", node.loc)

    def header(self, root: _Map) -> Tuple[str, str, str]:
        name_node = self.get(root, "name")
        if name_node is None:
            raise ModelError("missing key 'name'", root.loc)
        name = self.expect_string(name_node, "name")
        if not _MODEL_NAME.match(name):
            raise ModelError(f"invalid model name {name!r} (letters, digits, '_', '.', '-')",
                             name_node.loc)
        texts = []
        for key in ("description", "source"):
            node = self.get(root, key)
            texts.append("" if node is None else self.expect_string(node, key))
        return name, texts[0], texts[1]

    def form(self, root: _Map) -> str:
        """'explicit' or 'implicit', after checking the keys of the other form are absent."""
        explicit = [k for k in EXPLICIT_KEYS if k in root.entries]
        implicit = [k for k in IMPLICIT_KEYS if k in root.entries]
        if "mechanics" in root.entries:
            return self.mechanics_form(root, explicit + implicit)
        if explicit and implicit:
            key_node = root.entries[implicit[0]][0]
            raise ModelError(f"cannot mix the explicit form ({', '.join(EXPLICIT_KEYS)}) with "
                             f"the implicit form ({', '.join(IMPLICIT_KEYS)})", key_node.loc)
        if not explicit and not implicit:
            raise ModelError("missing system: give states, inputs and equations (explicit) or "
                             "variables and implicit (implicit)", root.loc)
        required = EXPLICIT_KEYS if explicit else IMPLICIT_KEYS
        for key in required:
            if key not in root.entries:
                raise ModelError(f"missing key '{key}'", root.loc)
        return "explicit" if explicit else "implicit"

    def mechanics_form(self, root: _Map, others: Sequence[str]) -> str:
        """'mechanics' (flatcli.mechanics): needs inputs, excludes the other forms' keys."""
        clash = [k for k in others if k != "inputs"]
        if clash:
            raise ModelError(f"cannot mix the mechanics form (mechanics, inputs) with "
                             f"'{clash[0]}'", root.entries[clash[0]][0].loc)
        if "inputs" not in root.entries:
            raise ModelError("missing key 'inputs'", root.loc)
        return "mechanics"

    def parameters(self, root: _Map) -> Tuple[Parameter, ...]:
        node = self.get(root, "parameters")
        if node is None:
            return ()
        params = []
        for key, (key_node, value_node) in self.expect_map(node, "parameters").entries.items():
            name = self.declare(key_node, "a parameter")
            params.append(self.parameter(name, value_node))
        return tuple(params)

    def parameter(self, name: str, node: _Node) -> Parameter:
        value: Optional[sympy.Rational] = None
        value_loc = node.loc
        assume: List[str] = []
        if isinstance(node, _Map):
            self.check_keys(node, PARAMETER_KEYS)
            value_node = self.get(node, "value")
            if value_node is not None:
                value = self.number(value_node, f"parameter '{name}'")
                value_loc = value_node.loc
            assume_node = self.get(node, "assume")
            if assume_node is not None:
                assume = self.assumptions(assume_node, name)
        elif not (isinstance(node, _Scalar) and node.value is None):
            value = self.number(node, f"parameter '{name}'")     # shorthand  g: 9.81
        if value is not None:
            self.check_value(value, tuple(assume), name, value_loc)
        symbol = sympy.Symbol(name, real=True, **{a: True for a in assume if a != "real"})
        self.table[name] = symbol
        return Parameter(name, symbol, value, tuple(assume))

    def assumptions(self, node: _Node, name: str) -> List[str]:
        result: List[str] = []
        for item in self.expect_list(node, f"assume of parameter '{name}'").items:
            if not isinstance(item, _Scalar) or item.value not in ASSUMPTIONS:
                shown = item.value if isinstance(item, _Scalar) else _type_name(item)
                raise ModelError(f"unknown assumption {shown!r} (allowed: "
                                 f"{', '.join(ASSUMPTIONS)})", item.loc)
            if item.value in result:
                raise ModelError(f"duplicate assumption '{item.value}'", item.loc)
            result.append(item.value)
        return result

    def check_value(self, value: sympy.Rational, assume: Tuple[str, ...], name: str,
                    loc: Location) -> None:
        """A parameter value must satisfy the parameter's assumptions."""
        if "positive" in assume and not value > 0:
            raise ModelError(f"value {value} of parameter '{name}' contradicts its assumption "
                             "'positive'", loc)
        if "nonzero" in assume and value == 0:
            raise ModelError(f"value 0 of parameter '{name}' contradicts its assumption "
                             "'nonzero'", loc)

    def definitions_section(self, root: _Map, derivatives: bool, bases: Set[str]) -> None:
        node = self.get(root, "definitions")
        if node is None:
            return
        for key, (key_node, value_node) in self.expect_map(node, "definitions").entries.items():
            name = self.check_name(key_node, "a definition")
            try:
                expr = self.expression(value_node, f"definition '{name}'", self.table,
                                       derivatives, bases)
            except ModelError as exc:
                raise self.later_definition_hint(exc, node) from None
            self.declare(key_node, "a definition")
            dummy = sympy.Dummy(name)
            self.table[name] = dummy
            self.definitions[dummy] = expr

    def later_definition_hint(self, exc: ModelError, node: _Map) -> ModelError:
        """Explain an undeclared name that is defined further down."""
        match = re.match(r"undeclared symbol '([^']+)'", exc.message)
        if match and match.group(1) in node.entries:
            return ModelError(exc.message + "; a definition may only use earlier definitions",
                              exc.location)
        return exc

    def explicit(self, root: _Map) -> Dict[str, object]:
        states = self.real_symbols(self.name_list(self.get(root, "states"), "a state",
                                                  "states", minimum=1))
        inputs = self.real_symbols(self.name_list(self.get(root, "inputs"), "an input",
                                                  "inputs", minimum=1))
        parameters = self.parameters(root)
        self.definitions_section(root, False, set())
        equations = self.equations(self.get(root, "equations"), states)
        return dict(states=states, inputs=inputs, equations=equations, parameters=parameters)

    def equations(self, node: _Node, states: Sequence[sympy.Symbol]) -> Tuple[sympy.Expr, ...]:
        names = [s.name for s in states]
        mapping = self.expect_map(node, "equations")
        rhs: Dict[str, sympy.Expr] = {}
        for key, (key_node, value_node) in mapping.entries.items():
            if key not in names:
                if key in self.declared:
                    what = f"'{key}', which is {self.declared[key][0]}, not a state"
                else:
                    what = f"undeclared state '{key}'"
                raise ModelError(f"equation for {what} (states: {', '.join(names)})",
                                 key_node.loc)
            rhs[key] = self.expression(value_node, f"equation of '{key}'", self.table)
        for name in names:
            if name not in rhs:
                raise ModelError(f"state '{name}' has no equation", mapping.loc)
        return tuple(rhs[name] for name in names)

    def implicit(self, root: _Map) -> Dict[str, object]:
        names = self.name_list(self.get(root, "variables"), "a variable", "variables",
                               minimum=1)
        variables = self.real_symbols(names)
        parameters = self.parameters(root)
        self.definitions_section(root, True, set(names))
        node = self.expect_list(self.get(root, "implicit"), "implicit")
        count = len(node.items)
        if count == 0:
            raise ModelError("implicit needs at least one equation", node.loc)
        if count >= len(names):
            raise ModelError(f"{count} implicit equation{'s' if count > 1 else ''} for "
                             f"{len(names)} variable{'s' if len(names) > 1 else ''}: an implicit "
                             "system needs fewer equations than variables (the difference is "
                             "the number of inputs)", node.loc)
        implicit = self.expression_list(node, "implicit", self.table, True, set(names))
        return dict(variables=variables, implicit=implicit, parameters=parameters)

    def candidates(self, root: _Map, kind: str, n_inputs: int) -> Tuple[Candidate, ...]:
        node = self.get(root, "candidates")
        if node is None:
            return ()
        seen: Dict[str, Location] = {}
        result = []
        for item in self.expect_list(node, "candidates").items:
            candidate = self.candidate(item, kind, n_inputs)
            if candidate.name in seen:
                raise ModelError(f"duplicate candidate name '{candidate.name}' (first at line "
                                 f"{seen[candidate.name].line})", item.loc)
            seen[candidate.name] = item.loc
            result.append(candidate)
        return tuple(result)

    def candidate(self, node: _Node, kind: str, n_inputs: int) -> Candidate:
        mapping = self.expect_map(node, "a candidate")
        self.check_keys(mapping, CANDIDATE_KEYS, required=("name", "outputs"),
                        what="candidate")
        name_node = self.get(mapping, "name")
        name = self.expect_string(name_node, "candidate name")
        if not _MODEL_NAME.match(name):
            raise ModelError(f"invalid candidate name {name!r} (letters, digits, '_', '.', '-')",
                             name_node.loc)
        scope: Dict[str, Tuple[str, Location]] = {}
        unknowns: Tuple[sympy.Symbol, ...] = ()
        unknowns_node = self.get(mapping, "unknowns")
        if unknowns_node is not None:
            items = self.expect_list(unknowns_node, "unknowns").items
            names = [self.declare(item, "an unknown", scope) for item in items]
            unknowns = tuple(sympy.Symbol(n, real=True) for n in names)
        table = dict(self.table)   # explicit models: inputs included
        table.update({s.name: s for s in unknowns})
        outputs_node = self.expect_list(self.get(mapping, "outputs"), "outputs")
        outputs = self.expression_list(outputs_node, "outputs", table)
        self.check_no_derivatives(outputs, outputs_node)
        if len(outputs) != n_inputs - 1:
            raise ModelError(f"candidate '{name}' has {len(outputs)} output"
                             f"{'s' if len(outputs) != 1 else ''}; the reduction test needs "
                             f"p-1 = {n_inputs - 1} for a system with p = {n_inputs} inputs",
                             outputs_node.loc)
        prolong = 0
        prolong_node = self.get(mapping, "prolong")
        if prolong_node is not None:
            value = prolong_node.value if isinstance(prolong_node, _Scalar) else None
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ModelError("prolong must be an integer >= 0", prolong_node.loc)
            prolong = value
        return Candidate(name, outputs, unknowns, prolong)

    def check_no_derivatives(self, exprs: Sequence[sympy.Expr], node: _Seq) -> None:
        for expr, item in zip(exprs, node.items):
            if any("'" in s.name for s in expr.free_symbols):
                raise ModelError("candidate outputs must not contain derivatives", item.loc)

    def sweep(self, root: _Map, parameters: Sequence[Parameter]
              ) -> Tuple[Tuple[str, Tuple[sympy.Rational, ...]], ...]:
        node = self.get(root, "sweep")
        if node is None:
            return ()
        result = []
        for key, (key_node, value_node) in self.expect_map(node, "sweep").entries.items():
            param = self.find_parameter(key, key_node, parameters)
            items = self.expect_list(value_node, f"sweep of '{key}'").items
            if not items:
                raise ModelError(f"sweep of '{key}' needs at least one value", value_node.loc)
            values: List[sympy.Rational] = []
            for item in items:
                value = self.number(item, f"sweep of '{key}'")
                self.check_value(value, param.assume, key, item.loc)
                if value in values:
                    raise ModelError(f"duplicate value {value} in sweep of '{key}'", item.loc)
                values.append(value)
            result.append((key, tuple(values)))
        return tuple(result)

    def find_parameter(self, name: str, node: _Scalar, parameters: Sequence[Parameter]
                       ) -> Parameter:
        for param in parameters:
            if param.name == name:
                return param
        declared = ", ".join(p.name for p in parameters) or "none"
        raise ModelError(f"'{name}' is not a declared parameter (parameters: {declared})",
                         node.loc)

    def expect(self, root: _Map, kind: str, n_inputs: int,
               parameters: Sequence[Parameter]) -> Expect:
        node = self.get(root, "expect")
        if node is None:
            return Expect()
        mapping = self.expect_map(node, "expect")
        self.check_keys(mapping, EXPECT_KEYS)
        flat = self.expect_flat(self.get(mapping, "flat"))
        flat_output = None
        output_node = self.get(mapping, "flat_output")
        if output_node is not None:
            bases = {s for s, (k, _) in self.declared.items() if k == "a variable"}
            flat_output = self.expression_list(output_node, "flat_output", self.table,
                                               kind == "implicit", bases)
            if len(flat_output) != n_inputs:
                raise ModelError(f"flat_output has {len(flat_output)} component"
                                 f"{'s' if len(flat_output) != 1 else ''}; a flat output of "
                                 f"this system has {n_inputs} (one per input)", output_node.loc)
        tests = self.expect_tests(self.get(mapping, "tests"))
        when: Dict[str, sympy.Rational] = {}
        when_node = self.get(mapping, "when")
        if when_node is not None:
            for key, (key_node, value_node) in self.expect_map(when_node, "when").entries.items():
                param = self.find_parameter(key, key_node, parameters)
                value = self.number(value_node, f"when '{key}'")
                self.check_value(value, param.assume, key, value_node.loc)
                when[key] = value
        return Expect(flat=flat, flat_output=flat_output, tests=tests, when=when)

    def expect_flat(self, node: Optional[_Node]) -> Optional[bool]:
        if node is None:
            return None
        if isinstance(node, _Scalar):
            if node.value is None or node.value == "unknown":
                return None
            if isinstance(node.value, bool):
                return node.value
        raise ModelError("expect.flat must be true, false or unknown", node.loc)

    def expect_tests(self, node: Optional[_Node]) -> Dict[str, Tuple[str, ...]]:
        if node is None:
            return {}
        tests: Dict[str, Tuple[str, ...]] = {}
        for key, (key_node, value_node) in self.expect_map(node, "expect.tests").entries.items():
            if key not in TEST_NAMES:
                raise ModelError(f"unknown test '{key}' (tests: {', '.join(TEST_NAMES)})",
                                 key_node.loc)
            items = value_node.items if isinstance(value_node, _Seq) else (value_node,)
            if not items:
                raise ModelError(f"expected verdicts of '{key}': empty list", value_node.loc)
            verdicts = []
            for item in items:
                if not isinstance(item, _Scalar) or item.value not in VERDICTS:
                    shown = item.value if isinstance(item, _Scalar) else _type_name(item)
                    raise ModelError(f"unknown verdict {shown!r} (verdicts: "
                                     f"{', '.join(VERDICTS)})", item.loc)
                verdicts.append(item.value)
            tests[key] = tuple(verdicts)
        return tests

    # whole model ------------------------------------------------------------------
    def read(self, root_node: _Node, sha256: str) -> Model:
        if not isinstance(root_node, _Map):
            raise ModelError(f"a model file must be a mapping, got {_type_name(root_node)}",
                             root_node.loc)
        root = root_node
        self.version(root)
        self.check_keys(root, TOP_KEYS)
        name, description, source = self.header(root)
        kind = self.form(root)
        reduced = None
        if kind == "mechanics":
            fields = read_mechanics(self, root)
            kind = fields.pop("kind")
            reduced = fields.pop("reduced", None)
        elif kind == "explicit":
            fields = self.explicit(root)
        else:
            fields = self.implicit(root)
        if kind == "explicit":
            n_inputs = len(fields["inputs"])
        else:
            n_inputs = len(fields["variables"]) - len(fields["implicit"])
        parameters = fields["parameters"]
        candidates = self.candidates(root, kind, n_inputs)
        sweep = self.sweep(root, parameters)
        expect = self.expect(root, kind, n_inputs, parameters)
        model = Model(name=name, path=self.path, sha256=sha256, kind=kind,
                      description=description, source=source, candidates=candidates,
                      sweep=sweep, expect=expect, **fields)
        if reduced is not None:
            # the same system in the momenta form (Rouchon 1992 §3.3), for the tests that decide there;
            # candidate families are written in the Euler-Lagrange variables, so they stay with the model
            model = replace(model, reduced=replace(model, states=(), inputs=(), equations=(), candidates=(),
                                                   **reduced))
        return model


# -- public API -----------------------------------------------------------------------

def load_model(path: str) -> Model:
    """Read and validate the model file at ``path``.

    Raises
    ------
    ModelError
        For every problem (unreadable file, YAML error, invalid model), with a
        ``path:line:col`` location.
    """
    path = os.fspath(path)
    data, text = _read(path)
    node = _compose(path, text)
    if node is None:
        raise ModelError("empty model file (expected a mapping with flatcli: 1, name, ...)",
                         Location(path, 1, 1))
    try:
        located = _Builder(path, text).build(node)
        return _ModelReader(path).read(located, hashlib.sha256(data).hexdigest())
    except RecursionError:
        raise ModelError("model nested too deeply", Location(path, 1, 1)) from None


def discover(paths: Sequence[str]) -> List[str]:
    """Model files named by ``paths``.

    Files are returned as given; a directory contributes its ``*.yaml`` and
    ``*.yml`` files, recursively, sorted (hidden files and directories, whose
    name starts with ``.``, are skipped).  Duplicates are dropped, keeping the
    first occurrence.

    Raises
    ------
    ModelError
        If a path does not exist.
    """
    found: List[str] = []
    for path in paths:
        path = os.fspath(path)
        if os.path.isdir(path):
            found.extend(_walk(path))
        elif os.path.exists(path):
            found.append(path)
        else:
            raise ModelError("no such file or directory", Location(path, 1, 1))
    unique: List[str] = []
    seen: Set[str] = set()
    for path in found:
        if path not in seen:
            seen.add(path)
            unique.append(path)
    return unique


def _walk(folder: str) -> List[str]:
    """The ``*.yaml``/``*.yml`` files below ``folder``, sorted by relative path."""
    result: List[Tuple[Tuple[str, ...], str]] = []
    for directory, subdirs, files in os.walk(folder):
        subdirs[:] = [d for d in subdirs if not d.startswith(".")]
        for name in files:
            if name.startswith(".") or not name.endswith((".yaml", ".yml")):
                continue
            full = os.path.join(directory, name)
            rel = os.path.relpath(full, folder)
            result.append((tuple(rel.split(os.sep)), full))
    return [full for _, full in sorted(result)]
