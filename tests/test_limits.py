"""Time and resources: hard time bounds (a query past --timeout is killed,
unknown "timeout", the run goes on), memory bounds, Ctrl-C, and -j N
giving the same verdicts as -j 1."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import ENCODINGS, ROOT
from drillsmt.backends import cvc5backend, solvers, worker, z3backend
from drillsmt.frontend.parser import parse_formula

# three polynomial equations in six unknowns: nlsat does not settle it in
# seconds, and cvc5 runs far past its own tlimit-per on it
HARD = """ArchiveEntry "hard"
ProgramVariables Real a, b, c, x, y, z; End.
Problem a^2*x^4 + b*y^3 - c*x*y*z = 1 & x^3*z^2 - y^2*a = b & c^2 + a*b*z^3 = x
  -> [?true;]x*y*z*a*b*c < 7 End.
End.
"""


def run(args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "drillsmt", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, **kw)


@pytest.mark.parametrize("solver", ["z3", "cvc5"])
def test_timeout_is_a_hard_bound(tmp_path, solver):
    if solvers.missing(solver):
        pytest.skip(solvers.missing(solver))
    f = tmp_path / "hard.kyx"
    f.write_text(HARD)
    t0 = time.perf_counter()
    # (synthesis off: it would ask further queries, each under the same bound)
    p = run(["check", str(f), "--timeout", "1", "--search", "0", "--no-synthesis",
             "--solver", solver], timeout=60)
    wall = time.perf_counter() - t0
    assert p.returncode == 3, p.stdout + p.stderr
    assert "UNKNOWN" in p.stdout and "timeout" in p.stdout and "Traceback" not in p.stderr
    # 1 s limit + 1 s grace + interpreter start; in-process cvc5 ran > 30 s
    assert wall < 1 + worker.GRACE + 4, wall


def _query(h, g):
    return z3backend.Session().query([parse_formula(x) for x in h], parse_formula(g))


def test_a_stuck_query_is_killed_and_the_rest_goes_on(monkeypatch):
    """A solver that never returns (as cvc5 past its limit): its worker is
    killed at the bound and replaced; the later queries are answered."""
    real = solvers._SOLVE["z3"]

    def stuck_on_y(q, timeout_s):
        if "$y" in q.goal.smt:
            time.sleep(1000)
        return real(q, timeout_s)
    monkeypatch.setitem(solvers._SOLVE, "z3", stuck_on_y)
    pool = worker.Pool(1)          # forked now: with the stuck solver
    try:
        stuck, fine = _query([], "y = y"), _query(["x >= 1"], "x^2 >= 1")
        t0 = time.perf_counter()
        out = pool.run([("solve", "z3", fine, 0.5), ("solve", "z3", stuck, 0.5),
                        ("solve", "z3", fine, 0.5), ("contradictory", "z3", stuck, 0.5)])
        wall = time.perf_counter() - t0
    finally:
        pool.close()
    assert [getattr(r, "status", r) for r in out[:3]] == ["valid", "unknown", "valid"]
    assert out[1].reason == "timeout" and out[3][0] is False
    assert pool.stops == 1 and wall < 0.5 + worker.GRACE + 2, wall


def test_memory_bound(monkeypatch):
    """With --memory, a query that allocates past the bound loses only
    itself (unknown), the next is answered."""
    real = solvers._SOLVE["z3"]

    def hog(q, timeout_s):
        if "$y" in q.goal.smt:
            bytearray(2 * 1024 ** 3)         # 2 GB, over the 200 MB bound: MemoryError
        return real(q, timeout_s)
    monkeypatch.setitem(solvers._SOLVE, "z3", hog)
    pool = worker.Pool(1, memory_mb=200)
    try:
        out = pool.run([("solve", "z3", _query([], "y = y"), 5),
                        ("solve", "z3", _query(["x >= 1"], "x^2 >= 1"), 5)])
    finally:
        pool.close()
    assert out[0].status == "unknown" and "memory" in out[0].reason, out[0]
    assert out[1].status == "valid"


def test_memory_option_keeps_proofs():
    p = run(["check", str(ENCODINGS / "1-basic-motion.kyx"), "--memory", "500"], timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr


def _strip(doc):
    """Everything but the times: every key naming seconds, at any depth."""
    if isinstance(doc, dict):
        return {k: _strip(v) for k, v in doc.items() if "seconds" not in k}
    if isinstance(doc, list):
        return [_strip(v) for v in doc]
    return doc


@pytest.mark.slow
def test_jobs_give_the_same_verdicts_and_reports():
    files = [str(ENCODINGS / "3-friction.kyx"), str(ENCODINGS / "flawed" / "1-brake-half-B.kyx")]
    one = run(["check", *files, "--json", "-j", "1"], timeout=120)
    two = run(["check", *files, "--json", "-j", "2"], timeout=120)
    assert one.returncode == two.returncode == 1, one.stderr + two.stderr
    a, b = _strip(json.loads(one.stdout)), _strip(json.loads(two.stdout))
    assert [r["verdict"] for r in a["results"]] == ["proved", "refuted"]
    assert a == b


def _as_from_a_shell():
    """Ctrl-C as a terminal's shell leaves it to the command it starts:
    delivered, with the default action. A child inherits an ignored SIGINT
    (and a blocked one): a non-interactive shell starts its background jobs
    with SIGINT ignored, so a suite started as `bash .ci/run &` gave the
    command an ignored Ctrl-C, and it ran its 60 s query to the end."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])


@pytest.mark.skipif(bool(cvc5backend.missing()), reason="needs a slow solver: cvc5")
def test_ctrl_c_stops_cleanly_and_prints_what_was_decided(tmp_path):
    hard = tmp_path / "z-hard.kyx"
    hard.write_text(HARD)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.Popen([sys.executable, "-m", "drillsmt", "check",
                          str(ENCODINGS / "1-basic-motion.kyx"), str(hard), "--solver", "cvc5",
                          "--timeout", "60", "--search", "0"],
                         cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, preexec_fn=_as_from_a_shell)
    deadline = time.time() + 30
    out = ""
    while time.time() < deadline:         # wait until model 1 is decided
        line = p.stdout.readline()
        out += line
        if line.startswith("PROVED "):
            break
    time.sleep(1.0)                        # now inside the hard query
    p.send_signal(signal.SIGINT)
    rest, err = p.communicate(timeout=20)
    out += rest
    assert p.returncode == 130, out + err
    assert "Traceback" not in err and "interrupted: 1 entry decided" in err
    assert "total: 1 entry: 1 proved" in out


def test_portfolio_keeps_the_answers_of_the_others_when_one_overruns(monkeypatch):
    """A solver that ignores its limit holds up neither the portfolio's
    answer nor the next query (its worker retires and is replaced)."""
    def stuck(q, timeout_s):
        time.sleep(1000)
    monkeypatch.setitem(solvers._SOLVE, "cvc5", stuck)
    monkeypatch.setattr(solvers, "available", lambda: ["z3", "cvc5"])
    pool = worker.Pool(1)
    try:
        q = _query(["x >= 1"], "x^2 >= 1")
        t0 = time.perf_counter()
        out = pool.run([("solve", "portfolio", q, 0.5), ("solve", "z3", q, 0.5)])
        wall = time.perf_counter() - t0
        # the last query of a batch leaves the worker retiring: the next batch
        # goes to a fresh one
        last = pool.run([("solve", "portfolio", q, 0.5)])
        again = pool.run([("solve", "z3", q, 0.5)])
    finally:
        pool.close()
    assert out[0].status == "valid" and out[0].solver.startswith("portfolio: z3")
    assert out[1].status == "valid" and pool.stops == 0
    assert last[0].status == again[0].status == "valid"
    assert wall < 0.5 + worker.GRACE, wall
