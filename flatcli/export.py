"""``flatcli export``: the flat maps of a model as a self-contained Python module (issue 17, item 3).

For a certified flat output y = h(x, u) of order K (Fliess-Levine-Martin-Rouchon 1995,
Def. 1; :mod:`flatcli.checks.certificate`) and its parameterization x = A(Y, ..., Y^(K)),
u = B(Y, ..., Y^(K+1)) (:mod:`flatcli.checks.parameterization`, checked by substitution),
the generated module holds

* ``forward(x, u, params)``: the flag ``zflag[i][k] = y_i^(k)``, k < FLAG_LENGTH, equal
  length for every output (python-control's cost and constraint paths need it).  The flag of
  order k depends on the input derivatives u', u'', ... which a state and an input alone do not
  give: **forward takes them as zero** (the input is locally constant).  Every jet is the jet
  of some trajectory, so ``reverse(forward(x, u)) == (x, u)`` holds exactly all the same.
* ``reverse(zflag, params)``: (x, u) from the flag (the formulas A, B);
* ``updfcn(t, x, u, params)``: x' = f(x, u), to simulate;
* ``singular_values(zflag, params)``: the denominators (and radicands) of A and B, whose zeros
  (negative values) form the singular set of the parameterization; ``singular_scales``: the sum
  of the absolute values of each one's terms (the self-test keeps its points where every value is
  not small relative to it);
* ``DRIFTLESS``: whether x' = f(x, u) is driftless (time-invariant, control-affine, f(x, 0) = 0;
  :func:`is_driftless`), for ``flatcli plan``'s path + time scaling;
* ``selftest()``: the round trip at seeded random points of the branch the parameterization
  takes (``python module.py --selftest``);
* with ``--to python-control``: ``flat_system(params)``, a ``control.flatsys.FlatSystem``.

Code is printed by sympy's NumPy printer after common-subexpression elimination; the
parameters are ``params`` with the model's values as defaults.  This module builds the text
only (no I/O, no printing); numpy is needed by the generated module, never here.
"""
from __future__ import annotations

import keyword
import re
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import sympy
from sympy.printing.numpy import NumPyPrinter

from . import __version__
from .checks.certificate import certify_flat_output
from .checks.parameterization import parse_outputs, solve_parameterization
from .kernel.generic import GenericOracle, SingularPoint
from .kernel.jets import ExplicitSystem, TotalDerivative, model_to_explicit
from .kernel.seeds import seed_sympy
from .model import jet_symbol, split_jet

TARGETS = ("python-control", "python")
RESERVED = {"numpy", "np", "x", "u", "zflag", "params", "p", "t", "control", "fs", "sys", "argparse", "rng",
            "math", "out", "PARAMS", "STATES", "INPUTS", "FLAG_LENGTH", "FLAT_OUTPUT"}


class ExportError(Exception):
    """The model cannot be exported (no flat output, no parameterization): one line."""


@dataclass(frozen=True)
class FlatMaps:
    """Everything the generated module evaluates, as sympy expressions."""
    name: str
    states: Tuple[sympy.Symbol, ...]
    inputs: Tuple[sympy.Symbol, ...]
    f: Tuple[sympy.Expr, ...]
    flat_output: Tuple[sympy.Expr, ...]
    flat_symbols: Tuple[sympy.Symbol, ...]
    flag_length: int
    forward: Tuple[Tuple[sympy.Expr, ...], ...]        # forward[i][k] = y_i^(k), input derivatives = 0
    reverse: Tuple[sympy.Expr, ...]                    # states then inputs, in the flat jets
    params: Tuple[Tuple[sympy.Symbol, float, bool], ...]  # (symbol, default, given in the model)
    singular: Tuple[Tuple[str, sympy.Expr], ...]       # ("denominator" | "radicand", expression)
    where: Tuple[Tuple[sympy.Symbol, sympy.Expr], ...] = ()  # names used by reverse, defined in this order
    driftless: bool = False                            # :func:`is_driftless`


def flat_maps(model, flat_output: Sequence[str], oracle: GenericOracle, max_order: int = 6,
              values: Optional[Mapping[str, float]] = None,
              point: Optional[Mapping[str, sympy.Rational]] = None) -> FlatMaps:
    """The flat maps of ``model`` for the certified flat output ``flat_output`` (report strings),
    with the model's parameters kept symbolic (defaults: ``values``, else the model's values).
    A flat output found at a parameter point may hold the values of that ``point`` (the Smith
    test's output of PVTOL at eps = 1/10): when it is no flat output of the symbolic model, the
    maps are built at the point, whose parameters are then fixed numbers in the code."""
    try:
        return _flat_maps(model, flat_output, oracle, max_order, values)
    except ExportError:
        if not point:
            raise
    fixed = model.substitute(dict(point))
    return _flat_maps(fixed, flat_output, oracle, max_order, {k: v for k, v in (values or {}).items()
                                                             if k not in point})


def _flat_maps(model, flat_output: Sequence[str], oracle: GenericOracle, max_order: int,
               values: Optional[Mapping[str, float]]) -> FlatMaps:
    seed_sympy(oracle.seed)           # sympy's factorization (tidy) draws from it: the same time in any process
    outputs = parse_outputs(model, flat_output)
    if outputs is None:
        raise ExportError(f"{model.name}: the flat output {', '.join(flat_output)} could not be read back")
    system = model_to_explicit(model, oracle)
    cert = certify_flat_output(system, outputs, oracle, max_order + system.n)
    if not cert.ok:
        raise ExportError(f"{model.name}: the flat output {', '.join(flat_output)} fails the certificate "
                          f"({cert.reason})")
    solved = solve_parameterization(system, outputs, cert.order, oracle)
    if not solved["found"]:
        raise ExportError(f"{model.name}: no parameterization of the flat output {', '.join(flat_output)}: "
                          f"{solved['reason']}")
    Ys, phi, where = solved["flat_symbols"], solved["phi"], tuple(solved.get("where") or ())
    top = max([split_jet(s)[1] for e in list(phi.values()) + [w for _, w in where] for s in e.free_symbols
               if split_jet(s)[0] in {Y.name for Y in Ys}] + [0])
    length = top + 1
    forward = _forward_flag(system, outputs, length)
    reverse = tuple(tidy(phi[s]) for s in list(system.states) + list(system.inputs))
    params = []
    used = set().union(*[sympy.sympify(e).free_symbols for e in list(system.f) + list(reverse)])
    for p in (q for q in model.parameters if q.symbol in used or q.value is None):
        given = values.get(p.name) if values else None
        if given is not None:
            params.append((p.symbol, float(given), True))
        elif p.value is not None:
            params.append((p.symbol, float(p.value), True))
        else:
            params.append((p.symbol, 1.0, False))
    return FlatMaps(model.name, tuple(system.states), tuple(system.inputs), tuple(system.f), tuple(outputs),
                    tuple(Ys), length, forward, reverse, tuple(params),
                    _singular_parts(list(reverse) + [w for _, w in where]), where, is_driftless(system, oracle))


def is_driftless(system: ExplicitSystem, oracle: GenericOracle) -> bool:
    """Whether x' = f(x, u) is driftless, x' = sum_i g_i(x) u_i: no explicit time, every
    d^2 f / du_i du_j zero and f(x, 0) zero, each decided by exact evaluation at the oracle's
    seeded random points.  Such a system is invariant under time reparameterization: with
    (x(s), u(s)) a trajectory, x(sigma(t)), sigma'(t) u(sigma(t)) is one too (a time scaling,
    Levine 2011, footnote 2; used for the car with n trailers by Rouchon-Fliess-Levine-Martin
    1993, ECC'93), which ``flatcli plan`` uses to plan rest to rest where the parameterization of
    the flat output is singular at rest."""
    if not system.is_time_invariant():
        return False
    second = [sympy.diff(e, a, b) for e in system.f for a in system.inputs for b in system.inputs]
    zero = {u: 0 for u in system.inputs}
    try:
        return oracle.all_zero(second) and oracle.all_zero([sympy.sympify(e).xreplace(zero) for e in system.f])
    except SingularPoint:           # no regular point found: not decided, so not used as driftless
        return False


TIDY_MAX_OPS = 1500     # expressions larger than this are printed as found


def tidy(e: sympy.Expr) -> sympy.Expr:
    """The smallest of e, factor_terms(e) and factor(together(e)) (sympy's operation count): the solver's
    back-substitution leaves removable 0/0 points (e.g. a spurious 1/Y2' in the car's steering rate)
    that a numeric evaluation along a plan would hit.  Display and code only: the
    parameterization was checked before."""
    size = sympy.count_ops(e)
    if size > TIDY_MAX_OPS or size == 0:
        return e
    best, best_size = e, size
    for make in (sympy.factor_terms, lambda x: sympy.factor(sympy.together(x))):
        try:
            cand = make(e)
        except (sympy.PolynomialError, ValueError, TypeError):  # pragma: no cover - display only
            continue
        if sympy.count_ops(cand) < best_size:
            best, best_size = cand, sympy.count_ops(cand)
    return best


def _forward_flag(system: ExplicitSystem, outputs: Sequence[sympy.Expr], length: int):
    """y_i^(k) for k < length by the total derivative, with u^(j) = 0 for j >= 1 (module docstring)."""
    D = TotalDerivative(system)
    bases = {u.name for u in system.inputs}
    flag = []
    for y in outputs:
        row, e = [], sympy.sympify(y)
        for k in range(length):
            zero = {s: 0 for s in e.free_symbols if split_jet(s)[0] in bases and split_jet(s)[1] >= 1}
            row.append(e.xreplace(zero))
            if k + 1 < length:
                e = D(e)
        flag.append(tuple(row))
    return tuple(flag)


def _singular_parts(exprs: Sequence[sympy.Expr]) -> Tuple[Tuple[str, sympy.Expr], ...]:
    """Bases of negative powers (denominators) and of fractional powers (radicands), sorted."""
    found: Dict[str, Tuple[str, sympy.Expr]] = {}
    for e in exprs:
        for pw in e.atoms(sympy.Pow):
            b, ex = pw.as_base_exp()
            if not ex.is_number or b.is_number:
                continue
            if not ex.is_integer:
                found.setdefault("r" + sympy.sstr(b, order="lex"), ("radicand", b))
            if ex.is_negative:
                found.setdefault("d" + sympy.sstr(b, order="lex"), ("denominator", b))
        for lg in e.atoms(sympy.log):
            found.setdefault("r" + sympy.sstr(lg.args[0], order="lex"), ("radicand", lg.args[0]))
    return tuple(found[k] for k in sorted(found))


# ---------------------------------------------------------------- code generation

def _identifier(name: str, taken: set) -> str:
    base = re.sub(r"\W", "_", name.replace("'", "_d"))
    if not base or base[0].isdigit():
        base = "v_" + base
    cand = base
    while (keyword.iskeyword(cand) or cand in RESERVED or cand in taken or cand.startswith("_")
           or cand.startswith("cse_")):
        cand += "_"
    taken.add(cand)
    return cand


def _names(maps: FlatMaps) -> Dict[sympy.Symbol, str]:
    """Python identifiers of every symbol the module uses (model names where possible)."""
    taken: set = set()
    names: Dict[sympy.Symbol, str] = {}
    for s in list(maps.states) + list(maps.inputs):
        names[s] = _identifier(s.name, taken)
    for sym, _, _ in maps.params:
        names[sym] = _identifier(sym.name, taken)
    for Y in maps.flat_symbols:
        for k in range(maps.flag_length):
            names[jet_symbol(Y, k)] = _identifier(f"{Y.name}_d{k}" if k else Y.name, taken)
    for w, _ in maps.where:
        names[w] = _identifier(w.name, taken)
    return names


def _body(exprs: Sequence[sympy.Expr], names: Dict[sympy.Symbol, str], indent: str = "    ",
          where: Sequence[Tuple[sympy.Symbol, sympy.Expr]] = ()) -> Tuple[List[str], List[str]]:
    """(assignment lines: the ``where`` definitions, then common subexpressions; printed expressions)."""
    subs = {s: sympy.Symbol(n) for s, n in names.items()}
    printer = NumPyPrinter({"fully_qualified_modules": True})
    lines = [f"{indent}{names[w]} = {printer.doprint(sympy.sympify(v).xreplace(subs))}" for w, v in where]
    renamed = [sympy.sympify(e).xreplace(subs) for e in exprs]
    replacements, reduced = sympy.cse(renamed, symbols=sympy.numbered_symbols("cse_"), order="none")
    lines += [f"{indent}{sym} = {printer.doprint(val)}" for sym, val in replacements]
    return lines, [printer.doprint(e) for e in reduced]


def _unpack(names, symbols, source: str, indent: str = "    ") -> List[str]:
    return [f"{indent}{names[s]} = {source}[{i}]" for i, s in enumerate(symbols)]


def _param_lines(maps: FlatMaps, names, indent: str = "    ") -> List[str]:
    lines = [f"{indent}p = _params(params)"]
    lines += [f"{indent}{names[sym]} = p[{sym.name!r}]" for sym, _, _ in maps.params]
    return lines


def generate_module(maps: FlatMaps, target: str = "python-control") -> str:
    """The text of the module (see the module docstring); ``target`` in :data:`TARGETS`."""
    if target not in TARGETS:
        raise ValueError(target)
    names = _names(maps)
    flat_order = [jet_symbol(Y, k) for Y in maps.flat_symbols for k in range(maps.flag_length)]
    out = _header(maps, target)
    lines, printed = _body(maps.f, names)
    out += ["def updfcn(t, x, u, params=None):", '    """x\' = f(x, u): the model\'s equations."""']
    out += _param_lines(maps, names) + _unpack(names, maps.states, "x") + _unpack(names, maps.inputs, "u")
    out += lines + ["    return numpy.array([" + ", ".join(printed) + "], dtype=float)", "", ""]
    lines, printed = _body([e for row in maps.forward for e in row], names)
    out += ["def forward(x, u, params=None):",
            '    """The flat flag: zflag[i][k] = y_i^(k), k < FLAG_LENGTH; the input derivatives the flag',
            '    needs are taken as zero (the input is locally constant)."""']
    out += _param_lines(maps, names) + _unpack(names, maps.states, "x") + _unpack(names, maps.inputs, "u") + lines
    L = maps.flag_length
    rows = [printed[i * L:(i + 1) * L] for i in range(len(maps.forward))]
    out += ["    return [" + ", ".join("numpy.array([" + ", ".join(r) + "], dtype=float)" for r in rows) + "]",
            "", ""]
    out += _reverse_lines(maps, names, flat_order)
    out += _footer(target)
    return "\n".join(out) + "\n"


def _reverse_lines(maps: FlatMaps, names, flat_order) -> List[str]:
    n = len(maps.states)
    L = maps.flag_length
    unpack = [f"    {names[s]} = zflag[{i // L}][{i % L}]" for i, s in enumerate(flat_order)]
    lines, printed = _body(maps.reverse, names, where=maps.where)
    out = ["def reverse(zflag, params=None):", '    """(x, u) from the flat flag (the parameterization)."""']
    out += _param_lines(maps, names) + unpack + lines
    out += ["    return (numpy.array([" + ", ".join(printed[:n]) + "], dtype=float),",
            "            numpy.array([" + ", ".join(printed[n:]) + "], dtype=float))", "", ""]
    lines, printed = _body([e for _, e in maps.singular] or [sympy.Integer(1)], names, where=maps.where)
    out += ["def singular_values(zflag, params=None):",
            '    """Values of SINGULAR (denominators must not vanish, radicands must be positive)."""']
    out += _param_lines(maps, names) + unpack + lines
    out += ["    return numpy.array([" + ", ".join(printed[:len(maps.singular)]) + "], dtype=float)", "", ""]
    scales = [sympy.Add(*[sympy.Abs(t) for t in sympy.Add.make_args(e)]) for _, e in maps.singular]
    lines, printed = _body(scales or [sympy.Integer(1)], names, where=maps.where)
    out += ["def singular_scales(zflag, params=None):",
            '    """The sum of the absolute values of the terms of each SINGULAR expression (its value is',
            '    small relative to this near the singular set)."""']
    out += _param_lines(maps, names) + unpack + lines
    out += ["    return numpy.array([" + ", ".join(printed[:len(maps.singular)]) + "], dtype=float)", "", ""]
    return out


def _header(maps: FlatMaps, target: str) -> List[str]:
    missing = [sym.name for sym, _, given in maps.params if not given]
    doc = [f'"""Flat maps of the model {maps.name}, generated by flatcli {__version__} (flatcli export --to {target}).',
           "",
           "Flat output: " + ", ".join(f"{Y.name} = {sympy.sstr(y, order='lex')}"
                                       for Y, y in zip(maps.flat_symbols, maps.flat_output)) + ".",
           "forward(x, u) takes the derivatives of the inputs as zero; reverse(forward(x, u)) == (x, u)",
           "holds all the same (python model.py --selftest checks it at random points).",
           "Singular set of the parameterization: SINGULAR (kind, expression in the flat jets)."]
    if missing:
        doc.append("Parameters without a value in the model (1.0 assumed): " + ", ".join(missing) + ".")
    doc += ['"""', "import numpy", "", f"STATES = {tuple(s.name for s in maps.states)!r}",
            f"INPUTS = {tuple(s.name for s in maps.inputs)!r}",
            f"FLAT_OUTPUT = {tuple(sympy.sstr(y, order='lex') for y in maps.flat_output)!r}",
            f"FLAG_LENGTH = {maps.flag_length}",
            f"DRIFTLESS = {maps.driftless!r}",
            f"MODEL = {maps.name!r}",
            "PARAMS = {" + ", ".join(f"{sym.name!r}: {v!r}" for sym, v, _ in maps.params) + "}",
            "SINGULAR = (" + "".join(f"({k!r}, {sympy.sstr(e, order='lex')!r}), " for k, e in maps.singular) + ")",
            "", "", "def _params(params):", "    p = dict(PARAMS)", "    p.update(params or {})", "    return p",
            "", ""]
    return doc


SELFTEST = '''def selftest(points=20, seed=0, tol=1e-6, params=None, near=0.1):
    """Round trip reverse(forward(x, u)) == (x, u) at seeded random points (x, u) = reverse(zflag),
    zflag standard normal away from the singular set (each SINGULAR value at least 1e-2 and ``near``
    times the sum of its terms' absolute values, else the flag is drawn again: close to the set the
    maps amplify rounding, by 1e9 on the 3D crane where g - Y1'' is 7 % of g + |Y1''|): the points
    lie on the branch the parameterization takes (e.g. an angle from atan is in (-pi/2, pi/2)).
    Largest relative error; AssertionError above tol."""
    rng = numpy.random.default_rng(seed)
    worst, used = 0.0, 0
    for _ in range(50 * points):
        if used == points:
            break
        zflag = [rng.standard_normal(FLAG_LENGTH) for _ in FLAT_OUTPUT]
        with numpy.errstate(all="ignore"):
            s, c = singular_values(zflag, params), singular_scales(zflag, params)
            if not (numpy.all(numpy.isfinite(s)) and numpy.all(numpy.isfinite(c))) or (
                    s.size and numpy.any(numpy.abs(s) < numpy.maximum(1e-2, near * c))):
                continue
            x, u = reverse(zflag, params)
            xr, ur = reverse(forward(x, u, params), params)
        ref, got = numpy.concatenate([x, u]), numpy.concatenate([xr, ur])
        if not (numpy.all(numpy.isfinite(ref)) and numpy.all(numpy.isfinite(got))):
            continue
        used += 1
        worst = max(worst, float(numpy.max(numpy.abs(got - ref) / (1.0 + numpy.abs(ref)))))
    assert used == points, f"only {used} of {points} random points are off the singular set"
    assert worst <= tol, f"round trip error {worst:.3g} > {tol:g}"
    return worst
'''


def _footer(target: str) -> List[str]:
    out = SELFTEST.splitlines() + ["", ""]
    if target == "python-control":
        out += ["def flat_system(params=None):",
                '    """A control.flatsys.FlatSystem with these maps (needs python-control)."""',
                "    import control.flatsys",
                "    return control.flatsys.FlatSystem(forward, reverse, updfcn=updfcn, inputs=list(INPUTS),",
                "                                      states=list(STATES), outputs=len(FLAT_OUTPUT),",
                "                                      params=_params(params), name=MODEL)",
                "", ""]
    out += ['if __name__ == "__main__":', "    import sys",
            '    if "--selftest" in sys.argv[1:]:',
            '        print(f"selftest ok: round trip error {selftest():.3g}")',
            "    else:", '        print(__doc__)']
    return out
