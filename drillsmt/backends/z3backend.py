"""Z3 back end: validity of first-order obligations (trusted core).

Validity of ``hypotheses -> goal`` is checked as unsatisfiability of
``hypotheses & (!goal | d1 = 0 | ... )`` where d1, ... are the divisors met
in the obligation: one query shows both that the goal follows and that
nothing is divided by zero. (Z3 treats ``a/0`` as an arbitrary value; without
the side condition it would prove things KeYmaera X would not.) A model
with a zero divisor is reported as a missing side condition, never as a
counterexample.

The obligation goes to Z3 as SMT-LIB text (``smtlib``), which Z3 parses in
C++: building the same terms through the Python API costs more than
deciding most of these obligations.

Solver choice: obligations without quantifiers or uninterpreted symbols are
QF_NRA. They run a plain tactic pipeline, simplify -> propagate-values ->
solve-eqs -> qfnra-nlsat: nlsat is a complete decision procedure for QF_NRA
(cylindrical algebraic decomposition driven by model search), and the
preprocessing removes the equalities that tests and assignments leave
behind. This is the decision procedure SolverFor("QF_NRA") would use, without
the portfolio set-up it pays on every query (about 2 ms here, more than most
obligations take). Quantified or uninterpreted queries use the general
solver. Transcendental built-ins (exp, sin, ...) are uninterpreted: "valid"
for every function is valid for exp, so "valid" stays sound, but such a
model is no counterexample (``approximate``).

Seeds and resource limits are set here, and only here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from fractions import Fraction
from typing import Optional, Tuple

import z3

from ..frontend import ir
from . import smtlib

SEED = 0
z3.set_param("smt.random_seed", SEED)
z3.set_param("sat.random_seed", SEED)
z3.set_param("nlsat.seed", SEED)

VERSION = z3.get_version_string()
_NRA = z3.Then("simplify", "propagate-values", "solve-eqs", "qfnra-nlsat")


@dataclass(frozen=True)
class Value:
    """A model value: exact (``p/q``, or Z3's root object for an algebraic
    number) and a decimal for people; ``rational`` is None when irrational."""
    exact: str
    decimal: str
    rational: Optional[Fraction]


@dataclass(frozen=True)
class SolverResult:
    status: str                        # valid | invalid | unknown
    seconds: float
    reason: str = ""                   # why unknown, or which divisor may be zero
    model: Tuple[Tuple[str, Value], ...] = ()
    approximate: bool = False          # the model is no counterexample (stand-ins, /0)
    solver: str = f"z3 {VERSION}"


Session = smtlib.Writer          # translations shared by one entry's obligations


def _solver(quantified: bool, uninterpreted: bool, timeout_s: float) -> z3.Solver:
    s = z3.Solver() if quantified or uninterpreted else _NRA.solver()
    s.set("timeout", max(1, int(timeout_s * 1000)))
    return s


def check_valid(hypotheses, goal: ir.Formula, timeout_s: float = 10.0,
                session: Optional[smtlib.Writer] = None) -> SolverResult:
    """Is ``/\\\\ hypotheses -> goal`` valid over the reals, every divisor
    non-zero?"""
    t0 = time.perf_counter()
    session = session or smtlib.Writer()
    try:
        hs = [session.formula(h) for h in hypotheses]
        g = session.formula(goal)
    except smtlib.NotFirstOrder as e:
        return SolverResult("unknown", time.perf_counter() - t0, f"unsupported: {e}")
    query, divisors = smtlib.validity_query(hs, g)
    quantified = any(t.quantified for t in hs + [g])
    uninterpreted = any(t.uninterpreted for t in hs + [g])
    s = _solver(quantified, uninterpreted, timeout_s)
    s.from_string(query)
    r = s.check()
    if r == z3.unknown:
        return SolverResult("unknown", time.perf_counter() - t0, s.reason_unknown() or "unknown")
    if r == z3.unsat:
        return SolverResult("valid", time.perf_counter() - t0)
    m = s.model()
    values = _model_values(m, hs + [g])
    zero = []
    if divisors:
        decls = smtlib.declarations(hs + [g])
        for shown, smt in divisors:
            [eq] = z3.parse_smt2_string(f"{decls}\n(assert (= {smt} 0.0))")
            if z3.is_true(m.eval(eq, model_completion=True)):
                zero.append(shown)
    seconds = time.perf_counter() - t0
    if zero:
        # The countermodel divides by zero: a missing side condition, not a
        # counterexample to the goal.
        return SolverResult("invalid", seconds, f"divisor {', '.join(zero)} is not proved non-zero",
                            values, True)
    return SolverResult("invalid", seconds, "", values, uninterpreted)


def _model_values(m: z3.ModelRef, texts) -> Tuple[Tuple[str, "Value"], ...]:
    names = set()
    for t in texts:
        names |= t.consts
    out = []
    for name in sorted(names):
        out.append((name, _value(m.eval(z3.Real(name), model_completion=True))))
    return tuple(out)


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
    return f"{float(q):.{digits}g}"
