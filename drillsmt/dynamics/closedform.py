"""Closed-form solutions of ODEs, exactly (the refuting side of the trusted
core, see docs/ARCHITECTURE.md).

A flow ``{x1'=f1, ..., xn'=fn & Q}`` has a closed form here when the system
is triangular and each equation is linear in its own variable with a
coefficient free of the state, ``x' = a*x + g(earlier, t)``. Then
``x(t) = e^(a t) (x0 + integral_0^t e^(-a s) g(s) ds)``. This covers the
polynomial (nilpotent) flows, where every ``a`` is 0, and the linear flows
with exponential solutions such as the drill's ``w' = (u - friction - c*w)/Jr``.

Closed forms are IR terms (``frontend.ir``): x(t) in the time ``TIME``
(the variable "t#", '#' is in no .kyx name), the initial values (named as
the variables themselves, so one solution serves every start state with the
same inputs) and the inputs, with ``exp(r*t#)`` for the exponentials. One
representation for every consumer: the rigorous executor (``execute``)
evaluates them with ``rigorous.rterm``, BMC encodes them, ``flows`` turns
them into numpy functions for simulation (through sympy, there).

Two solvers, both exact:

- the first (``_solve_rat``) needs no sympy: it computes in ``logic.poly``'s
  exact rational functions (Fraction coefficients), with each exponential
  ``e^(r t)`` a symbol of its own (lie's "fn#k", d/dt E = r*E; a product of
  them is the one of the summed rate), so that the solutions are sums of
  ``c(inputs) * t^k * E`` whose integral has the closed formula of
  ``integral_exp_poly`` (r = 0: t^(k+1)/(k+1)). It takes the fields whose
  right-hand sides are rational functions of the state, the inputs and
  numbers, with denominators free of the state;
- where that one does not apply (a function of the inputs, a root, a
  denominator with an earlier variable), the sympy solver of before
  (``sympy.integrate`` beyond ``integral_exp_poly``), sympy imported only
  then; its solutions come back as IR (``logic.lie.from_sympy``).

Every closed form is verified before it is returned: d/dt x(t) - f(x(t))
must be exactly 0 (as a rational function, the derivative of each
exponential by the chain rule from its IR argument; in the sympy solver by
``expand`` or else ``simplify``) and the value at t = 0 must be x0; one
that does not verify is not used. With symbolic inputs (``solve_cases``)
the general solution divides by expressions of the inputs (``c`` in
``(e^(ct) - 1)/c``): those divisors are returned, and a divisor affine in a
symbol gets its own case (c = 0), solved again.

What it must never do: compute in floats, or return a closed form that did
not verify.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Dict, List, Optional, Tuple

from .. import caches
from ..frontend import ir, printer
from ..frontend.walk import constant_value, nodes, substitute, term_symbols
from ..logic import lie
from ..logic.lie import NotDifferentiable, divisors, to_ir, to_rat
from ..logic.poly import Poly, Rat
from . import rigorous
from .rigorous import NotRigorous, NotSimulable

TIME_NAME = "t#"                 # '#': never a .kyx name
# monomials an integrand with symbolic inputs may have (the drill's have 4;
# 248 over the rates p - q, p*q, p + q took 20 s of exact gcds, which no
# query's time limit bounds): beyond, no general solution (BMC says so)
MAX_SYMBOLIC_TERMS = 64
TIME = ir.Var(TIME_NAME)


@dataclass(frozen=True)
class ExactForm:
    """x(t) for each evolving x, as IR terms in ``TIME`` and the initial
    values (variables named as the evolving ones). ``kind`` is
    "polynomial" or "exponential"."""
    exprs: Tuple[Tuple[str, ir.Term], ...]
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
    along the flow is refused (a solver would cancel y/y to 1 and hide it)."""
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
    fixed = {n: ir.Number(v) for n, v in values.items()}
    field = {x: substitute(rhs, fixed) for x, rhs in ode.eqs}
    xs = [x for x, _ in ode.eqs]
    # again with the inputs substituted: ``x^c`` divides by x only once c is
    # -2 (its closed form y + 1/x - 1/(x + t) would cross the pole at x = 0)
    if not defined(ir.ODE(tuple(field.items()), ode.domain), {}):
        return None
    solved = solve_triangular(field, xs, False)
    if solved is None:
        return None
    if any(TIME_NAME in term_symbols(d) for e in solved.values() for d in divisors(e)):
        return None        # a pole in the time could lie inside the flow
    return ExactForm(tuple((x, solved[x]) for x in xs), kind_of(solved))


def kind_of(solved: Dict[str, ir.Term]) -> str:
    """"exponential" if some solution has an ``exp``, else "polynomial"."""
    return "exponential" if any(isinstance(n, ir.FuncApp) and n.name == "exp"
                                for e in solved.values() for n in nodes(e)) \
        else "polynomial"


@dataclass(frozen=True)
class Case:
    """One case of a closed form whose inputs are symbolic: where the
    symbols of ``zero`` have those values (each makes a divisor of the
    general solution zero) and the divisors ``nonzero`` are not zero, the
    flow's solution is ``solution`` (x -> x(t), verified like any other).
    All IR terms."""
    zero: Tuple[Tuple[str, ir.Term], ...]
    nonzero: Tuple[ir.Term, ...]
    solution: Dict[str, ir.Term]


def _primitive(f: Poly) -> Poly:
    """A monic factor with integer coefficients and no common content
    (3*c - 2 rather than c - 2/3: the divisor as it reads best)."""
    den = 1
    for c in f.terms.values():
        den = den * c.denominator // math.gcd(den, c.denominator)
    g = f.scale(Fraction(den))
    num = 0
    for c in g.terms.values():
        num = math.gcd(num, c.numerator)
    return g.scale(Fraction(1, num)) if num > 1 else g


def parameter_divisors(solved: Dict[str, ir.Term]) -> Tuple[ir.Term, ...]:
    """The divisors of a solution, each free of the time: the irreducible
    factors the exact rational arithmetic keeps in its denominators (a
    symbol, or a polynomial of the inputs), which the general formula
    assumes non-zero (``c`` in ``(e^(ct) - 1)/c``). A divisor that is no
    rational function of the inputs is kept as it is."""
    factors: List[Poly] = []
    others: List[ir.Term] = []
    for e in solved.values():
        for d in divisors(e):
            if TIME_NAME in term_symbols(d):
                continue
            for part in _product_parts(d):
                try:
                    inv = Rat.const(1) / to_rat(part)
                except (NotDifferentiable, ZeroDivisionError):
                    if constant_value(part) is None and part not in others:
                        others.append(part)
                    continue
                for f, _ in inv.den:
                    p = _primitive(f)
                    if p not in factors:
                        factors.append(p)
    out = [to_ir(Rat(p)) for p in factors] + others
    return tuple(sorted(out, key=printer.term))


def _product_parts(d: ir.Term) -> List[ir.Term]:
    """The factors of a product as written (a denominator as ``to_ir``
    writes it: factor^e * ...), so that (3c - 2)^2 * J gives 3c - 2 and J
    rather than their expanded product."""
    if isinstance(d, ir.BinOp) and d.op == "*":
        return _product_parts(d.left) + _product_parts(d.right)
    if isinstance(d, ir.BinOp) and d.op == "^":
        n = constant_value(d.right)
        if n is not None and n.denominator == 1 and n > 0:
            return _product_parts(d.left)
    return [d]


def _zero_of(d: ir.Term):
    """(symbol, value) with d = 0 exactly where symbol = value: a symbol d
    is affine in with a non-zero rational coefficient; else None."""
    try:
        r = to_rat(d)
    except NotDifferentiable:
        return None
    if r.den:
        return None
    p = r.num
    for sym in sorted(p.symbols()):
        if "#" in sym or p.degree(sym) != 1:
            continue
        a = p.coeff(sym, 1).constant()
        if a is None or a == 0:
            continue
        value = Poly.var(sym) - p.scale(1 / a)
        return sym, to_ir(Rat(value))
    return None


def _divides_by_zero(rhs: ir.Term) -> bool:
    for d in divisors(rhs):
        try:
            if to_rat(d).is_zero():
                return True
        except NotDifferentiable:
            continue
    return False


def solve_cases(field: Dict[str, ir.Term], xs, depth: int = 3):
    """The closed forms of ``x' = field[x]`` (IR right-hand sides) with
    symbolic inputs, split on the divisors of the general solution: the
    general case (every divisor non-zero) and, for each divisor ``d``
    affine in a symbol ``s``, the case ``s = value`` (where d = 0), solved
    again with that value substituted, up to ``depth`` splits deep.
    Returns (cases, open) with ``open`` the divisors whose zeros no case
    covers (empty: the cases cover every value of the inputs), or None when
    there is no general solution."""
    solved = solve_triangular(field, xs, True)
    if solved is None:
        return None
    divs = parameter_divisors(solved)
    cases = [Case((), divs, solved)]
    open_: List[ir.Term] = []
    for d in divs:
        z = _zero_of(d) if depth > 0 else None
        if z is None:
            open_.append(d)
            continue
        sym, value = z
        sub = {x: substitute(e, {sym: value}) for x, e in field.items()}
        if any(_divides_by_zero(e) for e in sub.values()):
            continue         # the right-hand side divides by it too: no run there
        inner = solve_cases(sub, xs, depth - 1)
        if inner is None:
            open_.append(d)
            continue
        more, deeper = inner
        open_ += [e for e in deeper if e not in open_]
        cases += [Case(((sym, value),) + c.zero, c.nonzero, c.solution) for c in more]
    return cases, tuple(open_)


_TRIANGULAR: Dict[tuple, Optional[Dict[str, ir.Term]]] = caches.table(
    "closedform: triangular solutions")


def solve_triangular(field: Dict[str, ir.Term], xs, symbolic: bool
                     ) -> Optional[Dict[str, ir.Term]]:
    """x -> x(t) (IR) for the triangular system ``x' = field[x]``, each
    equation linear in its own variable with a coefficient free of the
    state, verified; None where the system is not solvable so.
    ``symbolic``: the coefficients may hold input symbols (the generic
    case; the result may then divide by an input that is zero for some
    values). The exact solver first, sympy's where it does not apply.
    Memoised on the field (IR terms compare and hash by structure):
    entries and models that share a flow (the drill's models 4 to 6)
    solve it once per process. Callers get a copy of the dict."""
    key = (tuple((x, field[x]) for x in xs), bool(symbolic))
    if key not in _TRIANGULAR:
        if len(_TRIANGULAR) > 2000:
            _TRIANGULAR.clear()
        try:
            got = _solve_rat(field, list(xs), symbolic)
        except _Fallback:
            got = _solve_sympy(field, list(xs), symbolic)
        _TRIANGULAR[key] = got
    hit = _TRIANGULAR[key]
    return None if hit is None else dict(hit)


# ------------------------------------------------- the exact solver
class _Fallback(Exception):
    """The exact solver does not apply: sympy's is asked."""


class _Exps:
    """The exponentials of one solution: each ``e^(r t)`` is lie's symbol
    "fn#k" of the IR ``exp(r*t#)``, with its rate r (a Rat of the inputs)
    kept here; rates are compared exactly, so each has one symbol."""

    def __init__(self):
        self.rates: Dict[str, Rat] = {}

    def symbol(self, r: Rat) -> Optional[str]:
        """The symbol of e^(r t); None for r = 0 (e^0 = 1)."""
        if r.is_zero():
            return None
        for name, q in self.rates.items():
            if (q - r).is_zero():
                return name
        app = ir.FuncApp("exp", (to_ir(r * Rat.var(TIME_NAME)),))
        name = lie.function_symbol(app)
        self.rates[name] = r
        return name

    def normal(self, r: Rat) -> Rat:
        """``r`` with every product of exponentials in a monomial made the
        one exponential of the summed rate (E1*E2 = e^((r1 + r2) t)), which
        makes the representation canonical: a sum is 0 exactly when it is
        the zero rational function."""
        out: Dict[tuple, Fraction] = {}
        for m, c in r.num.terms.items():
            es = [(v, e) for v, e in m if v in self.rates]
            if es and not (len(es) == 1 and es[0][1] == 1):
                rate = Rat.const(0)
                for v, e in es:
                    rate = rate + self.rates[v] * Rat.const(e)
                rest = [(v, e) for v, e in m if v not in self.rates]
                s = self.symbol(rate)
                m = tuple(sorted(rest + ([(s, 1)] if s is not None else [])))
            v = out.get(m, 0) + c
            if v:
                out[m] = v
            else:
                out.pop(m, None)
        return Rat(Poly(out), r.den) if out else Rat(Poly({}))


def _subst(r: Rat, sol: Dict[str, Rat], exps: _Exps) -> Rat:
    """``r`` (denominator free of the state) with each state symbol x
    replaced by ``sol[x]``."""
    total = Rat.const(0)
    powers: Dict[tuple, Rat] = {}
    for m, c in r.num.terms.items():
        term = Rat(Poly({tuple((v, e) for v, e in m if v not in sol): c}))
        for v, e in m:
            if v in sol:
                p = powers.get((v, e))
                if p is None:
                    p = powers[(v, e)] = exps.normal(sol[v] ** e)
                term = exps.normal(term * p)
        total = total + term
    if r.den:
        total = total * Rat(Poly.const(1), r.den)
    return exps.normal(total)


def _integral(g: Rat, exps: _Exps) -> Rat:
    """integral_0^t g(s) ds for g a sum of ``c * s^k * E`` (E one
    exponential e^(r s) or none; the denominator free of s and of every
    E): by parts, ``integral_0^T s^k e^(r s) ds = e^(r T) sum_(j=0..k)
    (-1)^j k!/(k-j)! T^(k-j)/r^(j+1) - (-1)^k k!/r^(k+1)``, and
    ``T^(k+1)/(k+1)`` for r = 0 (``integral_exp_poly``, the same formula)."""
    t = Rat.var(TIME_NAME)
    total = Rat.const(0)
    # the monomials grouped by (exponential, power of s) first: polynomial
    # sums are cheap, while every sum of rational functions reduces by a
    # gcd (thousands of monomials over symbolic rates took minutes)
    groups: Dict[tuple, Poly] = {}
    for m, c in g.num.terms.items():
        k = 0
        e_sym = None
        rest = []
        for v, n in m:
            if v == TIME_NAME:
                k = n
            elif v in exps.rates:
                if e_sym is not None or n != 1:
                    raise _Fallback()
                e_sym = v
            else:
                rest.append((v, n))
        groups[(e_sym, k)] = groups.get((e_sym, k), Poly({})) + Poly({tuple(rest): c})
    for (e_sym, k), p in groups.items():
        coeff = Rat(p)
        if e_sym is None:
            total = total + coeff * t ** (k + 1) * Rat.const(Fraction(1, k + 1))
            continue
        inv = exps.rates[e_sym].invert()
        fk = math.factorial(k)
        part = Rat.const(0)
        for j in range(k + 1):
            part = part + Rat.const(Fraction((-1) ** j * fk, math.factorial(k - j))) \
                * t ** (k - j) * inv ** (j + 1)
        total = total + coeff * (Rat.var(e_sym) * part
                                 - Rat.const((-1) ** k * fk) * inv ** (k + 1))
    if g.den:
        total = total * Rat(Poly.const(1), g.den)
    return exps.normal(total)


def _solve_rat(field: Dict[str, ir.Term], xs: List[str], symbolic: bool
               ) -> Optional[Dict[str, ir.Term]]:
    """The exact solver (module docstring). None where the system is
    certainly not triangular-linear (the sympy solver refuses those too);
    raises ``_Fallback`` where this solver does not apply."""
    state = set(xs)
    ev = frozenset(xs)
    f: Dict[str, Rat] = {}
    for x in xs:
        try:
            f[x] = to_rat(field[x], ev)
        except NotDifferentiable:
            raise _Fallback() from None
        syms = f[x].symbols()
        if TIME_NAME in syms or any("#" in s for s in syms):
            raise _Fallback()          # functions of constants, roots: sympy's
        for fac, _ in f[x].den:
            if x in fac.symbols():
                return None            # x in a denominator: not linear in x
            if fac.symbols() & state:
                raise _Fallback()      # 1/y(t) to integrate: sympy's
    exps = _Exps()
    sol: Dict[str, Rat] = {}
    pending = list(xs)
    while pending:
        for x in pending:
            fx = f[x]
            others = (fx.num.symbols() & state) - {x}
            if not others <= set(sol):
                continue
            if fx.degree(x) > 1:
                return None
            a = fx.coeff(x, 1)
            if a.symbols() & state or (a.symbols() and not symbolic):
                return None            # the coefficient depends on the state
            g = _subst(fx.coeff(x, 0), sol, exps)
            if symbolic and len(g.num.terms) > MAX_SYMBOLIC_TERMS:
                return None            # minutes of gcds over the inputs' rates
            if a.is_zero():
                sol[x] = exps.normal(Rat.var(x) + _integral(g, exps))
            else:
                down = exps.symbol(-a)
                integral = _integral(exps.normal(g * Rat.var(down)), exps)
                sol[x] = exps.normal(Rat.var(exps.symbol(a)) * (Rat.var(x) + integral))
            pending.remove(x)
            break
        else:
            return None                # not triangular
    if not _verified(f, sol, exps):
        raise _Fallback()
    return {x: to_ir(sol[x]) for x in xs}


def _verified(f: Dict[str, Rat], sol: Dict[str, Rat], exps: _Exps) -> bool:
    """d/dt x(t) = f(x(t)) and x(0) = x0, exactly, for every x. The time
    derivative is lie's (the chain rule for each exponential reads its rate
    from the IR argument, not from the table the integration used)."""
    along_time = {TIME_NAME: ir.Number(Fraction(1))}
    for x, xt in sol.items():
        dxt = exps.normal(lie.rat_derivative(xt, along_time))
        if not exps.normal(dxt - _subst(f[x], sol, exps)).is_zero():
            return False
        at0: Dict[tuple, Fraction] = {}
        for m, c in xt.num.terms.items():
            if any(v == TIME_NAME for v, _ in m):
                continue
            m0 = tuple((v, e) for v, e in m if v not in exps.rates)
            at0[m0] = at0.get(m0, 0) + c
        x0 = Rat(Poly({m: c for m, c in at0.items() if c}), xt.den)
        if not (x0 - Rat.var(x)).is_zero():
            return False
    return True


# ------------------------------------------------- the sympy solver
def sympy_time():
    """``TIME`` as a sympy symbol (for the sympy solver, ``flows`` and
    ``roots``)."""
    import sympy
    return sympy.Symbol(TIME_NAME, real=True)


def _solve_sympy(field: Dict[str, ir.Term], xs: List[str], symbolic: bool
                 ) -> Optional[Dict[str, ir.Term]]:
    """``_sympy_triangular`` on the IR field, its solutions back as IR;
    None where it finds none or they do not translate back."""
    import sympy
    try:
        fs = {x: sympy.sympify(rigorous.to_sympy(field[x])) for x in xs}
    except (NotSimulable, ZeroDivisionError, sympy.SympifyError, TypeError, ValueError):
        return None
    if any(e.has(sympy.zoo, sympy.nan, sympy.oo) for e in fs.values()):
        return None
    solved = _sympy_triangular(fs, xs, symbolic)
    if solved is None:
        return None
    try:
        return {x: lie.from_sympy(solved[x], exp=True) for x in xs}
    except NotDifferentiable:
        return None


def _sympy_triangular(field: Dict[str, object], xs, symbolic: bool) -> Optional[Dict[str, object]]:
    """Solve ``x' = field[x]`` (sympy right-hand sides) for a triangular
    system, each equation linear in its own variable with a coefficient
    free of the state; verified by differentiating back. ``symbolic``: the
    coefficients may hold input symbols (integrated for the generic case;
    the result may then divide by an input that is zero for some values).
    Returns x -> x(t) (sympy) in ``TIME`` and the initial values, or None
    where the system is not solvable so."""
    import sympy
    T, S = sympy_time(), sympy.Symbol("s#", real=True)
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
            g_s = sympy.expand(g.subs(T, S))
            integrand = g_s if a == 0 else sympy.expand(sympy.exp(-a * S) * g_s)
            integral = integral_exp_poly(integrand, S, T, symbolic)
            if integral is None:           # not a sum of c*s^k*e^(b*s): sympy's integrator
                integral = sympy.integrate(integrand, (S, 0, T), **conds)
            sol = sym[x] + integral if a == 0 else sympy.exp(a * T) * (sym[x] + integral)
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
        residual = sympy.diff(solved[x], T) - field[x].xreplace(at)
        if not _is_zero(residual):
            return None
        if not _is_zero(solved[x].subs(T, 0) - sym[x]):
            return None
    return solved


def _is_zero(e) -> bool:
    """Is ``e`` exactly 0? ``expand`` decides most residuals (sums of
    monomials times exponentials cancel term by term); only where it leaves
    something does ``simplify`` get its (much slower) try. Both are exact:
    an expression counts as 0 only when sympy rewrote it to the number 0."""
    import sympy
    e = sympy.expand(e)
    return e == 0 or sympy.simplify(e) == 0


def integral_exp_poly(g, s, upper, symbolic: bool):
    """``integral_0^upper g ds`` exactly (sympy), for ``g`` an expanded sum
    of terms ``c * s^k * e^(b*s + d)`` (``c``, ``b``, ``d`` free of ``s``,
    ``k`` a natural number); None for any other ``g`` (the caller then asks
    ``sympy.integrate``). By parts, for b != 0:
    ``integral_0^T s^k e^(b s) ds = e^(b T) sum_(j=0..k) (-1)^j k!/(k-j)! T^(k-j)/b^(j+1)
    - (-1)^k k!/b^(k+1)``, and ``T^(k+1)/(k+1)`` for b = 0. A rate ``b``
    with symbols is taken as non-zero, as ``sympy.integrate(..., conds="none")``
    takes it (the generic case; ``solve_cases`` splits on its zeros), and
    only when ``symbolic``: otherwise such a term gets None, as sympy would
    answer with a Piecewise that the caller refuses."""
    import sympy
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
        # than 2 - c), with a rational content taken out (3/(3c - 2))
        sign, base = (-1, -b) if b.could_extract_minus_sign() else (1, b)
        content, base = base.as_content_primitive()
        sign = sign / content
        part = sum(((-1) ** j * fk / sympy.factorial(k - j)) * upper ** (k - j)
                   * sign ** (j + 1) / base ** (j + 1) for j in range(k + 1))
        total += c * sympy.exp(d) * (ebt * part - (-1) ** k * fk * sign ** (k + 1)
                                     / base ** (k + 1))
    return sympy.expand(total)
