"""Barrier certificates fitted on their zero set (``synthesis.zeroset``)
and the blocks of product systems (``odecuts._blocks``): the proposer
finds a certificate the rules prove on a small system whose field is of
higher degree than the certificate, a wrong certificate forced on the
checker never yields ``proved``, the blocks of a product are found, and
the proposals are the same on every run.
"""

from __future__ import annotations

import pytest
import sympy

from conftest import problem
from drillsmt.checker import check_text
from drillsmt.frontend.parser import parse_formula
from drillsmt.logic.lie import to_sympy
from drillsmt.synthesis import odecuts, zeroset
from drillsmt.verdict import Verdict

X, Y, Z = (sympy.Symbol(n, real=True) for n in ("x", "y", "z"))
ONE = sympy.Integer(1)

# the corpus' "Locally stable nonlinear system" shape: a cubic field whose
# quadratic certificate has B' > 0 far away (so B' <= 0 on a box fails),
# B' < 0 only on its zero set
FIELD = {"x": -X + Y - X ** 3, "y": -X - Y + Y ** 2, "t": ONE}
PRE = [parse_formula("x^2 <= 1/2"), parse_formula("(y + 2)^2 <= 1/3")]
POST = parse_formula("(-1 + x)^2 + (-3/2 + y)^2 > 1/4")
ODE = "{x'=-x + y - x^3, y'=-x - y + y^2}"


def _sym(t):
    return to_sympy(t, frozenset({"x", "y", "t"}))


def _one(text, **kw):
    [r] = check_text(text, "<test>", 5.0, bmc=False, search=0, **{"synthesis": True, **kw})
    return r


@pytest.fixture(scope="module")
def fitted():
    return zeroset.certificates(FIELD, "t", PRE, POST, None, _sym)


def test_the_certificate_separates_and_decreases_on_its_zero_set(fitted):
    bs = fitted
    assert bs, "no certificate"
    b = bs[0]
    assert b.free_symbols <= {X, Y}
    assert b.subs({X: 0, Y: -2}) < 0            # an initial state
    assert b.subs({X: 1, Y: sympy.Rational(3, 2)}) > 0   # an unsafe state
    # the same proposals on a second run
    assert zeroset.certificates(FIELD, "t", PRE, POST, None, _sym) == bs


def test_its_cut_is_proved_by_the_rules_without_synthesis(fitted):
    b = fitted[0]
    cut = odecuts.to_ir(b, "t")
    from drillsmt.frontend import printer
    text = problem("Real x; Real y;",
                   f"x^2 <= 1/2 & (y + 2)^2 <= 1/3 -> [{ODE}@invariant({printer.term(cut)} < 0)] "
                   f"((-1 + x)^2 + (-3/2 + y)^2 > 1/4)")
    r = _one(text, synthesis=False)
    assert r.verdict == Verdict.PROVED, r.message


def test_the_model_is_proved_with_synthesis_and_says_how():
    text = problem("Real x; Real y;",
                   f"x^2 <= 1/2 & (y + 2)^2 <= 1/3 -> [{ODE}] ((-1 + x)^2 + (-3/2 + y)^2 > 1/4)")
    r = _one(text)
    assert r.verdict == Verdict.PROVED, r.message
    assert any("zero set" in n for n in r.notes), r.notes


def test_a_wrong_certificate_is_never_proved(monkeypatch):
    # false: the flow x' = x^2 + 1 leaves x <= 1 from x = 0; the forced
    # certificates claim x < 1 and x - 2 < 0 are kept
    calls = []

    def forced(*a, **k):
        calls.append(a)
        return [X - 1, X - 2]
    monkeypatch.setattr(zeroset, "certificates", forced)
    text = problem("Real x; Real y;", "x = 0 & y = 0 -> [{x'=x^2 + 1, y'=-y*x^2}] x <= 1")
    r = _one(text)
    assert calls, "the forced certificates were never offered"
    assert r.verdict != Verdict.PROVED, r.message


def test_no_certificate_where_the_field_has_symbolic_constants():
    field = {"x": -sympy.Symbol("k", real=True) * X, "y": -Y, "t": ONE}
    pre = [parse_formula("x^2 + y^2 <= 1")]
    assert zeroset.certificates(field, "t", pre, parse_formula("x < 5"), None,
                                lambda t: to_sympy(t, frozenset({"x", "y", "t"}))) == []


def test_the_blocks_of_a_product_system():
    field = {"x": -X + Y, "y": -Y, "z": Z ** 2, "t": ONE}
    pre = [parse_formula("x^2 <= 1"), parse_formula("y = 0"), parse_formula("z = -1")]
    post = parse_formula("!(x > 3) & !(z > 0)")
    parts = odecuts._blocks(field, "t", (pre, post), None)
    assert len(parts) == 3                       # the whole, then {x, y} and {z}
    assert set(parts[1][0]) == {"x", "y", "t"} and set(parts[2][0]) == {"z", "t"}
    assert [str(p) for p in parts[1][1][0]] == [str(pre[0]), str(pre[1])]
    # a coupled field is one block: only the whole
    coupled = dict(field, z=Z ** 2 + X)
    assert len(odecuts._blocks(coupled, "t", (pre, post), None)) == 1


def test_constants_bounded_by_the_precondition_are_sampled_in_their_intervals():
    u = sympy.Symbol("u", real=True)
    field = {"x": -u * X, "y": -Y, "t": ONE}
    pre = [parse_formula(f) for f in ("1 <= x", "x <= 2", "0 <= y", "y <= 1",
                                      "1/2 <= u", "u <= 1")]
    bs = zeroset.certificates(field, "t", pre, parse_formula("!(x >= 3)"), None,
                              lambda t: to_sympy(t, frozenset({"x", "y", "t"})))
    assert bs, "no certificate"
    b = bs[0]
    assert u not in b.free_symbols and sympy.Poly(b, X, Y).total_degree() == 1
    assert b.subs({X: sympy.Rational(3, 2), Y: sympy.Rational(1, 2)}) < 0
    assert b.subs({X: sympy.Rational(7, 2), Y: 0}) > 0


def test_the_zero_set_is_asked_only_where_the_darboux_signs_hold():
    # y > 0 is kept (y' = -y) and holds at the start; below it the field
    # pushes x down, so no bound x > c is a barrier without it
    field = {"x": -X + 2 * X ** 2 * Y, "y": -Y, "t": ONE}
    pre = [parse_formula("x^2 + (-2 + y)^2 < 1/24")]
    post = parse_formula("!(x <= -2 | y <= -1)")
    bs = zeroset.certificates(field, "t", pre, post, None,
                              lambda t: to_sympy(t, frozenset({"x", "y", "t"})))
    assert bs, "no certificate"
    for b in bs:
        lie = sympy.expand(sympy.diff(b, X) * field["x"] + sympy.diff(b, Y) * field["y"])
        # on B = 0 at a few states with y > 0, B' < 0
        for yv in (sympy.Rational(1, 2), 2, 5):
            for xs in sympy.solve(b.subs(Y, yv), X):
                if xs.is_real:
                    assert lie.subs({X: xs, Y: yv}) < 0, (b, xs, yv)
