"""Which solver answers: the registry of back ends and the portfolio.

``solve(name, query, timeout)`` asks one solver (``z3``, ``cvc5``,
``yices``) or all available ones (``portfolio``) in this process. (The
checker's worker processes do not use this in-process portfolio: there each
solver gets workers of its own, so that killing one that overruns loses no
other's answer; ``worker.Pool.race`` settles each query by the first
answer that is ``definitive`` and stops the others, and with
``--cross-check`` ``combine`` joins all their answers.) The in-process
portfolio runs them side by side, one thread each (Z3 leaves Python's lock
while it searches, Yices is a child process), and waits for each up to the
time limit (plus ``_SLACK``), so that every disagreement among those that
answer is seen: one solver's "valid" proves the obligation, but "valid"
from one and a model from another is a disagreement, which the checker
turns into an error, never into "proved" (status "unknown", reason
``DISAGREE``). A solver still running then (cvc5 overruns its own limit at
times) counts as a timeout; its thread cannot be stopped, so the worker
process holding it retires after answering (``ABANDONED``).

This module must never make a status up: every status it returns is one
solver's answer, or "unknown".
"""

from __future__ import annotations

import threading
import time
from typing import Dict, List, Tuple

from ..options import SOLVER_CHOICES, SOLVERS
from . import cvc5backend, yicesbackend, z3backend
from ..results import Query, SolverResult

NAMES = SOLVERS                  # ("z3", "cvc5", "yices"), named in options
# the reason of a result on which solvers contradict each other; the checker
# makes every entry with one an error
DISAGREE = "SOLVERS DISAGREE"
CHOICES = SOLVER_CHOICES

_SOLVE = {"z3": z3backend.solve, "cvc5": cvc5backend.solve, "yices": yicesbackend.solve}


def missing(name: str) -> str:
    """Why solver ``name`` cannot run here ("" if it can)."""
    return {"z3": lambda: "", "cvc5": cvc5backend.missing, "yices": yicesbackend.missing}[name]()


def load(name: str) -> None:
    """Import solver ``name``'s library now (``missing`` only looks for
    it): a first-answer portfolio does so in the parent before it forks that
    solver's first worker, so that later workers inherit it."""
    if name == "cvc5":
        cvc5backend.version()


def available() -> List[str]:
    return [n for n in NAMES if not missing(n)]


def versions() -> Dict[str, str]:
    return {"z3": z3backend.VERSION, "cvc5": cvc5backend.version(),
            "yices": yicesbackend.version()}


def seeds() -> Dict[str, int]:
    return {"z3": z3backend.SEED, "cvc5": cvc5backend.SEED, "yices": yicesbackend.SEED}


def _call(name: str, q: Query, timeout_s: float, memory_mb: int = 0) -> SolverResult:
    # Z3 and cvc5 run in this process, whose address space the worker
    # bounds (``worker``); Yices runs as a child process of its own and is
    # given the bound per call
    if memory_mb and name == "yices":
        return _SOLVE[name](q, timeout_s, memory_mb=memory_mb)
    return _SOLVE[name](q, timeout_s)


def solve(name: str, q: Query, timeout_s: float, memory_mb: int = 0) -> SolverResult:
    """One solver's answer (``portfolio``: all available ones'); ``memory_mb``
    bounds the solver processes a back end starts (0: none)."""
    if name == "portfolio":
        return portfolio(q, timeout_s, memory_mb)
    why = missing(name)
    if why:
        return SolverResult("unknown", 0.0, f"unsupported: {why}", solver=name)
    return _call(name, q, timeout_s, memory_mb)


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


def definitive(r: SolverResult, q: Query) -> bool:
    """Does ``r`` settle query ``q`` on its own, so that a first-answer
    portfolio may stop the other solvers? Only a literal unsat ("valid"),
    or a countermodel that is exact (rational values, no stand-ins, no
    divisor zero) and survives the re-check in exact arithmetic
    (``z3backend.model_holds``). "unknown", and a model that fails the
    re-check or cannot be re-checked, settle nothing: the others go on."""
    if r.status == "valid":
        return True
    if r.status != "invalid" or r.approximate or r.reason or not r.model:
        return False
    try:
        return z3backend.model_holds(q, r.model)
    except Exception:           # z3 rejects the re-check: not re-checked, no answer
        return False


# Set when a portfolio query left a solver thread running past its limit
# (cvc5 ignores its own limit at times): the answers of the others stand,
# and the worker process that holds the stray thread retires (``worker``).
ABANDONED = False
_SLACK = 0.25       # seconds past the limit before a solver's thread is left behind


def portfolio(q: Query, timeout_s: float, memory_mb: int = 0) -> SolverResult:
    global ABANDONED
    t0 = time.perf_counter()
    names = available()
    order: List[Tuple[str, SolverResult]] = []
    lock = threading.Lock()

    def run(n):
        try:
            r = _call(n, q, timeout_s, memory_mb)
        except Exception as e:   # a crashing solver answers nothing
            r = SolverResult("unknown", 0.0, f"{n} failed: {type(e).__name__}: {e}", solver=n)
        with lock:
            order.append((n, r))
    # every solver in its own thread (Z3's context is used by its thread
    # alone), so that one that overruns its limit holds up no other
    threads = [threading.Thread(target=run, args=(n,), daemon=True) for n in names]
    for t in threads:
        t.start()
    deadline = t0 + timeout_s + _SLACK
    for t in threads:
        t.join(max(0.0, deadline - time.perf_counter()))
    with lock:
        got = list(order)
    done = {n for n, _ in got}
    late = [n for n in names if n not in done]
    if late:
        ABANDONED = True
        got += [(n, SolverResult("unknown", timeout_s, "timeout", solver=n)) for n in late]
    return combine(got, time.perf_counter() - t0)
