"""Read model files (format v1, ``DESIGN.md`` §3) into :class:`flatcli.model.Model`.

The located YAML values (line and column of every value; no aliases, anchors or
non-standard tags) come from :mod:`flatcli.yaml_source`; this module validates
them and builds the model, keeping the marks for error messages.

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
from dataclasses import replace
from typing import Dict, List, Mapping, Optional, Sequence, Set, Tuple

import sympy

from flatcli.kernel.seeds import seed_sympy
from flatcli.mechanics import read_mechanics
from flatcli.model import (TEST_NAMES, VERDICTS, Candidate, Expect, Location, Model,
                           ModelError, Parameter)
from flatcli.parser import RESERVED_NAMES, is_valid_name, parse_expression
from flatcli.yaml_source import (MAX_FILE_SIZE, MAX_YAML_DEPTH, MAX_YAML_NODES, Builder, Map, Node, Scalar, Seq,
                                 compose, read_source, type_name)

__all__ = ["MODEL_SCHEMA_PATH", "MAX_FILE_SIZE", "MAX_YAML_NODES", "MAX_YAML_DEPTH", "MAX_EXPRESSION_TEXT",
           "FORMAT_VERSION", "load_model", "discover"]

#: JSON Schema (draft 2020-12) of the model format, for editors; shipped as package data.
MODEL_SCHEMA_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "schema",
                                 "model-v1.schema.json")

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
    def expect_map(self, node: Node, what: str) -> Map:
        """``node`` if it is a mapping, else ModelError naming ``what``."""
        if not isinstance(node, Map):
            raise ModelError(f"{what} must be a mapping, got {type_name(node)}", node.loc)
        return node

    def expect_list(self, node: Node, what: str) -> Seq:
        """``node`` if it is a list, else ModelError naming ``what``."""
        if not isinstance(node, Seq):
            raise ModelError(f"{what} must be a list, got {type_name(node)}", node.loc)
        return node

    def expect_string(self, node: Node, what: str) -> str:
        """The string value of ``node``, else ModelError naming ``what``."""
        if not isinstance(node, Scalar) or not isinstance(node.value, str):
            raise ModelError(f"{what} must be a string, got {type_name(node)}", node.loc)
        return node.value

    def check_keys(self, mapping: Map, allowed: Sequence[str],
                   required: Sequence[str] = (), what: str = "") -> None:
        """ModelError for a key of ``mapping`` outside ``allowed`` or a missing ``required`` key."""
        for key, (key_node, _) in mapping.entries.items():
            if key not in allowed:
                raise ModelError(f"unknown key '{key}' (allowed: {', '.join(allowed)})",
                                 key_node.loc)
        for key in required:
            if key not in mapping.entries:
                where = f" in {what}" if what else ""
                raise ModelError(f"missing key '{key}'{where}", mapping.loc)

    def get(self, mapping: Map, key: str) -> Optional[Node]:
        """The value node of ``key`` in ``mapping``, or None."""
        entry = mapping.entries.get(key)
        return None if entry is None else entry[1]

    def number(self, node: Node, what: str) -> sympy.Rational:
        """An exact rational from a YAML int or float (never a bool or string)."""
        if isinstance(node, Scalar):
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
        raise ModelError(f"non-numeric value for {what}: got {type_name(node)}", node.loc)

    # names ------------------------------------------------------------------
    def check_name(self, node: Node, kind: str) -> str:
        """A syntactically valid, non-reserved name (not yet declared)."""
        if not isinstance(node, Scalar) or not isinstance(node.value, str):
            raise ModelError(f"the name of {kind} must be a string, got {type_name(node)}",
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

    def declare(self, node: Node, kind: str, scope: Optional[Dict[str, Tuple[str, Location]]]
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

    def name_list(self, node: Node, kind: str, what: str, minimum: int = 0) -> List[str]:
        """The names of a list of declarations of ``kind`` (each declared; at least ``minimum``)."""
        items = self.expect_list(node, what).items
        if len(items) < minimum:
            raise ModelError(f"{what} needs at least {minimum} name"
                             f"{'s' if minimum > 1 else ''}", node.loc)
        return [self.declare(item, kind) for item in items]

    def real_symbols(self, names: Sequence[str]) -> Tuple[sympy.Symbol, ...]:
        """Real symbols for ``names``, entered in the symbol table."""
        symbols = tuple(sympy.Symbol(name, real=True) for name in names)
        self.table.update(zip(names, symbols))
        return symbols

    # expressions --------------------------------------------------------------
    def expression(self, node: Node, what: str, table: Mapping[str, sympy.Symbol],
                   derivatives: bool = False, bases: Optional[Set[str]] = None) -> sympy.Expr:
        """Parse one expression (string or number) and substitute definitions."""
        if not isinstance(node, Scalar) or node.value is None or isinstance(node.value, bool):
            raise ModelError(f"{what} must be an expression, got {type_name(node)}", node.loc)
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

    def expression_list(self, node: Node, what: str, table: Mapping[str, sympy.Symbol],
                        derivatives: bool = False, bases: Optional[Set[str]] = None
                        ) -> Tuple[sympy.Expr, ...]:
        """The parsed expressions of a list node (items named ``what[i]`` in errors)."""
        items = self.expect_list(node, what).items
        return tuple(self.expression(item, f"{what}[{i}]", table, derivatives, bases)
                     for i, item in enumerate(items))

    # sections -------------------------------------------------------------------
    def version(self, root: Map) -> None:
        """ModelError unless the file declares ``flatcli: FORMAT_VERSION``."""
        node = self.get(root, "flatcli")
        if node is None:
            raise ModelError(f"missing key 'flatcli' (the format version: flatcli: "
                             f"{FORMAT_VERSION})", root.loc)
        value = node.value if isinstance(node, Scalar) else None
        if isinstance(value, bool) or not isinstance(value, int):
            raise ModelError(f"flatcli (format version) must be the integer {FORMAT_VERSION}, "
                             f"got {type_name(node)}", node.loc)
        if value != FORMAT_VERSION:
            raise ModelError(f"unsupported format version {value} (this flatcli reads version "
                             f"{FORMAT_VERSION})", node.loc)

    def header(self, root: Map) -> Tuple[str, str, str]:
        """The model's (name, description, source); the name must be a valid model name."""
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

    def form(self, root: Map) -> str:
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

    def mechanics_form(self, root: Map, others: Sequence[str]) -> str:
        """'mechanics' (flatcli.mechanics): needs inputs, excludes the other forms' keys."""
        clash = [k for k in others if k != "inputs"]
        if clash:
            raise ModelError(f"cannot mix the mechanics form (mechanics, inputs) with "
                             f"'{clash[0]}'", root.entries[clash[0]][0].loc)
        if "inputs" not in root.entries:
            raise ModelError("missing key 'inputs'", root.loc)
        return "mechanics"

    def parameters(self, root: Map) -> Tuple[Parameter, ...]:
        """The declared parameters, in file order (() without a ``parameters:`` block)."""
        node = self.get(root, "parameters")
        if node is None:
            return ()
        params = []
        for key, (key_node, value_node) in self.expect_map(node, "parameters").entries.items():
            name = self.declare(key_node, "a parameter")
            params.append(self.parameter(name, value_node))
        return tuple(params)

    def parameter(self, name: str, node: Node) -> Parameter:
        """One parameter from its node: a value (shorthand ``g: 9.81``) or a mapping with ``value`` and
        ``assume``; the value checked against the assumptions, the symbol carrying them.
        """
        value: Optional[sympy.Rational] = None
        value_loc = node.loc
        assume: List[str] = []
        if isinstance(node, Map):
            self.check_keys(node, PARAMETER_KEYS)
            value_node = self.get(node, "value")
            if value_node is not None:
                value = self.number(value_node, f"parameter '{name}'")
                value_loc = value_node.loc
            assume_node = self.get(node, "assume")
            if assume_node is not None:
                assume = self.assumptions(assume_node, name)
        elif not (isinstance(node, Scalar) and node.value is None):
            value = self.number(node, f"parameter '{name}'")     # shorthand  g: 9.81
        if value is not None:
            self.check_value(value, tuple(assume), name, value_loc)
        symbol = sympy.Symbol(name, real=True, **{a: True for a in assume if a != "real"})
        self.table[name] = symbol
        return Parameter(name, symbol, value, tuple(assume))

    def assumptions(self, node: Node, name: str) -> List[str]:
        """The assumptions of a parameter (each one of ASSUMPTIONS, no duplicates)."""
        result: List[str] = []
        for item in self.expect_list(node, f"assume of parameter '{name}'").items:
            if not isinstance(item, Scalar) or item.value not in ASSUMPTIONS:
                shown = item.value if isinstance(item, Scalar) else type_name(item)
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

    def definitions_section(self, root: Map, derivatives: bool, bases: Set[str]) -> None:
        """Read ``definitions:``: each name is parsed and stands for its expression (a dummy in the table)."""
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

    def later_definition_hint(self, exc: ModelError, node: Map) -> ModelError:
        """Explain an undeclared name that is defined further down."""
        match = re.match(r"undeclared symbol '([^']+)'", exc.message)
        if match and match.group(1) in node.entries:
            return ModelError(exc.message + "; a definition may only use earlier definitions",
                              exc.location)
        return exc

    def explicit(self, root: Map) -> Dict[str, object]:
        """The fields of an explicit model: states, inputs, parameters and one equation per state."""
        states = self.real_symbols(self.name_list(self.get(root, "states"), "a state",
                                                  "states", minimum=1))
        inputs = self.real_symbols(self.name_list(self.get(root, "inputs"), "an input",
                                                  "inputs", minimum=1))
        parameters = self.parameters(root)
        self.definitions_section(root, False, set())
        equations = self.equations(self.get(root, "equations"), states)
        return dict(states=states, inputs=inputs, equations=equations, parameters=parameters)

    def equations(self, node: Node, states: Sequence[sympy.Symbol]) -> Tuple[sympy.Expr, ...]:
        """The right-hand sides in state order (ModelError for an unknown or missing state)."""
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

    def implicit(self, root: Map) -> Dict[str, object]:
        """The fields of an implicit model: variables, parameters and fewer equations than variables."""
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

    def candidates(self, root: Map, kind: str, n_inputs: int) -> Tuple[Candidate, ...]:
        """The candidate families of the reduction test (unique names, file order)."""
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

    def candidate(self, node: Node, kind: str, n_inputs: int) -> Candidate:
        """One candidate family: name, p−1 outputs without derivatives, its unknowns and prolongation order."""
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
            value = prolong_node.value if isinstance(prolong_node, Scalar) else None
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ModelError("prolong must be an integer >= 0", prolong_node.loc)
            prolong = value
        return Candidate(name, outputs, unknowns, prolong)

    def check_no_derivatives(self, exprs: Sequence[sympy.Expr], node: Seq) -> None:
        """ModelError if a candidate output contains a derivative."""
        for expr, item in zip(exprs, node.items):
            if any("'" in s.name for s in expr.free_symbols):
                raise ModelError("candidate outputs must not contain derivatives", item.loc)

    def sweep(self, root: Map, parameters: Sequence[Parameter]
              ) -> Tuple[Tuple[str, Tuple[sympy.Rational, ...]], ...]:
        """The swept parameter values, (name, values) in file order (checked, no duplicates)."""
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

    def find_parameter(self, name: str, node: Scalar, parameters: Sequence[Parameter]
                       ) -> Parameter:
        """The declared parameter ``name``, else ModelError listing the parameters."""
        for param in parameters:
            if param.name == name:
                return param
        declared = ", ".join(p.name for p in parameters) or "none"
        raise ModelError(f"'{name}' is not a declared parameter (parameters: {declared})",
                         node.loc)

    def expect(self, root: Map, kind: str, n_inputs: int,
               parameters: Sequence[Parameter]) -> Expect:
        """The ``expect:`` block: flat, a flat output of m components, the tests' verdicts and ``when`` values."""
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

    def expect_flat(self, node: Optional[Node]) -> Optional[bool]:
        """expect.flat: True, False or None (unknown)."""
        if node is None:
            return None
        if isinstance(node, Scalar):
            if node.value is None or node.value == "unknown":
                return None
            if isinstance(node.value, bool):
                return node.value
        raise ModelError("expect.flat must be true, false or unknown", node.loc)

    def expect_tests(self, node: Optional[Node]) -> Dict[str, Tuple[str, ...]]:
        """expect.tests: {test: expected verdicts} (known tests and verdicts only)."""
        if node is None:
            return {}
        tests: Dict[str, Tuple[str, ...]] = {}
        for key, (key_node, value_node) in self.expect_map(node, "expect.tests").entries.items():
            if key not in TEST_NAMES:
                raise ModelError(f"unknown test '{key}' (tests: {', '.join(TEST_NAMES)})",
                                 key_node.loc)
            items = value_node.items if isinstance(value_node, Seq) else (value_node,)
            if not items:
                raise ModelError(f"expected verdicts of '{key}': empty list", value_node.loc)
            verdicts = []
            for item in items:
                if not isinstance(item, Scalar) or item.value not in VERDICTS:
                    shown = item.value if isinstance(item, Scalar) else type_name(item)
                    raise ModelError(f"unknown verdict {shown!r} (verdicts: "
                                     f"{', '.join(VERDICTS)})", item.loc)
                verdicts.append(item.value)
            tests[key] = tuple(verdicts)
        return tests

    # whole model ------------------------------------------------------------------
    def read(self, root_node: Node, sha256: str) -> Model:
        """The model of a located document: version, header, form (explicit, implicit or mechanics), then
        candidates, sweep and expect; a mechanics model keeps its momenta form as ``reduced``.
        """
        if not isinstance(root_node, Map):
            raise ModelError(f"a model file must be a mapping, got {type_name(root_node)}",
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
    seed_sympy(0)          # a Lagrangian's factorizations (mechanics): the same time whatever was loaded before
    data, text = read_source(path)
    node = compose(path, text)
    if node is None:
        raise ModelError("empty model file (expected a mapping with flatcli: 1, name, ...)",
                         Location(path, 1, 1))
    try:
        located = Builder(path, text).build(node)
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
