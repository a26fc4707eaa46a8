"""Crossing times: where a comparison of a goal is zero along a flow, for
violations that last one instant (``x != 2`` failing only at t = sqrt(2)).

What it is for. A float simulation samples a flow and never lands on an
irrational instant, and a rational stopping time never shows ``x = 2``
when x = t^2. This module proposes where to look: for each equation or
disequation ``L = R`` / ``L != R`` of a goal, ``g(t) = L - R`` along the
flow's exact closed form from an exact start, and intervals ``[lo, hi]``
with rational ends that isolate its zeros:

- polynomial flows from a rational start: g is a polynomial in t with
  rational coefficients; sympy (imported here only then) isolates its real roots exactly
  (``Poly.intervals``, refined to a narrow width); a rational root is
  proposed as a stopping time of its own;
- exponential flows: g is enclosed with mpmath intervals on a rational
  grid; a certain change of sign between two grid points is narrowed by
  bisection while the signs stay certain.

The proposals become ``("ode-root", lo, hi)`` (or ``("ode", t)``)
decisions for the rigorous executor (``execute``), which decides whether
the goal is certainly false at the crossing. This module decides nothing:
a wrong interval costs a refutation, never soundness.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Dict, List

from ..frontend import ir
from ..frontend.walk import nodes, substitute
from ..logic.lie import NotDifferentiable, to_rat
from .closedform import TIME
from .rigorous import NotRigorous, NotSimulable, rcmp, rterm

GRID = 64              # grid points on an exponential flow's interval
BISECTIONS = 48        # halvings of a sign change's interval
MAX_PROPOSALS = 8      # per flow and goal


def _along(form, f: ir.Formula):
    """(comparison, g(t)) for each = / != comparison of ``f`` along ``form``
    (IR terms in the time)."""
    subst = dict(form.exprs)
    out = []
    for n in nodes(f):
        if isinstance(n, ir.Cmp) and n.op in ("=", "!="):
            out.append((n, substitute(ir.BinOp("-", n.left, n.right), subst)))
    return out


def _rational(q) -> Fraction:
    import sympy
    q = sympy.Rational(q)
    return Fraction(int(q.p), int(q.q))


def _polynomial(g, start: Dict[str, object], horizon: Fraction) -> List[tuple]:
    sub = {k: ir.Number(v) for k, v in start.items() if isinstance(v, Fraction)}
    try:
        r = to_rat(substitute(g, sub))
    except NotDifferentiable:
        return []
    if r.den or r.symbols() - {TIME.name} or r.num.degree(TIME.name) < 1:
        return []
    import sympy
    t = sympy.Symbol(TIME.name, real=True)
    eps = max(Fraction(1, 10 ** 12), horizon / 10 ** 12)
    try:
        p = sympy.Poly.from_dict({(m[0][1] if m else 0,): sympy.Rational(c.numerator,
                                                                         c.denominator)
                                  for m, c in r.num.terms.items()}, t, domain="QQ")
        found = p.intervals(eps=sympy.Rational(eps.numerator, eps.denominator))
    except (sympy.PolynomialError, sympy.CoercionFailed):
        return []
    out = []
    for (a, b), _mult in found:
        lo, hi = _rational(a), _rational(b)
        if hi < 0 or lo > horizon:
            continue
        if lo == hi:
            out.append(("ode", lo))           # a rational root: stop there
        else:
            out.append(("ode-root", max(lo, Fraction(0)), min(hi, horizon)))
    return out


def _sign(g, start, t: Fraction):
    env = dict(start)
    env[TIME.name] = t
    v = rterm(g, env)
    if rcmp(">", v, Fraction(0)) is True:
        return 1
    if rcmp("<", v, Fraction(0)) is True:
        return -1
    return 0


def _bisected(g, start, horizon: Fraction) -> List[tuple]:
    ts = [horizon * Fraction(k, GRID) for k in range(GRID + 1)]
    try:
        signs = [_sign(g, start, t) for t in ts]
    except (NotRigorous, NotSimulable, ZeroDivisionError, OverflowError):
        return []
    out = []
    for k in range(GRID):
        if signs[k] * signs[k + 1] != -1:
            continue
        lo, hi, s_lo = ts[k], ts[k + 1], signs[k]
        for _ in range(BISECTIONS):
            mid = (lo + hi) / 2
            try:
                s = _sign(g, start, mid)
            except (NotRigorous, NotSimulable, ZeroDivisionError, OverflowError):
                break
            if s == 0:
                break
            if s == s_lo:
                lo = mid
            else:
                hi = mid
        out.append(("ode-root", lo, hi))
    return out


def crossings(form, start: Dict[str, object], f: ir.Formula, horizon: Fraction) -> List[tuple]:
    """Decisions for a last flow (closed form ``form`` from ``start``) that
    stop it where an equation of ``f`` is zero, within ``[0, horizon]``."""
    if horizon <= 0:
        return []
    out: List[tuple] = []
    exact = all(isinstance(start.get(x), Fraction) for x, _ in form.exprs)
    for _, g in _along(form, f):
        try:
            if form.kind == "polynomial" and exact:
                found = _polynomial(g, start, horizon)
            else:
                found = _bisected(g, start, horizon)
        except (NotRigorous, NotSimulable, ZeroDivisionError, OverflowError, ValueError,
                TypeError, ArithmeticError):
            found = []
        for d in found:
            if d not in out:
                out.append(d)
        if len(out) >= MAX_PROPOSALS:
            break
    return out[:MAX_PROPOSALS]
