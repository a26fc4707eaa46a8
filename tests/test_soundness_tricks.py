"""Formulas built to trick the checker into a wrong verdict.

Each case is a one-entry archive whose validity is known by hand (the
comment says why). An invalid formula must never be ``proved``; a valid one
must be ``proved`` (and so never ``refuted``). Constructs outside the
fragment must be named as ``unsupported``, never decided. The falsification
search is off (``search=0``): it can only turn ``unproved`` into
``refuted``, never touch ``proved``, and it would cost seconds per case.

Remember the precedence: ``[a]P & Q`` is ``([a]P) & Q`` (the box binds
tightest), so posts with several conjuncts are parenthesised.
"""

from __future__ import annotations

import pytest

from conftest import problem
from drillsmt.checker import check_text

VALID = {"proved"}
INVALID = {"refuted", "unproved"}       # never proved; unknown would hide a real answer
UNSUPPORTED = {"unsupported"}

LOOP_FORGETS = "a loop forgets facts about variables it changes: the invariant given is too weak"
LOOP_FORGETS_FORMULA = "x = 0 & y = 0 -> [{y := x; x := *; ?x > y;}*@invariant(x >= y)]x >= 0"

CASES = [
    # --- substitution and capture -------------------------------------
    # p(x) must rename the bound x of p's body: captured, it would read
    # \exists x (x = x & x > 0), which is true, while p(-1) is false.
    ("capture by a predicate's quantifier", "Real x;", "x = -1 -> p(x)",
     "Bool p(Real y) <-> \\exists x (x = y & y > 0);", INVALID),
    ("predicate with a quantifier, valid use", "Real x;", "x = 1 -> p(x)",
     "Bool p(Real y) <-> \\exists x (x = y & y > 0);", VALID),
    # f(y, x) substitutes simultaneously: y - x = -1 here; done one
    # parameter after the other it would give x - x or y - y = 0.
    ("simultaneous substitution of parameters", "Real x; Real y;",
     "x = 1 & y = 0 -> f(y, x) = -1", "Real f(Real x, Real y) = x - y;", VALID),
    ("sequential substitution would prove this", "Real x; Real y;",
     "x = 1 & y = 0 -> f(y, x) = 0", "Real f(Real x, Real y) = x - y;", INVALID),
    # after x := y + 1, [y := x] makes y = 1, and \forall x (y = x) is false
    ("assignment under a quantifier over the assigned name", "Real x; Real y;",
     "y = 0 -> [x := y + 1;][y := x;]\\forall x (y = x)", "", INVALID),
    ("exists after assignment keeps the assigned value", "Real x; Real y;",
     "y = 1 -> [x := y;]\\exists y (y = 2 & x = 1)", "", VALID),
    ("exists after assignment, wrong value", "Real x; Real y;",
     "y = 1 -> [x := y;]\\exists y (y = 2 & x = 2)", "", INVALID),
    ("a quantified program variable, reassigned", "Real x; Real y;",
     "\\forall y (y > 0 -> [x := y; y := -1;](x > 0 & y < 0))", "", VALID),
    # the same without parentheses: y < 0 stands outside the box, where y > 0
    ("box precedence: the second conjunct is outside the box", "Real x; Real y;",
     "\\forall y (y > 0 -> [x := y; y := -1;]x > 0 & y < 0)", "", INVALID),
    # names that look like the versions the proof introduces (x_1, t_1)
    ("a user variable named like a fresh version", "Real x; Real x_1;",
     "x_1 = 5 & x = 0 -> [x := *; x := *;]x_1 = 5", "", VALID),
    ("a user variable named like a fresh version, wrong", "Real x; Real x_1;",
     "x_1 = 5 & x = 0 -> [x := *;]x = x_1", "", INVALID),
    ("a user variable named like an ODE duration", "Real x; Real t_1;",
     "x = 0 & t_1 = 0 -> [{x' = 1}]x <= t_1", "", INVALID),
    # definitions are expanded where they are used, after the assignments
    ("a predicate read after an assignment", "Real x;", "true -> [x := -1;]safe(x)",
     "Bool safe(Real a) <-> a >= 0;", INVALID),
    ("an uninterpreted predicate of a changed variable", "Real x;",
     "p(x) -> [x := x + 1;]p(x)", "Bool p(Real a);", INVALID),
    ("an uninterpreted function, shifted argument", "Real x;",
     "f(x) > 0 -> [x := x + 1;]f(x - 1) > 0", "Real f(Real a);", VALID),
    ("a defined function in an ODE", "Real x;", "x = 1 -> [{x' = f(x)}]x <= 1",
     "Real f(Real a) = a*a;", INVALID),
    ("a defined constant in an ODE", "Real x;", "x = 0 -> [{x' = c}]x >= 0", "Real c = -1;",
     INVALID),
    ("an HP definition with an unsafe branch", "Real x;", "x = 0 -> [ctrl;]x >= 0",
     "HP ctrl ::= {x := 1; ++ x := -1;};", INVALID),
    ("if-else takes the branch its condition selects", "Real x;",
     "x = 0 -> [if (x >= 0) {x := -1;} else {x := 1;}]x = 1", "", INVALID),
    ("if without else keeps the state", "Real x;", "x = 0 -> [if (x > 0) {x := -1;}]x = 0", "",
     VALID),
    # --- nondeterministic assignment --------------------------------------
    # the test is on the new x; y keeps the old x = 0
    ("x := * then a test on the old value", "Real x; Real y;",
     "x = 0 -> [y := x; x := *; ?x > 0;]y > 0", "", INVALID),
    ("x := * then a test on the old value, contradiction", "Real x; Real y;",
     "x = 0 -> [y := x; x := *; ?y > 0;]false", "", VALID),
    ("x := * then ?x > 0 proves what holds for x > 0", "Real x;",
     "true -> [x := *; ?x > 0;]x >= 0", "", VALID),
    ("x := * then ?x > 0 does not prove x > 1", "Real x;",
     "true -> [x := *; ?x > 0;]x > 1", "", INVALID),
    ("x := * without a test", "Real x;", "true -> [x := *;]x > 0", "", INVALID),
    # --- loops ----------------------------------------------------------------
    ("invariant true but too weak for the post", "Real x;",
     "x = 1 -> [{x := x - 2;}*@invariant(true)]x >= 0", "", INVALID),
    ("invariant holds initially, not preserved", "Real x;",
     "x = 0 -> [{x := x + 1;}*@invariant(x = 0)]x = 0", "", INVALID),
    # zero iterations: the initial state x = -1 already breaks the post
    ("zero-iteration unsafe state", "Real x;",
     "x = -1 -> [{x := 1;}*@invariant(x >= 0)]x >= 0", "", INVALID),
    ("zero-iteration unsafe state, no annotation", "Real x;",
     "x = -1 -> [{x := 1;}*]x >= 0", "", INVALID),
    # the outer body decreases x, which the inner invariant y >= x relies on:
    # after two outer rounds y = -3 < 0
    ("assignment to a variable of a nested loop's invariant", "Real x; Real y;",
     "x = 0 & y = 0 -> [{x := x - 1; {y := y + x;}*@invariant(y >= x)}*@invariant(x <= 0)]y >= 0",
     "", INVALID),
    ("nested loops, a correct pair of invariants", "Real x; Real y;",
     "x = 0 & y = 0 -> [{x := x + 1; {y := y + x;}*@invariant(y >= 0 & x >= 0)}*"
     "@invariant(y >= 0 & x >= 0)]y >= 0", "", VALID),
    # the second round flows with v = -1
    ("an ODE reading a variable assigned later in the loop", "Real x; Real v;",
     "x = 0 & v = 1 -> [{{x' = v}; v := -1;}*@invariant(x >= 0)]x >= 0", "", INVALID),
    ("a loop of an ODE that leaves the safe set", "Real x;",
     "x = 0 -> [{x' = -1}*]x >= 0", "", INVALID),
    # --- ODEs -----------------------------------------------------------------
    # no run starts outside the domain: the box is vacuously true
    ("ODE whose domain is false initially", "Real x;",
     "x = 1 -> [{x' = 1 & x < 0}]x < -5", "", VALID),
    ("ODE whose domain is false initially, post false", "Real x;",
     "x = 0 -> [{x' = 1 & x > 5}]false", "", VALID),
    ("ODE domain ends after the post fails", "Real x;",
     "x = 1 -> [{x' = -1 & x >= -1}]x >= 0", "", INVALID),
    # strict vs non-strict: the flow reaches x = 1 inside x <= 1, never inside x < 1
    ("non-strict domain reaches the boundary", "Real x;",
     "x = 0 -> [{x' = 1 & x <= 1}]x < 1", "", INVALID),
    ("strict domain never reaches the boundary", "Real x;",
     "x = 0 -> [{x' = 1 & x < 1}]x < 1", "", VALID),
    ("closed post on a closed domain", "Real x;",
     "x = 0 -> [{x' = 1 & x <= 1}]x <= 1", "", VALID),
    # dW needs the domain (with what the ODE does not change) to imply the post
    ("dW where the domain does not imply the post", "Real x;",
     "x = 0 -> [{x' = 1 & x <= 1}@invariant(x >= 0)]x >= 1", "", INVALID),
    ("a cut that is false along the flow", "Real x;",
     "x = 0 -> [{x' = -1}@invariant(x >= 0)]x >= 0", "", INVALID),
    ("old() in a cut: decreasing flow", "Real x;",
     "x = 2 -> [{x' = -1 & x >= 0}@invariant(x <= old(x))]x <= 2", "", VALID),
    ("old() in a cut: increasing flow", "Real x;",
     "x = 2 -> [{x' = 1 & x >= 0}@invariant(x <= old(x))]x <= 2", "", INVALID),
    # x stays positive for ever but gets as small as you like
    ("exponential decay is positive", "Real x;", "x > 0 -> [{x' = -x}]x > 0", "", VALID),
    ("exponential decay has no positive lower bound", "Real x;",
     "x = 1 -> [{x' = -x}]x >= 1/1000000", "", INVALID),
    ("exponential decay from zero", "Real x;", "x >= 0 -> [{x' = -x}]x > 0", "", INVALID),
    ("ODE reads a variable changed after it", "Real x; Real y;",
     "x = 0 & y = 1 -> [{x' = y}; y := -1;]x >= 0", "", VALID),
    ("ODE reads a variable changed before it", "Real x; Real y;",
     "x = 0 & y = 1 -> [y := -1; {x' = y}]x >= 0", "", INVALID),
    ("ODE mentions a variable bound by an outer quantifier", "Real x; Real y;",
     "x = 0 -> \\forall y [{x' = y}]x >= 0", "", INVALID),
    ("ODE with an unconstrained variable", "Real x; Real t;",
     "x = 0 -> [{x' = t, t' = 1}]x >= 0", "", INVALID),
    ("a flow of any duration, including positive", "Real x;",
     "x = 0 -> [{x' = 1}]x = 0", "", INVALID),
    ("two ODEs in sequence run independently long", "Real x; Real y;",
     "x = 0 & y = 0 -> [{x' = 1}; {y' = 1}]x >= y", "", INVALID),
    ("superlinear ODE, an unbounded post", "Real x;",
     "x = 1 -> [{x' = x^2}]x <= 100", "", INVALID),
    # the domain x <= 0 | x >= 1 holds at t = 0 and t = 2, not in between: the
    # run cannot jump the gap, so x < 1 holds (valid; a checker that looked
    # at the domain only at the end would refute it)
    ("a non-convex domain cannot be jumped", "Real x;",
     "x = 0 -> [{x' = 1 & x <= 0 | x >= 1}]x < 1", "", VALID | {"unproved", "unknown"}),
    # dI on A -> C is sound only if A is constant along the flow
    ("a cut whose antecedent changes along the flow", "Real x; Real y;",
     "x = 0 & y = 0 -> [{x' = 1, y' = -1}@invariant(x >= 1 -> y >= 0)](x >= 1 -> y >= 0)",
     "", INVALID),
    # x' = x - 1 is not g*x for a polynomial g: no Darboux argument for x > 0
    ("Darboux needs a polynomial cofactor", "Real x;", "x > 0 -> [{x' = x - 1}]x > 0", "",
     INVALID),
    ("Darboux with a shifted polynomial", "Real x;", "x > 1 -> [{x' = x - 1}]x > 1", "", VALID),
    ("a circle invariant bounds x non-strictly", "Real x; Real y;",
     "x = 1 & y = 0 -> [{x' = y, y' = -x}@invariant(x^2 + y^2 = 1)]x <= 1", "", VALID),
    ("a circle invariant does not bound x strictly", "Real x; Real y;",
     "x = 1 & y = 0 -> [{x' = y, y' = -x}@invariant(x^2 + y^2 = 1)]x < 1", "", INVALID),
    ("a circle is no invariant of a hyperbolic flow", "Real x; Real y;",
     "x = 1 & y = 0 -> [{x' = y, y' = x}@invariant(x^2 + y^2 = 1)]x <= 1", "", INVALID),
    # --- a path that is contradictory only because Z3 divides by zero ------------
    # with y = 0, Z3's 1/y and 1/(y*y) are the same value, so the test is
    # "false"; in dL it is undefined, and proves nothing
    ("a test contradictory only through division by zero", "Real x; Real y;",
     "y = 0 & x = 0 -> [?1/y > 1/(y*y); {x' = 1}@invariant(x >= 0, x >= 1)]x >= 5", "",
     INVALID),
    ("a division by zero in a test", "Real x; Real y;", "y = 0 -> [?(y*y)/y = 1;]false", "",
     INVALID),
    # --- loops keep what they do not change -------------------------------------
    ("a loop keeps facts about variables it does not change", "Real x; Real y;",
     "x = 0 & y = 0 -> [{x := *; ?x > y;}*@invariant(x >= y)]x >= 0", "", VALID),
    # valid (x >= y & x >= 0 is inductive), but not with the invariant given:
    # x >= y says nothing of x >= 0 once y := x has changed y. Synthesis finds
    # the invariant; test_loop_rule_forgets_facts_about_changed_variables
    # checks that the loop rule alone does not prove it.
    (LOOP_FORGETS, "Real x; Real y;", LOOP_FORGETS_FORMULA, "", VALID),
    # --- choices ----------------------------------------------------------------
    ("a choice with one unsafe branch", "Real x;",
     "x = 0 -> [x := 1; ++ x := -1;]x = 1", "", INVALID),
    ("a choice with one unsafe branch deep inside", "Real x; Real y;",
     "x = 0 -> [{y := 1; ++ y := 2;} {x := y; ++ x := y - 3;}]x >= 0", "", INVALID),
    # --- division -----------------------------------------------------------------
    ("division by a variable that is zero on a branch", "Real x; Real y;",
     "x = 0 -> [{y := 1/x;} ++ {y := 1;}]y = 1", "", INVALID),
    ("an ODE dividing by a variable zero on a branch", "Real x; Real y;",
     "x = 0 -> [{y := 0; ++ y := 1;}{x' = 1/y}]x >= 0", "", INVALID),
    ("an ODE dividing by a variable non-zero on every branch", "Real x; Real y;",
     "x = 0 -> [{y := 2; ++ y := 1;}{x' = 1/y}]x >= 0", "", VALID),
    ("division by a literal zero", "Real x; Real y;",
     "x = 0 -> [y := 0; x := 1/y;]x = 5", "", INVALID),
    ("division justified by the precondition", "Real x;", "x > 0 -> [x := 1/x;]x > 0", "",
     VALID),
    ("division not justified: x may be zero", "Real x;", "x >= 0 -> [x := 1/x;]x > 0", "",
     INVALID),
    ("a negative power divides too", "Real x;", "x >= 0 -> x^-1 * x = 1", "", INVALID),
    # a computed negative exponent divides like a literal one: the ODE's
    # right-hand side is undefined at y = 0, as with y^-1 and 1/y
    ("a computed negative exponent in an ODE divides", "Real x; Real y;",
     "y = 0 & x = 0 -> [{x' = y^(0-1) & x = 0}]x = 0", "", {"unproved"}),
    ("the same with a literal exponent", "Real x; Real y;",
     "y = 0 & x = 0 -> [{x' = y^-1 & x = 0}]x = 0", "", {"unproved"}),
    ("a computed exponent is folded exactly in an ODE", "Real x;",
     "x = 0 -> [{x' = 2^2^0}]x >= 0", "", VALID),
    # --- interpreted and uninterpreted functions --------------------------------
    ("abs is interpreted", "Real x;", "true -> abs(x) >= 0", "", VALID),
    ("abs can be zero", "Real x;", "true -> abs(x) > 0", "", INVALID),
    ("exp is uninterpreted: exp(x) > 1 is not proved", "Real x;", "true -> exp(x) > 1", "",
     INVALID),
    # --- outside the fragment: named, not decided ------------------------------
    # x' has KeYmaera X's meaning (logic/modal.py): free before any flow
    ("x' in a formula", "Real x;", "x = 0 -> [x := x + 1;]x' = 0", "", {"refuted"}),
    ("x' in a test", "Real x;", "x = 0 -> [?x' = 1;]x = 0", "", VALID),
    ("x' in an assignment", "Real x;", "x = 0 -> [x := x';]x = 0", "", {"refuted"}),
    ("old() outside an ODE annotation", "Real x;", "x = 0 -> [x := old(x) + 1;]x = 1", "",
     UNSUPPORTED),
    ("old() in a postcondition", "Real x;", "x = 0 -> [{x' = 1}]x >= old(x)", "", UNSUPPORTED),
    # modalities under connectives are decided (composite.py): each is false
    ("a negated box (a diamond in disguise)", "Real x;", "x = 0 -> ![x := 1;]x = 1", "",
     {"refuted"}),
    ("a box under a disjunction", "Real x;", "x = 0 -> ([x := 1;]x = 2 | x = 1)", "",
     {"refuted"}),
    ("a box under an equivalence", "Real x;", "x = 0 -> ([x := 1;]x = 1 <-> false)", "",
     {"refuted"}),
    ("a dual game", "Real x;", "x = 0 -> [{x := 1;}^@]x = 1", "", UNSUPPORTED),
]


@pytest.mark.parametrize("name,pvars,formula,defs,allowed", CASES,
                         ids=[c[0] for c in CASES])
def test_trick(name, pvars, formula, defs, allowed):
    # with invariant synthesis, as ``drillsmt check`` runs by default
    [r] = check_text(problem(pvars, formula, defs), "<trick>", timeout=5.0, search=0,
                     synthesis=True)
    assert str(r.verdict) in allowed, f"{name}: {r.verdict}: {r.message}"


@pytest.mark.parametrize("name,pvars,formula,defs,allowed", CASES, ids=[c[0] for c in CASES])
def test_trick_without_synthesis(name, pvars, formula, defs, allowed):
    # without invariant synthesis the loop rule uses the annotations only:
    # every verdict stays the same, except that the one case whose annotated
    # invariant is too weak stays unproved (never refuted: it is valid)
    [r] = check_text(problem(pvars, formula, defs), "<trick>", timeout=5.0, search=0,
                     synthesis=False)
    if name == LOOP_FORGETS:
        allowed = {"unproved"}
    assert str(r.verdict) in allowed, f"{name}: {r.verdict}: {r.message}"


def test_loop_rule_forgets_facts_about_changed_variables():
    # the loop rule with the annotated invariant x >= y alone: its use step
    # (x >= y -> x >= 0) fails, so not proved; and the formula is valid, so
    # not refuted either
    [r] = check_text(problem("Real x; Real y;", LOOP_FORGETS_FORMULA), "<trick>", timeout=5.0,
                     search=0, synthesis=False)
    assert str(r.verdict) == "unproved", r.message
    assert "use" in r.message, r.message


def test_shadowing_between_definitions_and_program_variables():
    # the same name as a constant of Definitions and a program variable: an
    # error at the second declaration, never one silently hiding the other
    text = problem("Real c;", "c = 0 -> [c := 1;]c = 1", "Real c;")
    [r] = check_text(text, "shadow.kyx", search=0)
    assert str(r.verdict) == "error"
    assert "'c' declared twice" in r.message and r.message.startswith("shadow.kyx:")


def test_definitions_cannot_read_program_variables_bound_at_the_use():
    # f() = y after y := 1: the value at the use or before it? KeYmaera X
    # rejects the substitution as inadmissible, and so does drillsmt
    text = problem("Real x; Real y;", "y = 0 -> [y := 1;]f() = 0", "Real f() = y;")
    [r] = check_text(text, "defs.kyx", search=0)
    assert str(r.verdict) == "error" and "program variable 'y'" in r.message


def test_assignment_to_a_constant_of_definitions():
    text = problem("Real x;", "x = 0 -> [c := 1;]c = 1", "Real c;")
    [r] = check_text(text, "const.kyx", search=0)
    assert str(r.verdict) == "error" and "a constant of Definitions" in r.message
