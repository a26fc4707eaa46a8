"""Closed-form solutions of ODEs, exactly (the refuting side of the trusted
core, see docs/ARCHITECTURE.md).

A flow ``{x1'=f1, ..., xn'=fn & Q}`` has a closed form here when the system
is triangular and each equation is linear in its own variable with a
coefficient free of the state, ``x' = a*x + g(earlier, t)``. Then
``x(t) = e^(a t) (x0 + integral_0^t e^(-a s) g(s) ds)``. This covers the
polynomial (nilpotent) flows, where every ``a`` is 0, and the linear flows
with exponential solutions such as the drill's ``w' = (u - friction - c*w)/Jr``.
There the integrand is a sum of terms ``c * s^k * e^(b*s)``, integrated by
the formula for such terms (``integral_exp_poly``: exact, and ten to a hundred
times faster than ``sympy.integrate``, which gets every other integrand).
Every closed form is verified by differentiating it back (the residual must
come out exactly 0, by ``expand`` or else ``simplify``, and the value at
t = 0 must be x0); one that does not verify is not used.

The initial values stay symbolic (named as the variables themselves), so
one solution serves every start state with the same inputs. The rigorous
executor (``execute``) evaluates these expressions in exact or interval
arithmetic; ``flows`` turns them into numpy functions for simulation.

What it must never do: compute in floats, or return a closed form that did
not verify.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Dict, Optional, Tuple

import sympy

from .. import caches
from ..frontend import ir
from ..frontend.walk import term_symbols
from ..logic.lie import divisors
from . import rigorous
from .rigorous import NotRigorous, NotSimulable, to_sympy

TIME = sympy.Symbol("t#", real=True)          # '#': never a .kyx name
_S = sympy.Symbol("s#", real=True)


@dataclass(frozen=True)
class ExactForm:
    """x(t) for each evolving x, as sympy expressions in ``TIME`` and the
    initial values (symbols named as the variables). ``kind`` is
    "polynomial" or "exponential"."""
    exprs: Tuple[Tuple[str, object], ...]
    kind: str


def inputs_of(ode: ir.ODE) -> Tuple[str, ...]:
    """The symbols an ODE reads but does not change, sorted."""
    xs = {x for x, _ in ode.eqs}
    syms = set()
    for _, rhs in ode.eqs:
        term_symbols(rhs, syms)
    return tuple(sorted(syms - xs))


def defined(ode: ir.ODE, values: Dict[str, Fraction]) -> bool:
    """Is the right-hand side defined along every run with these exact
    inputs? Every divisor must be certainly non-zero; a divisor that changes
    along the flow is refused (sympy would cancel y/y to 1 and hide it)."""
    xs = {x for x, _ in ode.eqs}
    for _, rhs in ode.eqs:
        for dv in divisors(rhs):
            if term_symbols(dv) & xs:
                return False
            try:
                if rigorous.rcmp("!=", rigorous.rterm(dv, values), Fraction(0)) is not True:
                    return False
            except (NotRigorous, NotSimulable, ZeroDivisionError):
                return False
    return True


_CACHE: Dict[tuple, Tuple[ir.ODE, Optional[ExactForm]]] = caches.table(
    "closedform: exact forms")


def exact_closed_form(ode: ir.ODE, values: Dict[str, Fraction]) -> Optional[ExactForm]:
    """The verified closed form of ``ode`` with the inputs fixed to rational
    ``values``, or None if the ODE has none this module can find."""
    ins = inputs_of(ode)
    key = (id(ode),) + tuple(Fraction(values[n]) for n in ins)
    hit = _CACHE.get(key)
    # the entry keeps its ODE alive, so its id cannot be reused while it is
    # cached; the identity check guards against that all the same
    if hit is None or hit[0] is not ode:
        hit = _CACHE[key] = (ode, _solve(ode, {n: Fraction(values[n]) for n in ins}))
        if len(_CACHE) > 2000:
            _CACHE.clear()
    return hit[1]


def clear_cache() -> None:
    """Forget every solution (they are pure: only memory is at stake)."""
    _CACHE.clear()


def _solve(ode: ir.ODE, values: Dict[str, Fraction]) -> Optional[ExactForm]:
    if not defined(ode, values):
        return None
    sub = {sympy.Symbol(n, real=True): sympy.Rational(v.numerator, v.denominator)
           for n, v in values.items()}
    try:
        field = {x: sympy.sympify(to_sympy(rhs)).subs(sub) for x, rhs in ode.eqs}
    except (NotSimulable, ZeroDivisionError):
        return None
    if any(e.has(sympy.zoo, sympy.nan, sympy.oo) for e in field.values()):
        return None
    solved = solve_triangular(field, [x for x, _ in ode.eqs], False)
    if solved is None:
        return None
    xs = [x for x, _ in ode.eqs]
    return ExactForm(tuple((x, solved[x]) for x in xs), kind_of(solved))


def kind_of(solved: Dict[str, object]) -> str:
    """"exponential" if some solution has an ``exp``, else "polynomial"."""
    return "exponential" if any(e.has(sympy.exp) for e in solved.values()) else "polynomial"


@dataclass(frozen=True)
class Case:
    """One case of a closed form whose inputs are symbolic: where the
    symbols of ``zero`` have those values (each makes a divisor of the
    general solution zero) and the divisors ``nonzero`` are not zero, the
    flow's solution is ``solution`` (x -> x(t), verified like any other)."""
    zero: Tuple[Tuple[str, object], ...]
    nonzero: Tuple[object, ...]
    solution: Dict[str, object]


def parameter_divisors(solved: Dict[str, object]) -> Tuple[object, ...]:
    """The divisors of a solution (bases of negative powers), each free of
    the time: expressions of the inputs that the general formula assumes
    non-zero (``c`` in ``(e^(ct) - 1)/c``)."""
    out = []
    for e in solved.values():
        for p in sympy.preorder_traversal(e):
            if p.is_Pow and p.args[1].is_Integer and p.args[1] < 0:
                # factors free of the time (c - 2 in c*e^(ct) - 2*e^(ct))
                _, factors = sympy.factor_list(p.args[0])
                for b, _k in factors:
                    if not b.has(TIME) and not b.is_number and b not in out:
                        out.append(b)
    return tuple(sorted(out, key=sympy.default_sort_key))


def _zero_of(d):
    """(symbol, value) with d = 0 exactly where symbol = value: a symbol d
    is affine in with a non-zero rational coefficient; else None."""
    for sym in sorted(d.free_symbols, key=lambda x: x.name):
        try:
            p = sympy.Poly(sympy.expand(d), sym)
        except sympy.PolynomialError:
            continue
        if p.degree() != 1:
            continue
        a = p.coeff_monomial(sym)
        if a.is_Rational and a != 0:
            return sym, sympy.expand(sym - d / a)
    return None


def solve_cases(field: Dict[str, object], xs, depth: int = 3):
    """The closed forms of ``x' = field[x]`` with symbolic inputs, split on
    the divisors of the general solution: the general case (every divisor
    non-zero) and, for each divisor ``d`` affine in a symbol ``s``, the case
    ``s = value`` (where d = 0), solved again with that value substituted,
    up to ``depth`` splits deep. Returns (cases, open) with ``open`` the
    divisors whose zeros no case covers (empty: the cases cover every value
    of the inputs), or None when there is no general solution."""
    solved = solve_triangular(field, xs, True)
    if solved is None:
        return None
    divs = parameter_divisors(solved)
    cases = [Case((), divs, solved)]
    open_ = []
    for d in divs:
        z = _zero_of(d) if depth > 0 else None
        if z is None:
            open_.append(d)
            continue
        sym, value = z
        sub = {x: sympy.expand(e.xreplace({sym: value})) for x, e in field.items()}
        if any(e.has(sympy.zoo, sympy.nan, sympy.oo) for e in sub.values()):
            continue         # the right-hand side divides by it too: no run there
        inner = solve_cases(sub, xs, depth - 1)
        if inner is None:
            open_.append(d)
            continue
        more, deeper = inner
        open_ += [e for e in deeper if e not in open_]
        cases += [Case(((sym.name, value),) + c.zero, c.nonzero, c.solution) for c in more]
    return cases, tuple(open_)


_TRIANGULAR: Dict[tuple, Optional[Dict[str, object]]] = caches.table(
    "closedform: triangular solutions")


def solve_triangular(field: Dict[str, object], xs, symbolic: bool) -> Optional[Dict[str, object]]:
    """``_solve_triangular``, memoised on the field itself (sympy
    expressions compare and hash by structure): entries and models that
    share a flow (the drill's models 4 to 6) solve it once per process.
    Callers get a copy of the dict; the expressions are immutable."""
    key = (tuple((x, field[x]) for x in xs), bool(symbolic))
    if key not in _TRIANGULAR:
        if len(_TRIANGULAR) > 2000:
            _TRIANGULAR.clear()
        _TRIANGULAR[key] = _solve_triangular(field, xs, symbolic)
    hit = _TRIANGULAR[key]
    return None if hit is None else dict(hit)


def _solve_triangular(field: Dict[str, object], xs, symbolic: bool) -> Optional[Dict[str, object]]:
    """Solve ``x' = field[x]`` (sympy right-hand sides) for a triangular
    system, each equation linear in its own variable with a coefficient
    free of the state; verified by differentiating back. ``symbolic``: the
    coefficients may hold input symbols (integrated for the generic case;
    the result may then divide by an input that is zero for some values).
    Returns x -> x(t) in ``TIME`` and the initial values, or None where the
    system is not solvable so."""
    sym = {x: sympy.Symbol(x, real=True) for x in xs}
    state = set(sym.values())
    solved: Dict[str, object] = {}
    pending = list(xs)
    conds = {"conds": "none"} if symbolic else {}
    while pending:
        for x in pending:
            e = field[x]
            others = {y for y in xs if y != x and e.has(sym[y])}
            if not others <= set(solved):
                continue
            try:
                poly = sympy.Poly(sympy.expand(e), sym[x])
            except sympy.PolynomialError:
                return None
            if poly.degree() > 1:
                return None
            a = poly.coeff_monomial(sym[x]) if poly.degree() == 1 else sympy.Integer(0)
            if a.free_symbols & state or (a.free_symbols and not symbolic):
                return None                    # coefficient depends on the state
            g = (e - a * sym[x]).subs({sym[y]: solved[y] for y in others})
            g_s = sympy.expand(g.subs(TIME, _S))
            integrand = g_s if a == 0 else sympy.expand(sympy.exp(-a * _S) * g_s)
            integral = integral_exp_poly(integrand, _S, TIME, symbolic)
            if integral is None:           # not a sum of c*s^k*e^(b*s): sympy's integrator
                integral = sympy.integrate(integrand, (_S, 0, TIME), **conds)
            sol = sym[x] + integral if a == 0 else sympy.exp(a * TIME) * (sym[x] + integral)
            if integral.has(sympy.Integral) or integral.has(sympy.Piecewise):
                return None
            solved[x] = sympy.expand(sol)
            pending.remove(x)
            break
        else:
            return None                         # not triangular
    # verify: d/dt x(t) = f(x(t)) and x(0) = x0, exactly
    at = {sym[x]: solved[x] for x in xs}
    for x in xs:
        residual = sympy.diff(solved[x], TIME) - field[x].xreplace(at)
        if not _is_zero(residual):
            return None
        if not _is_zero(solved[x].subs(TIME, 0) - sym[x]):
            return None
    return solved


def _is_zero(e) -> bool:
    """Is ``e`` exactly 0? ``expand`` decides most residuals (sums of
    monomials times exponentials cancel term by term); only where it leaves
    something does ``simplify`` get its (much slower) try. Both are exact:
    an expression counts as 0 only when sympy rewrote it to the number 0."""
    e = sympy.expand(e)
    return e == 0 or sympy.simplify(e) == 0


def integral_exp_poly(g, s, upper, symbolic: bool):
    """``integral_0^upper g ds`` exactly, for ``g`` an expanded sum of terms
    ``c * s^k * e^(b*s + d)`` (``c``, ``b``, ``d`` free of ``s``, ``k`` a
    natural number); None for any other ``g`` (the caller then asks
    ``sympy.integrate``). By parts, for b != 0:
    ``integral_0^T s^k e^(b s) ds = e^(b T) sum_(j=0..k) (-1)^j k!/(k-j)! T^(k-j)/b^(j+1)
    - (-1)^k k!/b^(k+1)``, and ``T^(k+1)/(k+1)`` for b = 0. A rate ``b``
    with symbols is taken as non-zero, as ``sympy.integrate(..., conds="none")``
    takes it (the generic case; ``solve_cases`` splits on its zeros), and
    only when ``symbolic``: otherwise such a term gets None, as sympy would
    answer with a Piecewise that the caller refuses."""
    total = sympy.Integer(0)
    for term in sympy.Add.make_args(g):
        coeff, k, arg = [], 0, sympy.Integer(0)
        for f in sympy.Mul.make_args(term):
            if not f.has(s):
                coeff.append(f)
            elif f == s:
                k += 1
            elif f.is_Pow and f.base == s and f.exp.is_Integer and f.exp > 0:
                k += int(f.exp)
            elif isinstance(f, sympy.exp):
                arg += f.args[0]
            else:
                return None
        c = sympy.Mul(*coeff)
        if arg == 0:
            total += c * upper ** (k + 1) / (k + 1)
            continue
        arg = sympy.expand(arg)
        b = sympy.diff(arg, s)
        d = sympy.expand(arg - b * s)
        if b.has(s) or d.has(s):
            return None                    # not linear in s
        if b == 0:
            total += c * sympy.exp(d) * upper ** (k + 1) / (k + 1)
            continue
        if b.free_symbols and not symbolic:
            return None
        ebt = sympy.exp(b * upper)
        fk = sympy.factorial(k)
        # 1/b^n written (-1)^n/(-b)^n where -b reads better (c - 2 rather
        # than 2 - c), the form sympy.integrate gives, so that the closed
        # forms (and the queries built on them) come out as they did before
        # and with a rational content taken out (3/(3c - 2), not 1/(c - 2/3))
        sign, base = (-1, -b) if b.could_extract_minus_sign() else (1, b)
        content, base = base.as_content_primitive()
        sign = sign / content
        part = sum(((-1) ** j * fk / sympy.factorial(k - j)) * upper ** (k - j)
                   * sign ** (j + 1) / base ** (j + 1) for j in range(k + 1))
        total += c * sympy.exp(d) * (ebt * part - (-1) ** k * fk * sign ** (k + 1)
                                     / base ** (k + 1))
    return sympy.expand(total)
