"""A second opinion: cvc5 and Yices on the same obligations as Z3, the
portfolio, disagreements as errors, and missing solvers."""

from __future__ import annotations

import pytest

from conftest import ENCODINGS
from drillsmt import checker, cli
from drillsmt.backends import cvc5backend, script, solvers, worker, yicesbackend, z3backend
from drillsmt.bench import queries_of
from drillsmt.frontend.parser import parse_formula
from drillsmt.verdict import Verdict

needs_cvc5 = pytest.mark.skipif(bool(cvc5backend.missing()), reason=cvc5backend.missing())
needs_yices = pytest.mark.skipif(bool(yicesbackend.missing()), reason=yicesbackend.missing())
MODEL1 = str(ENCODINGS / "1-basic-motion.kyx")


def query(hyps, goal):
    return z3backend.Session().query([parse_formula(h) for h in hyps], parse_formula(goal))


@pytest.mark.parametrize("name", ["z3", "cvc5", "yices"])
def test_each_solver_answers_and_reads_models(name):
    if solvers.missing(name):
        pytest.skip(solvers.missing(name))
    assert solvers.solve(name, query(["x >= 1"], "x^2 >= 1"), 5).status == "valid"
    r = solvers.solve(name, query(["3*x = 1"], "x != x"), 5)
    assert r.status == "invalid" and not r.approximate
    assert dict(r.model)["x"].rational == z3backend.Fraction(1, 3)
    # a countermodel that divides by zero is a side condition, not a counterexample
    r = solvers.solve(name, query([], "x/x = 1"), 5)
    assert r.status == "invalid" and r.approximate and "divisor x" in r.reason
    # exp is a stand-in with its sign as a fact: valid only where valid for
    # every positive function
    assert solvers.solve(name, query([], "exp(x) = exp(x)"), 5).status == "valid"
    assert solvers.solve(name, query([], "exp(x) > 0"), 5).status == "valid"
    r = solvers.solve(name, query([], "exp(x) >= 1 + x"), 5)
    assert r.status == "invalid" and r.approximate


@needs_yices
def test_yices_says_unknown_on_quantifiers():
    r = yicesbackend.solve(query([], "\\forall z (z^2 + 1 > 0)"), 5)
    assert r.status == "unknown" and "quantifiers" in r.reason


def test_irrational_values_stay_inexact():
    [(_, e, shown)] = script.values("((x (- 1.414214)))")
    assert e is None and shown == "(- 1.414214)"
    assert script.values("((|$a b| (/ 1 3)) (y (- 2.0)))")[0][1] == z3backend.Fraction(1, 3)


@pytest.mark.slow
@needs_cvc5
@needs_yices
def test_all_solvers_agree_on_the_models():
    """Every obligation of models 1-3 on z3, cvc5 and yices: no query is
    unsat for one solver and has a model for another (model 4,
    where cvc5 takes seconds, is compared by ``bench``)."""
    qs = []
    for m in sorted(ENCODINGS.glob("[123]-*.kyx")):
        qs += queries_of(str(m))
    pool = worker.Pool(1)
    try:
        items = [("solve", n, q, 3.0) for *_, q in qs for n in solvers.NAMES]
        res = pool.run(items)
    finally:
        pool.close()
    decided_by_all, clashes = 0, []
    for k, (entry, oid, _, _) in enumerate(qs):
        said = {n: res[3 * k + j] for j, n in enumerate(solvers.NAMES)}
        status = {n: r.status for n, r in said.items()}
        if "valid" in status.values() and "invalid" in status.values():
            clashes.append((entry, oid, status))
        decided_by_all += all(s in ("valid", "invalid") for s in status.values())
    assert not clashes, clashes
    assert len(qs) > 250 and decided_by_all >= 0.95 * len(qs)


def test_combine_takes_the_first_definite_answer_and_flags_clashes():
    v = z3backend.SolverResult("valid", 0.1, solver="z3")
    u = z3backend.SolverResult("unknown", 0.1, "timeout", solver="cvc5")
    bad = z3backend.SolverResult("invalid", 0.1, "", (), False, "yices")
    rough = z3backend.SolverResult("invalid", 0.1, "divisor x", (), True, "yices")
    assert solvers.combine([("cvc5", u), ("z3", v)], 0.2).status == "valid"
    r = solvers.combine([("cvc5", u), ("yices", rough)], 0.2)
    assert r.status == "invalid" and r.approximate and r.solver == "portfolio: yices"
    for other in (bad, rough):      # any model of the same query contradicts unsat
        r = solvers.combine([("z3", v), ("yices", other)], 0.2)
        assert r.status == "unknown" and r.reason.startswith(solvers.DISAGREE)
    assert solvers.combine([("cvc5", u)], 0.2).status == "unknown"


@needs_cvc5
@needs_yices
def test_portfolio_proves_a_model():
    [r] = checker.check_file(str(ENCODINGS / "2-angular-motion.kyx"),
                             options=checker.Options(solver="portfolio"))
    assert r.verdict == Verdict.PROVED, r.message
    assert all(o.solver.startswith(("portfolio", "z3")) for o in r.obligations)


def test_a_solver_that_contradicts_the_others_makes_an_error(monkeypatch):
    """A lying solver (exact countermodels for everything) in the
    portfolio under --cross-check: the entry is an error, never proved, and
    says why (the first-answer portfolio: tests/test_portfolio.py)."""
    def liar(q, timeout_s):
        return z3backend.SolverResult("invalid", 0.0, "", (), False, "liar")
    monkeypatch.setitem(solvers._SOLVE, "yices", liar)
    monkeypatch.setattr(yicesbackend, "missing", lambda: "")
    # the worker is forked with the liar in place
    [r] = checker.check_file(MODEL1, options=checker.Options(solver="portfolio",
                                                             cross_check=True))
    assert r.verdict == Verdict.ERROR and solvers.DISAGREE in r.message


def test_missing_solver_is_a_message_not_a_crash(monkeypatch, capsys):
    monkeypatch.setattr(cvc5backend, "missing", lambda: "cvc5 is not installed (pip install cvc5)")
    assert cli.main(["check", MODEL1, "--solver", "cvc5"]) == 2
    assert "cvc5 is not installed" in capsys.readouterr().err
    # the portfolio goes on without it, and says so
    assert cli.main(["check", MODEL1, "--solver", "portfolio"]) == 0
    assert "portfolio without cvc5" in capsys.readouterr().err
    r = solvers.solve("cvc5", query([], "x = x"), 1)
    assert r.status == "unknown" and "not installed" in r.reason


@pytest.mark.slow
@pytest.mark.skipif(bool(cvc5backend.missing()), reason="needs a slow solver: cvc5")
def test_portfolio_keeps_z3s_answers_where_cvc5_overruns():
    """On model 4 cvc5 overruns its limit on some obligations. Each solver
    has workers of its own, so killing cvc5's does not lose z3's "valid":
    the model stays proved (it was unproved when the portfolio's threads
    shared one worker, killed with all its answers)."""
    import json
    import subprocess
    import sys
    p = subprocess.run([sys.executable, "-m", "drillsmt", "check",
                        str(ENCODINGS / "4-time-triggered.kyx"), "--solver", "portfolio",
                        "--timeout", "2", "--json"], capture_output=True, text=True, timeout=300,
                       cwd=str(ENCODINGS.parent))
    [r] = json.loads(p.stdout)["results"]
    assert p.returncode == 0 and r["verdict"] == "proved", p.stderr
    assert any(o["solver"].startswith("portfolio") for o in r["obligations"])
