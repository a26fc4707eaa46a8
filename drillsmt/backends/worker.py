"""Solver calls under a hard time bound and an optional memory bound.

Z3's and cvc5's own time limits are soft on nonlinear queries: a query can
run far past them (cvc5 past ``tlimit-per``, nlsat inside one long
resultant). Queries therefore run in worker processes forked once, after
the solvers are loaded (a few milliseconds), and queries travel in
batches as SMT-LIB text, so that an obligation of ~1 ms costs about the
same as in-process. The parent watches each query: when one runs
``GRACE`` seconds past its limit the worker is killed (SIGKILL), the query
is ``unknown`` with reason "timeout", a fresh worker is forked and the rest
of the batch goes on. A worker that dies otherwise (memory limit, a solver
crash) loses only its current query, likewise "unknown". With
``memory_mb`` each worker's address space may grow by that much and no
more (and Z3 is told the same bound).

This module must never produce an answer of its own: a result is what the
solver said in the worker, or "unknown" with the reason it was stopped.
"""

from __future__ import annotations

import gc
import os
import signal
import time
from multiprocessing import connection
from typing import List, Optional

from . import solvers, z3backend
from ..results import SolverResult

GRACE = 1.0          # seconds past a query's limit before its worker is killed
_RETIRE = ("retire", None)   # a worker's last message when it must be replaced
_READY = ("ready", None)     # a worker has parsed a batch's formulas and starts its first item


def _vm_bytes() -> int:
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        return 0


def _bound_memory(memory_mb: int) -> None:
    import resource
    import z3
    # this process is the pool's own worker: its Z3 parameter and address
    # space are set once, at its start (Yices gets the bound per call)
    z3.set_param("memory_max_size", memory_mb)
    limit = _vm_bytes() + memory_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def run_item(item, memory_mb: int = 0):
    """Solve one item in this process: ("solve", solver, Query, timeout),
    ("contradictory", "z3", Query, timeout) or ("satisfiable", "z3", Query,
    timeout), the sanity checks' question ("sat", "unsat" or "unknown");
    ``memory_mb`` bounds the solver processes it starts (Yices)."""
    kind, name, q, timeout = item
    try:
        if kind == "contradictory":
            return z3backend.contradictory_query(q, timeout)
        if kind == "satisfiable":
            return z3backend.satisfiable_query(q, timeout)
        return solvers.solve(name, q, timeout, memory_mb)
    except MemoryError:
        return _stopped(item, "out of memory", 0.0)
    except Exception as e:       # a solver's exception is no answer
        return _stopped(item, f"{name} failed: {type(e).__name__}: {e}"[:300], 0.0)


def _stopped(item, reason: str, seconds: float):
    kind, name = item[0], item[1]
    if kind == "contradictory":
        return False, seconds
    if kind == "satisfiable":
        return "unknown"
    return SolverResult("unknown", seconds, reason, solver=name)


def _prepare(batch) -> None:
    """Parse the Z3 items' formulas in a few calls of Z3's parser, not one
    per formula (``z3backend.prepare``); the time it takes is bounded like a
    query's (the parent starts the first item's clock at ``_READY``, and
    until then counts it against the first item's limit; the rest of a
    batch whose worker was lost is sent without this step)."""
    qs = [item[2] for _, item in batch if item[1] == "z3"]
    if len(qs) > 1:
        try:
            z3backend.prepare(qs)
        except Exception:      # only a cache: each query parses its own formulas then
            pass


def _serve(conn, memory_mb: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the parent handles Ctrl-C
    if memory_mb:
        _bound_memory(memory_mb)
    while True:
        try:
            prepare, batch = conn.recv()
        except (EOFError, OSError):
            return
        if prepare:
            _prepare(batch)
            conn.send(_READY)
        for i, item in batch:
            conn.send((i, run_item(item, memory_mb)))
            if solvers.ABANDONED:
                # a solver thread is still running here: start afresh
                conn.send(_RETIRE)
                conn.close()
                os._exit(0)


class _Worker:
    def __init__(self, memory_mb: int):
        import multiprocessing
        ctx = multiprocessing.get_context("fork")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, memory_mb), daemon=True)
        # the child's garbage collector would touch (and so copy) every page
        # of the parent's objects: freeze them for the fork
        gc.freeze()
        try:
            self.proc.start()
        finally:
            gc.unfreeze()
        child.close()
        self.todo: list = []          # [(index, item)] sent, not answered, in order
        self.started = 0.0            # when the worker began todo[0]

    def send(self, batch, prepare: bool = True):
        self.todo = list(batch)
        self.started = time.perf_counter()
        self.conn.send((prepare, self.todo))

    def kill(self):
        try:
            self.proc.kill()
        except (OSError, AttributeError):
            pass
        self.proc.join(5)
        self.conn.close()


class Pool:
    """``jobs`` workers; ``run(items)`` returns one result per item, in order."""

    def __init__(self, jobs: int = 1, memory_mb: int = 0):
        self.jobs = max(1, jobs)
        self.memory_mb = memory_mb
        self.workers: List[Optional[_Worker]] = [None] * self.jobs
        self.stops = 0                # workers killed at a time limit (for tests, reports)

    def _worker(self, k: int) -> _Worker:
        w = self.workers[k]
        if w is not None and not w.proc.is_alive():    # retired after the last batch
            w.kill()
            w = None
        if w is None:
            w = self.workers[k] = _Worker(self.memory_mb)
        return w

    def _send(self, k: int, part, prepare: bool = True) -> _Worker:
        w = self._worker(k)
        try:
            w.send(part, prepare)
        except OSError:           # it left between the check and the send
            w.kill()
            self.workers[k] = None
            w = self._worker(k)
            w.send(part, prepare)
        return w

    def close(self):
        for k, w in enumerate(self.workers):
            if w is not None:
                w.kill()
                self.workers[k] = None

    def run(self, items) -> list:
        out: list = [None] * len(items)
        indexed = list(enumerate(items))
        # contiguous slices: neighbouring obligations share hypotheses, which
        # a batch pickles once and a worker parses once
        n = min(self.jobs, len(indexed)) or 1
        size = -(-len(indexed) // n)
        busy = {}
        for k in range(n):
            part = indexed[k * size:(k + 1) * size]
            if part:
                busy[k] = self._send(k, part)
        while busy:
            now = time.perf_counter()
            deadline = min(w.started + w.todo[0][1][3] + GRACE for w in busy.values())
            ready = connection.wait([w.conn for w in busy.values()], max(0.0, deadline - now))
            now = time.perf_counter()
            for k, w in list(busy.items()):
                if w.conn in ready:
                    try:
                        while w.conn.poll():
                            msg = w.conn.recv()
                            if msg == _RETIRE:
                                self._retire(k, w)
                                break
                            if msg == _READY:     # parsed: the first item starts now
                                w.started = time.perf_counter()
                                continue
                            i, res = msg
                            out[i] = res
                            w.todo.pop(0)
                            w.started = time.perf_counter()
                    except (EOFError, OSError):
                        self._lost(k, w, out, "died")
                elif now >= w.started + w.todo[0][1][3] + GRACE:
                    self.stops += 1
                    self._lost(k, w, out, "timeout")
                current = self.workers[k]
                if current is None or not current.todo:
                    del busy[k]
                else:
                    busy[k] = current
        return out

    def _retire(self, k: int, w: _Worker):
        """Worker ``w`` answered and left (a stray solver thread); the rest
        of its batch goes to a fresh worker."""
        w.kill()
        self.workers[k] = None
        rest, w.todo = w.todo, []
        if rest:
            self._send(k, rest, prepare=False)

    def _lost(self, k: int, w: _Worker, out: list, why: str):
        """Worker ``w`` was killed or died on its current query: that query
        is unknown; the rest of its batch goes to a fresh worker."""
        i, item = w.todo[0]
        seconds = time.perf_counter() - w.started
        w.kill()
        code = w.proc.exitcode
        if why == "timeout":
            reason = "timeout"
        elif self.memory_mb:
            reason = f"solver process died (exit {code}): memory limit of {self.memory_mb} MB?"
        else:
            reason = f"solver process died (exit {code})"
        out[i] = _stopped(item, reason, seconds)
        self.workers[k] = None
        rest, w.todo = w.todo[1:], []
        if rest:
            # without the batch parse: should it be what overran, the rest
            # must not lose one query after another to it
            self._send(k, rest, prepare=False)
