"""Darboux polynomials, split written cuts, and the Houdini bookkeeping
(which cut failed) of the synthesis layer.

Every proposal is re-proved by the rules: a proposer forced to return
a polynomial that is not Darboux (an invalid cofactor) never yields
``proved`` on a false formula.
"""

from __future__ import annotations

import pytest
import sympy

from conftest import problem
from drillsmt import synthesis
from drillsmt.checker import check_text
from drillsmt.synthesis import barrier, darboux, odecuts
from drillsmt.verdict import Verdict


def _one(text, **kw):
    [r] = check_text(text, "<test>", 5.0, bmc=False, search=0, **{"synthesis": True, **kw})
    return r


X, Y, Z = (sympy.Symbol(n, real=True) for n in ("x", "y", "z"))


def test_a_factor_that_divides_its_derivative_is_darboux():
    field = {"x": X * (2 * Z - 1), "y": 1 - Y, "z": X - Z ** 2}
    ps = darboux.darboux(field, "t", [Y - 3])
    assert X in ps                  # x' = x*(2z - 1)
    assert Y - 3 not in ps          # (y - 3)' = -(y - 1): not a multiple of y - 3
    assert all(sympy.div(sympy.expand(sum(sympy.diff(p, v) * field[str(v)]
                                          for v in (X, Y, Z))), p, X, Y, Z)[1] == 0
               for p in ps)


def test_eigenvectors_of_a_linear_field():
    # x' = y, y' = x: x + y grows like e^t, x - y like e^-t; x^2 - y^2 is conserved
    ps = darboux.darboux({"x": Y, "y": X}, "t", [])
    assert X + Y in ps and X - Y in ps
    # x^2 - y^2 = (x + y)*(x - y) is a product of those: left out (its sign
    # cuts follow from theirs)
    assert not any(sympy.expand(p - (X ** 2 - Y ** 2)) == 0 or
                   sympy.expand(p + (Y ** 2 - X ** 2)) == 0 for p in ps), ps
    # an irreducible quadratic eigenvector stays: x^2 + y^2 of x' = -x + y, y' = -x - y
    ps = darboux.darboux({"x": -X + Y, "y": -X - Y}, "t", [])
    assert any(sympy.expand(p - (X ** 2 + Y ** 2)) == 0 for p in ps), ps


def test_the_darboux_sign_cut_proves_what_dI_cannot():
    # x stays positive (x' = x*y); x >= 1/2 is no differential invariant, and
    # the postcondition x > 0 is proved with the sign cut x > 0 by dbx
    f = problem("Real x; Real y;", "x = 1 & y = 0 -> [{x' = x*y, y' = -y + x^2}](x > 0)")
    r = _one(f)
    assert r.verdict == Verdict.PROVED, r.message


def test_a_forced_non_darboux_polynomial_never_proves_a_false_formula(monkeypatch):
    # y' = 1 leaves y = 0 at once: a proposer claiming y is Darboux (with
    # whatever cofactor) hands the rules y = 0, which dbx must reject
    monkeypatch.setattr(darboux, "darboux", lambda field, clock, polys: [Y, X - Y])
    f = problem("Real x; Real y;", "x = 0 & y = 0 -> [{x' = x, y' = 1}](y <= 0)")
    r = _one(f)
    assert r.verdict != Verdict.PROVED, r.notes
    r = _one(f, ignore_annotations=True)
    assert r.verdict != Verdict.PROVED, r.notes


def test_a_written_conjunction_is_offered_conjunct_by_conjunct():
    # y <= 0 is proved only once y - x + 1 <= 0 is known, and the second
    # part by dI: the chain (A, B) works where the one cut A & B does not
    text = problem("Real x; Real y;",
                   "x = 2 & y = -1 -> [{x' = 1, y' = x - y - 1}@invariant(x - y - 1 >= 0 & x >= 2)]"
                   "(x >= 2)")
    r = _one(text)
    assert r.verdict == Verdict.PROVED, r.message


def test_houdini_drops_only_the_cuts_that_failed(monkeypatch):
    # a chain of a true cut proved by dbx only (dI fails), a false cut and a
    # cut that needs the first: the false one is dropped, the others kept
    from drillsmt.frontend.parser import parse_formula

    def cuts(ode, clock, ctx):
        # tier 0 starts with the clock's cut, as odecuts.propose has it
        return [[parse_formula(f"{clock} >= old({clock})"), parse_formula("x > 0"),
                 parse_formula("y >= 5"), parse_formula("x*y >= 0")], [], [], []]
    monkeypatch.setattr(odecuts, "propose", cuts)
    f = problem("Real x; Real y;", "x = 1 & y = 1 -> [{x' = x*y, y' = x}](x*y >= 0 & x > 0)")
    r = _one(f)
    assert r.verdict == Verdict.PROVED, r.message
    used = [n for n in r.notes if n.startswith("synthesised @invariant(")]
    assert used and "y >= 5" not in used[0] and "x > 0" in used[0], r.notes


def test_a_failed_alternative_of_a_proved_cut_does_not_drop_it():
    from drillsmt.checker import _cut_failed
    from drillsmt.verdict import ObligationResult

    class R:
        def __init__(self, status):
            self.status = status
    solved = {"O1": R("valid"), "O2": R("invalid"), "O3": R("valid")}
    assert not _cut_failed(["O1", "O2", "O3"], solved)     # dI failed, dbx proved it
    solved["O3"] = R("unknown")
    assert _cut_failed(["O1", "O2", "O3"], solved)
    assert _cut_failed(["O1", "O3"], {"O1": R("invalid"), "O3": R("valid")})   # init failed
    assert not _cut_failed(["O1", "O2"], {"O1": R("valid")})   # not asked yet
    assert ObligationResult  # the real results carry .status the same way


# ------------------------------------------------------------- barriers
BARRIER = problem("Real x; Real y;", "x^2 + y^2 <= 1/4 -> [{x' = -x + y, y' = -x - y}] x < 1")


def test_barrier_certificates_are_fitted_and_rational():
    from drillsmt.frontend import ir
    from drillsmt.frontend.parser import parse_formula
    from drillsmt.logic.lie import to_sympy
    field = {"x": -X + Y, "y": -X - Y}
    bs = barrier.certificates(field, "t", [parse_formula("x^2 + y^2 <= 1/4")],
                              parse_formula("x < 1"), None,
                              lambda t: to_sympy(t, frozenset({"x", "y"})))
    assert bs
    for b in bs:
        assert all(c.is_Rational for c in sympy.Poly(b, X, Y).coeffs())
    # deterministic: the same fit twice
    assert bs == barrier.certificates(field, "t", [parse_formula("x^2 + y^2 <= 1/4")],
                                      parse_formula("x < 1"), None,
                                      lambda t: to_sympy(t, frozenset({"x", "y"})))
    assert ir  # the candidates are turned into cuts by odecuts


@pytest.mark.slow
def test_a_barrier_certificate_proves_what_nothing_else_does(monkeypatch):
    # (x^2 + y^2 is a Darboux polynomial with cofactor -2 here, whose monotone
    # cut proves it too: the Darboux and level-set proposers are turned off)
    monkeypatch.setattr(odecuts, "_darboux_cuts", lambda *a, **k: [])
    monkeypatch.setattr(odecuts, "_level_cuts", lambda *a, **k: [])
    r = _one(BARRIER, ignore_annotations=True)
    assert r.verdict == Verdict.PROVED, r.message
    assert any("barrier certificates" in n for n in r.notes), r.notes


def test_a_forced_wrong_barrier_never_proves_a_false_formula(monkeypatch):
    # the flow x' = 1 leaves x < 1; barriers whose rounded coefficients fail
    # (not decreasing, not separating, or false at the start) must be dropped
    wrong = [X ** 2 + Y ** 2 - 100, X - 1, -X - 1, X ** 2 - sympy.Rational(1, 4)]
    monkeypatch.setattr(barrier, "certificates", lambda *a, **k: wrong)
    f = problem("Real x; Real y;", "x^2 + y^2 <= 1/4 -> [{x' = 1, y' = -y}] x < 1")
    r = _one(f, ignore_annotations=True)
    assert r.verdict != Verdict.PROVED, r.notes


# ------------------------------------------------------ the numeric filter
def test_the_filter_drops_only_what_a_simulated_run_breaks():
    from drillsmt.frontend.parser import parse_formula
    from drillsmt.logic.lie import to_sympy
    from drillsmt.synthesis import sampling
    field = {"x": -X + Y, "y": -X - Y, "g": sympy.Integer(1)}
    cands = [parse_formula(s) for s in (
        "x^2 + y^2 <= old(x)^2 + old(y)^2",      # true: the norm decreases
        "x^2 + y^2 >= old(x)^2 + old(y)^2 + g - old(g)",   # false along every run
        "x <= 1/2",                              # true from x^2 + y^2 <= 1/4
        "x >= old(x)",                           # false on some run
        "z <= 0")]                               # another symbol: kept
    ev = frozenset({"x", "y", "g", "old#x", "old#y", "old#g"})
    ok = sampling.keep(cands, field, "g", True, [parse_formula("x^2 + y^2 <= 1/4")], None,
                       lambda t: to_sympy(t, ev))
    assert ok == [True, False, True, False, True]
    # a precondition about a constant: no filtering at all
    ok = sampling.keep(cands, field, "g", True, [parse_formula("x^2 + y^2 <= c")], None,
                       lambda t: to_sympy(t, ev))
    assert ok == [True] * 5


S_, R_ = sympy.Symbol("s", real=True), sympy.Symbol("r", real=True)


def test_a_constant_cofactor_from_the_diagonal_over_symbolic_coefficients():
    # the Lorenz system with b = 2*s: (x^2 - 2*s*z)' = -2*s*(x^2 - 2*s*z)
    field = {"x": S_ * (Y - X), "y": R_ * X - Y - X * Z, "z": -2 * S_ * Z + X * Y}
    ps = darboux.darboux(field, "t", [])
    assert sympy.expand(X ** 2 - 2 * S_ * Z) in ps, ps
    for p in ps:                      # every proposal is Darboux, without divisions
        lie = sympy.expand(sum(sympy.diff(p, v) * field[str(v)] for v in (X, Y, Z)))
        assert sympy.div(lie, p, X, Y, Z)[1] == 0 and sympy.fraction(sympy.together(p))[1] == 1


def test_the_preconditions_equations_between_constants_reach_the_proposers():
    # b = 2*s only in the precondition: the Darboux polynomial exists under it
    decl = "Real x; Real y; Real z;"
    defs = "Real b; Real r; Real s;"
    ode = "{x' = s*(y - x), y' = r*x - y - x*z, z' = -b*z + x*y}"
    r = _one(problem(decl, f"b = 2*s & x^2 - 2*s*z >= 1 -> [{ode}]x^2 >= 2*s*z", defs))
    assert r.verdict == Verdict.PROVED, r.message
    # without the equation it is not Darboux (and the Problem is false: b = 0,
    # s = 1, r = 10 from x = 1, y = 0, z = 0 takes x^2 - 2*z down to -26)
    r = _one(problem(decl, f"x^2 - 2*s*z >= 1 -> [{ode}]x^2 >= 2*s*z", defs))
    assert r.verdict != Verdict.PROVED


def test_a_constant_cofactor_makes_a_darboux_polynomial_monotone():
    # (y^2 + z^2)' = -2*(y^2 + z^2): y^2 + z^2 <= old(y)^2 + old(z)^2
    decl = "Real x; Real y; Real z;"
    ode = "{x' = s*(y - x), y' = -y - x*z, z' = -z + x*y}"
    r = _one(problem(decl, f"2*y^2 + z^2 <= 0.5 -> [{ode}]y^2 + 2*z^2 <= 5", "Real s;"))
    assert r.verdict == Verdict.PROVED, r.message
    assert any("y^2 + z^2 <= old(y)^2 + old(z)^2" in n for n in r.notes), r.notes
    # y' = y - x*z: y^2 + z^2 is no Darboux polynomial, and y grows (z = 0, x = 0)
    ode = "{x' = s*(y - x), y' = y - x*z, z' = -z + x*y}"
    r = _one(problem(decl, f"2*y^2 + z^2 <= 0.5 -> [{ode}]y^2 + 2*z^2 <= 5", "Real s;"))
    assert r.verdict != Verdict.PROVED
