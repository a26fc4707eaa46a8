"""Cheap failure in synthesis: the answer cache keyed up to renaming, the
counted query budget per entry, and the exact linear algebra's guards.

A key shared by two different questions would hand one question's
``valid`` to the other: the key tests below are the ones that would catch
a wrong renaming.
"""

from __future__ import annotations

import sympy

from drillsmt import checker, synthesis
from drillsmt.backends import z3backend
from drillsmt.checker import check_text, query_key
from drillsmt.frontend.parser import parse_formula
from drillsmt.synthesis import odecuts
from drillsmt.verdict import Verdict


def _q(hyps, goal):
    s = z3backend.Session()
    return s.query(tuple(parse_formula(h) for h in hyps), parse_formula(goal))


def test_a_renamed_question_has_the_same_key():
    assert query_key(_q(["x > 0", "y > x"], "y > 0")) == \
        query_key(_q(["a_1 > 0", "b > a_1"], "b > 0"))


def test_different_questions_have_different_keys():
    base = query_key(_q(["x > 0"], "x >= 0"))
    assert base != query_key(_q(["x > 0"], "y >= 0"))      # another symbol in the goal
    assert base != query_key(_q(["x > 0"], "x > 0"))
    assert base != query_key(_q(["x >= 0"], "x >= 0"))
    # a symbol that is a prefix of another stays itself
    assert query_key(_q(["x > 0", "x_1 >= 0"], "x_1 > 0")) != \
        query_key(_q(["x > 0", "x_1 >= 0"], "x > 0"))
    k1 = query_key(_q(["x > 0", "x1 > 0"], "x1 >= x"))
    k2 = query_key(_q(["x > 0", "x1 > 0"], "x >= x1"))
    assert k1 != k2


def test_a_hit_under_another_naming_keeps_no_model():
    from drillsmt.backends.pool import SolverPool
    from drillsmt.logic.obligations import Obligation
    from drillsmt.options import Options
    obs = [Obligation(id=f"O{i}", rule="t", branch="", hypotheses=(parse_formula(h),),
                      goal=parse_formula(g))
           for i, (h, g) in enumerate([("x > 0", "x > 1"), ("y > 0", "y > 1")])]
    cache = checker.SynthesisCache()
    with SolverPool.of(Options(hard=False)) as pool:
        a = checker.solve_all(obs[:1], 2.0, z3backend.Session(), pool, cache)
        b = checker.solve_all(obs[1:], 2.0, z3backend.Session(), pool, cache)
    assert a[0].status == b[0].status == "invalid"
    assert a[0].model and not b[0].model
    assert cache.asked == 1


def test_over_the_budget_nothing_is_asked_and_nothing_is_valid():
    from drillsmt.backends.pool import SolverPool
    from drillsmt.logic.obligations import Obligation
    from drillsmt.options import Options
    obs = [Obligation(id=f"O{i}", rule="t", branch="", hypotheses=(parse_formula("x > 0"),),
                      goal=parse_formula(g)) for i, g in enumerate(["x >= 0", "x > -1"])]
    cache = checker.SynthesisCache()
    cache.allowance = 1
    with SolverPool.of(Options(hard=False)) as pool:
        rs = checker.solve_all(obs, 2.0, z3backend.Session(), pool, cache)
    assert [r.status for r in rs] == ["valid", "unknown"]
    assert "budget" in rs[1].reason


UNPROVABLE = """
ArchiveEntry "hard"
ProgramVariables Real x; Real y; End.
Problem x^2 + y^2 <= 1/4 -> [{x' = -x + x*y^3, y' = -y - x^2*y & x^2 < 4}] x < 1 End.
End.
"""


def test_an_entry_synthesis_cannot_prove_stays_within_its_query_budget(monkeypatch):
    made = []

    class Recording(checker.SynthesisCache):
        def __init__(self):
            super().__init__()
            made.append(self)
    monkeypatch.setattr(checker, "SynthesisCache", Recording)
    monkeypatch.setattr(synthesis, "query_budget", lambda left, cap: 5)
    [r] = check_text(UNPROVABLE, "<hard>", 2.0, search=0, bmc=False, synthesis=True)
    assert r.verdict in (Verdict.UNPROVED, Verdict.UNKNOWN), r.message
    [c] = made
    assert c.allowance is not None
    assert c.asked <= c.allowance


def test_the_budget_grows_with_what_is_left_and_is_capped():
    b = synthesis.query_budget
    assert b(1, 10_000) < b(5, 10_000) < b(15, 10_000)
    assert b(10_000, 100) == 100
    assert b(10_000, 10_000) == synthesis.MAX_QUERIES


def test_nullspace_is_exact_and_guarded():
    a, b = sympy.symbols("a b")
    [v] = odecuts.nullspace(sympy.Matrix([[a, b], [2 * a, 2 * b]]))
    assert sympy.simplify(a * v[0] + b * v[1]) == 0 and any(c != 0 for c in v)
    # full rank at a sample point of the constants: no nullspace at all
    assert odecuts.nullspace(sympy.Matrix([[a, 1], [1, b]])) == []
    # numbers only
    [w] = odecuts.nullspace(sympy.Matrix([[1, 2, 3], [2, 4, 6], [1, 0, 1]]))
    assert list(sympy.Matrix([[1, 2, 3], [1, 0, 1]]) * w) == [0, 0]
    # too many constants for exact elimination: nothing (a proposer may give up)
    cs = sympy.symbols("c0:6")
    assert odecuts.nullspace(sympy.Matrix([list(cs), list(cs)])) == []
