"""Rigorous arithmetic: exact rationals and outward-rounded intervals (the
refuting side of the trusted core, see docs/ARCHITECTURE.md).

A value is either an exact ``Fraction`` or an ``mpmath.iv`` interval that
certainly contains the true real. Comparisons are three-valued: True or
False only when certain, ``None`` otherwise. This is what a run is
re-checked in before it may refute a Problem (``execute``): rationals stay
exact; ``exp`` gives an outward-rounded interval.

Nothing here rounds silently: a Fraction becomes an interval by exact
endpoint division (outward rounded by mpmath), and a division by an
interval containing 0 raises ``NotRigorous``. What it must never do:
compute in floats (no numpy, no ``float``), or answer True/False where the
enclosures do not decide.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Dict, Optional

from mpmath import iv

from ..frontend import ir

iv.prec = 113           # quadruple precision endpoints: ample for the drill's scales


class NotRigorous(Exception):
    """The value cannot be enclosed (division by an interval around 0, an
    uninterpreted function, a non-integer power)."""


class NotSimulable(Exception):
    """The program uses something the simulator cannot execute."""


Interval = type(iv.mpf(0))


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
    if isinstance(t, ir.BinOp) and t.op in ("+", "-"):
        # a closed form's sum is a left-nested chain of its monomials (lie's
        # ``to_ir``), thousands deep: walked in a loop, not by recursion,
        # in the same order (left to right)
        spine = []
        while isinstance(t, ir.BinOp) and t.op in ("+", "-"):
            spine.append(t)
            t = t.left
        out = rterm(t, env)
        for n in reversed(spine):
            b = rterm(n.right, env)
            out = radd(out, b) if n.op == "+" else rsub(out, b)
        return out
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
    if isinstance(f, (ir.Forall, ir.Exists)):
        # exact values substituted, a closed sentence remains: Z3 decides it
        # (logic.evaluate); an interval value leaves it undecided
        from ..frontend.walk import free_symbols
        from ..logic import evaluate
        free = free_symbols(f)
        if any(not isinstance(env.get(n), Fraction) for n in free):
            return None
        try:
            return evaluate.formula(f, {n: env[n] for n in free}, sentence)
        except evaluate.NotExact:
            return None
    raise NotRigorous(f"cannot decide a {type(f).__name__} formula")


SENTENCE_SECONDS = 5      # Z3's limit on one closed sentence


def sentence(f: ir.Formula, seconds: int = SENTENCE_SECONDS) -> Optional[bool]:
    """A closed first-order sentence of real arithmetic (no free symbol, no
    division, no function) as Z3 decides it: True only when its negation is
    unsatisfiable, False only when it is; None otherwise. A division is
    refused: Z3 gives x/0 a value, which could decide a quantified one."""
    from ..backends import z3backend      # here: the float simulator imports this module
    from ..frontend.walk import free_symbols, nodes
    if free_symbols(f):
        return None
    for n in nodes(f):
        if (isinstance(n, ir.BinOp) and n.op == "/") or isinstance(n, (ir.FuncApp, ir.PredApp)):
            return None
    if z3backend.check_valid((), f, seconds).status == "valid":
        return True
    if z3backend.check_valid((), ir.Not(f), seconds).status == "valid":
        return False
    return None


# -------------------------------------------------------- IR to sympy
_SYMPY_FUNCS = {"exp": "exp", "sin": "sin", "cos": "cos", "tan": "tan", "abs": "Abs",
                "min": "Min", "max": "Max"}


def to_sympy(t: ir.Term):
    """A term as sympy, with the built-in functions as sympy functions (the
    logic's converter keeps functions opaque; simulation needs their values).
    sympy is imported here, when called: the rigorous executor itself
    evaluates IR (``rterm``) and never needs it."""
    import sympy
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
        return getattr(sympy, _SYMPY_FUNCS[t.name])(*[to_sympy(a) for a in t.args])
    raise NotSimulable(f"cannot simulate {type(t).__name__} {getattr(t, 'name', '')}".rstrip())


