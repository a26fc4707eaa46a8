"""The first-answer portfolio (``--solver portfolio``, issue 14 item 7) and
``--cross-check``: the first definitive answer settles a query and the
other solvers are stopped, leaving no process behind; "proved" never comes
from a solver's sat or unknown; a model settles only if it survives the
exact re-check; under --cross-check every disagreement is an error."""

from __future__ import annotations

import os
import subprocess
import time
from fractions import Fraction

import pytest

from conftest import ENCODINGS
from drillsmt import checker
from drillsmt.backends import solvers, worker, yicesbackend, z3backend
from drillsmt.backends.pool import SolverPool
from drillsmt.frontend.parser import parse_formula
from drillsmt.results import SolverResult, Value
from drillsmt.verdict import Verdict

MODEL1 = str(ENCODINGS / "1-basic-motion.kyx")


def query(hyps, goal):
    return z3backend.Session().query([parse_formula(h) for h in hyps], parse_formula(goal))


def fake(status, model=(), reason="", approximate=False, delay=0.0, name="fake"):
    def solve(q, timeout_s, memory_mb=0):
        time.sleep(delay)
        return SolverResult(status, delay, reason, tuple(model), approximate, name)
    return solve


@pytest.fixture
def three(monkeypatch):
    """Three solvers by the names the registry knows, each replaceable."""
    monkeypatch.setattr(solvers, "available", lambda: ["z3", "cvc5", "yices"])
    return lambda name, fn: monkeypatch.setitem(solvers._SOLVE, name, fn)


def race(queries, head=None, jobs=3):
    pool = worker.Pool(jobs)          # forked now: with the solvers as patched
    try:
        return pool.race(queries, solvers.available(), 5.0, head), pool
    finally:
        pool.close()


def test_definitive_means_unsat_or_a_model_that_survives_the_recheck():
    q = query(["x >= 1"], "x^2 >= 2")
    one = (("x", Value.of(Fraction(1))),)
    two = (("x", Value.of(Fraction(2))),)
    assert solvers.definitive(SolverResult("valid", 0.0), q)
    assert solvers.definitive(SolverResult("invalid", 0.0, "", one), q)
    assert not solvers.definitive(SolverResult("invalid", 0.0, "", two), q)   # no countermodel
    assert not solvers.definitive(SolverResult("invalid", 0.0, "", one, True), q)  # stand-ins
    assert not solvers.definitive(SolverResult("invalid", 0.0, "", ()), q)
    assert not solvers.definitive(SolverResult("unknown", 0.0, "timeout"), q)
    irrational = (("x", Value("(root-obj (+ (^ x 2) (- 2)) 2)", "~1.41", None)),)
    assert not solvers.definitive(SolverResult("invalid", 0.0, "", irrational), q)


def test_first_answer_never_proves_from_sat_or_unknown(three):
    """No solver says unsat: whatever they say fast or slow, in whatever
    order, the answer is no "valid"."""
    wrong = (("x", Value.of(Fraction(5))),)           # x^2 >= 2 holds there: no countermodel
    three("z3", fake("unknown", reason="incomplete"))
    three("cvc5", fake("invalid", wrong, delay=0.05))
    three("yices", fake("unknown", reason="timeout", delay=0.1))
    q = query(["x >= 1"], "x^2 >= 2")
    for head in (0.0, 0.1):
        [r], _ = race([q], head)
        assert r.status != "valid", r
        assert r.status == "invalid"        # cvc5's model, not settled but the only one
    # and an entry on such answers is not proved
    three("cvc5", fake("unknown", reason="incomplete"))
    [e] = checker.check_file(MODEL1, options=checker.Options(solver="portfolio", search=0,
                                                             bmc_depth=0))
    assert e.verdict != Verdict.PROVED and all(o.status != "valid" for o in e.obligations
                                               if not o.reason.startswith("infeasible"))


def test_the_first_definitive_answer_wins_and_the_others_are_not_waited_for(three):
    three("z3", fake("valid", delay=3.0))
    three("cvc5", fake("valid", delay=0.05))
    three("yices", fake("unknown", reason="timeout", delay=3.0))
    t0 = time.perf_counter()
    [r], pool = race([query(["x >= 1"], "x^2 >= 1")], head=0.1)
    assert r.status == "valid" and r.solver == "portfolio: fake"
    assert time.perf_counter() - t0 < 2.0 and pool.stopped == 2


def test_a_model_that_fails_the_recheck_settles_nothing(three):
    """A lying solver's fast, exact-looking model does not beat a slower
    unsat: the unsat arrives with the model in hand, a disagreement."""
    wrong = (("x", Value.of(Fraction(5))),)
    three("z3", fake("valid", delay=0.3))
    three("cvc5", fake("invalid", wrong))
    three("yices", fake("unknown", reason="incomplete"))
    [r], _ = race([query(["x >= 1"], "x^2 >= 1")], head=0.0)
    assert r.status == "unknown" and r.reason.startswith(solvers.DISAGREE), r


def test_a_stopped_solver_leaves_no_orphan_process(three, tmp_path):
    """A solver at work in a child process of its own (as yices-smt2 is)
    when another settles the query: its worker and the child are killed."""
    marker = tmp_path / "started"
    secs = "987.25"                  # a unique command line to look for

    def child_solver(q, timeout_s, memory_mb=0):
        p = subprocess.Popen(["sleep", secs])
        marker.write_text(str(p.pid))
        p.wait()
        return SolverResult("unknown", 0.0, "timeout", solver="child")
    three("z3", fake("valid", delay=0.6))
    three("cvc5", child_solver)
    three("yices", fake("unknown", reason="incomplete"))
    [r], pool = race([query(["x >= 1"], "x^2 >= 1")], head=0.05)
    assert r.status == "valid" and marker.exists()
    pid = int(marker.read_text())
    deadline = time.time() + 5
    while time.time() < deadline and _running(pid):
        time.sleep(0.05)
    assert not _running(pid), "the stopped solver's child process is still running"
    assert all(w is None for w in pool.workers)


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"     # a zombie is dead
    except OSError:
        return False


def test_race_gives_z3s_answers_on_real_obligations():
    from drillsmt.bench import queries_of
    qs = [q for *_, q in queries_of(MODEL1)][:40]
    pool = worker.Pool(1)
    try:
        alone = pool.run([("solve", "z3", q, 10.0) for q in qs])
    finally:
        pool.close()
    got, _ = race(qs, head=0.0)
    assert [r.status for r in got] == [r.status for r in alone]


def test_cross_check_makes_a_disagreement_an_error(monkeypatch):
    """A lying solver (exact countermodels for everything) in the portfolio
    under --cross-check: the entry is an error, never proved, and says why."""
    def liar(q, timeout_s, memory_mb=0):
        return SolverResult("invalid", 0.0, "", (), False, "liar")
    monkeypatch.setitem(solvers._SOLVE, "yices", liar)
    monkeypatch.setattr(yicesbackend, "missing", lambda: "")
    [r] = checker.check_file(MODEL1, options=checker.Options(solver="portfolio",
                                                             cross_check=True))
    assert r.verdict == Verdict.ERROR and solvers.DISAGREE in r.message


def test_cross_check_waits_for_every_solver(three):
    three("z3", fake("valid"))
    three("cvc5", fake("valid", delay=0.5))
    three("yices", fake("valid", delay=0.5))
    with SolverPool("portfolio", jobs=1, cross_check=True) as pool:
        t0 = time.perf_counter()
        [r] = pool.solve([query(["x >= 1"], "x^2 >= 1")], 5.0)
        assert time.perf_counter() - t0 >= 0.5 and pool.stopped == 0
    assert r.status == "valid"


def test_cross_check_needs_the_portfolio(capsys):
    from drillsmt import cli
    with pytest.raises(SystemExit) as e:
        cli.main(["check", MODEL1, "--cross-check"])
    assert e.value.code == 2 and "--cross-check needs --solver portfolio" in \
        capsys.readouterr().err


def test_a_stuck_leader_is_relieved_and_goes_on_with_its_other_queries(three):
    """Z3 stuck on one query (as a solver past its own limit): the others
    join it after the head start and settle it; Z3's worker is replaced and
    answers its remaining queries."""
    real = solvers._SOLVE["z3"]

    def stuck_on_y(q, timeout_s, memory_mb=0):
        if "$y" in q.goal.smt:
            time.sleep(1000)
        return real(q, timeout_s)
    three("z3", stuck_on_y)
    three("cvc5", fake("valid", delay=0.05))
    three("yices", fake("unknown", reason="incomplete"))
    fine, stuck = query(["x >= 1"], "x^2 >= 1"), query([], "y^2 >= 0")
    t0 = time.perf_counter()
    out, pool = race([stuck, fine, fine], head=0.1)
    assert [r.status for r in out] == ["valid"] * 3
    assert out[0].solver == "portfolio: fake" and out[1].solver.startswith("portfolio: z3")
    assert time.perf_counter() - t0 < 3 and pool.stops == 0


def test_every_solver_stuck_is_unknown_timeout_within_the_bound(three):
    def stuck(q, timeout_s, memory_mb=0):
        time.sleep(1000)
    for name in ("z3", "cvc5", "yices"):
        three(name, stuck)
    pool = worker.Pool(3)
    try:
        t0 = time.perf_counter()
        [r] = pool.race([query(["x >= 1"], "x^2 >= 1")], solvers.available(), 0.3, 0.05)
        wall = time.perf_counter() - t0
    finally:
        pool.close()
    assert r.status == "unknown" and r.reason == "timeout", r
    assert pool.stops == 3 and wall < 0.3 + worker.GRACE + 1.5, wall
