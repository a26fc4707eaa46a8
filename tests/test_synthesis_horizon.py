"""Interval boxes over a bounded time horizon (``synthesis.horizon``): the
precondition's intervals are read exactly, a short-horizon reachability
problem is proved with the box the proposer finds, a false one is not, a
wrong box forced on the checker never yields ``proved``, monotone
variables get their exact cuts in dependency order, and the proposals are
the same on every run.
"""

from __future__ import annotations

from fractions import Fraction

from conftest import problem
from drillsmt.checker import check_text
from drillsmt.frontend import ir, printer
from drillsmt.frontend.parser import parse_formula, parse_program
from drillsmt.synthesis import horizon, odecuts
from drillsmt.verdict import Verdict

PRE = "t = 0 & -1 <= r & r <= 1 & x = 1.4 + 0.1*r & y = 2.4"
ODE = "{x' = y, y' = (1 - x^2)*y - x, t' = 1 & t <= 0.1}"
VARS = "Real x; Real y; Real t;"


def _one(text):
    [r] = check_text(text, "<test>", 5.0, bmc=False, search=0, synthesis=True)
    return r


def _ode(text=ODE) -> ir.ODE:
    return parse_program(text)


def _pre(text=PRE):
    return [parse_formula(text)]


def test_the_precondition_box_is_exact_and_follows_implications():
    box = horizon.precondition_box(_pre(
        "m = 1250 & a = 2027.5/m & c = max(a - 1, 1500/m) & (c <= 3 -> k = 2) & "
        "(c > 3 -> k = 7) & -1 <= r & r <= 1 & x = 0.15*r + 1.4 & z <= 3"))
    assert box["a"] == (Fraction(811, 500),) * 2
    assert box["c"] == (Fraction(6, 5),) * 2           # 1500/1250 > 1.622 - 1
    assert box["k"] == (Fraction(2),) * 2              # only the first antecedent holds
    assert box["x"] == (Fraction(5, 4), Fraction(31, 20))
    assert "z" not in box                               # one end only


def test_a_short_horizon_is_proved_with_the_box():
    r = _one(problem(VARS, f"{PRE} -> [{ODE}]y < 2.45", "Real r;"))
    assert r.verdict == Verdict.PROVED, r.message
    assert any("interval boxes over the time horizon" in n for n in r.notes), r.notes


def test_a_false_post_over_the_horizon_is_not_proved():
    # y falls by about 0.37 in 0.1 time units: y > 2.2 fails at the end
    r = _one(problem(VARS, f"{PRE} -> [{ODE}]y > 2.2", "Real r;"))
    assert r.verdict != Verdict.PROVED


def test_a_wrong_box_forced_on_the_checker_never_proves(monkeypatch):
    # the box claims y falls at most 0.05 per time unit: it would prove the
    # false y > 2.2 if the rules took it on trust
    wrong = parse_formula("y > 2.399 - 0.05*(t - old(t)) & y < 2.401")
    monkeypatch.setattr(horizon, "cuts", lambda *a, **k: [wrong])
    r = _one(problem(VARS, f"{PRE} -> [{ODE}]y > 2.2", "Real r;"))
    assert r.verdict != Verdict.PROVED


def test_no_horizon_or_no_bounded_start_gives_no_box():
    assert horizon.cuts(_ode("{x' = y, y' = -x, t' = 1}"), "t", _pre()) == []
    assert horizon.cuts(_ode(), "t", _pre("t = 0 & x = 1.4")) == []   # y unbounded: none bounded reads it
    # a flow that leaves every box over the horizon (x' = x^2 from 10 blows up at t = 0.1)
    assert horizon.cuts(_ode("{x' = x^2, t' = 1 & t <= 1}"), "t", _pre("t = 0 & x = 10")) == []


def test_monotone_variables_get_exact_cuts_in_dependency_order():
    ode = _ode("{v' = a - 1, a' = a^2/10, t' = 1 & t <= 0.1}")
    cs = [printer.formula(c) for c in horizon.cuts(ode, "t", _pre("v = -5 & a = 1 & t = 0"))]
    assert cs[:2] == ["a >= old(a)", "v >= old(v)"], cs
    # v >= -5 needs the exact v >= old(v): a strict box atom allows v < -5
    r = _one(problem("Real v; Real a; Real t;",
                     "v = -5 & a = 1 & t = 0 -> [{v' = a - 1, a' = a^2/10, t' = 1 & t <= 0.1}]"
                     "v^2 <= 25"))
    assert r.verdict == Verdict.PROVED, r.message


def test_the_proposals_are_the_same_on_every_run():
    one = [printer.formula(c) for c in horizon.cuts(_ode(), "t", _pre())]
    two = [printer.formula(c) for c in horizon.cuts(_ode(), "t", _pre())]
    assert one == two and one
    ctx = odecuts.Context(barrier=(_pre(), parse_formula("y < 2.45")))
    tiers = odecuts.propose(_ode(), "t", ctx)
    assert any(printer.formula(c) == one[-1] for t in tiers for c in t)
