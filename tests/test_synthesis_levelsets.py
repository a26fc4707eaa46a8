"""Invariant lines, polynomial first integrals and their level sets
(``synthesis.levelsets``): the proposals lead to proofs on small models,
a proposer forced to return wrong levels never yields ``proved`` on a
false formula, and the proposals are the same on every run.
"""

from __future__ import annotations

import pytest
import sympy

from conftest import problem
from drillsmt.checker import check_text
from drillsmt.frontend.parser import parse_formula
from drillsmt.logic.lie import to_sympy
from drillsmt.synthesis import levelsets, sampling
from drillsmt.verdict import Verdict

X, Y = (sympy.Symbol(n, real=True) for n in ("x", "y"))
ONE = sympy.Integer(1)


def _one(text, **kw):
    [r] = check_text(text, "<test>", 5.0, bmc=False, search=0, **{"synthesis": True, **kw})
    return r


def _lie(p, field):
    return sympy.expand(sum(sympy.diff(p, v) * field[str(v)] for v in (X, Y)))


def test_invariant_lines_divide_their_derivative():
    # x' = x^2 + 2xy + 3y^2, y' = 2y(2x + y): the lines y = x, x + y = 0, y = 0
    field = {"x": X ** 2 + 2 * X * Y + 3 * Y ** 2, "y": 2 * Y * (2 * X + Y), "t": ONE}
    lines = levelsets.invariant_lines(field, "t")
    assert lines, lines
    for p in lines:
        assert sympy.div(_lie(p, field), p, X, Y)[1] == 0, p
    assert any(sympy.expand(p - (Y - X)) == 0 or sympy.expand(p + (Y - X)) == 0 for p in lines)


def test_first_integrals_are_conserved():
    field = {"x": Y ** 2 - 2 * Y, "y": X ** 2 + 2 * X, "t": ONE}
    ints = levelsets.first_integrals(field, "t")
    assert ints and all(_lie(p, field) == 0 for p in ints)
    assert all(sympy.Poly(p, X, Y).total_degree() == 3 for p in ints)


def test_a_line_the_flow_never_crosses_proves_the_model():
    # not provable with the factors of the model's polynomials alone:
    # x - y < 0 is kept because (x - y)' = (x - y)^2 ... with y' = x*y - y^2
    text = problem("Real x; Real y;",
                   "(2+x)^2 + (-1+y)^2 <= 1/4 -> "
                   "[{x'=x^2+2*x*y+3*y^2, y'=2*y*(2*x+y)}] !(x>0)")
    r = _one(text)
    assert r.verdict == Verdict.PROVED, r.message
    assert any("invariant lines" in n for n in r.notes), r.notes


def test_a_level_set_of_a_first_integral_proves_the_model():
    # x^2 - y^2 is conserved; the initial disc and the unsafe disc lie on
    # either side of one of its levels (a gap of about 2)
    text = problem("Real x; Real y;",
                   "(x+15)^2+(y-17)^2-1<=0 -> [{x'=y^2, y'=x*y}] !((x-11)^2+(y-16.5)^2-1<=0)")
    r = _one(text)
    assert r.verdict == Verdict.PROVED, r.message
    assert any("level sets" in n or "first integrals" in n for n in r.notes), r.notes


def test_a_lyapunov_level_proves_the_limit_cycle_bound():
    text = problem("Real a; Real y;",
                   "a^2 + y^2 < 1/16 -> [{a'=a-a^3+y-a*y^2, y'=-a+y-a^2*y-y^3}]"
                   " !(a < -1 | y < -1 | a > 1 | y > 1)")
    r = _one(text)
    assert r.verdict == Verdict.PROVED, r.message


def test_forced_wrong_levels_never_prove_a_false_formula(monkeypatch):
    # a rotation from (1, 0) reaches x = -1: x >= -1/2 is false. Levels
    # that would give it (x^2 + y^2 <= 1/4: false at the start; x >= -1/2
    # itself: not kept) must fail in the rules
    monkeypatch.setattr(levelsets, "level_cuts", lambda *a, **k: [
        (X ** 2 + Y ** 2, "<=", sympy.Rational(1, 4), True), (X, ">=", sympy.Rational(-1, 2), False),
        (X ** 2 + Y ** 2, "=", ONE, True)])
    monkeypatch.setattr(levelsets, "invariant_lines", lambda *a, **k: [X + 1, Y])
    # and the simulated runs, which would drop them first, keep everything
    monkeypatch.setattr(sampling, "keep", lambda cands, *a, **k: [True] * len(cands))
    text = problem("Real x; Real y;", "x = 1 & y = 0 -> [{x' = -y, y' = x}](x >= -1/2)")
    assert _one(text).verdict != Verdict.PROVED
    assert _one(text, ignore_annotations=True).verdict != Verdict.PROVED


def test_level_proposals_are_deterministic():
    pre = [parse_formula("(x+15)^2+(y-17)^2-1<=0")]
    post = parse_formula("!((x-11)^2+(y-16.5)^2-1<=0)")
    ev = frozenset({"x", "y", "t"})
    field = {"x": Y ** 2, "y": X * Y, "t": ONE}
    runs = [levelsets.level_cuts(field, "t", pre, post, None, lambda t: to_sympy(t, ev))
            for _ in range(2)]
    assert runs[0] == runs[1] and runs[0]
    # the conserved quantity's level lies between the two discs
    assert any(f == Y ** 2 - X ** 2 and op == "<=" and 109 < c < 112 and integral
               for f, op, c, integral in runs[0])


# ------------------------------------------------------------ loop invariants
BALL = ("Real x; Real v; Real H; Real g; Real c;",
        "x>=0 & x=H & v=0 & g>0 & 1>=c&c>=0 -> "
        "[{{x'=v,v'=-g&x>=0}{?x=0; v:=-c*v; ++ ?x!=0;}}*@invariant(x>=0)](x>=0 & x<=H)")


def test_the_conserved_energy_gives_the_bouncing_ball_invariant():
    # the written invariant is too weak: with annotations ignored, the
    # energy 2*g*x + v^2 at most its initial value (with the postcondition)
    r = _one(problem(*BALL), ignore_annotations=True)
    assert r.verdict == Verdict.PROVED, r.message
    assert any("loop invariant" in n and "v^2" in n for n in r.notes), r.notes


def test_an_inward_boundary_gives_the_ping_pong_invariant():
    text = problem("Real x; Real v; Real g; Real c; Real f;",
                   "0<=x&x<=5 & v<=0 & g>0 & 1>=c&c>=0 & f>=0 -> "
                   "[{{ {x'=v,v'=-g&x>=0&x<=5}++{x'=v,v'=-g&x>=5} }"
                   "{?x=0; v:=-c*v; ++ ?(4<=x&x<=5&v>=0); v:=-f*v; ++ ?(x!=0&x<4|x>5);}}*]"
                   "(0<=x&x<=5)")
    r = _one(text)
    assert r.verdict == Verdict.PROVED, r.message
    assert any("x = 5 -> v <= 0" in n for n in r.notes), r.notes


@pytest.mark.slow
def test_forced_wrong_loop_invariants_never_prove_a_false_formula(monkeypatch):
    # the ball bounces back up with c = 2 (more energy each time): x <= H is
    # false; a proposer insisting on the energy bound hands it to the rules
    from drillsmt.synthesis import loops
    wrong = [parse_formula("2*g*x + v^2 <= 2*g*H & x >= 0 & x <= H"),
             parse_formula("x <= H"), parse_formula("x >= 0 & x <= H")]
    monkeypatch.setattr(loops, "propose", lambda *a, **k: list(wrong))
    text = problem("Real x; Real v; Real H; Real g; Real c;",
                   "x>=0 & x=H & v=0 & g>0 & c=2 -> "
                   "[{{x'=v,v'=-g&x>=0}{?x=0; v:=-c*v; ++ ?x!=0;}}*](x>=0 & x<=H)")
    assert _one(text).verdict != Verdict.PROVED
    assert _one(text, ignore_annotations=True).verdict != Verdict.PROVED


def test_loop_proposals_are_deterministic():
    runs = [_one(problem(*BALL), ignore_annotations=True) for _ in range(2)]
    assert [r.verdict for r in runs] == [Verdict.PROVED] * 2
    assert runs[0].notes == runs[1].notes



def test_every_return_of_level_cuts_says_whether_it_is_an_integral():
    # a point start whose domain reads the clock: the sampling step cannot
    # compile the domain and returns early; that return once left out the
    # flag, and the ODE lost every proposal (odecuts.propose raised)
    v, a = (sympy.Symbol(n, real=True) for n in ("v", "a"))
    field = {"v": a - 1, "a": a ** 2 / 10, "t": ONE}
    pre = [parse_formula("v = -5"), parse_formula("a = 1"), parse_formula("t = 0")]
    out = levelsets.level_cuts(field, "t", pre, parse_formula("v^2 <= 25"),
                               parse_formula("t <= 0.1"),
                               lambda t: to_sympy(t, frozenset({"v", "a", "t"})))
    assert out and all(len(c) == 4 for c in out), out


def test_the_squares_of_the_variables_pre_and_post_read_are_a_shape():
    # the Lorenz system at r = 0 with s = 10: y^2 + z^2 (x left out) decreases
    y, z, x = (sympy.Symbol(n, real=True) for n in ("y", "z", "x"))
    field = {"x": 10 * (y - x), "y": -y - x * z, "z": -z + x * y, "t": ONE}
    out = levelsets.level_cuts(field, "t", [parse_formula("2*y^2 + z^2 <= 0.5")],
                               parse_formula("y^2 + 2*z^2 <= 5"), None,
                               lambda t: to_sympy(t, frozenset({"x", "y", "z", "t"})))
    assert any(sympy.expand(f - (y ** 2 + z ** 2)) == 0 and op == "<=" for f, op, c, _ in out), out
