"""Each proof rule against a false formula that a wrong implementation of it
would prove, and against true formulas it must prove.

The verdict names: proved, refuted, unproved, unknown, unsupported, error.
A formula that is not valid must never be ``proved``; a valid one must never
be ``refuted``.
"""

from __future__ import annotations

import pytest

from conftest import problem, verdict_of

NOT_PROVED = {"refuted", "unproved", "unknown", "unsupported"}


def check(pvars, formula, defs=""):
    # the rules alone: synthesis would add proposals of its own (tests/test_synthesis.py)
    return verdict_of(problem(pvars, formula, defs), synthesis=False)


# ----------------------------------------------------- discrete programs
def test_assignment_substitutes():
    assert check("Real x;", "x >= 0 -> [x := x + 1;]x >= 1") == "proved"
    assert check("Real x;", "x >= 0 -> [x := x - 1;]x >= 0") == "refuted"


def test_assignment_is_capture_avoiding():
    # after x := y the bound y of the quantifier must not capture x's value
    assert check("Real x; Real y;", "true -> [x := y;]\\forall y (y = x)") in NOT_PROVED
    assert check("Real x; Real y;", "y = 1 -> [x := y;]\\forall y (y = 2 -> x = 1)") == "proved"


def test_nondeterministic_assignment_forgets_the_old_value():
    assert check("Real x;", "x = 0 -> [x := *;]x = 0") == "refuted"
    # a test after x := * constrains the new value, not the old one
    assert check("Real x;", "x = 0 -> [x := *; ?x >= 0;]x = 0") == "refuted"
    assert check("Real x;", "x = 0 -> [x := *; ?x >= 0;]x >= 0") == "proved"


def test_tests_become_assumptions():
    assert check("Real x;", "true -> [?x >= 5;]x >= 5") == "proved"
    assert check("Real x;", "true -> [?x >= 5;]x >= 6") == "refuted"


def test_choice_needs_every_branch():
    assert check("Real x;", "x = 0 -> [x := 1; ++ x := -1;]x >= 0") == "refuted"
    assert check("Real x;", "x = 0 -> [x := 1; ++ x := 2;]x >= 1") == "proved"


def test_sequence_order():
    assert check("Real x; Real y;", "x = 1 -> [y := x; x := 2;]y = 1") == "proved"
    assert check("Real x; Real y;", "x = 1 -> [x := 2; y := x;]y = 1") == "refuted"


def test_nested_boxes_and_conjunctions():
    assert check("Real x;", "x = 0 -> [x := x + 1;]x = 1 & [x := x + 2;]x = 2") == "proved"
    assert check("Real x;", "x = 0 -> [x := x + 1;][x := x + 1;]x = 1") == "refuted"


def test_division_by_zero_is_never_proved_through():
    # valid under Z3's total division (x/0 is one fixed value), not in dL
    assert check("Real x; Real y;", "true -> [y := 1/x;]y = 1/x") == "unproved"
    assert check("Real x; Real y;", "x >= 0 -> [y := x/x;](x != 0 -> y = 1)") == "unproved"
    assert check("Real x; Real y;", "x > 0 -> [y := x/x;]y = 1") == "proved"


def test_division_by_zero_reports_the_divisor():
    from drillsmt.checker import check_text
    [r] = check_text(problem("Real x; Real y;", "true -> [y := 1/(x-2);]y = 1/(x-2)"))
    assert str(r.verdict) == "unproved"
    assert "divisor x - 2" in r.message


# ----------------------------------------------------------------- loops
def test_loop_invariant_must_be_preserved():
    # true initially, implies the postcondition, but not inductive: x = 1
    # reaches -1 in two steps, a real counterexample (bounded model checking
    # finds it); the safe x := -x keeps x*x = 1 but not the invariant x = 1
    assert check("Real x;", "x >= 1 -> [{x := x - 1;}*@invariant(x >= 0)]x >= 0") == "refuted"
    assert check("Real x;", "x = 1 -> [{x := -x;}*@invariant(x = 1)]x*x = 1") == "unproved"
    assert check("Real x;", "x >= 1 -> [{x := x + 1;}*@invariant(x >= 1)]x >= 0") == "proved"


def test_loop_invariant_must_hold_initially_and_imply_the_post():
    assert check("Real x;", "x >= 0 -> [{x := x + 1;}*@invariant(x >= 1)]x >= 0") == "unproved"
    assert check("Real x;", "x >= 5 -> [{x := x + 1;}*@invariant(x >= 0)]x >= 5") == "unproved"


def test_loop_without_annotation_tries_candidates():
    from drillsmt.checker import check_text
    [r] = check_text(problem("Real x;", "x >= 0 -> [{x := x + 1;}*]x >= 0"))
    assert str(r.verdict) == "proved"
    assert any("postcondition" in n for n in r.notes)
    [r] = check_text(problem("Real x; Real y;",
                             "x >= 0 & y >= 0 -> [{x := x + y; y := y + 1;}*]x >= 0"))
    assert str(r.verdict) == "proved"
    assert any("precondition" in n for n in r.notes)
    # false (x = 0 steps to -1): the failed step's replay from x = 0 refutes it
    assert check("Real x;", "x >= 0 -> [{x := x - 1;}*]x >= 0") == "refuted"


def test_loop_forgets_what_the_body_changes():
    # y is not changed by the loop, so y = 1 survives; x's initial value does not
    assert check("Real x; Real y;", "x = 0 & y = 1 -> [{x := x + y;}*@invariant(y = 1)]y = 1") \
        == "proved"
    assert check("Real x; Real y;", "x = 0 & y = 1 -> [{x := x + y;}*@invariant(y = 1)]x = 0") \
        in NOT_PROVED


# ------------------------------------------------------------------ ODEs
def test_dw_keeps_no_facts_about_evolving_variables():
    # x = 1 holds initially only; a dW that kept it would prove this
    assert check("Real x; Real y;",
                 "x = 1 & y = 0 -> [{x' = -x, y' = 0}@invariant(y = 0)]x = 1") in NOT_PROVED
    assert check("Real x;", "x = 1 -> [{x' = x^2}]x = 1") in NOT_PROVED


def test_dw_keeps_facts_about_constants_and_unchanged_variables():
    assert check("Real x; Real y;",
                 "y = 3 & x >= 0 -> [{x' = x^2}@invariant(x >= 0)]y = 3") == "proved"


def test_di_sign_of_the_derivative():
    # x' < 0 everywhere: a dI with the comparison flipped would prove these
    assert check("Real x;", "x >= 0 -> [{x' = -1 - x^2}]x >= 0") in NOT_PROVED
    assert check("Real x;", "x > 0 -> [{x' = -1 - x^2}]x > 0") in NOT_PROVED
    assert check("Real x;", "x <= 0 -> [{x' = 1 + x^2}]x <= 0") in NOT_PROVED
    assert check("Real x;", "x >= 0 -> [{x' = 1 + x^2}]x >= 0") == "proved"
    assert check("Real x;", "x <= 0 -> [{x' = -1 - x^2}]x <= 0") == "proved"


def test_di_equalities_need_equal_derivatives():
    assert check("Real x; Real y;", "x = y -> [{x' = x, y' = -y}]x = y") in NOT_PROVED
    assert check("Real x; Real y;", "x = y -> [{x' = x*y, y' = x*y}]x = y") == "proved"


def test_di_disequality_and_disjunction():
    assert check("Real x;", "x != 5 -> [{x' = x^2 + 1}]x != 5") in NOT_PROVED
    assert check("Real x; Real y;",
                 "x >= 0 | y >= 0 -> [{x' = x^2, y' = y^2}](x >= 0 | y >= 0)") == "proved"


def test_di_holds_initially_is_checked():
    assert check("Real x;", "x >= -1 -> [{x' = 1 + x^2}]x >= 0") in NOT_PROVED


def test_a_cut_must_be_proved_before_it_is_used():
    # x <= 0 is no invariant of x' = 1 + x^2: using it unproved would give x <= 0
    assert check("Real x;", "x = 0 -> [{x' = 1 + x^2}@invariant(x <= 0)]x <= 0") in NOT_PROVED
    # a later cut may use an earlier one
    assert check("Real x; Real y;",
                 "x >= 0 & y >= 0 -> [{x' = x^2, y' = x}@invariant(x >= 0, y >= 0)]y >= 0") \
        == "proved"
    # ...but not the other way round
    assert check("Real x; Real y;",
                 "x >= 0 & y >= 0 -> [{x' = x^2, y' = x}@invariant(y >= 0, x >= 0)]y >= 0") \
        == "unproved"


def test_cut_implication_with_constant_antecedent():
    assert check("Real x; Real a;",
                 "x >= 0 -> [{x' = a*x^2}@invariant(a >= 0 -> x >= 0)](a >= 0 -> x >= 0)") \
        == "proved"
    # the antecedent changes along the flow: dI does not apply
    assert check("Real x; Real y;",
                 "x >= 0 & y >= 0 -> [{x' = x^2, y' = -1 - y^2}@invariant(y >= 0 -> x >= 0)]"
                 "x >= 0") in NOT_PROVED


def test_old_is_the_initial_value_not_the_current_one():
    # cut old(x) >= 1 is a fact about the start; using it for the current x proves this falsely
    assert check("Real x;", "x = 1 -> [{x' = -x}@invariant(old(x) >= 1)]x >= 1") in NOT_PROVED
    assert check("Real x;", "x >= 0 -> [{x' = 1 + x^2}@invariant(x >= old(x))]x >= 0") == "proved"
    assert check("Real x;", "x = 1 -> [{x' = 1 + x^2}@invariant(x >= old(x))]x >= 2") \
        in NOT_PROVED


def test_old_outside_ode_annotation_is_not_accepted():
    assert check("Real x;", "x >= 0 -> [x := old(x);]x >= 0") == "unsupported"


def test_domain_holds_at_the_start():
    # a run of {x' = 1 & x >= 5} must start in x >= 5; the box is vacuous from x = 0
    assert check("Real x;", "x = 0 -> [{x' = -x & x >= 5}@invariant(true)]x >= 5") == "proved"


def test_solve_checks_every_duration():
    assert check("Real x; Real v;", "x = 0 & v = 1 -> [{x' = v}]x >= 0") == "proved"
    assert check("Real x; Real v;", "x = 0 & v = -1 -> [{x' = v}]x >= 0") == "refuted"
    assert check("Real x; Real v; Real a;",
                 "x = 0 & v = 0 & a = 2 -> [{x' = v, v' = a}]x = v^2/4") == "proved"


def test_solve_with_domain():
    assert check("Real x;", "x = 0 -> [{x' = 1 & x <= 1}]x <= 1") == "proved"
    assert check("Real x;", "x = 0 -> [{x' = 1 & x <= 1}]x <= 0.5") == "refuted"


def test_refuted_only_when_the_domain_holds_all_along():
    # Valid: from 0 the flow cannot jump over (1, 2). A candidate run that is
    # inside the domain only at its end must not be called a counterexample;
    # the solve rule's whole-flow domain (\forall s in [0, t]) proves it.
    v = check("Real x;", "x = 0 -> [{x' = 1 & x <= 1 | x >= 2}]x <= 1")
    assert v == "proved"


def test_refuted_counterexample_is_exact():
    from drillsmt.checker import check_text
    [r] = check_text(problem("Real x; Real v;", "x = 0 & v = -1 -> [{x' = v}]x >= 0"))
    assert str(r.verdict) == "refuted"
    c = r.counterexample
    assert c.genuine
    vals = {k: v.rational for k, v in c.state}
    assert vals["x"] == 0 and vals["v"] == -1
    durations = [k for k in vals if k.startswith("t_")]
    assert durations and vals[durations[0]] > 0


def test_unsupported_constructs_are_named():
    from drillsmt.checker import check_text
    # a diamond under a box of a loop (a loop-free one is decided: tests/test_diamond.py)
    [r] = check_text(problem("Real x;", "x = 0 -> [{x := x + 1;}*]<{x := x + 1;}*>x >= 3"))
    assert str(r.verdict) == "unsupported" and "diamond" in r.message
    [r] = check_text(problem("Real x;", "x = 0 -> [{x := 1;}^@]x = 1"))
    assert str(r.verdict) == "unsupported" and "^@" in r.message


def test_modal_assumption_is_dropped_soundly():
    # the unsound Barcan formula of the corpus: never proved
    assert check("Real x;", "\\forall x [x:=0;]x>=0 -> [x:=0;]\\forall x x>=0") in NOT_PROVED


# ------------------------------------------------- infeasible branches
def test_infeasible_branch_is_valid_feasible_one_is_checked():
    # the branch ?x > 1 contradicts x = 0: its ODE obligations hold vacuously
    f = ("x = 0 -> [{ ?x > 1; ++ ?x <= 0; }"
         " {x' = -1 - x^2}@invariant(x <= old(x), x <= 1)]x <= 0")
    assert check("Real x;", f) == "proved"
    # the same with a feasible bad branch must not be proved
    g = ("x = 0 -> [{ ?x >= 0; x := x + 2; ++ ?x <= 0; }"
         " {x' = -1 - x^2}@invariant(x <= old(x), x <= 1)]x <= 0")
    assert check("Real x;", g) in NOT_PROVED


@pytest.mark.slow
def test_parallel_workers_give_the_same_verdicts():
    import json
    import subprocess
    import sys
    from conftest import ROOT

    def run(j):
        p = subprocess.run([sys.executable, "-m", "drillsmt", "check", "all", "--json", "-j", j],
                           cwd=ROOT, capture_output=True, text=True, timeout=300)
        doc = json.loads(p.stdout)
        return p.returncode, [(r["entry"], r["verdict"], r["message"],
                               [(o["id"], o["rule"], o["branch"], o["status"], o["taken"])
                                for o in r["obligations"]]) for r in doc["results"]]
    assert run("1") == run("2")


# ------------------------------------------- regressions from review
def test_identifiers_cannot_meet_internal_symbols():
    # '__t' once stood for the integration variable, '__app_k' for applications
    assert check("Real x; Real __t;", "__t = -1 & x = 0 -> [{x' = __t}]x >= 0") == "refuted"
    assert check("Real x; Real __t;", "__t = -1 & x = 0 -> [{x' = __t}]x <= 0") == "proved"
    assert check("Real x; Real __app_1;", "x = 0 & __app_1 = 0 -> [{x' = __app_1}]x <= 0") \
        == "proved"


def test_sympy_cancellation_does_not_hide_divisors():
    # sympy turns x/x and c/c into 1; the divisors must still be non-zero
    assert check("Real x;", "x > 0 -> [{x' = -1 - x^2}] x/x = 1") in NOT_PROVED
    assert check("Real x; Real t; Real c;",
                 "x = 0 & t = 0 & c = 0 -> [{x' = c/c, t' = 1}] x = t") in NOT_PROVED
    # a run through an undefined right-hand side is no counterexample
    assert check("Real x; Real y;", "x = 0 & y = 0 -> [{x' = y/y}] x <= 0") != "refuted"
    assert check("Real x; Real c;", "x = 0 & c = 2 -> [{x' = c/c}] x >= 0") == "proved"


def test_undefined_right_hand_sides_do_not_crash():
    assert check("Real x;", "x = 0 -> [{x' = 1/0}] x >= 0") == "unproved"
    assert check("Real x;", "x = 0 -> [{x' = 0^(-1)}] x >= 0") == "unproved"


def test_definitions_cannot_capture_program_variables():
    assert check("Real x;", "\\forall x (f() = x)", "Real f() = x;") == "error"
    assert check("Real x;", "x = 1 -> p(x)", "Bool p(Real y) <-> y > 0;") == "proved"


def test_builtin_names_cannot_be_redefined():
    # declared with its signature it is the builtin (KeYmaera X 4.x), with a
    # body or another signature an error (tests/test_builtins.py has more)
    assert check("Real x;", "abs(-1) = 1", "Real abs(Real x);") == "proved"
    assert check("Real x;", "abs(-1) = 1", "Real abs(Real x) = x;") == "error"
    assert check("Real x;", "abs(-1) = 1", "Real abs(Real x, Real y);") == "error"


def test_quantifier_cannot_bind_a_constant_of_definitions():
    # expanding k = c + 1 under \forall c would capture the constant c
    assert check("Real x;", "\\forall c (k = c + 1)", "Real c; Real k = c + 1;") == "error"
    assert check("Real x;", "\\forall c [a;]x = c", "Real c; HP a ::= { x := c; };") == "error"


def test_loop_of_an_ode():
    assert check("Real x;", "x >= 0 -> [{x' = 1}*@invariant(x >= 0)]x >= 0") == "proved"


def test_hypotheses_that_divide_by_zero_prove_nothing():
    # with y = 0 both sides are Z3's single value of 1/0: contradictory only
    # through the division by zero
    assert check("Real x; Real y;", "y = 0 & 1/y > 1/(y*y) -> [x := 1;]false") == "unproved"
    # justified divisors still work
    assert check("Real x; Real y;", "y > 0 & 1/y > 2 -> [x := 1;]y < 1/2") == "proved"


# ------------------------------------------------------------------ dbx
def test_darboux_inequality_proves_what_plain_di_cannot():
    # y' = -y: dI needs -y >= 0 (false), dbx takes the cofactor -1
    assert check("Real y;", "y >= 0 -> [{y' = -y}]y >= 0") == "proved"
    assert check("Real x; Real y;", "x > 0 -> [{x' = x*y}]x > 0") == "proved"
    assert check("Real x; Real y;",
                 "x = 1 & y = 1/8 -> [{x' = x - y^2, y' = y*(x - y^2)}@invariant(y^2 < x)]!(x < 0)") \
        == "proved"


def test_darboux_remainder_sign_and_equalities():
    # p' = -p - 1 = (-1)*p + (-1): the remainder -1 must make dbx fail
    assert check("Real x;", "x >= 0 -> [{x' = -x - 1}]x >= 0") in NOT_PROVED
    assert check("Real x; Real y;", "x > 0 -> [{x' = -x*y - 1}]x > 0") in NOT_PROVED
    # x' = x leaves x = 1: p = x - 1, p' = x = 1*p + 1, remainder 1 != 0
    assert check("Real x;", "x = 1 -> [{x' = x}]x = 1") in NOT_PROVED
    assert check("Real x;", "x = 0 -> [{x' = x}]x = 0") == "proved"


def _rules_only(pvars, formula, defs=""):
    """The rules' verdict without the falsification search (a flow without
    a closed form makes the search run its whole budget on a false case)."""
    from drillsmt.checker import check_text
    [r] = check_text(problem(pvars, formula, defs), "<test>", 5.0, search=0, bmc=False,
                     synthesis=False)
    return str(r.verdict)


def test_exp_sin_cos_are_differentiated_by_the_chain_rule():
    check = _rules_only
    defs = "import kyx.math.{exp,sin,cos};"
    # (exp(x)*z)' = exp(x)*z - exp(x)*z = 0: a conserved quantity
    assert check("Real x; Real z; Real y;", "y = exp(x)*z -> [{x' = 1, z' = -z}]exp(x)*z = y",
                 defs) == "proved"
    # with z' = z it doubles its rate: not conserved (exp taken as a constant
    # would prove this)
    assert check("Real x; Real z; Real y;", "y = exp(x)*z -> [{x' = 1, z' = z}]exp(x)*z = y",
                 defs) in NOT_PROVED
    assert check("Real x; Real y;", "y = exp(x) -> [{x' = 1}]exp(x) = y", defs) in NOT_PROVED
    # sin' = cos, cos' = -sin: sin^2 + cos^2 is conserved (a wrong sign is not)
    # (annotated: x' = 1 has a solution, and the solve rule would be tried instead)
    assert check("Real x; Real y;", "y = sin(x)^2 + cos(x)^2 -> "
                 "[{x' = 1}@invariant(sin(x)^2 + cos(x)^2 = y)]sin(x)^2 + cos(x)^2 = y",
                 defs) == "proved"
    assert check("Real x; Real y;", "y = sin(x)^2 - cos(x)^2 -> "
                 "[{x' = 1}@invariant(sin(x)^2 - cos(x)^2 = y)]sin(x)^2 - cos(x)^2 = y",
                 defs) in NOT_PROVED
    # exp(u) > 0 and u' = 1: exp(x) grows (dI: exp(x)*1 >= 0 from exp's fact)
    assert check("Real x; Real y;", "y = exp(x) -> [{x' = 1}@invariant(exp(x) >= y)]exp(x) >= y",
                 defs) == "proved"


def test_closed_forms_do_not_take_exp_sin_cos_of_the_state_for_constants():
    # y' = cos(x), x' = 1 from 0: y = sin(t), not y0 + cos(x0)*t (which makes
    # y = x*cos(0) "hold"; false at t = 1: sin(1) < 1)
    defs = "import kyx.math.{exp,sin,cos};"
    assert check("Real x; Real y;", "x = 0 & y = 0 -> [{x' = 1, y' = cos(x)}]y = x*cos(0)",
                 defs) in NOT_PROVED
    # the same through the dL axioms of a modality under <->
    assert check("Real x; Real y;",
                 "x = 0 & y = 0 -> ([{x' = 1, y' = cos(x)}]y = x*cos(0) <-> true)",
                 defs) in NOT_PROVED
    # x' = x + exp(y), y' = 1 from 0: x = t*e^t, not the linear solution with
    # exp(y0) for a constant input, (x0 + exp(0))*e^t - exp(0)
    assert check("Real x; Real y;",
                 "x = 0 & y = 0 -> [{x' = x + exp(y), y' = 1}]x = exp(0)*(exp(y) - 1)",
                 defs) in NOT_PROVED


def test_darboux_with_a_rational_cofactor():
    # x' = -x/z: p' = (-1/z)*p, a cofactor continuous where the domain keeps z > 0
    assert check("Real x; Real z;", "x > 0 & z > 0 -> [{x' = -x/z, z' = 1 & z > 0}]x > 0") \
        == "proved"
    assert check("Real x; Real z;", "x = 0 & z > 0 -> [{x' = x/z, z' = 1 & z > 0}]x = 0") \
        == "proved"
    # the remainder of dividing p' = (-x - z)/z by p = x is -1: x reaches 0
    assert check("Real x; Real z;", "x > 0 & z > 0 -> [{x' = -x/z - 1, z' = 1 & z > 0}]x > 0") \
        in NOT_PROVED
    assert check("Real x; Real z;", "x = 0 & z > 0 -> [{x' = x/z + 1/z, z' = 1 & z > 0}]x = 0") \
        in NOT_PROVED


def test_darboux_cofactor_chosen_with_a_domain_equation():
    # x + z = 0 along x' = (A*y + B*x)/z^2, z' = (A*x + B)/z: with y = x^2 of
    # the domain, p' = (A*x + B)/z^2 * p (KeYmaera X's fractional Darboux equality)
    defs = "Real A; Real B; Real y;"
    ode = "x' = (A*y + B*x)/z^2, z' = (A*x + B)/z"
    assert check("Real x; Real z;", f"x + z = 0 -> [{{{ode} & y = x^2 & z^2 > 0}}]x + z = 0",
                 defs) == "proved"
    # y = x^2 + 1 leaves the remainder A/z^2: x + z leaves 0 (A = 1, B = 0, x = -z = 1)
    assert check("Real x; Real z;", f"x + z = 0 -> [{{{ode} & y = x^2 + 1 & z^2 > 0}}]x + z = 0",
                 defs) in NOT_PROVED
    # an equation under a disjunction is not a fact of the domain
    assert check("Real x; Real z;",
                 f"x + z = 0 -> [{{{ode} & (y = x^2 | y = x^2 + 1) & z^2 > 0}}]x + z = 0",
                 defs) in NOT_PROVED


def test_a_differential_symbol_in_a_cut_reads_its_right_hand_side():
    # along x' = -1, the cut's x' is -1 (KeYmaera X's DE axiom), at the start too
    assert check("Real x;", "x = 0 -> [{x' = -1}@invariant(x' = -1 -> x <= old(x))]x <= 0") \
        == "proved"
    # the same cut's conclusion the other way is false: x falls
    assert check("Real x;", "x = 0 -> [{x' = -1}@invariant(x' = -1 -> x >= old(x))]x >= 0") \
        in NOT_PROVED
    # x' = 1 never holds along x' = -1: the cut is true and says nothing
    assert check("Real x;", "x = 0 -> [{x' = -1}@invariant(x' = 1 -> x >= old(x))]x >= 0") \
        in NOT_PROVED
    # STTT Example 10's shape: the case of a constant rate chosen by the controller
    assert check("Real x; Real v; Real a; Real c;",
                 "v >= 0 & a >= 0 & c = 0 -> [{x' = v, v' = a, c' = 1}"
                 "@invariant(c >= 0, (v' = a -> v = old(v) + a*c))]v >= 0") == "proved"


def test_a_cut_reads_only_the_flows_own_differential_symbols():
    # false (x = -1 at t = 1): y' is no symbol of the flow, so the cut is
    # not x >= 0 by any reading of y', and (x - y)' is no plain x'
    assert check("Real x; Real y;",
                 "x = 0 & y' = 1 -> [{x' = -1}@invariant(y' = 1 -> x >= 0)]x >= 0") in NOT_PROVED
    assert check("Real x; Real y;",
                 "x = 0 & y = 0 -> [{x' = -1, y' = -1}@invariant((x - y)' = 0 -> x >= 0)]x >= 0") \
        in NOT_PROVED
    # x' = -1 read at the start too: the cut x' < 0 holds from the first instant
    assert check("Real x;", "x = 1 -> [{x' = -x - 1}@invariant(x' < 0)]x > 0") in NOT_PROVED
