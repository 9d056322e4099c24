"""GF(p⁶) = GF(p)[τ]/(τ⁶ − g) for the roots of constants that are not residues mod p (issue 19).

The zero tests and ranks of :mod:`flatcli.kernel.generic` read a model's field through a ring
homomorphism into a finite field at a random point (Schwartz-Zippel holds over any field: a
non-zero element of degree d vanishes at a random point of F^N with probability ≤ d/|F|).  For
p = 2^61 − 1 the constants √3, √7 (3, 7 are not squares: p ≡ 1 mod 3, p ≡ 3 mod 4) and 5^(1/3)
(5 is not a cube) have no image in GF(p); they have one in an extension of GF(p).  Here one
extension serves them all:

* **The field.**  g = 37 generates GF(p)^× (kernel/tower_roots.py), so it is neither a square nor a
  cube, and as 6 | p − 1 (and 4 ∤ 6) X⁶ − g is irreducible over GF(p) (Capelli's criterion; Lang,
  *Algebra*, VI §9, Thm. 9.1).  GF(p⁶) = GF(p)[τ], τ⁶ = g, contains the subfields GF(p²) = GF(p)[τ³]
  and GF(p³) = GF(p)[τ²]; an element is the tuple of its 6 coordinates on 1, τ, ..., τ⁵.  Its
  automorphisms over GF(p) are σ_i(τ) = ζ^i τ (ζ = g^((p−1)/6), a primitive 6th root of unity in
  GF(p)); 1/a = Π_(i=1..5) σ_i(a) / N(a) with the norm N(a) = Π σ_i(a) ∈ GF(p).
* **The roots** (:func:`constant_root`).  For a prime c write c = g^m and j = m mod 6 (from the
  characters c^((p−1)/2), c^((p−1)/3)).  Then c·g^(−j) is a 6th power in GF(p) and
  ρ₆(c) = τ^j·ζ^i·r₀, r₀ = residue_root(c·g^(−j), 6), is a 6th root of c; ρ(c, q) = ρ₆(c)^(6/q) for
  q | 6, so ρ(c, 6)^(6/q') = ρ(c, q') for every divisor q' of q -- property (C) of
  kernel/tower_roots.py.  i ∈ [0, 6) is the first one for which ρ(c, q) = residue_root(c, q) for
  every q | 6 for which c is a q-th power residue (c a square: ρ₆³ = g^(j/2) ζ^(3i) r₀³ fixes ζ^(3i) =
  ±1; c a cube: ρ₆² fixes ζ^(2i) ∈ μ₃; only one of the two applies when j ≠ 0): so the roots
  that GF(p) has are the same in GF(p⁶), and a value computed in GF(p) may meet one computed here.
  Q(c_1^(1/N_1), …) is a field of degree Π N_i (Besicovitch 1940), and any choice of a root of
  X^(N_i) − c_i per prime gives a ring homomorphism of it into GF(p⁶): with the consistency (C) the
  evaluation of every radical of the model is that homomorphism, in every expression.  Orders
  q ∤ 6 of a non-residue (3^(1/4), 5^(1/9)) have no root here (NotExact; numeric as before).
* **The subfield of a model** (:func:`subfield_degree`): the values of a model whose constant roots
  are square roots only lie in GF(p²) = span(1, τ³); the series of the certificate
  (kernel/series_ext.py) compute in the smallest subfield GF(p^L) that holds the model's constants,
  with the basis 1, β, …, β^(L−1), β = τ^(6/L), β^L = g (:func:`to_subfield`).
"""
from __future__ import annotations

import functools
from fractions import Fraction
from typing import Iterable, Optional, Sequence, Tuple

from .tower import NotExact, SingularPoint
from .tower_roots import PRIME, PRIMITIVE_ROOT, residue_root

DEGREE = 6
G = PRIMITIVE_ROOT                                  # τ⁶ = g
ZETA = pow(G, (PRIME - 1) // DEGREE, PRIME)         # a primitive 6th root of unity in GF(p)
Coords = Tuple[int, ...]


def _inv(v: int) -> int:
    if v % PRIME == 0:
        raise SingularPoint("division by zero")
    return pow(v, PRIME - 2, PRIME)


def coords_mul(a: Sequence[int], b: Sequence[int], k: int = DEGREE, g: int = G) -> Coords:
    """The product in GF(p)[β]/(β^k − g) of coordinate vectors (zero coordinates skipped)."""
    out = [0] * k
    bs = [(j, y) for j, y in enumerate(b) if y]
    for i, x in enumerate(a):
        if not x:
            continue
        for j, y in bs:
            s = i + j
            if s >= k:
                out[s - k] += g * x * y
            else:
                out[s] += x * y
    return tuple(v % PRIME for v in out)


def conjugate(a: Sequence[int], i: int, k: int = DEGREE) -> Coords:
    """σ_i(a) with σ_i(β) = ζ_k^i β (ζ_k a primitive k-th root of unity in GF(p), k | 6)."""
    z = pow(ZETA, DEGREE // k * i, PRIME)
    out, w = [], 1
    for x in a:
        out.append(x * w % PRIME)
        w = w * z % PRIME
    return tuple(out)


def coords_inverse(a: Sequence[int], k: int = DEGREE, g: int = G) -> Coords:
    """1/a = Π_(i≥1) σ_i(a) / N(a) (the norm N(a) = a·Π_(i≥1) σ_i(a) lies in GF(p))."""
    if not any(x % PRIME for x in a):
        raise SingularPoint("division by zero")
    if not any(x % PRIME for x in a[1:]):
        return (_inv(a[0]),) + (0,) * (k - 1)
    rest = conjugate(a, 1, k)
    for i in range(2, k):
        rest = coords_mul(rest, conjugate(a, i, k), k, g)
    norm = coords_mul(a, rest, k, g)[0]
    n = _inv(norm)
    return tuple(x * n % PRIME for x in rest)


class ModPk:
    """An element of GF(p⁶) = GF(p)[τ]/(τ⁶ − g) (module docstring): field operations with ints,
    Fractions and ModPk; ==, !=, hash, bool.  No order and no rational reconstruction
    (``numerator`` raises NotExact: callers fall back)."""
    __slots__ = ("c",)

    def __init__(self, c: Iterable[int] = (0,)):
        c = tuple(x % PRIME for x in c)
        self.c = c + (0,) * (DEGREE - len(c))

    @staticmethod
    def lift(x) -> "ModPk":
        """x as an element of GF(p⁶) (ints and Fractions by their residues)."""
        if isinstance(x, ModPk):
            return x
        if isinstance(x, int):
            return ModPk((x,))
        if isinstance(x, Fraction):
            return ModPk((x.numerator * _inv(x.denominator),))
        raise TypeError(f"ModPk and {type(x).__name__}")

    def __add__(self, o):
        o = ModPk.lift(o)
        return ModPk(x + y for x, y in zip(self.c, o.c))

    __radd__ = __add__

    def __sub__(self, o):
        o = ModPk.lift(o)
        return ModPk(x - y for x, y in zip(self.c, o.c))

    def __rsub__(self, o):
        return ModPk.lift(o) - self

    def __mul__(self, o):
        o = ModPk.lift(o)
        return ModPk(coords_mul(self.c, o.c))

    __rmul__ = __mul__

    def inverse(self) -> "ModPk":
        """1/z (SingularPoint for 0)."""
        return ModPk(coords_inverse(self.c))

    def __truediv__(self, o):
        return self * ModPk.lift(o).inverse()

    def __rtruediv__(self, o):
        return ModPk.lift(o) * self.inverse()

    def __pow__(self, k: int, modulus: Optional[int] = None):
        """z**k; ``pow(z, k, PRIME)`` is z**k too, except Fermat's inverse idiom of GF(p) code,
        pow(z, PRIME − 2, PRIME), which is 1/z (code written for GF(p) values, kernel/ring.py and
        the echelons, then runs on values in GF(p⁶) unchanged)."""
        if modulus is not None:
            if modulus != PRIME:
                raise TypeError("ModPk powers modulo another number than p")
            if k == PRIME - 2:
                return self.inverse()
        z, out = (self if k >= 0 else self.inverse()), ModPk((1,))
        k = abs(k)
        while k:
            if k & 1:
                out = out * z
            z, k = z * z, k >> 1
        return out

    def __neg__(self):
        return ModPk(-x for x in self.c)

    def __mod__(self, modulus: int):
        """z mod p = z (the coordinates are reduced): GF(p) code's ``x % PRIME`` runs unchanged."""
        if modulus != PRIME:
            raise TypeError("ModPk modulo another number than p")
        return self

    def __bool__(self):
        return any(self.c)

    def __eq__(self, o):
        try:
            o = ModPk.lift(o)
        except (TypeError, SingularPoint):
            return NotImplemented
        return self.c == o.c

    def __hash__(self):
        return hash(self.c)

    @property
    def in_base(self) -> bool:
        """Whether the element lies in GF(p)."""
        return not any(self.c[1:])

    @property
    def numerator(self):
        """No rational preimage is read from GF(p⁶): NotExact (callers fall back)."""
        raise NotExact("a value in GF(p^6)")

    denominator = numerator

    def __repr__(self):
        return f"ModPk({self.c})"


TAU = ModPk((0, 1))


def _class_mod6(c: int) -> int:
    """j ∈ [0, 6) with c = g^m, j = m mod 6 (from the quadratic and cubic characters of c)."""
    two = 0 if pow(c, (PRIME - 1) // 2, PRIME) == 1 else 1
    chi = pow(c, (PRIME - 1) // 3, PRIME)
    omega = pow(G, (PRIME - 1) // 3, PRIME)
    three = next(t for t in range(3) if pow(omega, t, PRIME) == chi)
    return next(j for j in range(6) if j % 2 == two and j % 3 == three)


@functools.lru_cache(maxsize=1024)
def sixth_root(c: int) -> ModPk:
    """ρ₆(c): the 6th root of the prime ``c`` of the module docstring (agrees with
    residue_root(c, q) for every q | 6 for which c is a q-th power residue)."""
    c %= PRIME
    j = _class_mod6(c)
    r0 = residue_root(c * pow(_inv(G), j, PRIME) % PRIME, 6)
    tau_j = TAU ** j
    for i in range(6):
        rho = tau_j * (pow(ZETA, i, PRIME) * r0 % PRIME)
        if j % 2 == 0 and rho ** 3 != residue_root(c, 2):
            continue
        if j % 3 == 0 and rho ** 2 != residue_root(c, 3):
            continue
        return rho
    raise AssertionError("no consistent 6th root")      # (excluded by the docstring's argument)


def constant_root(c: int, q: int) -> ModPk:
    """ρ(c, q) in GF(p⁶) for a prime ``c``: residue_root(c, q) where c is a q-th power residue,
    else ρ₆(c)^(6/q) for q | 6; NotExact for other orders (module docstring)."""
    r = residue_root(c, q)
    if r is not None:
        return ModPk((r,))
    if DEGREE % q:
        raise NotExact(f"{q}-th root of {c}: neither in GF(p) nor in GF(p^6)")
    return sixth_root(c) ** (DEGREE // q)


def subfield_degree(values: Iterable[ModPk]) -> int:
    """The degree L of the smallest subfield GF(p^L) ⊂ GF(p⁶) (L | 6) holding the values: the
    coordinates on τ^i, i not a multiple of 6/L, are 0."""
    used = set()
    for v in values:
        used.update(i for i, x in enumerate(v.c) if x)
    for L in (1, 2, 3, 6):
        if all(i % (DEGREE // L) == 0 for i in used):
            return L
    return DEGREE


def to_subfield(v: ModPk, L: int) -> Coords:
    """The coordinates of v on 1, β, …, β^(L−1), β = τ^(6/L) (NotExact outside GF(p^L))."""
    step = DEGREE // L
    if any(x for i, x in enumerate(v.c) if i % step):
        raise NotExact("a value outside the model's subfield")
    return v.c[::step]
