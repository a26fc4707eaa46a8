"""The falsification search (dynamics.search) proposes, the rigorous replay
decides: a float-only violation must never refute, a real one must."""

from fractions import Fraction
import json
import os
import subprocess
import sys

import pytest

from drillsmt import checker
from drillsmt.dynamics import replay, search
from drillsmt.frontend import ir
from drillsmt.frontend.parser import parse_formula
from drillsmt.verdict import Verdict

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIG5 = "encodings/flawed/4-quadratic-bound-both-signs.kyx"

# x reaches exactly 1/200 when v reaches 0 (x = v0^2/2 with v0 = 1/10); in
# floating point 0.1*0.1 - 0.1^2/2 rounds above 0.005, so a float run
# "violates" x <= 1/200 where the exact run does not.
BOUNDARY = """
ArchiveEntry "boundary"
ProgramVariables Real x; Real v; End.
Problem
  x = 0 & v = 1/10 -> [{ {x' = v, v' = -1 & v >= 0} }*@invariant(x <= 1/200)] x <= 1/200
End.
End.
"""


def _f(text):
    return parse_formula(text)


@pytest.mark.parametrize("text,env,expected", [
    ("x <= 3", {"x": 1.0}, 2.0),
    ("x > 3", {"x": 1.0}, -2.0),
    ("x = 3", {"x": 1.0}, -2.0),
    ("x <= 3 & x >= 0", {"x": -1.0}, -1.0),
    ("x <= 3 | x >= 5", {"x": 4.5}, -0.5),
    ("x > 0 -> x <= -3", {"x": -2.0}, 2.0),
    ("!(x <= 3)", {"x": 1.0}, -2.0),
])
def test_robustness_is_the_signed_distance_to_failure(text, env, expected):
    assert search.robustness(_f(text), env) == pytest.approx(expected)


def _cli_json(path, *extra):
    """One fresh process, as a user runs it: Z3's models can depend on what
    the same process parsed before, a new run of the command cannot."""
    out = subprocess.run([sys.executable, "-m", "drillsmt", "check", path, "--json", *extra],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert out.returncode == 1, out.stderr
    [r] = json.loads(out.stdout)["results"]
    r.pop("seconds")
    for o in r["obligations"]:
        o.pop("seconds")
    return r


@pytest.mark.slow
def test_search_finds_the_real_crossing_of_the_figure_5_variant():
    # without bounded model checking, which finds it first (tests/test_bmc.py)
    r = _cli_json(FIG5, "--bmc", "0")
    assert r["verdict"] == "refuted"
    cex = r["counterexample"]
    assert cex["genuine"] and cex["classification"] == replay.GENUINE
    assert "search" in r["message"]
    # the run starts in the assumptions (pos below d) and breaks the stopping
    # condition pos + a2*Jr*w/c <= d later on
    run = cex["trace"]
    start = run[0]["state"]
    d = start["d"]
    assert start["pos"] + start["a2"] * start["Jr"] * start["w"] / start["c"] <= d
    assert any(p["state"]["pos"] + p["state"]["a2"] * p["state"]["Jr"] * p["state"]["w"]
               / p["state"]["c"] > d for p in run)
    # the search shrinks its find towards round numbers
    assert all(len(v) <= 6 for v in cex["state"].values()), cex["state"]
    # deterministic: the same input gives the same report
    assert _cli_json(FIG5, "--bmc", "0") == r


def test_without_search_the_figure_5_variant_is_only_unproved():
    # and without bounded model checking
    [r] = checker.check_file(FIG5, options=checker.Options(timeout=10, search=0, bmc_depth=0))
    assert r.verdict is Verdict.UNPROVED


def test_a_float_only_violation_never_refutes():
    [r] = checker.check_text(BOUNDARY, search=0)
    assert r.verdict is Verdict.UNPROVED
    bad = next(o for o in r.obligations if o.status == "invalid" and o.obligation.replay)
    text = BOUNDARY
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    archive = parse_archive(text, "<b>")
    model = elaborate(archive.entries[0], "<b>", text, archive.shared_definitions)
    cand = search.falsify(bad.obligation, bad.model, model.constants, 400)
    # the search does propose the boundary run (its float trace overshoots) ...
    assert cand is not None
    values = {k: v.rational for k, v in cand}
    assert values["x_1"] == 0 and values["v_1"] == Fraction(1, 10)
    # ... and the rigorous replay does not take it for a counterexample
    rep = replay.replay(bad.obligation, cand, model.constants)
    assert rep.classification != replay.GENUINE
    [r2] = checker.check_text(BOUNDARY)
    assert r2.verdict is Verdict.UNPROVED


def test_outside_the_assumptions_no_run_scores_as_a_find():
    """However badly a run fails, a start outside the assumptions scores
    below every run from inside them."""
    [r] = checker.check_text(BOUNDARY, search=0)
    bad = next(o for o in r.obligations if o.status == "invalid" and o.obligation.replay)
    far = {"x_1": 1e6, "v_1": 1e6, "x": 0.0, "v": 0.1, "t_1": 1.0}
    assert search._score(bad.obligation, far, frozenset(), 10.0) < -search.PENALTY / 2
    inside = {"x_1": 0.0, "v_1": 0.1, "x": 0.0, "v": 0.1, "t_1": 1.0}
    assert search._score(bad.obligation, inside, frozenset(), 10.0) > -1.0


# Found in review: where the run may stop decides what is checked.
REVIEW = """
ArchiveEntry "J1"
ProgramVariables Real x, y, t, z; End.
Problem x = 0 & y = 1 & t = 0 & z = 1 -> [{x' = y, y' = -y, t' = 1}; z := x;] z < 1/2 End.
End.
ArchiveEntry "E1"
ProgramVariables Real x, y, t; End.
Problem x = 0 & y = 1 & t = 0 -> [{x' = y, y' = -y, t' = 1}; ?t >= 1;] x < 1/2 End.
End.
ArchiveEntry "F1"
ProgramVariables Real x, y; End.
Problem x = 0 & y = 1 -> [x := 1; {x' = y, y' = -y}] x >= 1 End.
End.
"""


def test_a_program_that_is_not_a_loop_cannot_stop_in_its_initial_state():
    """J1 and E1 are unsafe (x(t) = 1 - e^-t passes 1/2 before t = 1); their
    initial states also break the postcondition (z = 1, x = 0 < 1/2 holds but
    the run must go on). F1 is safe (x := 1 first, then x grows): the
    initial state x = 0 breaks x >= 1 but is no state the program stops in,
    so nothing may be said of it."""
    j1, e1, f1 = checker.check_text(REVIEW)
    assert j1.verdict is Verdict.REFUTED and e1.verdict is Verdict.REFUTED
    assert f1.verdict is not Verdict.REFUTED
    assert f1.counterexample is None or f1.counterexample.classification != replay.STEP


# The only initial state is x = 12345/7; one step from it breaks the bound.
# From a loop step's invariant state far away (x = 0) perturbation alone
# cannot hit that one value; a start from a model of the assumptions does.
NARROW = """
ArchiveEntry "narrow start"
ProgramVariables Real x; End.
Problem x = 12345/7 -> [{x := x + 1;}*] x <= 12345/7 End.
End.
"""


def _step_of(text):
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    from drillsmt.logic.obligations import flatten
    from drillsmt.logic.rules import ObligationGenerator
    archive = parse_archive(text, "<n>")
    model = elaborate(archive.entries[0], "<n>", text, archive.shared_definitions)
    obs = flatten(ObligationGenerator(model).generate())
    step = next(o for o in obs if o.rule == "loop step" and o.replay is not None
                and o.replay.assumptions is not None)
    return model, step


def test_the_search_also_starts_from_an_initial_state():
    from drillsmt.results import Value
    model, step = _step_of(NARROW)
    [(x, sym)] = step.replay.start
    far = ((sym, Value.of(Fraction(0))),)
    cand = search.falsify(step, far, model.constants, 200)
    assert cand is not None
    assert dict(cand)[sym].rational == Fraction(12345, 7)
    rep = replay.replay(step, cand, model.constants)
    assert rep.classification == replay.GENUINE and checker.witnessed(rep.witness)


def test_the_initial_start_is_only_a_proposal():
    """A safe model stays unrefuted however the search starts: every
    proposal goes through the rigorous replay."""
    safe = NARROW.replace("x := x + 1", "x := x - 1")
    model, step = _step_of(safe)
    [(x, sym)] = step.replay.start
    from drillsmt.results import Value
    cand = search.falsify(step, ((sym, Value.of(Fraction(0))),), model.constants, 200)
    assert cand is None
