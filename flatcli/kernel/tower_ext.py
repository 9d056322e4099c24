"""log and atan of arguments over radical constants: primitives of the tower over E = Q(c^(1/q), …) (issue 19).

kernel/tower.py's canonical primitives are log|f| for f irreducible over Q and arg g for g
irreducible over Q(i); an argument with a radical constant (atan(√3·x), log(x + √3),
log(1 + 5^(1/3)·x²)) is none of them.  Such an atom is a primitive θ over the field
K = E(x) (E the model's constants): ∂θ = ∂f/f for θ = log|f|, ∂θ = ∂a/(1 + a²) for θ = atan a.

**When a random value is valid.**  Every primitive of the tower is of logarithmic type: its
derivative is a Q̄-linear combination of logarithmic derivatives dh/h (log|f| = Re log f,
atan a = Im log(1 + i·a), arg g = Im log g).  For such θ_1, …, θ_n, Kolchin-Ostrowski (Ostrowski
1946; Kolchin 1968, Ann. of Math. 88) says they are algebraically dependent over C(x) iff
Σ c_i θ_i ∈ C(x) for constants c_i not all zero; then Σ c_i dθ_i = dk with k ∈ C(x), and as the
left side has only simple poles with the residues Σ c_i·ord(h), a derivative of a rational
function none, k is constant and Σ c_i dθ_i = 0.  So the θ_i are algebraically independent --
each may take an independent random value, constants included -- **iff their gradients are
linearly independent over the constants**, which :func:`gradients_independent` decides by the
rank of the gradient matrix at n + 1 auxiliary random points of GF(p)^N, read in the model's
field GF(p^K) (kernel/extension.py; Schwartz-Zippel bounds the chance of a wrong rank).

Dependent atoms are **not merged** here (as kernel/tower_args.py merges atan x and atan(1/x)):
when a new primitive over E is dependent on the ones met at the point (atan(√3·x) and
atan(1/(√3·x)), log(x² − 3) with log(x − √3) and log(x + √3)), the evaluation raises NotExact
and the caller falls back to numbers (counted in ``numeric_fallbacks``): an identity among the
atoms is never read as independent.  The check runs whenever a primitive joins a point's tower
that holds one over E (:class:`flatcli.kernel.tower.Tower`'s ``ext_check``).  The branch
convention is kernel/tower.py's: log means log|·| (a sign is a constant of log|f|, f is kept
with no extractable minus sign), atan is odd.
"""
from __future__ import annotations

import contextlib
import functools
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import sympy

from .extension import ModPk, constant_root
from .field_echelon import reduced_row_echelon
from .tower import (AUX_POINT_KEY, PRIME, NotExact, SingularPoint, Tower, atan_decomposition, log_mod, log_parts,
                    odd_normal, over_radicals, primitive_gradients, radical_parts, seeded_residue)

EXT_KINDS = ("logx", "atanx")


@functools.lru_cache(maxsize=4096)
def ext_log_parts(arg: sympy.Expr) -> Tuple[Tuple[str, object, sympy.Rational], ...]:
    """log|arg| = Σ c·(part) as kernel/tower.py's :func:`~flatcli.kernel.tower.log_parts` (parts
    "prime", "log", "value"), plus ("logx", f) for a factor f over radical constants (f with no
    extractable minus sign: log|−f| = log|f|); log_parts itself when there is no such factor."""
    parts: Dict[Tuple[str, object], sympy.Rational] = {}
    found = False
    for factor in sympy.Mul.make_args(sympy.factor_terms(arg)):
        b, e = factor.as_base_exp()
        if not e.is_Rational:
            raise NotExact(f"log of {factor}")
        if b.is_Integer or not over_radicals(b):
            subparts = log_parts(factor)
            for kind, obj, c in subparts:
                parts[(kind, obj)] = parts.get((kind, obj), 0) + c
            continue
        f = sympy.expand(b)
        if f.could_extract_minus_sign():
            f = sympy.expand(-f)
        parts[("logx", f)] = parts.get(("logx", f), 0) + e
        found = True
    if not found:                   # log(√3·x) = log 3 / 2 + log|x|: kernel/tower.py's parts
        return log_parts(arg)
    out = tuple((kind, obj, sympy.Rational(c)) for (kind, obj), c in parts.items() if c)
    return tuple(sorted(out, key=lambda t: (t[0], sympy.default_sort_key(sympy.sympify(t[1])))))


@functools.lru_cache(maxsize=4096)
def ext_atan_normal(arg: sympy.Expr) -> Tuple[int, sympy.Expr]:
    """atan(arg) = sign·atan(a), a = arg over a common denominator with no extractable minus sign
    (NotExact unless ``arg`` is over radical constants)."""
    if not over_radicals(arg):
        raise NotExact(f"atan of {arg}")
    return odd_normal(arg)


def ext_value(e: sympy.Expr, vals: Dict[sympy.Symbol, int]):
    """The value of a rational function over radical constants in GF(p^K) at the coordinates
    ``vals`` (the roots of kernel/extension.py: one embedding of E)."""
    if e.is_Rational:
        return ModPk((int(e.p) * pow(int(e.q), PRIME - 2, PRIME),))
    if e.is_Symbol:
        return ModPk((vals[e],))
    if e.is_Add:
        out = ModPk()
        for a in e.args:
            out = out + ext_value(a, vals)
        return out
    if e.is_Mul:
        out = ModPk((1,))
        for a in e.args:
            out = out * ext_value(a, vals)
        return out
    if e.is_Pow and e.args[1].is_Integer:
        b = ext_value(e.args[0], vals)
        if not b and e.args[1] < 0:
            raise SingularPoint("pole")
        return b ** int(e.args[1])
    if e.is_Pow and e.args[0].is_Integer:
        out = ModPk((1,))
        for part in radical_parts(e.args[0], sympy.Rational(e.args[1]), extension=True):
            if part[0] is None:
                out = out * (-1) ** part[2]
                continue
            _, f, whole, q, r = part
            out = out * ModPk((int(f),)) ** whole * (constant_root(int(f), q) ** r if r else 1)
        return out
    raise NotExact(f"{e} is not rational over radical constants")


def _gradients(kind: str, f: sympy.Expr):
    return primitive_gradients({"logx": "log", "atanx": "atan"}.get(kind, kind), f)


@functools.lru_cache(maxsize=1024)
def gradients_independent(items: Tuple[Tuple[str, sympy.Expr], ...]) -> bool:
    """Whether the primitives ((kind, f), ...) -- "log", "arg" of kernel/tower.py, "logx", "atanx"
    of this module -- have gradients linearly independent over the constants: the rank of the
    gradient matrix at len(items) + 1 auxiliary random points, in GF(p^K) (module docstring)."""
    n = len(items)
    grads = [dict(_gradients(k, f)) for k, f in items]
    syms = sorted(set().union(*[g.keys() for g in grads]), key=lambda s: s.name)
    rows: List[list] = []
    tries = 0
    while len(rows) < (n + 1) * max(1, len(syms)) and tries < 4 * (n + 1):
        tries += 1
        vals = {s: seeded_residue(1, tries, f"{AUX_POINT_KEY}-ext:{s.name}") for s in syms}
        try:
            rows += [[ext_value(g.get(s, sympy.Integer(0)), vals) for g in grads] for s in syms]
        except SingularPoint:
            continue
    return len(reduced_row_echelon(rows)[1]) == n


def check_tower(tower: Tower) -> None:
    """NotExact when the primitives met at the point (those over Q and those over E) are not
    independent (module docstring: the caller falls back to numbers)."""
    key = sympy.default_sort_key
    items = tuple(sorted(set(tower.primitives) | set(tower.ext_primitives), key=lambda t: (t[0], key(t[1]))))
    if not gradients_independent(items):
        raise NotExact("dependent primitives over radical constants: " + ", ".join(f"{k}({f})" for k, f in items))


def _ext_primitive(tower: Tower, kind: str, f: sympy.Expr, check: bool = True) -> int:
    """The seeded value of the primitive (kind, f) over E, after the independence check of the
    point's primitives (NotExact where a dependency was found: Tower.ext_dependent).  Inside
    :func:`trusted` (or ``check`` False) the check is left to the caller, who has checked every
    primitive its values combine (kernel/ring.py: :func:`require_independent` on the model); the
    next checked use at the point checks again (Tower.ext_unchecked)."""
    trust = not check or tower.trusted
    if not trust and tower.ext_dependent:
        raise NotExact("dependent primitives over radical constants at this point")
    if (kind, f) not in tower.ext_primitives:
        tower.ext_primitives.append((kind, f))
        tower.ext_check = check_tower
        tower.ext_unchecked = True
    if not trust and tower.ext_unchecked:
        try:
            check_tower(tower)
        except NotExact:
            tower.ext_dependent = True
            raise
        tower.ext_unchecked = False
    tower.note("log" if kind == "logx" else "atanx", f)
    return tower.generator(kind, f)


@contextlib.contextmanager
def trusted(tower: Optional[Tower]):
    """Values of the tower read without the per-point independence check (module docstring), for a
    caller that checked its primitives itself (kernel/ring.py); no tower (None): nothing to do."""
    if tower is None:
        yield tower
        return
    tower.trusted += 1
    try:
        yield tower
    finally:
        tower.trusted -= 1


def ext_log_mod(arg: sympy.Expr, tower: Tower, value: Callable[[sympy.Expr], int], check: bool = True) -> int:
    """log|arg| in GF(p) for an argument with factors over radical constants (:func:`ext_log_parts`)."""
    return log_mod(arg, tower, value, ext_log_parts(arg), lambda kind, f: _ext_primitive(tower, kind, f, check))


def ext_atan_mod(arg: sympy.Expr, tower: Tower, check: bool = True) -> int:
    """atan(arg) in GF(p) for an argument over radical constants: ±(its primitive's value)."""
    sign, a = ext_atan_normal(arg)
    return sign * _ext_primitive(tower, "atanx", a, check) % PRIME


def atoms_independent(logs: Sequence[sympy.Expr], atans: Sequence[sympy.Expr]) -> bool:
    """Whether the primitives of the log and atan atoms (arguments ``logs``, ``atans``) -- the
    canonical ones over Q of kernel/tower.py and those over radical constants -- are independent
    (:func:`gradients_independent`; True without primitives over radical constants: kernel/tower.py
    merges the others)."""
    items = set()
    for a in logs:
        parts = ext_log_parts(a) if over_radicals(a) else log_parts(a)
        items.update(("log" if k == "log" else k, f) for k, f, _ in parts if k in ("log", "logx"))
    for a in atans:
        if over_radicals(a):
            items.add(("atanx", ext_atan_normal(a)[1]))
        else:
            items.update(("arg", g) for g, _ in atan_decomposition(a)[0])
    if not any(k in EXT_KINDS for k, _ in items):
        return True
    key = sympy.default_sort_key
    return gradients_independent(tuple(sorted(items, key=lambda t: (t[0], key(t[1])))))


def require_independent(logs: Sequence[sympy.Expr], atans: Sequence[sympy.Expr]) -> None:
    """NotExact unless :func:`atoms_independent` (kernel/ring.py refuses such a model)."""
    if not atoms_independent(logs, atans):
        raise NotExact("dependent primitives over radical constants")


def ext_items(exprs: Sequence[sympy.Expr]) -> List[Tuple[str, sympy.Expr]]:
    """The primitives over radical constants of the expressions (for tests and reports), sorted."""
    out = set()
    for e in exprs:
        for a in sympy.sympify(e).atoms(sympy.log, sympy.atan):
            try:
                if isinstance(a, sympy.atan):
                    out.add(("atanx", ext_atan_normal(a.args[0])[1]))
                else:
                    out.update((k, f) for k, f, _ in ext_log_parts(a.args[0]) if k == "logx")
            except NotExact:
                continue
    return sorted(out, key=lambda t: (t[0], sympy.default_sort_key(t[1])))
