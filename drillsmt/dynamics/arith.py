"""Evaluating IR in floats, for simulation, search and plots.

numpy floats or arrays (broadcast): never decides a verdict. The rigorous
mode (exact rationals, mpmath intervals) that re-checks a run before it may
refute a Problem is ``rigorous``; its names are re-exported here for the
modules that use both.
"""

from __future__ import annotations

import math
from typing import Dict, Optional

import numpy as np

from ..frontend import ir
from .rigorous import (Interval, NotRigorous, NotSimulable, radd, rcmp, rdiv, rexp,  # noqa: F401
                       rformula, rmul, rpow, rsub, rsympy, rterm, to_interval, to_sympy)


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
