"""Composite Problems (issue 15): modalities under connectives and
quantifiers, dL's equivalence axioms, differential symbols.

Every expected verdict is justified by hand next to the formula. The
composition tests are built so that a wrong rule proves a false formula or
refutes a true one: a disjunct left undecided taken as proved, a modal
assumption dropped and still used in a counterexample, a quantified
variable not renamed fresh.
"""

from __future__ import annotations

from fractions import Fraction

import pytest

from drillsmt.checker import check_text
from drillsmt.frontend import ir
from drillsmt.frontend.parser import parse_archive
from drillsmt.frontend.elaborate import elaborate
from drillsmt.logic import modal
from drillsmt.logic.sequent import Sequent, refutes, sequents
from drillsmt.options import Options
from drillsmt.verdict import Verdict

OPTS = Options(timeout=5, search=0, synthesis=False)


def verdict(problem: str, variables=("x", "y")) -> Verdict:
    return result(problem, variables).verdict


def result(problem: str, variables=("x", "y")):
    decl = " ".join(f"Real {v};" for v in variables)
    text = f'ArchiveEntry "t"\nProgramVariables {decl} End.\nProblem {problem} End.\nEnd.\n'
    [r] = check_text(text, options=OPTS)
    return r


def problem_of(problem: str, variables=("x", "y")) -> ir.Formula:
    decl = " ".join(f"Real {v};" for v in variables)
    text = f'ArchiveEntry "t"\nProgramVariables {decl} End.\nProblem {problem} End.\nEnd.\n'
    a = parse_archive(text, "t")
    return elaborate(a.in_order()[0], "t", text, a.shared_definitions).problem


# ------------------------------------------------------------ sequents
def test_sequents_split_or_into_one_and_equiv_into_two():
    f = problem_of("x = 0 -> [{x := x + 1;}*]x <= 1 | y = 0")
    [s] = sequents(f)
    assert len(s.antecedent) == 1 and len(s.succedent) == 2
    g = problem_of("[{x := x + 1;}*]x >= 0 <-> x >= 0")
    assert len(sequents(g)) == 2


def test_forall_on_the_right_is_a_fresh_symbol():
    f = problem_of("x >= 0 -> \\forall x [{x := x + 1;}*]x >= 0")
    [s] = sequents(f)
    (fresh, orig), = s.fresh
    assert orig == "x" and fresh != "x"
    # the body reads the fresh symbol, not the x of the assumption
    assert isinstance(s.succedent[0], ir.Box) and s.succedent[0].program == \
        ir.Assign("x", ir.Var(fresh))


def test_refutes_needs_every_atom_decided_the_wrong_way():
    s = Sequent((ir.TrueF(),), (ir.FalseF(), ir.FalseF()))
    assert refutes(s, {0: True, 1: False, 2: False})
    assert not refutes(s, {0: True, 1: False, 2: None})      # an undecided goal
    assert not refutes(s, {0: None, 1: False, 2: False})     # an undecided assumption
    assert not refutes(s, {0: True, 1: True, 2: False})


# --------------------------------------------------- composition rules
def test_or_with_false_disjunct_and_unproved_box_is_not_proved():
    # x = 0: the disjunct x > 5 is false; [loop]x < 2 fails after 2 steps
    r = result("x = 0 -> (x > 5 | [{x := x + 1;}*]x < 2)")
    assert r.verdict == Verdict.REFUTED
    assert dict((n, v.rational) for n, v in r.counterexample.state)["x"] == 0


def test_or_with_true_disjunct_is_proved_by_the_context():
    # x = 0 makes x < 5 true whatever the loop does
    assert verdict("x = 0 -> (x < 5 | [{x := x + 1;}*]x < 3)") == Verdict.PROVED


def test_or_with_undecided_box_never_proved():
    # x >= 0 & x <= 5 -> x > 5 | [loop]x <= 1000: false from x = 0 (1000 steps
    # are beyond the search) and unprovable: a wrong "or" proves it
    v = verdict("x >= 0 & x <= 5 -> x > 5 | [{x := x + 1;}*]x <= 1000")
    assert v != Verdict.PROVED


def test_not_box_refuted_only_with_the_box_proved():
    # at x = 0, [x := x + 1] x > 0 is true, so its negation is false
    assert verdict("x = 0 -> !([{x := x + 1;}*]x >= 0)") == Verdict.REFUTED


def test_not_box_true_is_never_refuted():
    # [loop]x < 0 is false whenever x >= 0 (zero iterations): !(...) is true;
    # dropping the modal assumption would "refute" it from any state
    assert verdict("x >= 0 -> !([{x := x + 1;}*]x < 0)") != Verdict.REFUTED


def test_not_box_proved_by_a_witness_from_a_fixed_start():
    # from x = 0 the loop reaches x = 3, so [loop]x < 3 is false
    assert verdict("x = 0 -> !([{x := x + 1;}*]x < 3)") == Verdict.PROVED


def test_dropped_modal_assumption_never_in_a_counterexample():
    # valid: [loop]x >= 1 holds after zero iterations, so x >= 1; a checker
    # that drops the assumption finds x = 0 and must not call it refuted
    assert verdict("[{x := x + 1;}*]x >= 1 -> x >= 1") != Verdict.REFUTED
    # invalid: x = 0 with the assumption proved false there is no
    # counterexample either; x = 5 is one ([loop]x >= 1 true from 5, x >= 10 false)
    r = result("[{x := x + 1;}*]x >= 1 -> x >= 10")
    assert r.verdict in (Verdict.REFUTED, Verdict.UNPROVED)
    if r.verdict == Verdict.REFUTED:
        x = dict((n, v.rational) for n, v in r.counterexample.state)["x"]
        assert 1 <= x < 10


def test_equiv_both_directions():
    # valid both ways: the box of a discrete assignment reduces exactly
    assert verdict("[x := x + 1;]x > 0 <-> x > -1") == Verdict.PROVED
    # false: x = -1/2 makes the left true, the right false
    assert verdict("[x := x + 1;]x > 0 <-> x > 0") == Verdict.REFUTED
    # valid, the right-to-left direction needs a witness; never refuted
    assert verdict("[{x := x + 1;}*]x >= 0 <-> x >= 0") != Verdict.REFUTED


def test_forall_rebinding_an_assumed_variable_is_refuted():
    # \forall x rebinds x: x = -1 breaks [loop]x >= 0 although the
    # assumption says x >= 0 of the outer x; a non-fresh rename proves it
    assert verdict("x >= 0 -> \\forall x [{x := x + 1;}*]x >= 0") == Verdict.REFUTED
    assert verdict("\\forall x (x >= 0 -> [{x := x + 1;}*]x >= 0)") == Verdict.PROVED


def test_exists_on_the_left_is_a_fresh_symbol():
    # \exists y (y >= 0 & x = y) gives x >= 0, which the loop keeps
    assert verdict("(\\exists y (y >= 0 & x = y & [{x := x + 1;}*]x >= y)) -> x >= 0") == \
        Verdict.PROVED


# ------------------------------------------------- dL's equivalences
def test_barcan_refuted():
    # \forall x [x:=0]x>=0 is true, [x:=0]\forall x x>=0 is false
    assert verdict("\\forall x [x:=0;]x>=0 -> [x:=0;]\\forall x x>=0", ("x",)) == \
        Verdict.REFUTED


@pytest.mark.parametrize("problem, expected", [
    ("[x := *;]x >= 0", Verdict.REFUTED),                 # x = -1
    ("<x := *;>x >= 0", Verdict.PROVED),                  # x = 0
    ("<{x' = 1}>x >= 10", Verdict.PROVED),                # wait long enough
    ("<{x' = 1 & x <= 0}>x >= 10", Verdict.REFUTED),      # the domain stops it (x = 0)
    ("x = 0 -> <{x' = 1 & x <= 1 | x >= 2}>x >= 3", Verdict.REFUTED),   # cannot jump the gap
    ("x = 0 -> <{x' = 1 & x <= 1 | x >= 2}>x >= 1", Verdict.PROVED),
    ("<?x > 0; ++ x := 1;>x > 0", Verdict.PROVED),        # the second branch always
    ("<?x > 0;>x > 0", Verdict.REFUTED),                  # x = 0
    ("<{x' = y, y' = 1}>x >= 0", Verdict.PROVED),         # x + y t + t^2/2 grows
])
def test_loop_free_modalities(problem, expected):
    assert verdict(problem) == expected


def test_reduce_leaves_loops_and_keeps_equivalence():
    f = problem_of("[{x := x + 1;}*]x >= 0 | [x := 2;]x = 2")
    g = modal.reduce(modal.with_prime_symbols(f))
    assert isinstance(g, ir.Or) and isinstance(g.left, ir.Box)
    assert not isinstance(g.right, ir.Box)


# ------------------------------------------------ differential symbols
@pytest.mark.parametrize("problem, expected", [
    ("[{x' = 2}]x' = 2", Verdict.PROVED),               # along the flow x' reads 2
    ("x' = 2", Verdict.REFUTED),                        # before a flow x' is free
    ("[{x' = 2 & x' >= 5}]false", Verdict.PROVED),     # the domain is never true: no run
    ("[{x' = 2 & x' >= 5}]false -> (x' >= 5 -> false)", Verdict.REFUTED),  # x' = 5
    ("x' = 0 -> [x := 3;]x' = 0", Verdict.PROVED),      # x := e leaves x' alone
    ("[x := 3;]x' = 0", Verdict.REFUTED),
    ("(x*y)' = x'*y + x*y'", Verdict.PROVED),           # the product rule
    ("(x+y)' = x' + y' -> (x+y)' = y' + y'", Verdict.REFUTED),
    ("x >= 0 -> [{x' = 1 & x' >= 0}]x >= 0", Verdict.PROVED),
])
def test_differential_symbols(problem, expected):
    assert verdict(problem) == expected


def test_differential_under_a_loop_is_unsupported():
    r = result("[{x := x + 1;}*]x' = 0 | x = 1")
    assert r.verdict == Verdict.UNSUPPORTED and "differential" in r.message


def test_the_solution_axiom_counts_duration_zero():
    # [{x'=1}]x > 0 fails at duration 0 from x = 0 (a wrong reduction
    # starting at t > 0 proves it)
    assert verdict("x >= 0 -> [{x' = 1}]x > 0 | x' = 7") == Verdict.REFUTED


# ------------------------------------------------ quantifiers (item 3)
def test_exists_over_a_box_proved_by_an_instance():
    # y = 0 keeps x where it is
    r = result("x >= 0 -> \\exists y [{x := x + y;}*]x >= 0")
    assert r.verdict == Verdict.PROVED
    assert any("instance y = 0" in n for n in r.notes)


def test_exists_over_a_box_with_no_good_instance_is_not_proved():
    # from x = 0 no y helps: zero iterations leave x = 0 < 1
    assert verdict("x >= 0 -> \\exists y [{x := x + y;}*]x >= 1") != Verdict.PROVED


def test_forall_in_the_antecedent_is_decided_at_the_state():
    # \forall y [loop]y*y >= 0 is true everywhere, so the Problem says x >= 0
    # in every state: false at any x < 0, with the assumption proved there
    r = result("(\\forall y [{x := x;}*]y*y >= 0) -> x >= 0")
    assert r.verdict == Verdict.REFUTED
    assert dict((n, v.rational) for n, v in r.counterexample.state)["x"] < 0
    # valid: zero iterations need x >= y for every y, so the assumption is
    # false; taking it for true would refute the Problem
    assert verdict("(\\forall y [{x := y;}*]x >= y) -> x >= 0") != Verdict.REFUTED


# ------------------------------------------- modal loop invariants (item 4)
def test_modal_loop_invariant_reduced_and_proved():
    # [x := x + 1]x >= 1 is x >= 0: inductive for x := x + 1
    assert verdict("x >= 0 -> [{x := x + 1;}*@invariant([x := x + 1;]x >= 1)]x >= 0") == \
        Verdict.PROVED
    # a flow in the invariant: [{y' = 1}]y >= 0 is y >= 0 (all t >= 0)
    assert verdict("x >= 0 & y >= 0 -> [{x := x + y;}*@invariant(x >= 0 & [{y' = 1}]y >= 0)]"
                   "x >= 0") == Verdict.PROVED


def test_modal_loop_invariant_not_inductive_is_not_proved():
    # [y := 0]x >= 0 is x >= 0, which x := x - 1 breaks; a rule that read
    # a modal invariant as true proves it
    assert verdict("x >= 0 -> [{x := x - 1;}*@invariant([y := 0;]x >= 0)]x >= 0") != \
        Verdict.PROVED


def test_modal_loop_invariant_with_a_loop_inside_is_unsupported():
    r = result("x >= 0 -> [{x := x + 1;}*@invariant([{y := y;}*]x >= 0)]x >= 0")
    assert r.verdict == Verdict.UNSUPPORTED and "loop invariant" in r.message


def test_x_prime_is_never_handed_to_the_box_rules_or_the_executor():
    # x' = x along {x' = x}: the domain holds always, x = e^t grows; read as
    # a plain symbol c the domain would say x = c, runs of duration 0 only,
    # and "x stays x0" would be proved. It must not be.
    for p in ["x = 1 -> [{{x' = x & x' = x}}*]x <= 1 | y = 1",
              "x = 1 -> !(<{{x' = x & x' = x}}*>x >= 2)"]:
        assert verdict(p) != Verdict.PROVED, p


def test_a_modal_assumption_gives_its_zero_iteration_case():
    # [loop]x >= 1 implies x >= 1 (zero iterations): valid
    assert verdict("[{x := x + 1;}*]x >= 1 -> x >= 1") == Verdict.PROVED
    # it does not give x >= 2 (x = 1 keeps [loop]x >= 1 and breaks x >= 2)
    assert verdict("[{x := x + 1;}*]x >= 1 -> x >= 2") != Verdict.PROVED
    # nor does a flow's box give its goal outside the domain: x = -1 with
    # domain x >= 0 makes [{x' = 1 & x >= 0}]false true, and x < 0
    assert verdict("[{x' = 1 & x >= 0}]false -> x >= 0", ("x",)) != Verdict.PROVED


def test_an_error_in_a_modal_atom_claims_nothing(monkeypatch):
    # a sub-check that errs (e.g. solvers disagreeing) makes the entry an
    # error even where another way would decide it
    from drillsmt import composite
    real = composite._Composite.sub

    def erring(self, problem, label):
        r = real(self, problem, label)
        self.errors.append("forced error")
        return r
    monkeypatch.setattr(composite._Composite, "sub", erring)
    assert verdict("x = 0 -> (x > 5 | [{x := x + 1;}*]x < 2)") == Verdict.ERROR


def test_x_prime_in_an_ode_annotation_stays_with_the_box_rules():
    # the rules read a cut's x' themselves (STTT Example 10's v' = a -> ...)
    from drillsmt import composite
    f = problem_of("x >= 0 -> [{x' = 1 & true}@invariant(x' = 1 -> x >= old(x))]x >= 0", ("x",))
    assert not composite.wanted(f)
    r = result("x >= 0 -> [{x' = 1 & true}@invariant(x' = 1 -> x >= old(x))]x >= 0", ("x",))
    assert r.verdict != Verdict.REFUTED and "differential symbol in" not in r.message


def test_composite_queries_go_through_the_runs_solver_pool():
    # the composite checker's own first-order questions are obligations of
    # the run like any other: the chosen solver answers them (in its worker
    # process, with its hard limits), and a spent --max-seconds leaves them
    # unknown (budget), never valid
    import time
    from drillsmt.backends import solvers
    text = ('ArchiveEntry "t"\nProgramVariables Real x; End.\n'
            'Problem x = 0 -> <x := x + 1;>x > 0 & [x := x + 2;]x > 1 End.\nEnd.\n')
    [r] = check_text(text, options=OPTS)
    assert r.verdict == Verdict.PROVED
    composite = [o for o in r.obligations if o.obligation.id.startswith("C")]
    assert composite and all(o.solver.startswith("z3") for o in composite)
    if not solvers.missing("cvc5"):
        [r] = check_text(text, options=Options(timeout=5, search=0, synthesis=False,
                                               solver="cvc5"))
        composite = [o for o in r.obligations if o.obligation.id.startswith("C")]
        assert r.verdict == Verdict.PROVED
        assert composite and all(o.solver.startswith("cvc5") for o in composite)
    from drillsmt import composite as comp
    asked = []
    c = comp._Composite("f", "t", None, Options(timeout=5, deadline=time.monotonic() - 1),
                        None, lambda ob, s: asked.append(ob))
    status, _ = c.valid((), ir.TrueF(), "first order", "b")
    assert status == "unknown" and not asked and c.results[0].reason == "budget"


@pytest.mark.parametrize("problem, expected", [
    # the antecedent's y > 0 makes x/y defined: a hypothesis of the query
    ("y > 0 -> ([x := y;]x/y = 1 <-> true)", Verdict.PROVED),
    ("y > 0 -> (x = 1 -> ([x := x*y;]x/y = 1 <-> true))", Verdict.PROVED),
    # y = 0 is allowed: x/y is not defined there, so never proved
    ("y >= 0 -> ([x := y;]x/y = 1 <-> true)", "not proved"),
    # the split keeps the question: a false goal stays false
    ("y > 0 -> ([x := y;]x/y = 2 <-> true)", Verdict.REFUTED),
])
def test_first_order_rest_takes_the_antecedent_as_hypotheses(problem, expected):
    v = verdict(problem)
    if expected == "not proved":
        assert v != Verdict.PROVED
    else:
        assert v == expected


@pytest.mark.parametrize("problem, expected", [
    # the rest point -(-r)^(1/2) of x' = r + x^2 (KeYmaera X's Bifurcation)
    ("r <= 0 -> \\exists f (x = f -> [{x' = r + x^2}]x = f)", Verdict.PROVED),
    ("\\exists f (x = f -> [{x' = 2*x - 6}]x = f)", Verdict.PROVED),        # f = 3
])
def test_an_exists_over_a_flow_tries_its_equilibria(problem, expected):
    # (false \exists with an undefined rest point: test_an_undefined_equilibrium_proves_nothing)
    assert verdict(problem, ("x", "r")) == expected


@pytest.mark.parametrize("problem", [
    # false where the divisor is defined: x = -1, y = 1 (the disjunction,
    # the implication and the quantified division justify no divisor)
    "(x > 0 | y > 0) -> ([z := 1/x;]z > 0 <-> true)",
    "(x > 0 -> y > 0) -> ([z := y/x;]z > 0 <-> true)",
    # x = 0: the hypothesis divides by its bound z only, x/z >= 0 holds for x = 0
    "(\\forall z (z > 0 -> x/z >= 0)) -> ([y := x;]y > 0 <-> true)",
])
def test_first_order_rest_justifies_divisors_only_by_plain_hypotheses(problem):
    assert verdict(problem, ("x", "y", "z")) != Verdict.PROVED


@pytest.mark.parametrize("problem", [
    # a = 0: no f with f*a = 1 (the rest point 1/a of x' = a*x - 1 is undefined)
    "\\exists f (f*a = 1 & [{x' = a*x - 1 & x = f}]x = f)",
    # r = 1: no real f with f^2 + r = 0 (the rest point -(-r)^(1/2) is not real)
    "\\exists f (f^2 + r = 0 & [{x' = r + x^2}]true)",
])
def test_an_undefined_equilibrium_proves_nothing(problem):
    assert verdict(problem, ("x", "r", "a")) != Verdict.PROVED
