"""The near misses of issue 17 (tests/near/*.kyx): small archives, valid
and invalid, that drillsmt used to leave ``unproved``. Each file's header
gives the hand justification and its ``Expected:`` verdict; the checker
must give exactly that (a wrong ``proved`` or ``refuted`` fails as surely
as a missed one). ``benchmarks/near_misses.py`` prints them as a table for
any checkout, for before/after comparisons."""

from __future__ import annotations

import re
from fractions import Fraction

import pytest

from conftest import ROOT
from drillsmt import checker, options
from drillsmt.verdict import Verdict

NEAR = sorted((ROOT / "tests" / "near").glob("*.kyx"))


def _expected(path) -> str:
    m = re.search(r"Expected:\s*(\w+)", path.read_text(encoding="utf-8"))
    assert m, f"{path.name}: no 'Expected:' line in its header"
    return m.group(1)


@pytest.mark.slow
@pytest.mark.parametrize("path", NEAR, ids=[p.name for p in NEAR])
def test_near_miss_archive_gets_its_hand_verdict(path):
    want = _expected(path)
    assert want in ("proved", "refuted")
    results = checker.check_file(str(path))
    assert results and all(str(r.verdict) == want for r in results), \
        [(r.entry, str(r.verdict), r.message) for r in results]
    for r in results:
        if r.verdict is Verdict.REFUTED:
            assert r.counterexample is not None and r.counterexample.genuine


# ---------------------------------------------------------- 1. deepening
COUNTER3 = """
ArchiveEntry "counter"
ProgramVariables Real x; End.
Problem x = 0 -> [{x := x + 1;}*] x <= 2 End.
End.
"""


def test_bmc_depth_is_a_cap():
    """--bmc K stays a cap: the violation needs three iterations."""
    [r] = checker.check_text(COUNTER3, options=options.Options(bmc_depth=2, search=0))
    assert r.verdict is Verdict.UNPROVED
    assert any("up to depth 2" in n for n in r.notes), r.notes
    [r] = checker.check_text(COUNTER3, options=options.Options(bmc_depth=3, search=0))
    assert r.verdict is Verdict.REFUTED


def test_bmc_query_budget_is_counted():
    """The deepening stops when its Z3 queries are spent, whatever the
    clock says: two queries settle depths 0 and 1 only."""
    from drillsmt.dynamics import bmc
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    a = parse_archive(COUNTER3, "<c>")
    model = elaborate(a.entries[0], "<c>", COUNTER3, a.shared_definitions)
    r = bmc.run(model, 10, timeout=5.0, queries=2)
    assert r.status == bmc.INCONCLUSIVE and [d["depth"] for d in r.per_depth] == [0, 1]
    assert "budget of 2 Z3 queries" in r.explanation
    r = bmc.run(model, 10, timeout=5.0, queries=10)
    assert r.status == bmc.FOUND and r.depth == 3


def test_deepening_never_refutes_a_safe_loop():
    """x stays at 0 or above; no invariant candidate proves x != -1, and
    deepening to the cap must find nothing."""
    safe = COUNTER3.replace("x <= 2", "x != -1")
    [r] = checker.check_text(safe, options=options.Options(bmc_depth=6, search=0))
    assert r.verdict is Verdict.UNPROVED, r.message


# ------------------------------------------------ 2. case splits on divisors
def _model(text):
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    a = parse_archive(text, "<m>")
    return elaborate(a.entries[0], "<m>", text, a.shared_definitions)


def test_closed_form_cases_split_on_the_rate():
    import sympy
    from drillsmt.dynamics.closedform import TIME_NAME, solve_cases
    from drillsmt.dynamics.rigorous import to_sympy
    from drillsmt.frontend import ir
    from drillsmt.frontend.parser import parse_term
    TIME = sympy.Symbol(TIME_NAME, real=True)
    x, v = sympy.symbols("x v", real=True)
    cases, open_ = solve_cases({"x": parse_term("c*x + 1")}, ["x"])
    assert open_ == () and len(cases) == 2
    zero = cases[1]
    assert zero.zero == (("c", ir.Number(F(0))),)
    assert sympy.expand(to_sympy(zero.solution["x"]) - (x + TIME)) == 0
    assert cases[0].nonzero == (ir.Var("c"),)
    # a divisor inside a product with e^(ct) is found as its factor c - 2
    cases, open_ = solve_cases({"x": parse_term("(c - 2)*x + 1")}, ["x"])
    assert open_ == () and [z.zero for z in cases] == [(), (("c", ir.Number(F(2))),)]
    # each case is a solution of its own flow (verified as the general one is)
    cases, _ = solve_cases({"x": parse_term("v"), "v": parse_term("1 - k*v")}, ["x", "v"])
    zero = [z for z in cases if z.zero][0]
    assert sympy.expand(to_sympy(zero.solution["x"]) - (x + v * TIME + TIME ** 2 / 2)) == 0


def test_a_divisor_not_affine_in_a_symbol_is_not_split():
    from drillsmt.dynamics.closedform import solve_cases
    from drillsmt.frontend import printer
    from drillsmt.frontend.parser import parse_term
    cases, open_ = solve_cases({"x": parse_term("(c^2 - 2)*x + 1")}, ["x"])
    assert [printer.term(d) for d in open_] == ["c^2 - 2"] and len(cases) == 1


SAFE_RATE = """
ArchiveEntry "safe at every rate"
ProgramVariables Real x; Real t; Real n; End.
Definitions Real c; End.
Problem x = 0 & t = 0 & n = 0 & c >= 0 -> [{{x' = c*x + 1, t' = 1 & t <= n + 1}; n := n + 1;}*] x >= t End.
End.
"""


def test_bmc_covers_the_zero_rate_and_says_so():
    """x >= t holds for c >= 0 (x = t at c = 0): the c = 0 runs are now
    in the encoding, so BMC finds none up to its depth without the old
    caveat; a wrong zero case (say x(t) = x0) would "find" x < t, and the
    executor would refuse it, but the search must not even propose it."""
    from drillsmt.dynamics import bmc
    r = bmc.run(_model(SAFE_RATE), 2, timeout=10.0)
    assert r.status == bmc.NONE_UP_TO, r.explanation
    assert "not covered" not in r.explanation and r.divisors == ()


def test_bmc_keeps_the_caveat_for_a_divisor_it_cannot_split():
    from drillsmt.dynamics import bmc
    text = """
ArchiveEntry "rate c^2 - 2"
ProgramVariables Real x; Real t; End.
Definitions Real c; End.
Problem x = 0 & t = 0 -> [{x' = (c^2 - 2)*x + 1, t' = 1}] (x >= t | c^2 < 2) End.
End.
"""
    r = bmc.run(_model(text), 1, timeout=1.0, pin=False)
    assert [d.replace(" ", "") for d in r.divisors] == ["c^2-2"]


def test_the_parametric_form_takes_the_zero_case_per_lane():
    import numpy as np
    from drillsmt.dynamics.flows import parametric
    from drillsmt.frontend.parser import parse_program
    pf = parametric(parse_program("{x' = c*x + 1}"))
    [xs] = pf.fn(np.array([1.0, 1.0]), np.array([0.0, 0.0]), np.array([0.0, 1.0]))
    assert xs[0] == 1.0 and abs(xs[1] - (np.e - 1)) < 1e-12


# --------------------------------- 3. exact first: crossings and near margins
def _confirm(program_text, start, decisions, violates, assumptions=None):
    from drillsmt.dynamics import execute
    from drillsmt.frontend.parser import parse_formula, parse_program
    return execute.confirm(parse_program(program_text), start, decisions,
                           violates=parse_formula(violates),
                           assumptions=parse_formula(assumptions) if assumptions else None)


F = Fraction
SQUARE = "{x' = 2*t, t' = 1}"          # x = t^2 from x = t = 0
AT0 = {"x": F(0), "t": F(0)}


def test_a_crossing_refutes_only_with_a_certain_sign_change():
    c = _confirm(SQUARE, AT0, [("ode-root", F(14, 10), F(15, 10))], "x != 2", "x = 0 & t = 0")
    assert c.refutes, c.why
    # no zero of x - 2 on [0, 1]: nothing is claimed
    c = _confirm(SQUARE, AT0, [("ode-root", F(0), F(1))], "x != 2")
    assert not c.ok
    # the comparison's zero is where the goal must be false: t > 1 holds there
    assert not _confirm(SQUARE, AT0, [("ode-root", F(14, 10), F(15, 10))], "x != 2 | t > 1").ok
    assert _confirm(SQUARE, AT0, [("ode-root", F(14, 10), F(15, 10))], "x != 2 | t > 3").ok


def test_a_touching_root_is_no_sign_change():
    """x = (t - 1)^2 touches 0 at t = 1 without changing sign: the crossing
    rule claims nothing (the rational stop t = 1 is the ordinary way)."""
    prog = "{x' = 2*(t - 1), t' = 1}"
    start = {"x": F(1), "t": F(0)}
    assert not _confirm(prog, start, [("ode-root", F(1, 2), F(3, 2))], "x != 0").ok
    assert _confirm(prog, start, [("ode", F(1))], "x != 0").ok


def test_a_sign_change_across_a_pole_is_no_crossing():
    """1/(t - 1) changes sign on [1/2, 3/2] and is never 0: a rule that
    only looked at the ends would refute a valid formula."""
    c = _confirm("{t' = 1}", {"t": F(0)}, [("ode-root", F(1, 2), F(3, 2))], "1/(t - 1) != 0")
    assert not c.ok


def test_a_crossing_stop_must_end_the_run_and_keep_its_domain():
    c = _confirm(SQUARE + "; x := x + 1;", AT0, [("ode-root", F(14, 10), F(15, 10))], "x != 2")
    assert not c.ok and "end the run" in c.why
    c = _confirm("{x' = 2*t, t' = 1 & t <= 141/100}", AT0, [("ode-root", F(14, 10), F(15, 10))],
                 "x != 2")
    assert not c.ok
    for bad in ([("ode-root", F(1), F(1))], [("ode-root", F(-1), F(2))], [("ode-root", 1.4, 1.5)]):
        assert not _confirm(SQUARE, AT0, bad, "x != 2").ok


def test_a_crossing_of_an_exponential_flow_is_shown_with_intervals():
    prog = "{x' = -x - 1, t' = 1 & t <= 1}"             # x = 2e^(-t) - 1: zero at ln 2
    start = {"x": F(1), "t": F(0)}
    assert _confirm(prog, start, [("ode-root", F(69, 100), F(70, 100))], "x != 0").ok
    assert not _confirm(prog, start, [("ode-root", F(70, 100), F(71, 100))], "x != 0").ok


def test_roots_proposes_isolating_intervals():
    import sympy
    from drillsmt.dynamics import roots
    from drillsmt.dynamics.closedform import exact_closed_form
    from drillsmt.frontend.parser import parse_formula, parse_program
    form = exact_closed_form(parse_program(SQUARE), {})
    [d] = roots.crossings(form, AT0, parse_formula("x != 2"), F(10))
    assert d[0] == "ode-root" and d[1] ** 2 < 2 < d[2] ** 2 and d[2] - d[1] < F(1, 10 ** 9)
    # a rational root is a plain stopping time
    assert roots.crossings(form, AT0, parse_formula("x != 4"), F(10)) == [("ode", F(2))]
    exp_form = exact_closed_form(parse_program("{x' = -x - 1, t' = 1}"), {})
    [d] = roots.crossings(exp_form, {"x": F(1), "t": F(0)}, parse_formula("x != 0"), F(1))
    from mpmath import iv
    lo, hi = (iv.mpf(q.numerator) / q.denominator for q in d[1:])
    assert d[0] == "ode-root" and (2 * iv.exp(-lo) - 1).a > 0 and (2 * iv.exp(-hi) - 1).b < 0


def test_a_float_rounded_bound_is_not_a_violation_unless_it_is_one():
    """x(1) = e: the bound 2.718281828459045 is below e (refuted, by the
    exact re-check of a near-margin state), and 2.718281828459046 above
    it (must not be refuted: the float run is within rounding of both)."""
    text = (ROOT / "tests" / "near" / "exact_e_bound.kyx").read_text()
    above = text.replace("2.718281828459045", "2.718281828459046")
    for t, want in ((text, Verdict.REFUTED), (above, Verdict.UNPROVED)):
        [r] = checker.check_text(t, options=options.Options(bmc_depth=0, search=0))
        assert r.verdict is want, r.message


# ----------------------------------------- 4. quantifiers in refutation
def test_closed_sentences_are_decided_by_z3():
    from drillsmt.dynamics.rigorous import sentence
    from drillsmt.frontend.parser import parse_formula
    assert sentence(parse_formula("\\exists r (r^2 = 2)")) is True
    assert sentence(parse_formula("\\exists r (r^2 = -1)")) is False
    assert sentence(parse_formula("\\forall e (e > 0 -> \\exists d (d > 0 & d*3 < e))")) is True
    # not a sentence, or one with a division (x/0 has a value in Z3): undecided
    assert sentence(parse_formula("\\exists r (r^2 = a)")) is None
    assert sentence(parse_formula("\\exists r (r*(1/r) != 1)")) is None


def test_quantified_subformulas_need_a_decider():
    from drillsmt.dynamics.rigorous import rformula, sentence
    from drillsmt.frontend.parser import parse_formula
    from drillsmt.logic import evaluate
    f = parse_formula("x > 0 & \\exists k (k > 0 & v = 2*k)")
    with pytest.raises(evaluate.NotExact):
        evaluate.formula(f, {"x": F(1), "v": F(2)})
    assert evaluate.formula(f, {"x": F(1), "v": F(2)}, sentence) is True
    assert evaluate.formula(f, {"x": F(1), "v": F(-2)}, sentence) is False
    assert rformula(f, {"x": F(1), "v": F(-2)}) is False
    from mpmath import iv
    assert rformula(f, {"x": F(1), "v": iv.mpf([1, 3])}) is None   # an interval: undecided


@pytest.mark.parametrize("problem", [
    # valid: a >= 0 through the existential; ignoring it would "refute" with a = -1
    "x = 0 & (\\exists r (r^2 = a)) -> [x := x + a;] x >= 0",
    # valid: v > 0 through the existential
    "x > 0 & (\\exists k (k > 0 & v = 2*k)) -> [x := x + v;] x > 0",
    # valid: x <= 0 through the universal, and the flow goes down
    "(\\forall y (y > 0 -> x < y)) -> [{x' = -1}] x <= 0",
])
def test_a_quantified_assumption_is_never_read_as_true(problem):
    text = f'ArchiveEntry "q"\nProgramVariables Real x; Real v; Real a; End.\n' \
           f'Problem {problem} End.\nEnd.\n'
    [r] = checker.check_text(text, options=options.Options(search=2))
    assert r.verdict is not Verdict.REFUTED, r.message


# ------------------------------------------------------ 5. division guards
@pytest.mark.parametrize("post", [
    "x >= 0 -> y/x > 0",                 # x = 0 is allowed: the divisor is not guarded
    "x > 0 -> y/x > 1",                  # guarded, but false (x = 2)
    "(x > 0 -> y > 0) -> y/x > 0",       # x > 0 is no fact here (x = -1, y = 1 breaks it)
    "x != 0 -> (y/x > 0 -> x > 1)",      # x = 1/2 breaks it
])
def test_a_guard_from_the_goal_never_proves_a_false_formula(post):
    text = f'ArchiveEntry "g"\nProgramVariables Real x; Real y; End.\n' \
           f'Problem true -> [y := 1;] ({post}) End.\nEnd.\n'
    [r] = checker.check_text(text, options=options.Options(search=0, bmc_depth=1))
    assert r.verdict is not Verdict.PROVED, r.message


def test_the_antecedent_becomes_hypotheses_only_where_the_goal_divides():
    from drillsmt.frontend.parser import parse_formula
    from drillsmt.logic.obligations import flatten
    from drillsmt.logic.rules import ObligationGenerator
    model = _model('ArchiveEntry "g"\nProgramVariables Real x; Real y; End.\n'
                   'Problem true -> [y := 1;] (x > 0 & y > 0 -> y/x > 0) & [y := 1;] (x > 0 -> x > 0)'
                   ' End.\nEnd.\n')
    [a, b] = flatten(ObligationGenerator(model).generate())
    assert a.goal == parse_formula("1/x > 0")
    assert parse_formula("x > 0") in a.hypotheses and parse_formula("1 > 0") in a.hypotheses
    assert b.goal == parse_formula("x > 0 -> x > 0")
    # a division the program made is guarded by nothing the goal says
    model = _model('ArchiveEntry "g"\nProgramVariables Real x; Real y; End.\n'
                   'Problem true -> [y := 1/x;] (x > 0 -> y > 0) End.\nEnd.\n')
    [c] = flatten(ObligationGenerator(model).generate())
    assert c.goal == parse_formula("x > 0 -> 1/x > 0")


# ------------------------------------------- 6. whole-flow domains in solve
@pytest.mark.parametrize("problem,want", [
    # false: x = 1 is reached inside the first piece of the domain
    ("x = 0 -> [{x' = 1 & x <= 1 | x >= 2}] x <= 1/2", "refuted"),
    # false: a rule quantifying over all s >= 0 (not just up to the stop)
    # would make the domain x <= 1 contradictory and prove this
    ("x = 0 -> [{x' = 1 & x <= 1}] x <= 1/2", "refuted"),
    # false: a rule reading the domain only at s = 0 would prove this
    ("x = 0 -> [{x' = 1 & x <= 1 | x >= 2}] x <= 0", "refuted"),
    # true: the gap keeps the run below 1
    ("x = 0 -> [{x' = 1 & x <= 1 | x >= 2}] x <= 1", "proved"),
])
def test_the_whole_flow_domain_proves_only_what_is_true(problem, want):
    text = f'ArchiveEntry "w"\nProgramVariables Real x; End.\nProblem {problem} End.\nEnd.\n'
    [r] = checker.check_text(text, options=options.Options(search=0, bmc_depth=1))
    assert str(r.verdict) == want, r.message


def test_the_whole_flow_is_an_alternative_after_the_end_points():
    from drillsmt.logic.obligations import AnyOf
    from drillsmt.logic.rules import ObligationGenerator
    model = _model('ArchiveEntry "w"\nProgramVariables Real x; End.\n'
                   'Problem x = 0 -> [{x\' = 1 & x <= 1 | x >= 2}] x <= 1 End.\nEnd.\n')
    goals = ObligationGenerator(model).generate()
    [g] = [g for g in goals if isinstance(g, AnyOf)]
    (first, ends), (second, whole) = g.options
    assert "end points" in first and "every time" in second
    assert any(isinstance(h, ir_forall()) for h in whole[0].hypotheses)
    assert not any(isinstance(h, ir_forall()) for h in ends[0].hypotheses)


def ir_forall():
    from drillsmt.frontend import ir
    return ir.Forall


# ---------------------------------------- 6. exponential solutions in proofs
@pytest.mark.parametrize("problem", [
    "x = 1 & t = 0 -> [{x' = x, t' = 1}] x <= 1 + t + t^2/2",    # e^t is above it
    "x = 1 -> [{x' = -x}] x >= 1/2",                             # e^(-1) < 1/2
    "x = 1 -> [{x' = -x}] x >= 1",                               # facts of a > 0 used for a < 0
    "x = 1 & t = 0 -> [{x' = -x, t' = 1}] x >= 1 - t + t^2/4",  # fails at t = 4
    "x = 0 & t = 0 -> [{x' = -x + 1, t' = 1}] x <= t/2",        # fails near 0
])
def test_exponential_solutions_never_prove_a_false_bound(problem):
    text = f'ArchiveEntry "e"\nProgramVariables Real x; Real t; End.\nProblem {problem} End.\nEnd.\n'
    [r] = checker.check_text(text, options=options.Options(search=0, bmc_depth=0))
    assert r.verdict is not Verdict.PROVED, r.message


def test_the_exponential_solution_verifies_by_differentiation():
    """x(t) = (x0 + b/a) e^(at) - b/a solves x' = a*x + b, x(0) = x0."""
    import sympy
    from drillsmt.frontend.parser import parse_program
    from drillsmt.logic.lie import to_sympy
    from drillsmt.logic.rules import _DURATION, exp_solution
    ode = parse_program("{x' = -2*x + b, t' = 1}")
    sol, rates = exp_solution(dict(ode.eqs))
    assert rates == [F(-2)]
    T, x, b = sympy.Symbol(_DURATION, real=True), sympy.Symbol("x", real=True), \
        sympy.Symbol("b", real=True)
    e = to_sympy(sol["x"]).subs({sympy.Symbol(n, real=True): sympy.exp(-2 * T)
                                for n in [str(s) for s in to_sympy(sol["x"]).free_symbols]
                                if n.startswith("app#")})
    assert sympy.simplify(sympy.diff(e, T) - (-2 * e + b)) == 0
    assert sympy.simplify(e.subs(T, 0) - x) == 0
    # a symbolic rate (c*x) or a state-dependent input is not solved here
    assert exp_solution(dict(parse_program("{x' = c*x}").eqs)) is None
    assert exp_solution(dict(parse_program("{x' = -x + y, y' = 1}").eqs)) is None
