"""The translation to SMT-LIB and the Z3 back end."""

from __future__ import annotations

import z3

from conftest import ENCODINGS
from drillsmt.backends import smtlib, z3backend
from drillsmt.frontend.elaborate import elaborate
from drillsmt.frontend.parser import parse_archive, parse_formula
from drillsmt.logic.obligations import flatten
from drillsmt.logic.rules import generate


def valid(hyps, goal):
    return z3backend.check_valid([parse_formula(h) for h in hyps], parse_formula(goal)).status


def test_basic_answers():
    assert valid(["x >= 1"], "x^2 >= 1") == "valid"
    assert valid(["x >= -1"], "x^2 >= 1") == "invalid"
    assert valid([], "x^2 >= 0") == "valid"
    assert valid([], "x*x*x >= 0") == "invalid"


def test_numbers_and_powers():
    assert valid([], "0.5 + 1/4 = 0.75") == "valid"
    assert valid(["x != 0"], "x^-2 > 0") == "valid"
    assert valid([], "x^-2 > 0") == "invalid"          # x = 0: divisor
    assert valid([], "x^0 = 1") == "valid"


def test_divisors_are_side_conditions():
    r = z3backend.check_valid([], parse_formula("x/x = 1"))
    assert r.status == "invalid" and "divisor x" in r.reason and r.approximate
    assert valid(["x > 0"], "x/x = 1") == "valid"


def test_a_hypothesis_with_an_unjustified_divisor_is_left_out_not_fatal():
    # y/g = 1 says nothing where g = 0; the goal follows without it
    assert valid(["y/g = 1"], "x^2 >= 0") == "valid"
    assert valid(["y/g = 1", "x > 1"], "x > 0") == "valid"
    # ... but it is never used where g may be 0: y/g = 1 -> y != 0 needs g != 0
    assert valid(["y/g = 1"], "y != 0") == "invalid"
    assert valid(["g != 0", "y/g = 1"], "y != 0") == "valid"
    # a false goal stays false, and the goal's own divisor stays required
    assert valid(["y/g = 1"], "x > 0") == "invalid"
    r = z3backend.check_valid([parse_formula("y/g = 1")], parse_formula("x/g = x/g"))
    assert r.status == "invalid" and "divisor g" in r.reason


def test_divisor_under_a_quantifier_ranges_over_all_values():
    # a free y > 0 must not make the bound y's division safe
    assert valid(["y > 0"], "\\forall y (y*(1/y) = 1 | true)") == "invalid"
    assert valid(["y > 0"], "\\forall z (z > 0 -> z*(1/z) = 1)") == "invalid"
    assert valid([], "\\forall z (z^2 + 1 > 0)") == "valid"


def test_quantifier_does_not_capture_a_free_symbol():
    # the free x is 1; the bound x ranges freely
    assert valid(["x = 1"], "\\exists x (x = 2) & x = 1") == "valid"
    assert valid(["x = 1"], "\\forall x (x = 1)") == "invalid"


def test_abs_min_max_are_interpreted():
    assert valid([], "abs(x) >= 0") == "valid"
    assert valid([], "min(x, y) <= max(x, y)") == "valid"
    assert valid([], "abs(x) = x") == "invalid"


def test_transcendentals_are_uninterpreted_and_models_approximate():
    # exp is a stand-in with its sign as the one fact given: `exp(x) > 0`
    # follows, `exp(x) >= 1 + x` (true) does not, and its countermodel is
    # marked approximate (it holds only for some function, not for exp)
    assert valid([], "exp(x) > 0") == "valid"
    r = z3backend.check_valid([], parse_formula("exp(x) >= 1 + x"))
    assert r.status == "invalid" and r.approximate
    assert valid([], "exp(x) = exp(x)") == "valid"


def test_model_values_are_exact():
    r = z3backend.check_valid([parse_formula("3*x = 1")], parse_formula("x != x"))
    assert r.status == "invalid"
    [(name, v)] = r.model
    assert name == "x" and v.exact == "1/3" and v.rational == z3.Q(1, 3).as_fraction()


def test_smtlib_query_text_agrees_with_the_back_end():
    """The standalone SMT-LIB form of each obligation, parsed by Z3's own
    SMT-LIB front end, gets the same answer as the back end."""
    checked = 0
    for path in sorted(ENCODINGS.glob("*.kyx"))[:3]:
        text = path.read_text()
        a = parse_archive(text, str(path))
        m = elaborate(a.entries[0], str(path), text)
        w = smtlib.Writer()
        for ob in flatten(generate(m))[:40]:
            if ob.goal is None:
                continue
            hs = smtlib.conjunct_texts(w, ob.hypotheses)
            g = w.formula(ob.goal)
            query, _ = smtlib.validity_query(hs, g)
            # quantifier-free unless a rule quantifies (the whole-flow solve)
            quantified = "(forall" in query or "(exists" in query
            s = z3.Solver() if quantified else z3.SolverFor("QF_NRA")
            s.set("timeout", 10000)
            s.from_string(query)
            r = s.check()
            answer = "valid" if r == z3.unsat else "invalid" if r == z3.sat else "unknown"
            assert answer == z3backend.check_valid(ob.hypotheses, ob.goal).status, ob.id
            checked += 1
    assert checked > 50


# Universal hypotheses, \forall s (0 <= s & s <= t -> Q(s)) as the solve
# rule writes the domain at every time of the flow, are decided first
# without them (z3backend._without_foralls); each case below would come out
# wrong under one way of getting that short cut wrong.

def _check(hyps, goal, timeout=10.0):
    return z3backend.check_valid([parse_formula(h) for h in hyps], parse_formula(goal), timeout)


def test_a_model_without_the_universal_hypothesis_is_no_countermodel_of_it():
    # x + t >= 0 follows only from the hypothesis at s = t; without it,
    # x = -1, t = 0 is a model, which violates the hypothesis at s = 0
    r = _check(["t >= 0", "\\forall s (0 <= s & s <= t -> x + s >= 0)"], "x + t >= 0")
    assert r.status == "valid"
    r = _check(["t >= 0", "\\forall s (0 <= s & s <= t -> x + s >= 0)"], "x >= 0")
    assert r.status == "valid"                      # the hypothesis at s = 0


def test_a_model_that_satisfies_the_universal_hypothesis_is_a_countermodel():
    hyps = ["t >= 0", "\\forall s (0 <= s & s <= t -> v - s >= 0)"]
    r = _check(hyps, "v - t >= 1")
    assert r.status == "invalid" and not r.approximate
    m = {k: v.rational for k, v in r.model}
    t, v = m["t"], m["v"]
    # the model satisfies every hypothesis (v - s >= 0 on [0, t] is v >= t)
    # and violates the goal, in exact arithmetic
    assert t >= 0 and v - t >= 0 and not v - t >= 1


def test_a_divisor_in_a_universal_hypothesis_must_still_be_non_zero():
    # y may be 0: the hypothesis divides by it, so it says nothing there,
    # and y > 0 (which it implies where y != 0) is not valid
    r = _check(["\\forall s (0 <= s & s <= 1 -> s/y >= 0)"], "y > 0")
    assert r.status == "invalid" and "divisor y" in r.reason
    # a goal that holds without the hypothesis is valid with it
    assert _check(["\\forall s (0 <= s & s <= 1 -> s/y >= 0)"], "y^2 >= 0").status == "valid"
    r = _check(["y > 0", "\\forall s (0 <= s & s <= 1 -> s/y >= 0)"], "y^2 > 0")
    assert r.status == "valid"


def test_an_existential_hypothesis_is_not_dropped_for_a_model():
    # \exists s (s*s = x) makes x >= 0; a model without it (x = -1) must
    # not be taken as a countermodel
    r = _check(["\\exists s (s*s = x)"], "x >= 0")
    assert r.status != "invalid"
