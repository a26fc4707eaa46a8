"""Z3 back end: first-order IR formulas -> Z3, and validity checks (trusted core).

Validity of ``hypotheses -> goal`` is checked as unsatisfiability of
``hypotheses & !goal``. Obligations are nonlinear real arithmetic; without
quantifiers or uninterpreted symbols Z3's QF_NRA solver runs nlsat, a
complete decision procedure (cylindrical algebraic decomposition guided by
model construction), which answers these small sequents in milliseconds and
never answers "unknown" for lack of completeness, only for lack of time.
With quantifiers or uninterpreted functions the general solver is used.

Every division ``a/b`` met during translation is recorded; the obligation is
valid only if, in addition, ``hypotheses -> b != 0`` is valid for each
divisor, so nothing is proved through a division by zero (Z3 itself treats
``a/0`` as an arbitrary value, which would otherwise let it prove things
KeYmaera X would not).

Transcendental built-ins (exp, sin, cos, tan) become uninterpreted
functions: a formula valid for every function is valid for exp, so "valid"
stays sound, but a model is then no counterexample (``approximate``).

Seeds and resource limits are set here, and only here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Dict, List, Optional, Tuple

import z3

from ..frontend import ir, printer

SEED = 0


def _configure():
    z3.set_param("smt.random_seed", SEED)
    z3.set_param("sat.random_seed", SEED)
    z3.set_param("nlsat.seed", SEED)


_configure()

VERSION = z3.get_version_string()


class Untranslatable(Exception):
    pass


@dataclass(frozen=True)
class Value:
    """A model value: exact (``p/q``, or Z3's root object for an algebraic
    number) and a decimal for people."""
    exact: str
    decimal: str
    rational: Optional[Fraction]


@dataclass(frozen=True)
class SolverResult:
    status: str                        # valid | invalid | unknown
    seconds: float
    reason: str = ""                   # for unknown / invalid divisor
    model: Tuple[Tuple[str, Value], ...] = ()
    approximate: bool = False          # model involves uninterpreted stand-ins
    solver: str = f"z3 {VERSION}"


class Translator:
    """IR -> Z3 for one query. Records divisors and uninterpreted stand-ins."""

    def __init__(self):
        self.consts: Dict[str, z3.ArithRef] = {}
        self.funcs: Dict[Tuple[str, int], z3.FuncDeclRef] = {}
        self.preds: Dict[Tuple[str, int], z3.FuncDeclRef] = {}
        self.divisors: List[Tuple[str, z3.ArithRef]] = []
        self.uninterpreted = False
        self.quantified = False

    def var(self, name: str) -> z3.ArithRef:
        c = self.consts.get(name)
        if c is None:
            c = self.consts[name] = z3.Real(name)
        return c

    def term(self, t: ir.Term) -> z3.ArithRef:
        if isinstance(t, ir.Number):
            v = t.value
            return z3.RealVal(f"{v.numerator}/{v.denominator}")
        if isinstance(t, ir.Var):
            return self.var(t.name)
        if isinstance(t, ir.Neg):
            return -self.term(t.arg)
        if isinstance(t, ir.BinOp):
            a = self.term(t.left)
            if t.op == "^":
                n = _int_exponent(t.right)
                if n is None:
                    raise Untranslatable(f"power with non-integer exponent: {printer.term(t)}")
                if n == 0:
                    return z3.RealVal(1)
                if n < 0:
                    self.divisors.append((printer.term(t.left), a))
                    return 1 / (a ** (-n))
                return a ** n
            b = self.term(t.right)
            if t.op == "+":
                return a + b
            if t.op == "-":
                return a - b
            if t.op == "*":
                return a * b
            if t.op == "/":
                self.divisors.append((printer.term(t.right), b))
                return a / b
        if isinstance(t, ir.FuncApp):
            args = [self.term(x) for x in t.args]
            if t.name == "abs" and len(args) == 1:
                return z3.If(args[0] >= 0, args[0], -args[0])
            if t.name in ("min", "max") and len(args) == 2:
                a, b = args
                return z3.If(a <= b, a, b) if t.name == "min" else z3.If(a >= b, a, b)
            self.uninterpreted = True
            key = (t.name, len(args))
            f = self.funcs.get(key)
            if f is None:
                f = self.funcs[key] = z3.Function(t.name, *([z3.RealSort()] * (len(args) + 1))) \
                    if args else None
            if f is None:
                return self.var(t.name)
            return f(*args)
        raise Untranslatable(f"{type(t).__name__} in a first-order obligation")

    def formula(self, f: ir.Formula) -> z3.BoolRef:
        if isinstance(f, ir.TrueF):
            return z3.BoolVal(True)
        if isinstance(f, ir.FalseF):
            return z3.BoolVal(False)
        if isinstance(f, ir.Cmp):
            a, b = self.term(f.left), self.term(f.right)
            return {"=": lambda: a == b, "!=": lambda: a != b, "<": lambda: a < b,
                    "<=": lambda: a <= b, ">": lambda: a > b, ">=": lambda: a >= b}[f.op]()
        if isinstance(f, ir.PredApp):
            self.uninterpreted = True
            key = (f.name, len(f.args))
            p = self.preds.get(key)
            if p is None:
                p = self.preds[key] = z3.Function(f.name, *([z3.RealSort()] * len(f.args)),
                                                  z3.BoolSort()) if f.args else z3.Bool(f.name)
            return p(*[self.term(a) for a in f.args]) if f.args else p
        if isinstance(f, ir.Not):
            return z3.Not(self.formula(f.arg))
        if isinstance(f, ir.And):
            return z3.And(self.formula(f.left), self.formula(f.right))
        if isinstance(f, ir.Or):
            return z3.Or(self.formula(f.left), self.formula(f.right))
        if isinstance(f, ir.Imply):
            return z3.Implies(self.formula(f.left), self.formula(f.right))
        if isinstance(f, ir.Equiv):
            return self.formula(f.left) == self.formula(f.right)
        if isinstance(f, (ir.Forall, ir.Exists)):
            self.quantified = True
            saved = {x: self.consts.get(x) for x in f.vars}
            bound = [z3.Real(x) for x in f.vars]
            for x, b in zip(f.vars, bound):
                self.consts[x] = b
            body = self.formula(f.body)
            for x, old in saved.items():
                if old is None:
                    self.consts.pop(x, None)
                else:
                    self.consts[x] = old
            return z3.ForAll(bound, body) if isinstance(f, ir.Forall) else z3.Exists(bound, body)
        raise Untranslatable(f"{type(f).__name__} in a first-order obligation")


def _int_exponent(t: ir.Term) -> Optional[int]:
    if isinstance(t, ir.Number) and t.value.denominator == 1:
        return int(t.value)
    if isinstance(t, ir.Neg) and isinstance(t.arg, ir.Number) and t.arg.value.denominator == 1:
        return -int(t.arg.value)
    return None


def _value(v) -> Value:
    if z3.is_rational_value(v):
        q = Fraction(v.numerator_as_long(), v.denominator_as_long())
        return Value(str(q), _decimal(q), q)
    if z3.is_algebraic_value(v):
        approx = v.approx(20)
        q = Fraction(approx.numerator_as_long(), approx.denominator_as_long())
        return Value(v.sexpr(), "~" + _decimal(q), None)
    return Value(str(v), str(v), None)


def _decimal(q: Fraction, digits: int = 12) -> str:
    if q.denominator == 1:
        return str(q.numerator)
    s = f"{float(q):.{digits}g}"
    return s


def _solver(tr: Translator, timeout_s: float) -> z3.Solver:
    if tr.quantified:
        s = z3.Solver()
    elif tr.uninterpreted:
        s = z3.SolverFor("QF_UFNRA")
    else:
        s = z3.SolverFor("QF_NRA")      # nlsat: complete for QF_NRA
    s.set("timeout", max(1, int(timeout_s * 1000)))
    s.set("random_seed", SEED)
    return s


def check_valid(hypotheses, goal: ir.Formula, timeout_s: float = 10.0) -> SolverResult:
    """Is ``/\\ hypotheses -> goal`` valid over the reals, divisors non-zero?"""
    t0 = time.perf_counter()
    tr = Translator()
    try:
        hs = [tr.formula(h) for h in hypotheses]
        g = tr.formula(goal)
    except Untranslatable as e:
        return SolverResult("unknown", time.perf_counter() - t0, f"unsupported: {e}")
    s = _solver(tr, timeout_s)
    s.add(*hs)
    s.add(z3.Not(g))
    r = s.check()
    if r == z3.sat:
        return _invalid(s, tr, t0)
    if r == z3.unknown:
        return SolverResult("unknown", time.perf_counter() - t0, s.reason_unknown())
    # Valid; now every divisor met must be provably non-zero.
    seen = set()
    for text, d in tr.divisors:
        if text in seen:
            continue
        seen.add(text)
        remaining = max(0.001, timeout_s - (time.perf_counter() - t0))
        sd = _solver(tr, remaining)
        sd.add(*hs)
        sd.add(d == 0)
        rd = sd.check()
        if rd == z3.sat:
            res = _invalid(sd, tr, t0)
            return SolverResult("invalid", res.seconds,
                                f"divisor {text} is not proved non-zero", res.model, True)
        if rd == z3.unknown:
            return SolverResult("unknown", time.perf_counter() - t0,
                                f"divisor {text}: {sd.reason_unknown()}")
    return SolverResult("valid", time.perf_counter() - t0)


def _invalid(s: z3.Solver, tr: Translator, t0: float) -> SolverResult:
    m = s.model()
    vals = []
    for name in sorted(tr.consts):
        vals.append((name, _value(m.eval(tr.consts[name], model_completion=True))))
    return SolverResult("invalid", time.perf_counter() - t0, "", tuple(vals), tr.uninterpreted)
