"""Evaluating IR in floats, for simulation, search and plots.

numpy floats or arrays (broadcast): never decides a verdict. The rigorous
mode (exact rationals, mpmath intervals) that re-checks a run before it may
refute a Problem is ``rigorous``; its names are re-exported here for the
modules that use both.

Plain Python floats (one state, as a replay reads its points) are computed
without numpy, with numpy's float semantics (x/0 is inf or nan, a negative
base to a fractional power nan, an overflow inf, comparisons with nan
false): numpy is imported when an array, a numpy scalar or a function
(exp, sin, ...) is met, so that a replay of a discrete run loads none.
"""

from __future__ import annotations

import contextlib
import math
from typing import Dict, Optional

from ..frontend import ir
from .rigorous import (Interval, NotRigorous, NotSimulable, radd, rcmp, rdiv, rexp,  # noqa: F401
                       rformula, rmul, rpow, rsub, rterm, to_interval, to_sympy)


# ------------------------------------------------------------ float mode
_NP_FUNCS = {"exp": "exp", "sin": "sin", "cos": "cos", "tan": "tan", "abs": "abs",
             "min": "minimum", "max": "maximum"}

_PLAIN = (float, int, bool)        # exactly these types: numpy's scalars go to numpy


def _plain(*xs) -> bool:
    return all(type(x) in _PLAIN for x in xs)


class _LazyNumpy:
    """``np`` until numpy is first needed: then numpy itself (the module
    global is rebound, so later calls pay nothing)."""

    def __getattr__(self, name):
        import numpy
        globals()["np"] = numpy
        return getattr(numpy, name)


np = _LazyNumpy()


def _divide(a: float, b: float) -> float:
    """a / b as numpy divides floats: x/0 is +-inf, 0/0 and nan/0 nan."""
    if b != 0 or b != b:
        return a / b
    if a != a or a == 0:
        return math.nan
    return math.copysign(math.inf, a) * math.copysign(1.0, b)


def _odd(b: float) -> bool:
    return math.isfinite(b) and b == int(b) and int(b) % 2 == 1


def _power(a: float, b: float) -> float:
    """a ** b as numpy's float power: nan for a negative base and a
    fractional exponent, +-inf for 0 to a negative power and on overflow."""
    a, b = float(a), float(b)
    if -math.inf < a < 0 and math.isfinite(b) and b != int(b):
        return math.nan
    if a == -math.inf and b == 0.5:          # numpy takes x^0.5 as sqrt(x)
        return math.nan
    try:
        r = a ** b
    except ZeroDivisionError:                # 0 ** negative
        return math.copysign(math.inf, a) if _odd(b) else math.inf
    except OverflowError:
        return -math.inf if a < 0 and _odd(b) else math.inf
    return math.nan if isinstance(r, complex) else r


def _quiet(*xs):
    """Where numpy computes (arrays, numpy scalars): its warnings for x/0,
    overflow and nan silenced, as the float mode reads inf and nan itself;
    plain floats raise none."""
    return contextlib.nullcontext() if _plain(*xs) else np.errstate(all="ignore")


def _binop(op: str, a, b):
    """``a op b`` with numpy's float semantics, plain floats or numpy."""
    if op in ir.RING:
        return ir.RING[op](a, b)
    if _plain(a, b):
        return _divide(float(a), float(b)) if op == "/" else _power(a, b)
    return np.divide(a, b) if op == "/" else np.power(a, b)


def _maximum(a, b):
    """max with nan winning, as numpy.maximum."""
    if _plain(a, b):
        return math.nan if a != a or b != b else max(a, b)
    return np.maximum(a, b)


def fterm(t: ir.Term, env: Dict[str, object]):
    """A term in floats: a float, or a numpy array where the environment
    holds arrays (broadcast)."""
    if isinstance(t, ir.Number):
        return float(t.value)
    if isinstance(t, ir.Var):
        try:
            return env[t.name]
        except KeyError:
            raise NotSimulable(f"no value for {t.name}") from None
    if isinstance(t, ir.Neg):
        return -fterm(t.arg, env)
    if isinstance(t, ir.BinOp) and t.op in _OPS:
        a, b = fterm(t.left, env), fterm(t.right, env)
        with _quiet(a, b):
            return _binop(t.op, a, b)
    if isinstance(t, ir.FuncApp) and t.name in _NP_FUNCS:
        with np.errstate(all="ignore"):
            return getattr(np, _NP_FUNCS[t.name])(*[fterm(a, env) for a in t.args])
    raise NotSimulable(f"cannot simulate {type(t).__name__} "
                       f"{getattr(t, 'name', '')}".rstrip())


_OPS = ("+", "-", "*", "/", "^")


def fmag(t: ir.Term, env: Dict[str, object], scale: Optional[Dict[str, float]] = None):
    """The scale of a term's rounding error: the term evaluated with every
    operand made non-negative (|a| + |b| for a sum or difference), so that
    ``x - 1/10`` near 0 still has the scale 1/5 of what it cancels."""
    if isinstance(t, ir.Number):
        return abs(float(t.value))
    if isinstance(t, ir.Var):
        v = abs(fterm(t, env))
        # a value computed along a flow carries the rounding of the larger
        # values it came from (w -> 0 from w0): ``scale`` gives that size
        return _maximum(v, scale[t.name]) if scale and t.name in scale else v
    if isinstance(t, ir.Neg):
        return fmag(t.arg, env, scale)
    if isinstance(t, ir.BinOp) and t.op in _OPS:
        a = fmag(t.left, env, scale)
        if t.op in ("/", "^"):
            b = fterm(t.right, env)
            op, b = t.op, (abs(b) if t.op == "/" else b)
        else:
            op, b = ("*" if t.op == "*" else "+"), fmag(t.right, env, scale)
        with _quiet(a, b):
            return _binop(op, a, b)
    return abs(fterm(t, env))


_CMP = {"=": lambda a, b: a == b, "!=": lambda a, b: a != b, "<": lambda a, b: a < b,
        "<=": lambda a, b: a <= b, ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}


def _within(op: str, a, b, slack):
    """``a op b`` up to rounding ``slack`` (``fformula``), floats or arrays."""
    if op == "<=":
        return a <= b + slack
    if op == ">=":
        return a >= b - slack
    if op == "<":
        return a < b - slack
    if op == ">":
        return a > b + slack
    if op == "=":
        return abs(a - b) <= slack
    return abs(a - b) > slack


def fformula(f: ir.Formula, env: Dict[str, object], tol: float = 0.0,
             scale: Optional[Dict[str, float]] = None):
    """A formula in floats: a bool, or a bool array.

    With ``tol`` > 0 comparisons are read up to rounding, at the scale of
    their sides' rounding error (``fmag``): a non-strict one (``<=``, ``=``)
    holds within the slack, a strict one (``<``, ``!=``) only beyond it. So
    on an event surface, where float noise decides which side a state is
    on, both ``M <= d`` and ``M >= d`` hold and ``M < d`` does not, as in
    exact arithmetic; and the reading is the same under negation
    (``!(a < b)`` is ``a >= b`` up to rounding). For simulation only, never
    for a verdict."""
    if isinstance(f, ir.TrueF):
        return True
    if isinstance(f, ir.FalseF):
        return False
    if isinstance(f, ir.Cmp):
        a, b = fterm(f.left, env), fterm(f.right, env)
        if not tol:
            with _quiet(a, b):
                return _CMP[f.op](a, b)
        slack = tol * (fmag(f.left, env, scale) + fmag(f.right, env, scale))
        with _quiet(a, b, slack):
            return _within(f.op, a, b, slack)
    if isinstance(f, ir.Not):
        a = fformula(f.arg, env, tol, scale)
        return (not a) if _plain(a) else np.logical_not(a)
    if isinstance(f, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
        a, b = fformula(f.left, env, tol, scale), fformula(f.right, env, tol, scale)
        if _plain(a, b):
            a, b = bool(a), bool(b)
            return {ir.And: lambda: a and b, ir.Or: lambda: a or b,
                    ir.Imply: lambda: (not a) or b, ir.Equiv: lambda: a == b}[type(f)]()
        if isinstance(f, ir.And):
            return np.logical_and(a, b)
        if isinstance(f, ir.Or):
            return np.logical_or(a, b)
        if isinstance(f, ir.Imply):
            return np.logical_or(np.logical_not(a), b)
        return np.equal(a, b)
    raise NotSimulable(f"cannot simulate a {type(f).__name__} formula")


def decimal(x, digits: int = 6) -> float:
    """A float for display: the midpoint of an interval."""
    if isinstance(x, Interval):
        return float((x.a + x.b) / 2)
    return float(x)


def robustness(f: ir.Formula, env) -> float:
    """How far ``f`` is from failing (> 0 holds, < 0 fails), in the units of
    its terms: the usual quantitative semantics (a comparison's difference,
    min for and, max for or)."""
    if isinstance(f, ir.TrueF):
        return math.inf
    if isinstance(f, ir.FalseF):
        return -math.inf
    if isinstance(f, ir.Cmp):
        a, b = float(fterm(f.left, env)), float(fterm(f.right, env))
        if f.op in ("<=", "<"):
            return b - a
        if f.op in (">=", ">"):
            return a - b
        if f.op == "=":
            return -abs(a - b)
        return abs(a - b)
    if isinstance(f, ir.Not):
        return -robustness(f.arg, env)
    if isinstance(f, ir.And):
        return min(robustness(f.left, env), robustness(f.right, env))
    if isinstance(f, ir.Or):
        return max(robustness(f.left, env), robustness(f.right, env))
    if isinstance(f, ir.Imply):
        return max(-robustness(f.left, env), robustness(f.right, env))
    if isinstance(f, ir.Equiv):
        a, b = robustness(f.left, env), robustness(f.right, env)
        return min(max(-a, b), max(a, -b))
    raise NotSimulable(f"no robustness for {type(f).__name__}")
