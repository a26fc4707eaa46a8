"""Exact evaluation of first-order IR under a rational assignment.

Used to confirm a counterexample: every hypothesis true and the goal false,
computed with ``fractions.Fraction``, never floating point. A quantified
subformula is decided once the assignment's values are substituted into
it: a closed first-order sentence of real arithmetic (rationals in, a
sentence out), handed to the caller's ``sentence`` decider (the logic
calls no solver; ``dynamics.rigorous.sentence`` asks Z3). Anything that cannot be decided exactly (transcendental or
uninterpreted functions, division by zero, a division inside a quantifier,
a sentence Z3 leaves open) raises ``NotExact``; the caller then does not
call the counterexample genuine.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Dict

from ..frontend import ir
from ..frontend.walk import exact_root, free_symbols, substitute



class NotExact(Exception):
    pass


def term(t: ir.Term, env: Dict[str, Fraction]) -> Fraction:
    if isinstance(t, ir.Number):
        return t.value
    if isinstance(t, ir.Var):
        if t.name not in env:
            raise NotExact(f"no value for {t.name}")
        return env[t.name]
    if isinstance(t, ir.Neg):
        return -term(t.arg, env)
    if isinstance(t, ir.BinOp):
        a, b = term(t.left, env), term(t.right, env)
        if t.op in ir.RING:
            return ir.RING[t.op](a, b)
        if t.op == "/":
            if b == 0:
                raise NotExact("division by zero")
            return a / b
        if t.op == "^":
            if b.denominator != 1:
                r = exact_root(a, b)        # 4^(1/2) = 2; 2^(1/2) is irrational
                if r is None:
                    raise NotExact("power not exactly computable")
                return r
            if a == 0 and b < 0:
                raise NotExact("power not exactly computable")
            return a ** int(b)
    if isinstance(t, ir.FuncApp):
        args = [term(a, env) for a in t.args]
        if t.name == "abs" and len(args) == 1:
            return abs(args[0])
        if t.name == "min" and len(args) == 2:
            return min(args)
        if t.name == "max" and len(args) == 2:
            return max(args)
        raise NotExact(f"function {t.name} is not exactly computable")
    raise NotExact(f"cannot evaluate {type(t).__name__}")


_CMP = {"=": lambda a, b: a == b, "!=": lambda a, b: a != b, "<": lambda a, b: a < b,
        "<=": lambda a, b: a <= b, ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}


def formula(f: ir.Formula, env: Dict[str, Fraction], sentence=None) -> bool:
    """``f`` under ``env``; ``sentence``: closed formula -> True, False or
    None (undecided), for quantified subformulas (None: they raise)."""
    if isinstance(f, ir.TrueF):
        return True
    if isinstance(f, ir.FalseF):
        return False
    if isinstance(f, ir.Cmp):
        return _CMP[f.op](term(f.left, env), term(f.right, env))
    if isinstance(f, ir.Not):
        return not formula(f.arg, env, sentence)
    if isinstance(f, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
        # both sides always: an undefined part (division by zero) anywhere
        # must stop the confirmation, even where it would not matter
        a, b = formula(f.left, env, sentence), formula(f.right, env, sentence)
        if isinstance(f, ir.And):
            return a and b
        if isinstance(f, ir.Or):
            return a or b
        if isinstance(f, ir.Imply):
            return (not a) or b
        return a == b
    if isinstance(f, (ir.Forall, ir.Exists)) and sentence is not None:
        free = free_symbols(f)
        missing = sorted(n for n in free if n not in env)
        if missing:
            raise NotExact(f"no value for {', '.join(missing)}")
        closed = substitute(f, {n: ir.Number(env[n]) for n in free})
        v = sentence(closed)
        if v is None:
            raise NotExact("Z3 did not decide a quantified formula")
        return v
    raise NotExact(f"cannot evaluate {type(f).__name__} exactly")
