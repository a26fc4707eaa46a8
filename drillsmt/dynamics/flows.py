"""Solutions of ODEs for simulation: closed forms where they exist, else numbers.

A flow ``{x1'=f1, ..., xn'=fn & Q}`` is solved once the symbols it does not
change (constants, inputs such as u and wob) have values:

- *closed form*: the system is triangular and each equation is linear in its
  own variable with a constant coefficient, ``x' = a*x + g(earlier, t)``.
  Then ``x(t) = e^(a t) (x0 + integral_0^t e^(-a s) g(s) ds)``, integrated by
  sympy. This covers the polynomial (nilpotent) flows, where every ``a`` is 0,
  and the linear flows with exponential solutions such as the drill's
  ``w' = (u - friction - c*w)/Jr``. Every closed form is verified by
  differentiating it back (sympy must simplify the residual to exactly 0
  and the value at t = 0 to x0); one that does not verify is not used.
- *numeric*: otherwise scipy's ``solve_ivp`` (LSODA, tight tolerances,
  a deadline) with dense output. A numeric flow can draw a plot but never confirm a
  counterexample.

The initial values stay symbolic (named as the variables themselves), so one
solution serves every start state with the same inputs; solutions are cached
per ODE and input values.

``parametric`` solves once with the inputs symbolic too, for searches that
run thousands of float simulations with changing constants. Its formula
is the generic one (it may divide by a coefficient that is zero for some
inputs, giving inf or nan there): it serves float search only, never a
verdict; a candidate it finds is re-run with ``closed_form``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable, Dict, Optional, Tuple

import numpy as np
import sympy

from ..frontend import ir
from ..frontend.walk import term_symbols
from ..logic.lie import divisors
from . import arith
from .arith import NotSimulable, to_sympy

TIME = sympy.Symbol("t#", real=True)          # '#': never a .kyx name
_S = sympy.Symbol("s#", real=True)


@dataclass(frozen=True)
class ClosedForm:
    """x(t) for each evolving x, in ``TIME`` and the initial values (symbols
    named as the variables). ``kind`` is "polynomial" or "exponential"."""
    exprs: Tuple[Tuple[str, object], ...]
    kind: str
    fn: Callable                               # (t array, *initial values) -> tuple of arrays

    def at(self, ts, start: Dict[str, float]) -> Dict[str, np.ndarray]:
        names = [x for x, _ in self.exprs]
        vals = self.fn(np.asarray(ts, dtype=float), *[float(start[x]) for x in names])
        return {x: np.broadcast_to(np.asarray(v, dtype=float), np.shape(ts)).copy()
                for x, v in zip(names, vals)}


def inputs_of(ode: ir.ODE) -> Tuple[str, ...]:
    """The symbols an ODE reads but does not change, sorted."""
    xs = {x for x, _ in ode.eqs}
    syms = set()
    for _, rhs in ode.eqs:
        term_symbols(rhs, syms)
    return tuple(sorted(syms - xs))


_CACHE: Dict[tuple, Tuple[ir.ODE, Optional[ClosedForm]]] = {}


def closed_form(ode: ir.ODE, values: Dict[str, Fraction]) -> Optional[ClosedForm]:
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


def defined(ode: ir.ODE, values: Dict[str, object]) -> bool:
    """Is the right-hand side defined along every run with these inputs?
    Every divisor must be non-zero; a divisor that changes along the flow is
    refused (sympy would cancel y/y to 1 and hide it)."""
    xs = {x for x, _ in ode.eqs}
    for _, rhs in ode.eqs:
        for dv in divisors(rhs):
            if term_symbols(dv) & xs:
                return False
            try:
                if arith.fterm(dv, {k: float(v) for k, v in values.items()}) == 0:
                    return False
            except NotSimulable:
                return False
    return True


def _solve(ode: ir.ODE, values: Dict[str, Fraction]) -> Optional[ClosedForm]:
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
    solved = _triangular(field, [x for x, _ in ode.eqs], False)
    if solved is None:
        return None
    xs = [x for x, _ in ode.eqs]
    kind = "exponential" if any(e.has(sympy.exp) for e in solved.values()) else "polynomial"
    fn = sympy.lambdify([TIME] + [sympy.Symbol(x, real=True) for x in xs],
                        [solved[x] for x in xs], modules="numpy")
    return ClosedForm(tuple((x, solved[x]) for x in xs), kind, fn)


def _triangular(field, xs, symbolic: bool):
    """Solve ``x' = field[x]`` for a triangular system, each equation linear
    in its own variable with a coefficient free of the state; verified by
    differentiating back. ``symbolic``: the coefficients may hold input
    symbols (integrated for the generic case). None where not solvable."""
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
            if a == 0:
                integral = sympy.integrate(g_s, (_S, 0, TIME), **conds)
                sol = sym[x] + integral
            else:
                integral = sympy.integrate(sympy.expand(sympy.exp(-a * _S) * g_s),
                                           (_S, 0, TIME), **conds)
                sol = sympy.exp(a * TIME) * (sym[x] + integral)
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
        if sympy.simplify(sympy.expand(residual)) != 0:
            return None
        if sympy.simplify(solved[x].subs(TIME, 0) - sym[x]) != 0:
            return None
    return solved


@dataclass(frozen=True)
class ParametricForm:
    """x(t) in ``TIME``, the initial values and the inputs, for float search."""
    names: Tuple[str, ...]
    inputs: Tuple[str, ...]
    kind: str
    fn: Callable                   # (t array, *initial values, *inputs) -> tuple of arrays

    def bind(self, values: Dict[str, float]) -> "_Bound":
        return _Bound(self, tuple(float(values[n]) for n in self.inputs))


@dataclass(frozen=True)
class _Bound:
    form: ParametricForm
    args: Tuple[float, ...]

    @property
    def kind(self) -> str:
        return self.form.kind

    def at(self, ts, start: Dict[str, float]) -> Dict[str, np.ndarray]:
        ts = np.asarray(ts, dtype=float)
        with np.errstate(all="ignore"):
            vals = self.form.fn(ts, *[float(start[x]) for x in self.form.names], *self.args)
        return {x: np.broadcast_to(np.asarray(v, dtype=float), np.shape(ts)).copy()
                for x, v in zip(self.form.names, vals)}


_PARAMETRIC: Dict[int, Tuple[ir.ODE, Optional[ParametricForm]]] = {}


def parametric(ode: ir.ODE) -> Optional[ParametricForm]:
    """The closed form of ``ode`` with its inputs symbolic (cached), or None."""
    hit = _PARAMETRIC.get(id(ode))
    if hit is None or hit[0] is not ode:
        form = None
        try:
            field = {x: sympy.sympify(to_sympy(rhs)) for x, rhs in ode.eqs}
            xs = [x for x, _ in ode.eqs]
            solved = _triangular(field, xs, True)
            if solved is not None:
                ins = inputs_of(ode)
                kind = ("exponential" if any(e.has(sympy.exp) for e in solved.values())
                        else "polynomial")
                fn = sympy.lambdify([TIME] + [sympy.Symbol(x, real=True) for x in xs]
                                    + [sympy.Symbol(n, real=True) for n in ins],
                                    [solved[x] for x in xs], modules="numpy")
                form = ParametricForm(tuple(xs), ins, kind, fn)
        except (NotSimulable, ZeroDivisionError, sympy.SympifyError, TypeError, ValueError):
            form = None
        hit = _PARAMETRIC[id(ode)] = (ode, form)
    return hit[1]


NUMERIC_SECONDS = 0.5     # a stiff or exploding flow is given up, not waited for


class NumericFlow:
    """A flow integrated by scipy on [0, horizon], with dense output."""
    kind = "numeric"

    def __init__(self, ode: ir.ODE, values: Dict[str, float], start: Dict[str, float],
                 horizon: float):
        from scipy.integrate import solve_ivp

        self.names = [x for x, _ in ode.eqs]
        sym = [sympy.Symbol(x, real=True) for x in self.names]
        sub = {sympy.Symbol(n, real=True): float(v) for n, v in values.items()}
        exprs = [sympy.sympify(to_sympy(rhs)).subs(sub) for _, rhs in ode.eqs]
        f = sympy.lambdify([TIME] + sym, exprs, modules="numpy")

        deadline = time.perf_counter() + NUMERIC_SECONDS

        def rhs(t, y):
            if time.perf_counter() > deadline:
                raise NotSimulable(f"numerical integration took over {NUMERIC_SECONDS:g} s")
            with np.errstate(all="ignore"):
                return np.array([float(v) for v in f(t, *y)])

        y0 = [float(start[x]) for x in self.names]
        self.sol = solve_ivp(rhs, (0.0, float(horizon)), y0, method="LSODA", dense_output=True,
                             rtol=1e-9, atol=1e-12)
        self.end = float(self.sol.t[-1])      # < horizon if the integrator gave up (blow-up)

    def at(self, ts, start=None) -> Dict[str, np.ndarray]:
        ts = np.clip(np.asarray(ts, dtype=float), 0.0, self.end)
        ys = self.sol.sol(ts)
        return {x: np.asarray(ys[i]) for i, x in enumerate(self.names)}
