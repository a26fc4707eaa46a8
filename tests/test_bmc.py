"""Bounded model checking (drillsmt.dynamics.bmc, the ``bmc`` command):
it finds known crossings with confirmed runs, reports none on the proved
models, keeps its exp enclosure sound, and enforces evolution domains along
whole flows, not only at their ends."""

from __future__ import annotations

import json
import subprocess
import sys
from fractions import Fraction

import pytest
from mpmath import iv

from conftest import ROOT
from drillsmt.checker import check_file, read_text
from drillsmt.dynamics import arith, bmc
from drillsmt.dynamics.simulate import problem_parts
from drillsmt.frontend import ir
from drillsmt.frontend.elaborate import elaborate
from drillsmt.frontend.parser import parse_archive
from drillsmt.verdict import Verdict

ENC = ROOT / "encodings"


def _model(path=None, text=None):
    text = text if text is not None else read_text(str(path))
    archive = parse_archive(text, str(path or "<test>"))
    return elaborate(archive.entries[0], str(path or "<test>"), text, archive.shared_definitions)


def _kyx(problem: str, definitions: str = "", variables: str = "Real x;") -> str:
    return (f"ArchiveEntry \"t\"\nDefinitions {definitions} End.\n"
            f"ProgramVariables {variables} End.\nProblem {problem} End.\nEnd.\n")


def _exact(s: str) -> Fraction:
    return Fraction(s)


def _interval(s: str):
    return iv.mpf(s.strip("[]").split(",")) if s.startswith("[") else arith.to_interval(Fraction(s))


# ------------------------------------------------------ known crossings
def test_finds_the_crossing_of_braking_at_half_B():
    m = _model(ENC / "flawed" / "1-brake-half-B.kyx")
    r = bmc.run(m, 2)
    assert r.status == bmc.FOUND and r.depth == 1
    # check the run's ends ourselves: an initial state, and pos > d exactly
    start = dict(r.start)
    assumptions, _, post = problem_parts(m.problem)
    assert arith.rformula(assumptions, start) is True
    final = {k: _exact(v) for k, v in r.final}
    assert final["pos"] > final["d"]
    assert r.violated == "pos <= d"
    assert r.steps and all(s.duration >= 0 for s in r.steps)


@pytest.mark.slow
def test_check_refutes_the_figure_5_variant_and_bmc_finds_its_run():
    # the search near the solver's models found this one only by luck; BMC
    # finds it from the assumptions, through an exponential flow. check
    # refutes by whichever comes first: an obligation's countermodel that
    # the exact re-check confirms (which one Z3 gives depends on what its
    # worker parsed before, here the earlier tests of this process), or BMC
    path = ENC / "flawed" / "4-quadratic-bound-both-signs.kyx"
    [r] = check_file(str(path))
    assert r.verdict == Verdict.REFUTED
    c = r.counterexample
    assert c.genuine and c.run is not None
    found = bmc.run(_model(path), bmc.DEFAULT_DEPTH)
    assert found.status == bmc.FOUND
    assert "interval" in found.explanation        # exp: outward-rounded intervals
    fin = {k: _interval(v) for k, v in found.final}
    assert fin["pos"].a > fin["d"].b or \
        (fin["a2"] * fin["Jr"] * fin["w"] / fin["c"]).a > (fin["d"] - fin["pos"]).b


def test_the_invalid_bouncing_ball_of_the_corpus_is_refuted_by_bmc(corpus_dir):
    # SOURCES.md: its precondition allows h = -1, and with zero iterations
    # h >= 0 fails; the replays of its failed obligations did not show that
    [r] = check_file(str(corpus_dir / "release-bouncing-ball-cex.kyx"), timeout=2)
    assert r.verdict == Verdict.REFUTED
    assert r.counterexample.obligation == "bmc"
    start = {k: v.rational for k, v in r.counterexample.state}
    assert start["h"] < 0


def test_decisions_that_do_not_fit_are_rejected_not_crashed():
    m = _model(ENC / "flawed" / "1-brake-half-B.kyx")
    r = bmc.run(m, 1)
    assumptions, program, post = problem_parts(m.problem)
    assert bmc._confirm(program, dict(r.start), r.decisions, assumptions, post, None).ok
    # the same run stopped at time 0 keeps the property: not confirmed
    short = [("ode", Fraction(0), d[2]) if d[0] == "ode" else d for d in r.decisions]
    c = bmc._confirm(program, dict(r.start), short, assumptions, post, None)
    assert not c.ok
    for bad in ([("choice", 7)] + list(r.decisions[1:]), list(r.decisions[:-1]),
                [("any", "x", 1)] + list(r.decisions)):
        c = bmc._confirm(program, dict(r.start), bad, assumptions, post, None)
        assert not c.ok and c.why


# ------------------------------------------------------ proved models
@pytest.mark.slow
@pytest.mark.parametrize("name,depth", [("1-basic-motion", 3), ("2-angular-motion", 1),
                                        ("3-friction", 1), ("4-time-triggered", 1)])
def test_no_counterexample_on_the_proved_models(name, depth):
    r = bmc.run(_model(ENC / f"{name}.kyx"), depth, timeout=2.0, seconds=5)
    assert r.status != bmc.FOUND, r.explanation
    if name == "1-basic-motion":
        assert r.status == bmc.NONE_UP_TO and "not a proof" in r.explanation


# ------------------------------------------------------ exp enclosure
@pytest.mark.parametrize("m", bmc.TAYLOR_M)
def test_exp_bounds_hold_for_exp_and_exclude_what_is_far(m):
    e, z = ir.Var("e"), ir.Var("z")
    f = bmc.exp_bounds(e, z, m)
    for zq in [Fraction(k, 4) for k in range(-40, 13)]:
        true = iv.exp(arith.to_interval(zq))
        assert arith.rformula(f, {"z": zq, "e": true}) is not False, zq
        # a value 20% off is excluded where |z| is small enough for the degree
        if abs(zq) <= 1:
            assert arith.rformula(f, {"z": zq, "e": true * iv.mpf("1.2")}) is False, zq


def test_a_candidate_the_exact_exp_disproves_is_not_reported():
    # x(1) = exp(-1) = 0.3679 >= 9/25 = 0.36: safe after one iteration. The
    # degree-3 enclosure (P_3(-1) = 1/3) admits x(1) < 0.36; the interval
    # re-check refuses that candidate and the enclosure is tightened.
    text = _kyx("x = 1 & y = 0 -> [{y := 0; {x' = -x, y' = 1 & y <= 1}}*] x >= 9/25",
                variables="Real x; Real y;")
    r = bmc.run(_model(text=text), 1)
    assert r.status != bmc.FOUND
    assert r.status == bmc.NONE_UP_TO
    assert r.per_depth[-1]["rounds"] >= 2      # a candidate was refused, then unsat


def test_the_same_model_is_refuted_where_it_is_unsafe():
    # two iterations give exp(-2) = 0.135 < 0.36: a genuine crossing
    text = _kyx("x = 1 & y = 0 -> [{y := 0; {x' = -x, y' = 1 & y <= 1}}*] x >= 9/25",
                variables="Real x; Real y;")
    r = bmc.run(_model(text=text), 3)
    assert r.status == bmc.FOUND and r.depth == 2


# ------------------------------------------------------ domains along flows
def test_domain_violated_mid_flow_gives_no_counterexample():
    # from x = 0 the flow x' = 1 must keep (x-1)^2 >= 1/4, so it stops by
    # x = 1/2; x = 2 satisfies the domain at both ends of a flow of length 2,
    # but the flow through x = 1 is no run
    text = _kyx("x = 0 -> [{{x' = 1 & (x-1)^2 >= 1/4}}*] x <= 1")
    r = bmc.run(_model(text=text), 2)
    assert r.status != bmc.FOUND
    assert r.status == bmc.NONE_UP_TO
    assert r.per_depth[1]["rounds"] >= 2       # the endpoint-only candidate was refused


def test_domain_that_holds_lets_the_crossing_through():
    text = _kyx("x = 0 -> [{{x' = 1 & (x-1)^2 >= 0}}*] x <= 1")
    r = bmc.run(_model(text=text), 2)
    assert r.status == bmc.FOUND and r.depth == 1


# ------------------------------------------------------ command line
def _cli(*args, timeout=120):
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "drillsmt", "bmc", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_cli_json_trace_and_determinism():
    f = "encodings/flawed/1-stopping-distance-precedence.kyx"
    a, b = _cli(f, "--depth", "2", "--json"), _cli(f, "--depth", "2", "--json")
    assert a.returncode == 1 and b.returncode == 1, a.stderr
    da, db = json.loads(a.stdout), json.loads(b.stdout)
    for d in (da, db):
        for r in d["results"]:
            r.pop("seconds")
            for row in r["per_depth"]:
                row.pop("seconds")
    assert da == db
    [r] = da["results"]
    assert r["status"] == "found" and r["steps"] and r["violated"]


def test_cli_reach_witness_with_the_documented_parameters(tmp_path):
    png = tmp_path / "w.png"
    p = _cli("encodings/1-basic-motion.kyx", "--depth", "4", "--params", "--initial",
             "--reach", "pos >= d - 1/10000", "--plot", str(png))
    assert p.returncode == 0, p.stdout + p.stderr
    assert "reachability witness" in p.stdout and png.stat().st_size > 1000


@pytest.mark.parametrize("args,what", [
    (("encodings/1-basic-motion.kyx", "--reach", "pos >= eps"), "unknown name eps"),
    (("encodings/1-basic-motion.kyx", "--reach", "pos >="), "expected"),
    (("no/such.kyx",), "cannot read"),
    (("encodings/1-basic-motion.kyx", "--depth", "-1"), "--depth"),
    (("encodings/1-basic-motion.kyx", "--initial"), "--initial needs --params"),
])
def test_cli_bad_input(args, what):
    p = _cli(*args)
    assert p.returncode == 2
    assert what in p.stderr and "Traceback" not in p.stderr


def test_reach_stops_a_flow_inside_it():
    # the goal lies strictly inside the flow (the domain ends at x = 10):
    # the witness stops the flow there, as any prefix of a flow is a flow
    text = _kyx("x = 0 -> [{{x' = 1 & x <= 10}}*] x <= 10")
    m = _model(text=text)
    goal = ir.And(ir.Cmp(">=", ir.Var("x"), ir.Number(Fraction(5))),
                  ir.Cmp("<=", ir.Var("x"), ir.Number(Fraction(51, 10))))
    r = bmc.run(m, 2, reach=goal)
    assert r.status == bmc.FOUND and r.depth == 1
    x = _exact(dict(r.final)["x"])
    assert 5 <= x <= Fraction(51, 10) and r.steps[0].duration == x
    # and an unreachable goal gets no witness, said as bounded
    r = bmc.run(m, 2, reach=ir.Cmp(">", ir.Var("x"), ir.Number(Fraction(10))))
    assert r.status == bmc.NONE_UP_TO and "not a proof" in r.explanation
