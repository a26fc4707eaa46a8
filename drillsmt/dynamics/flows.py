"""Solutions of ODEs for simulation: closed forms where they exist, else numbers.

A flow ``{x1'=f1, ..., xn'=fn & Q}`` is solved once the symbols it does not
change (constants, inputs such as u and wob) have values:

- *closed form*: the verified solution of ``closedform`` (triangular
  systems, each equation linear in its own variable: the polynomial flows
  and the drill's exponential ``w' = (u - friction - c*w)/Jr``), made a
  numpy function here for plots and searches;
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
verdict; a candidate it finds is re-run with the exact closed form.

This module decides nothing: floats live here, the exact solutions in
``closedform`` (IR terms, made sympy here for ``lambdify``). numpy and
sympy are imported when a float function is first made or run, so that
importing the module (the simulator does) loads neither.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable, Dict, Optional, Tuple

from .. import caches
from ..frontend import ir
from ..frontend.walk import term_symbols
from ..logic.lie import divisors
from . import arith
from .arith import NotSimulable, to_sympy
from .closedform import ExactForm, exact_closed_form, inputs_of, kind_of, solve_cases, sympy_time
from .closedform import defined as exact_defined


def numpy_modules() -> list:
    """lambdify's namespace: the numpy module itself. modules="numpy" means
    ``from numpy import *``, which in numpy 2 imports every submodule (f2py,
    testing, ma, random, ...: about 0.15 s on the first call); the printed
    code and the functions it calls are the same either way."""
    import numpy
    return [numpy]


def __getattr__(name):            # ``flows.NUMPY``, made when first asked for
    if name == "NUMPY":
        return numpy_modules()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class ClosedForm:
    """A verified closed form (``closedform.ExactForm``) with a numpy
    function for float evaluation: ``exprs`` are x(t) in ``TIME`` and the
    initial values (symbols named as the variables); ``kind`` is
    "polynomial" or "exponential"."""
    exprs: Tuple[Tuple[str, object], ...]
    kind: str
    fn: Callable                               # (t array, *initial values) -> tuple of arrays

    def at(self, ts, start: Dict[str, float]) -> Dict[str, "np.ndarray"]:
        import numpy as np
        names = [x for x, _ in self.exprs]
        vals = self.fn(np.asarray(ts, dtype=float), *[float(start[x]) for x in names])
        return {x: np.broadcast_to(np.asarray(v, dtype=float), np.shape(ts)).copy()
                for x, v in zip(names, vals)}


_NUMPY: Dict[int, Tuple[ExactForm, ClosedForm]] = {}


def closed_form(ode: ir.ODE, values: Dict[str, Fraction]) -> Optional[ClosedForm]:
    """The verified closed form of ``ode`` with the inputs fixed to rational
    ``values`` (``closedform.exact_closed_form``) and its numpy function, or
    None if the ODE has none."""
    exact = exact_closed_form(ode, values)
    if exact is None:
        return None
    hit = _NUMPY.get(id(exact))
    if hit is None or hit[0] is not exact:
        import sympy
        xs = [x for x, _ in exact.exprs]
        fn = sympy.lambdify([sympy_time()] + [sympy.Symbol(x, real=True) for x in xs],
                            [to_sympy(e) for _, e in exact.exprs], modules=numpy_modules())
        hit = _NUMPY[id(exact)] = (exact, ClosedForm(exact.exprs, exact.kind, fn))
        if len(_NUMPY) > 2000:
            _NUMPY.clear()
    return hit[1]


def defined(ode: ir.ODE, values: Dict[str, object]) -> bool:
    """Is the right-hand side defined along every run with these inputs?
    Exact inputs are decided exactly (``closedform.defined``); float inputs
    (fast search) by a float check of every divisor."""
    if all(isinstance(v, Fraction) for v in values.values()):
        return exact_defined(ode, values)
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

    def at(self, ts, start: Dict[str, float]) -> Dict[str, "np.ndarray"]:
        import numpy as np
        ts = np.asarray(ts, dtype=float)
        with np.errstate(all="ignore"):
            vals = self.form.fn(ts, *[float(start[x]) for x in self.form.names], *self.args)
        return {x: np.broadcast_to(np.asarray(v, dtype=float), np.shape(ts)).copy()
                for x, v in zip(self.form.names, vals)}


_PARAMETRIC: Dict[int, Tuple[ir.ODE, Optional[ParametricForm]]] = caches.table(
    "flows: parametric forms")


def parametric(ode: ir.ODE) -> Optional[ParametricForm]:
    """The closed form of ``ode`` with its inputs symbolic (cached), or None."""
    hit = _PARAMETRIC.get(id(ode))
    if hit is None or hit[0] is not ode:
        form = None
        try:
            xs = [x for x, _ in ode.eqs]
            split = solve_cases({x: rhs for x, rhs in ode.eqs}, xs)
            if split is not None:
                ins = inputs_of(ode)
                cases = split[0]
                kind = kind_of(cases[0].solution)
                form = ParametricForm(tuple(xs), ins, kind, _case_function(cases, xs, ins))
        except (NotSimulable, ZeroDivisionError, TypeError, ValueError):
            form = None
        hit = _PARAMETRIC[id(ode)] = (ode, form)
    return hit[1]


def _case_function(cases, xs, ins) -> Callable:
    """One numpy function over the cases of a parametric closed form
    (``closedform.solve_cases``): each lane takes the first case, most
    specific first, whose zero conditions hold exactly in floats (c == 0
    for x' = c*x + b), else the general one. Float search only."""
    import numpy as np
    import sympy
    NUMPY = numpy_modules()
    args = [sympy_time()] + [sympy.Symbol(x, real=True) for x in xs] + \
        [sympy.Symbol(n, real=True) for n in ins]
    general = sympy.lambdify(args, [to_sympy(cases[0].solution[x]) for x in xs], modules=NUMPY)
    special = []
    for c in sorted(cases[1:], key=lambda c: -len(c.zero)):
        fn = sympy.lambdify(args, [to_sympy(c.solution[x]) for x in xs], modules=NUMPY)
        conds = [sympy.lambdify(args, sympy.Symbol(s_, real=True) - to_sympy(v), modules=NUMPY)
                 for s_, v in c.zero]
        special.append((conds, fn))
    if not special:
        return general

    def fn(*a):
        a = [np.asarray(x, dtype=float) for x in a]     # x/0 gives nan, not an exception
        with np.errstate(all="ignore"):
            out = [np.asarray(v, dtype=float) for v in general(*a)]
            for conds, f in reversed(special):      # the most specific wins: applied last
                take = np.ones(np.broadcast(*[np.asarray(x) for x in a]).shape, dtype=bool)
                for cond in conds:
                    take = take & (np.asarray(cond(*a), dtype=float) == 0)
                if take.any():
                    vals = f(*a)
                    out = [np.where(take, np.asarray(v, dtype=float), o)
                           for v, o in zip(vals, out)]
        return tuple(out)
    return fn


NUMERIC_SECONDS = 0.5     # a stiff or exploding flow is given up, not waited for


class NumericFlow:
    """A flow integrated by scipy on [0, horizon], with dense output."""
    kind = "numeric"

    def __init__(self, ode: ir.ODE, values: Dict[str, float], start: Dict[str, float],
                 horizon: float):
        import numpy as np
        import sympy
        from scipy.integrate import solve_ivp

        self.names = [x for x, _ in ode.eqs]
        sym = [sympy.Symbol(x, real=True) for x in self.names]
        sub = {sympy.Symbol(n, real=True): float(v) for n, v in values.items()}
        exprs = [sympy.sympify(to_sympy(rhs)).subs(sub) for _, rhs in ode.eqs]
        f = sympy.lambdify([sympy_time()] + sym, exprs, modules=numpy_modules())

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

    def at(self, ts, start=None) -> Dict[str, "np.ndarray"]:
        import numpy as np
        ts = np.clip(np.asarray(ts, dtype=float), 0.0, self.end)
        ys = self.sol.sol(ts)
        return {x: np.asarray(ys[i]) for i, x in enumerate(self.names)}
