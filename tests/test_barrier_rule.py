"""The barrier rule for ODE invariants (``logic.lie.barrier_condition``,
the third alternative of ``rules.di`` after dI and dbx).

Each way of getting the rule wrong is tried against a false formula that
the wrong rule would prove: a higher-order condition on a strict atom
(p touches 0 and comes back), ``p' >= 0`` instead of ``p' > 0`` on the
boundary, strict atoms assuming the other atoms instead of their
closures, no init obligation, a divisor that is zero along the flow. The
true formulas below need the rule (dI and dbx fail on them), and so do
the corpus entries at the end, which were unproved before it.
"""

from __future__ import annotations

import pytest

from conftest import problem
from drillsmt.checker import check_entry, check_text, read_text
from drillsmt.frontend.parser import parse_archive
from drillsmt.options import DEFAULT
from drillsmt.backends import z3backend
from drillsmt.frontend import ir, printer
from drillsmt.frontend.parser import parse_formula, parse_term
from drillsmt.logic import lie
from drillsmt.logic.lie import NotDifferentiable, barrier_condition
from drillsmt.verdict import Verdict


def _check(pvars: str, formula: str):
    # the rules alone: no synthesis, no search, no BMC (they cannot prove,
    # and a refutation here would hide which rule said what)
    [r] = check_text(problem(pvars, formula), "<test>", 5.0, search=0, bmc=False,
                     synthesis=False)
    return r


def _rules(r):
    """rule -> statuses of the obligations the checker tried."""
    out = {}
    for o in r.obligations:
        out.setdefault(o.obligation.rule, []).append(o.status)
    return out


def _cond(formula: str, field: dict, domain: str = "true"):
    f = parse_formula(formula)
    fl = {x: parse_term(t) for x, t in field.items()}
    return barrier_condition(f, fl, frozenset(fl)), parse_formula(domain)


def _valid(cond, domain) -> bool:
    return z3backend.check_valid([domain], cond, 5.0).status == "valid"


# ------------------------------------------------- strict atoms: first order
def test_a_strict_atom_that_touches_zero_is_not_proved():
    # x goes from -1 through 0 along x' = 1: x^2 > 0 fails at x = 0, where
    # p = x^2 has p' = 0 and p'' = 2 > 0. A second-order condition would
    # hold there; the first-order one (p = 0 -> p' > 0) does not.
    for post in ("x^2 > 0", "-x^2 < 0", "!(x^2 <= 0)"):
        r = _check("Real x; Real y;",
                   f"x = -1 & y = 0 -> [{{x' = 1 + y, y' = -y}}@invariant({post})]x != 0")
        assert r.verdict != Verdict.PROVED, (post, r.message)
        assert "invalid" in _rules(r).get("barrier", []), (post, _rules(r))
    cond, dom = _cond("x^2 > 0", {"x": "1"})
    assert not _valid(cond, dom)
    assert "x^2 = 0 -> 2*x > 0" in printer.formula(cond)


def test_strict_atoms_never_get_higher_derivatives():
    cond, _ = _cond("x^2 > 0", {"x": "1"})
    assert not any(isinstance(n, ir.Or) for n in _walk(cond))
    closed, _ = _cond("x^2 >= 0", {"x": "1"})
    assert any(isinstance(n, ir.Or) for n in _walk(closed))


def _walk(f):
    from drillsmt.frontend.walk import nodes
    return list(nodes(f))


# ------------------------------------------------ closed atoms: p' > 0, not >= 0
def test_a_zero_derivative_on_the_boundary_is_not_enough():
    # p = -x^2 >= 0 holds only at x = 0; along x' = 1 it fails at once.
    # At p = 0, p' = -2x = 0: "p' >= 0" would hold, "p' > 0" (and every
    # higher derivative: p'' = -2) does not.
    r = _check("Real x; Real y;",
               "x = 0 & y = 0 -> [{x' = 1 + y^2, y' = -y}@invariant(-x^2 >= 0)]x = 0")
    assert r.verdict != Verdict.PROVED, r.message
    assert "invalid" in _rules(r).get("barrier", []), _rules(r)
    cond, dom = _cond("-x^2 >= 0", {"x": "1"})
    assert not _valid(cond, dom)


def test_a_closed_atom_is_proved_by_its_second_derivative():
    # x' = y, y' = 1 + x^2 from the origin: x >= 0 & y >= 0 is invariant. At
    # x = y = 0 the atom x >= 0 has x' = 0 and x'' = 1 + x^2 > 0; the atom
    # y >= 0 has y' > 0. dI (y >= 0 is not known) and dbx (no cofactor) fail.
    r = _check("Real x; Real y;",
               "x = 0 & y = 0 -> [{x' = y, y' = 1 + x^2}@invariant(x >= 0 & y >= 0)]x >= 0")
    assert r.verdict == Verdict.PROVED, r.message
    assert _rules(r).get("barrier") == ["valid"], _rules(r)
    assert "invalid" in _rules(r).get("dI", []), _rules(r)


def test_the_same_flow_from_below_is_not_proved():
    # from y = -1 the flow leaves x >= 0 at once (x' = -1 < 0)
    r = _check("Real x; Real y;",
               "x = 0 & y = -1 -> [{x' = y, y' = 1 + x^2}@invariant(x >= 0 & y >= -1)]x >= 0")
    assert r.verdict != Verdict.PROVED, r.message


# ---------------------------------------------------------- conjunctions
def test_strict_atoms_assume_the_closures_of_the_others():
    # x' = y' = -1 on the line x = y from (1, 1): x > 0 & y > 0 fails at t = 1,
    # where both reach 0 together. Assuming the other atom itself (y > 0
    # with x = 0 and x = y: impossible) would make the condition vacuous;
    # its closure y >= 0 admits x = y = 0, where x' = -1.
    r = _check("Real x; Real y;",
               "x = 1 & y = 1 -> [{x' = -1, y' = -1 & x = y}@invariant(x > 0 & y > 0)]x > 0")
    assert r.verdict != Verdict.PROVED, r.message
    assert "invalid" in _rules(r).get("barrier", []), _rules(r)
    cond, dom = _cond("x > 0 & y > 0", {"x": "-1", "y": "-1"}, "x = y")
    assert not _valid(cond, dom)
    text = printer.formula(cond)
    assert "y >= 0 & x = 0 ->" in text and "x >= 0 & y = 0 ->" in text, text


def test_a_closed_atom_needs_the_other_atoms():
    # alone, x >= 0 is no barrier of x' = y, y' = 1 + x^2 (y may be negative
    # at x = 0); with y >= 0 beside it, it is
    cond, dom = _cond("x >= 0", {"x": "y", "y": "1 + x^2"})
    assert not _valid(cond, dom)
    cond, dom = _cond("x >= 0 & y >= 0", {"x": "y", "y": "1 + x^2"})
    assert _valid(cond, dom)


def test_the_domain_is_assumed_and_needed():
    # the domain x > 0 | y >= 0 gives y >= 0 on the boundary x = 0, which
    # makes x >= 0 a barrier (x' = y, x'' = 1 + x^2 at y = 0); dI needs
    # x' = y >= 0 everywhere in the domain (false at x > 0 > y), and without
    # the domain the barrier fails too (y could be negative at x = 0)
    ok = "x = 0 & y = 0 -> [{x' = y, y' = 1 + x^2 & x > 0 | y >= 0}@invariant(x >= 0)]x >= 0"
    r = _check("Real x; Real y;", ok)
    assert r.verdict == Verdict.PROVED, r.message
    assert _rules(r).get("barrier") == ["valid"], _rules(r)
    cond, dom = _cond("x >= 0", {"x": "y", "y": "1 + x^2"}, "x > 0 | y >= 0")
    assert _valid(cond, dom) and not _valid(cond, ir.TrueF())


def test_constant_conjuncts_and_implications_are_assumed():
    # a > 0 never changes: assumed by the other atom, no condition of its own
    cond, dom = _cond("a > 0 & x >= 0", {"x": "a"})
    assert _valid(cond, dom)
    cond, dom = _cond("a > 0 -> x >= 0", {"x": "a"})
    assert _valid(cond, dom)
    # without the guard, x' = a is not positive
    cond, dom = _cond("x >= 0", {"x": "a"})
    assert not _valid(cond, dom)


def test_formulas_the_rule_does_not_cover():
    for f in ("x = 1", "x >= 0 | y >= 0", "x != 0", "a > 0", "(x >= 0 -> y >= 0)"):
        with pytest.raises(NotDifferentiable):
            _cond(f, {"x": "y", "y": "-x"})
    with pytest.raises(NotDifferentiable):          # not a rational function of x
        _cond("sin(x) >= 0", {"x": "1"})


# ------------------------------------------------------ the init premise
def test_the_formula_must_hold_at_the_start():
    # x' = 1 crosses x = 0 upwards: the barrier condition holds, but x >= 0
    # is false at x = -1
    r = _check("Real x; Real y;",
               "x = -1 & y = 0 -> [{x' = 1 + y^2, y' = -y}@invariant(x >= 0)]x >= 0")
    assert r.verdict != Verdict.PROVED, r.message
    assert _rules(r).get("dI init") == ["invalid"], _rules(r)


# ---------------------------------------------------------------- divisors
def test_a_divisor_zero_along_the_flow_is_not_proved():
    # 1/x < 0 has no boundary (1/x is never 0): the implication is vacuous,
    # but 1/x jumps from -oo to +oo where x' = 1 takes x through 0. The
    # divisor x must be non-zero throughout the domain, and it is not.
    r = _check("Real x; Real y;",
               "x = -1 & y = 0 -> [{x' = 1 + y^2, y' = -y}@invariant(1/x < 0)]x < 0")
    assert r.verdict != Verdict.PROVED, r.message
    cond, dom = _cond("1/x < 0", {"x": "1"})
    assert not _valid(cond, dom)
    # the guard stands beside the implications, not under them
    assert isinstance(cond, ir.And) and printer.formula(cond.right) == "x != 0", \
        printer.formula(cond)
    # with the domain keeping x away from 0 the vacuous boundary is fine
    assert _valid(cond, parse_formula("x < 0"))


# ---------------------------------------------------------------- the corpus
NONLINEAR = "projects-benchmarks-nonlinear.kyx"
# unproved before the rule (dI and dbx fail on a cut or the postcondition)
PROVED_BY_BARRIER = [
    "Benchmarks/Nonlinear/Arrowsmith Place Fig_3_5e page 79",
    "Benchmarks/Nonlinear/Ben Sassi Girard Sankaranarayanan 2014 Fitzhugh-Nagumo",
    "Benchmarks/Nonlinear/Hamiltonian System 1",
    "Benchmarks/Nonlinear/Strogatz Exercise 6_1_5",
    "Benchmarks/Nonlinear/Wien bridge oscillator",
    "Benchmarks/Nonlinear/Ferragut Giacomini 2010: Example 3",
]


@pytest.mark.parametrize("name", PROVED_BY_BARRIER)
def test_corpus_entries_proved_by_the_barrier_rule(corpus_dir, name):
    path = corpus_dir / NONLINEAR
    text = read_text(str(path))
    archive = parse_archive(text, NONLINEAR, recover=True)
    [entry] = [e for e in archive.in_order() if e.name == name]
    r = check_entry(NONLINEAR, text, archive, entry,
                    DEFAULT.but(timeout=5.0, search=0, bmc_depth=0, synthesis=False))
    assert r.verdict == Verdict.PROVED, r.message
    assert "valid" in _rules(r).get("barrier", []), _rules(r)


# ------------------------------------------------------ the postcondition
def test_a_postcondition_is_proved_by_the_barrier_rule_after_dI_and_dW():
    # no annotation: dI fails (x' = y < 0 at x > 0 > y), dW fails (the
    # domain allows x < 0), the barrier rule holds (y >= 0 at x = 0)
    r = _check("Real x; Real y;",
               "x = 0 & y = 0 -> [{x' = y, y' = 1 + x^2 & x > 0 | y >= 0}]x >= 0")
    assert r.verdict == Verdict.PROVED, r.message
    rules = _rules(r)
    assert rules.get("barrier") == ["valid"] and rules.get("dW") == ["invalid"], rules
    assert any("barrier proved it" in n for n in r.notes), r.notes
    # its own init: false at the start, not proved
    r = _check("Real x; Real y;",
               "x = -1 & y = 0 -> [{x' = y, y' = 1 + x^2 & x > 0 | y >= 0}]x >= 0")
    assert r.verdict != Verdict.PROVED, r.message


def test_what_dW_proves_keeps_its_obligations():
    # dI fails on the goal, dW proves it: the barrier rule is not even tried
    r = _check("Real x; Real y;",
               "x = 1 & y = 0 -> [{x' = y, y' = -x & x >= 0}]x >= 0")
    assert r.verdict == Verdict.PROVED, r.message
    assert "barrier" not in _rules(r), _rules(r)
    assert _rules(r).get("dI") == ["invalid"], _rules(r)


def test_a_capped_chain_is_a_stronger_condition(monkeypatch):
    # with no room for higher derivatives the chain ends at p' > 0: the
    # origin (x = y = 0, x' = 0) is no longer covered, never more covered
    monkeypatch.setattr(lie, "BARRIER_TERMS", 0)
    cond, dom = _cond("x >= 0 & y >= 0", {"x": "y", "y": "1 + x^2"})
    assert not any(isinstance(n, ir.Or) for n in _walk(cond))
    assert not _valid(cond, dom)
