"""Model 5 (encodings/5-exact-drift.kyx, issue 16): the exact-drift guard.

The three entries' verdicts are in tests/test_models.py. Here: the guard is
not proved when it is weakened (so the proof rests on it), the lemma needs
its assumption w >= 0, the converse's counterexample really separates the
two checks (evaluated by hand in rationals), and entry 1 keeps model 4's
plant, assumptions, invariant and postcondition (only the check differs).
"""

from __future__ import annotations

from fractions import Fraction as F

import pytest

from conftest import ENCODINGS
from drillsmt.checker import check_text, read_text
from drillsmt.frontend import ir
from drillsmt.frontend.parser import parse_archive
from drillsmt.frontend.walk import nodes
from drillsmt.verdict import Verdict

MODEL5 = ENCODINGS / "5-exact-drift.kyx"
MODEL4 = ENCODINGS / "4-time-triggered.kyx"
GUARD = "?(a2*Jr*w/c + (a1*wob + a2*(u - friction)/c)*T <= d - pos);"


def _text():
    return read_text(str(MODEL5))


def _entries(text):
    return parse_archive(text, "<model 5>").entries


def _verdicts(text, **kw):
    return [r.verdict for r in check_text(text, "<model 5>", 10.0, **kw)]


def test_the_guard_is_written_once_per_entry_that_uses_it():
    # entries 1 and 3 use the exact-drift guard, verbatim
    assert _text().count(GUARD) == 2


@pytest.mark.parametrize("old,new", [
    # half the period only: a flow may last T
    ("*T <= d - pos); };", "*T/2 <= d - pos); };"),
    # the guard without the rotation's part of the drift (weaker while u > friction)
    ("(a1*wob + a2*(u - friction)/c)*T <= d - pos); };", "(a1*wob)*T <= d - pos); };"),
    # no guard at all
    (GUARD, "?(true);"),
])
def test_a_weakened_guard_is_not_proved(old, new):
    text = _text()
    assert text.count(old) >= 1
    # only entry 1 (the model) is changed: the first occurrence
    v = _verdicts(text.replace(old, new, 1), sanity=False)
    assert v[0] in (Verdict.REFUTED, Verdict.UNPROVED)
    assert v[1] == Verdict.PROVED          # the lemma does not use the guard as a test


@pytest.mark.slow
def test_a_wrong_drift_cut_is_not_proved():
    # a cut with the wrong rate is not a differential invariant; without
    # synthesis nothing else can prove the flow
    old = "+ (a1*wob + a2*(u - friction)/c)*t\n"
    text = _text()
    assert text.count(old) == 1
    v = _verdicts(text.replace(old, "+ (a1*wob + a2*u/c)*t\n"), synthesis=False,
                  sanity=False)
    assert v[0] != Verdict.PROVED


def test_the_lemma_needs_w_nonnegative():
    # without w >= 0 model 4's bound adds a2*w*T < 0: the lemma fails
    text = _text()
    start = text.index('ArchiveEntry "Dental drill 5 lemma')
    end = text.index('ArchiveEntry "Dental drill 5 converse')
    lemma = text[start:end]
    assert lemma.count("& w >= 0 & a2*Jr*w/c <= d - pos") == 1
    broken = text[:start] + lemma.replace("& w >= 0 & a2*Jr*w/c <= d - pos",
                                          "& a2*Jr*w/c <= d - pos") + text[end:]
    assert _verdicts(broken, sanity=False)[1] == Verdict.REFUTED


def _paper_check(v):
    r = (v["u"] - v["friction"]) / v["Jr"]
    wfin = v["w"] + r * v["T"]
    if r >= 0:
        pfin = v["pos"] + v["a1"] * v["wob"] * v["T"] + v["a2"] * (r * v["T"] ** 2 / 2
                                                                     + v["w"] * v["T"])
    else:
        pfin = v["pos"] + v["a1"] * v["wob"] * v["T"] + v["a2"] * v["w"] * v["T"]
    return (v["wob"] == 0 and v["u"] == 0) or v["a2"] * v["Jr"] * wfin / v["c"] <= v["d"] - pfin


def _exact_guard(v):
    return (v["a2"] * v["Jr"] * v["w"] / v["c"]
            + (v["a1"] * v["wob"] + v["a2"] * (v["u"] - v["friction"]) / v["c"]) * v["T"]
            <= v["d"] - v["pos"])


def test_the_converse_counterexample_separates_the_checks():
    [_, _, r] = check_text(_text(), "<model 5>", 10.0, sanity=False)
    assert r.verdict == Verdict.REFUTED
    ce = r.counterexample
    assert ce is not None and ce.genuine
    state = {k: F(getattr(v, "rational", v)) for k, v in ce.state}
    # the decisions of the run: wob_1, u_1 (the values chosen at := *)
    v = dict(state)
    v["wob"], v["u"] = state.get("wob_1", state.get("wob")), state.get("u_1", state.get("u"))
    # the controller's friction, as frictionCase sets it
    kinetic = v["w"] > 0 or v["u"] > v["sfriction"] * v["wob"] * v["rob"]
    v["friction"] = v["kfriction"] * v["wob"] * v["rob"] if kinetic else v["u"]
    assert v["w"] >= 0 and v["a2"] * v["Jr"] * v["w"] / v["c"] <= v["d"] - v["pos"]
    assert _exact_guard(v) and not _paper_check(v)


def test_entry_1_is_model_4_but_for_the_check():
    from drillsmt.frontend.elaborate import elaborate
    t4, t5 = read_text(str(MODEL4)), _text()
    m4 = elaborate(_entries(t4)[0], str(MODEL4), t4)
    m5 = elaborate(_entries(t5)[0], str(MODEL5), t5)
    odes4 = [n for n in nodes(m4.problem) if isinstance(n, ir.ODE)]
    odes5 = [n for n in nodes(m5.problem) if isinstance(n, ir.ODE)]
    assert len(odes4) == len(odes5) == 1
    assert odes4[0].eqs == odes5[0].eqs and odes4[0].domain == odes5[0].domain
    assert m4.problem.left == m5.problem.left               # assumptions
    assert m4.problem.right.body == m5.problem.right.body   # postcondition
    assert m4.problem.right.program.invariants == m5.problem.right.program.invariants


NECESSITY = """ArchiveEntry "necessity"
Definitions
  Real a1; Real a2; Real c; Real Jr; Real d; Real T;
End.
ProgramVariables
  Real pos; Real w; Real wob; Real u; Real friction; Real t;
End.
Problem
  a1 > 0 & a2 > 0 & c > 0 & Jr > 0 & T > 0 & w >= 0
  & a2*Jr*w/c + (a1*wob + a2*(u - friction)/c)*T > d - pos
  ->
  [ t := 0;
    {pos' = a1*wob + a2*w, w' = (1/Jr)*(-c*w + u - friction), t' = 1 & w >= 0 & t <= T & t >= 0}
    @invariant(pos + a2*Jr*w/c = old(pos) + a2*Jr*old(w)/c + (a1*wob + a2*(u - friction)/c)*t)
  ] (t = END -> a2*Jr*w/c > d - pos)
End.
End.
"""


def test_the_guard_is_necessary_for_a_flow_that_lasts_the_period():
    # exactness: when the guard fails, every flow that reaches t = T (w >= 0
    # all along) ends with a negative margin; a flow stopped earlier by
    # w = 0 need not (t = T/2 is not proved)
    [r] = check_text(NECESSITY.replace("END", "T"), "<necessity>", 10.0, sanity=False)
    assert r.verdict == Verdict.PROVED, r.message
    [r] = check_text(NECESSITY.replace("END", "T/2"), "<necessity>", 10.0, sanity=False)
    assert r.verdict != Verdict.PROVED
