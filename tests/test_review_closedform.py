"""Adversarial review of the refuting side's closed forms and executor
(review 6): each test is a formula or a flow on which an earlier version
lied (a wrong "refuted", a closed form used where it is no solution)."""

from __future__ import annotations

from fractions import Fraction

from conftest import problem
from drillsmt.checker import check_text
from drillsmt.dynamics import closedform
from drillsmt.frontend import ir
from drillsmt.options import Options
from drillsmt.verdict import Verdict


def _pow_flow():
    # {x' = 1, y' = x^c}: with c = -2 the field divides by x, which the
    # written term does not show (the exponent is a symbol)
    return ir.ODE((("x", ir.Number(Fraction(1))),
                   ("y", ir.BinOp("^", ir.Var("x"), ir.Var("c")))))


def test_a_symbolic_negative_exponent_is_a_division_by_the_state():
    # y(t) = y + 1/x - 1/(x + t) verifies as a rational function but has a
    # pole at t = -x inside a flow from x = -1: the closed form of a run
    # that does not exist
    assert closedform.exact_closed_form(_pow_flow(), {"c": Fraction(-2)}) is None
    form = closedform.exact_closed_form(_pow_flow(), {"c": Fraction(2)})
    assert form is not None and form.kind == "polynomial"


def test_no_refutation_through_a_pole_of_the_field():
    # true: y' = x^-2 > 0 wherever it is defined, and the solution from
    # x = -1 exists only until x reaches 0 (y -> oo); the old closed form
    # crossed the pole and gave y(2) = -2
    text = problem("Real x; Real y; Real c;",
                   "x = -1 & y = 0 & c = -2 -> [{x' = 1, y' = x^c}] y >= 0")
    [r] = check_text(text, options=Options(timeout=5, search=0))
    assert r.verdict != Verdict.REFUTED
