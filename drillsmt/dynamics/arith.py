"""Evaluating IR and closed-form solutions in two kinds of numbers.

- *float*: numpy floats or arrays, for simulation and plots. Never decides
  a verdict.
- *rigorous*: a value is either an exact ``Fraction`` or an ``mpmath.iv``
  interval that certainly contains the true real. Comparisons are
  three-valued: True or False only when certain, ``None`` otherwise. This is
  what a replayed counterexample is re-checked in before it may refute a
  Problem: rationals stay exact; ``exp`` gives an outward-rounded interval.

Nothing here rounds silently in the rigorous mode: a Fraction becomes an
interval by exact endpoint division (outward rounded by mpmath), and a
division by an interval containing 0 raises ``NotRigorous``.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Dict, Optional

import numpy as np
import sympy
from mpmath import iv

from ..frontend import ir

iv.prec = 113           # quadruple precision endpoints: ample for the drill's scales


class NotRigorous(Exception):
    """The value cannot be enclosed (division by an interval around 0, an
    uninterpreted function, a non-integer power)."""


class NotSimulable(Exception):
    """The program uses something the simulator cannot execute."""


Interval = type(iv.mpf(0))


# ------------------------------------------------------------ float mode
_NP_FUNCS = {"exp": np.exp, "sin": np.sin, "cos": np.cos, "tan": np.tan, "abs": np.abs,
             "min": np.minimum, "max": np.maximum}


def fterm(t: ir.Term, env: Dict[str, object]):
    """A term in floats (numpy arrays broadcast)."""
    if isinstance(t, ir.Number):
        return float(t.value)
    if isinstance(t, ir.Var):
        try:
            return env[t.name]
        except KeyError:
            raise NotSimulable(f"no value for {t.name}") from None
    if isinstance(t, ir.Neg):
        return -fterm(t.arg, env)
    if isinstance(t, ir.BinOp):
        a, b = fterm(t.left, env), fterm(t.right, env)
        with np.errstate(all="ignore"):
            if t.op == "+":
                return a + b
            if t.op == "-":
                return a - b
            if t.op == "*":
                return a * b
            if t.op == "/":
                return np.divide(a, b)
            if t.op == "^":
                return np.power(a, b)
    if isinstance(t, ir.FuncApp) and t.name in _NP_FUNCS:
        with np.errstate(all="ignore"):
            return _NP_FUNCS[t.name](*[fterm(a, env) for a in t.args])
    raise NotSimulable(f"cannot simulate {type(t).__name__} "
                       f"{getattr(t, 'name', '')}".rstrip())


def fmag(t: ir.Term, env: Dict[str, object], scale: Optional[Dict[str, float]] = None):
    """The scale of a term's rounding error: the term evaluated with every
    operand made non-negative (|a| + |b| for a sum or difference), so that
    ``x - 1/10`` near 0 still has the scale 1/5 of what it cancels."""
    if isinstance(t, ir.Number):
        return abs(float(t.value))
    if isinstance(t, ir.Var):
        v = np.abs(fterm(t, env))
        # a value computed along a flow carries the rounding of the larger
        # values it came from (w -> 0 from w0): ``scale`` gives that size
        return np.maximum(v, scale[t.name]) if scale and t.name in scale else v
    if isinstance(t, ir.Neg):
        return fmag(t.arg, env, scale)
    if isinstance(t, ir.BinOp):
        with np.errstate(all="ignore"):
            if t.op in ("+", "-"):
                return fmag(t.left, env, scale) + fmag(t.right, env, scale)
            if t.op == "*":
                return fmag(t.left, env, scale) * fmag(t.right, env, scale)
            if t.op == "/":
                return np.divide(fmag(t.left, env, scale), np.abs(fterm(t.right, env)))
            if t.op == "^":
                return np.power(fmag(t.left, env, scale), fterm(t.right, env))
    return np.abs(fterm(t, env))


_FCMP = {"=": np.equal, "!=": np.not_equal, "<": np.less, "<=": np.less_equal,
         ">": np.greater, ">=": np.greater_equal}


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
        with np.errstate(invalid="ignore"):
            if tol:
                slack = tol * (fmag(f.left, env, scale) + fmag(f.right, env, scale))
                if f.op == "<=":
                    return np.less_equal(a, b + slack)
                if f.op == ">=":
                    return np.greater_equal(a, b - slack)
                if f.op == "<":
                    return np.less(a, b - slack)
                if f.op == ">":
                    return np.greater(a, b + slack)
                if f.op == "=":
                    return np.less_equal(np.abs(a - b), slack)
                return np.greater(np.abs(a - b), slack)
            return _FCMP[f.op](a, b)
    if isinstance(f, ir.Not):
        return np.logical_not(fformula(f.arg, env, tol, scale))
    if isinstance(f, ir.And):
        return np.logical_and(fformula(f.left, env, tol, scale), fformula(f.right, env, tol, scale))
    if isinstance(f, ir.Or):
        return np.logical_or(fformula(f.left, env, tol, scale), fformula(f.right, env, tol, scale))
    if isinstance(f, ir.Imply):
        return np.logical_or(np.logical_not(fformula(f.left, env, tol, scale)),
                             fformula(f.right, env, tol, scale))
    if isinstance(f, ir.Equiv):
        return np.equal(fformula(f.left, env, tol, scale), fformula(f.right, env, tol, scale))
    raise NotSimulable(f"cannot simulate a {type(f).__name__} formula")


# -------------------------------------------------------- rigorous mode
def to_interval(x) -> Interval:
    if isinstance(x, Interval):
        return x
    x = Fraction(x)
    return iv.mpf(x.numerator) / iv.mpf(x.denominator)


def _both_exact(a, b) -> bool:
    return isinstance(a, Fraction) and isinstance(b, Fraction)


def radd(a, b):
    return a + b if _both_exact(a, b) else to_interval(a) + to_interval(b)


def rsub(a, b):
    return a - b if _both_exact(a, b) else to_interval(a) - to_interval(b)


def rmul(a, b):
    if _both_exact(a, b):
        return a * b
    if (isinstance(a, Fraction) and a == 0) or (isinstance(b, Fraction) and b == 0):
        return Fraction(0)
    return to_interval(a) * to_interval(b)


def rdiv(a, b):
    if isinstance(b, Fraction):
        if b == 0:
            raise NotRigorous("division by zero")
        return a / b if isinstance(a, Fraction) else to_interval(a) / to_interval(b)
    if b.a <= 0 <= b.b:
        raise NotRigorous("division by an interval containing 0")
    return to_interval(a) / b


def rpow(a, n: int):
    if isinstance(a, Fraction):
        if a == 0 and n < 0:
            raise NotRigorous("division by zero")
        return a ** n
    if n < 0:
        return rdiv(Fraction(1), rpow(a, -n))
    out = Fraction(1)
    for _ in range(n):
        out = rmul(out, a)
    if n % 2 == 0 and n > 0 and out.a < 0:       # an even power is never negative
        out = iv.mpf([0, out.b])
    return out


def rexp(a):
    if isinstance(a, Fraction) and a == 0:
        return Fraction(1)
    return iv.exp(to_interval(a))


def rcmp(op: str, a, b) -> Optional[bool]:
    """Three-valued comparison: None when the enclosures do not decide it."""
    if _both_exact(a, b):
        return {"=": a == b, "!=": a != b, "<": a < b, "<=": a <= b,
                ">": a > b, ">=": a >= b}[op]
    d = to_interval(a) - to_interval(b)
    lo, hi = d.a, d.b
    if op == "<":
        return True if hi < 0 else False if lo >= 0 else None
    if op == "<=":
        return True if hi <= 0 else False if lo > 0 else None
    if op == ">":
        return True if lo > 0 else False if hi <= 0 else None
    if op == ">=":
        return True if lo >= 0 else False if hi < 0 else None
    if op == "=":
        return False if (lo > 0 or hi < 0) else None
    if op == "!=":
        return True if (lo > 0 or hi < 0) else None
    raise NotRigorous(f"comparison {op}")


def rterm(t: ir.Term, env: Dict[str, object]):
    """A term rigorously: Fraction if exact, else an enclosing interval."""
    if isinstance(t, ir.Number):
        return t.value
    if isinstance(t, ir.Var):
        if t.name not in env:
            raise NotRigorous(f"no value for {t.name}")
        return env[t.name]
    if isinstance(t, ir.Neg):
        return rsub(Fraction(0), rterm(t.arg, env))
    if isinstance(t, ir.BinOp):
        a, b = rterm(t.left, env), rterm(t.right, env)
        if t.op == "+":
            return radd(a, b)
        if t.op == "-":
            return rsub(a, b)
        if t.op == "*":
            return rmul(a, b)
        if t.op == "/":
            return rdiv(a, b)
        if t.op == "^":
            if isinstance(b, Fraction) and b.denominator == 1:
                return rpow(a, int(b))
            raise NotRigorous("a power with a non-integer exponent")
    if isinstance(t, ir.FuncApp) and t.name == "exp" and len(t.args) == 1:
        return rexp(rterm(t.args[0], env))
    raise NotRigorous(f"cannot enclose {type(t).__name__} {getattr(t, 'name', '')}".rstrip())


def _and(vals):
    vals = list(vals)
    return False if False in vals else True if all(v is True for v in vals) else None


def _not(v):
    return None if v is None else not v


def rformula(f: ir.Formula, env: Dict[str, object]) -> Optional[bool]:
    """A formula rigorously: True, False, or None (undecided)."""
    if isinstance(f, ir.TrueF):
        return True
    if isinstance(f, ir.FalseF):
        return False
    if isinstance(f, ir.Cmp):
        return rcmp(f.op, rterm(f.left, env), rterm(f.right, env))
    if isinstance(f, ir.Not):
        return _not(rformula(f.arg, env))
    if isinstance(f, ir.And):
        return _and((rformula(f.left, env), rformula(f.right, env)))
    if isinstance(f, ir.Or):
        return _not(_and((_not(rformula(f.left, env)), _not(rformula(f.right, env)))))
    if isinstance(f, ir.Imply):
        return _not(_and((rformula(f.left, env), _not(rformula(f.right, env)))))
    if isinstance(f, ir.Equiv):
        a, b = rformula(f.left, env), rformula(f.right, env)
        return None if a is None or b is None else a == b
    raise NotRigorous(f"cannot decide a {type(f).__name__} formula")


def rsympy(e, env: Dict[str, object]):
    """A sympy expression (a closed-form solution) rigorously."""
    if e.is_Rational:
        return Fraction(int(e.p), int(e.q))
    if e.is_Symbol:
        if e.name not in env:
            raise NotRigorous(f"no value for {e.name}")
        return env[e.name]
    if e is sympy.E:
        return rexp(Fraction(1))
    if e.is_Add:
        out = Fraction(0)
        for a in e.args:
            out = radd(out, rsympy(a, env))
        return out
    if e.is_Mul:
        out = Fraction(1)
        for a in e.args:
            out = rmul(out, rsympy(a, env))
        return out
    if e.is_Pow:
        base, ex = e.args
        if ex.is_Integer:
            return rpow(rsympy(base, env), int(ex))
        raise NotRigorous("a power with a non-integer exponent")
    if isinstance(e, sympy.exp):
        return rexp(rsympy(e.args[0], env))
    raise NotRigorous(f"cannot enclose {e.func.__name__}")


# -------------------------------------------------------- IR to sympy
_SYMPY_FUNCS = {"exp": sympy.exp, "sin": sympy.sin, "cos": sympy.cos, "tan": sympy.tan,
                "abs": sympy.Abs, "min": sympy.Min, "max": sympy.Max}


def to_sympy(t: ir.Term):
    """A term as sympy, with the built-in functions as sympy functions (the
    logic's converter keeps functions opaque; simulation needs their values)."""
    if isinstance(t, ir.Number):
        return sympy.Rational(t.value.numerator, t.value.denominator)
    if isinstance(t, ir.Var):
        return sympy.Symbol(t.name, real=True)
    if isinstance(t, ir.Neg):
        return -to_sympy(t.arg)
    if isinstance(t, ir.BinOp):
        a, b = to_sympy(t.left), to_sympy(t.right)
        return {"+": lambda: a + b, "-": lambda: a - b, "*": lambda: a * b,
                "/": lambda: a / b, "^": lambda: a ** b}[t.op]()
    if isinstance(t, ir.FuncApp) and t.name in _SYMPY_FUNCS:
        return _SYMPY_FUNCS[t.name](*[to_sympy(a) for a in t.args])
    raise NotSimulable(f"cannot simulate {type(t).__name__} {getattr(t, 'name', '')}".rstrip())


def decimal(x, digits: int = 6) -> float:
    """A float for display: the midpoint of an interval."""
    if isinstance(x, Interval):
        return float((x.a + x.b) / 2)
    return float(x)
