"""Which solver answers: the registry of back ends and the portfolio.

``solve(name, query, timeout)`` asks one solver (``z3``, ``cvc5``,
``yices``) or all available ones (``portfolio``) in this process. The
portfolio runs them side by side (threads; Z3 and cvc5 leave Python's lock
while they search, Yices is a child process) and waits for all of them,
each within the time limit, so that every disagreement is seen: one
solver's "valid" proves the obligation, but "valid" from one and "invalid"
from another is a ``disagreement`` result, which the checker turns into
an error, never into "proved" (status "unknown", reason ``DISAGREE``).

This module must never make a status up: every status it returns is one
solver's answer, or "unknown".
"""

from __future__ import annotations

import threading
import time
from typing import Dict, List, Tuple

from . import cvc5backend, yicesbackend, z3backend
from .z3backend import Query, SolverResult

NAMES = ("z3", "cvc5", "yices")
# the reason of a result on which solvers contradict each other; the checker
# makes every entry with one an error
DISAGREE = "SOLVERS DISAGREE"
CHOICES = NAMES + ("portfolio",)

_SOLVE = {"z3": z3backend.solve, "cvc5": cvc5backend.solve, "yices": yicesbackend.solve}


def missing(name: str) -> str:
    """Why solver ``name`` cannot run here ("" if it can)."""
    return {"z3": lambda: "", "cvc5": cvc5backend.missing, "yices": yicesbackend.missing}[name]()


def available() -> List[str]:
    return [n for n in NAMES if not missing(n)]


def versions() -> Dict[str, str]:
    return {"z3": z3backend.VERSION, "cvc5": cvc5backend.version(),
            "yices": yicesbackend.version()}


def seeds() -> Dict[str, int]:
    return {"z3": z3backend.SEED, "cvc5": cvc5backend.SEED, "yices": yicesbackend.SEED}


def solve(name: str, q: Query, timeout_s: float) -> SolverResult:
    if name == "portfolio":
        return portfolio(q, timeout_s)
    why = missing(name)
    if why:
        return SolverResult("unknown", 0.0, f"unsupported: {why}", solver=name)
    return _SOLVE[name](q, timeout_s)


def combine(answers: List[Tuple[str, SolverResult]], seconds: float) -> SolverResult:
    """One result from several solvers' answers, in the order they came.
    The first definite answer counts; a valid/invalid clash is reported."""
    valid = [n for n, r in answers if r.status == "valid"]
    # every solver got the same SMT-LIB query: unsat from one and a model
    # from another (even one that divides by zero or uses stand-ins: it is
    # still a model of that query) means one of them is wrong
    if valid and any(r.status == "invalid" for _, r in answers):
        said = ", ".join(f"{n} {r.status}" for n, r in answers)
        return SolverResult("unknown", seconds, f"{DISAGREE}: {said}", solver="portfolio")
    for n, r in answers:
        if r.status in ("valid", "invalid"):
            return SolverResult(r.status, seconds, r.reason, r.model, r.approximate,
                                f"portfolio: {r.solver}")
    reasons = "; ".join(f"{n}: {r.reason}" for n, r in answers)
    timeout = any(r.reason == "timeout" or "canceled" in r.reason for _, r in answers)
    return SolverResult("unknown", seconds, "timeout" if timeout else reasons,
                        solver="portfolio")


def portfolio(q: Query, timeout_s: float) -> SolverResult:
    t0 = time.perf_counter()
    names = available()
    order: List[Tuple[str, SolverResult]] = []
    lock = threading.Lock()

    def run(n):
        try:
            r = _SOLVE[n](q, timeout_s)
        except Exception as e:   # a crashing solver answers nothing
            r = SolverResult("unknown", 0.0, f"{n} failed: {type(e).__name__}: {e}", solver=n)
        with lock:
            order.append((n, r))
    threads = [threading.Thread(target=run, args=(n,), daemon=True) for n in names[1:]]
    for t in threads:
        t.start()
    run(names[0])          # z3 in this thread: its context is not shared
    for t in threads:
        t.join()
    return combine(order, time.perf_counter() - t0)
