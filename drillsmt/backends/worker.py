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

A worker parses a batch's Z3 formulas in a few calls of Z3's parser
before its first item (``z3backend.prepare``) and says ``_READY``: the
parse is not counted against the first query. Each worker leads a
process group of its own, and a kill kills the group, so that a solver
process it started (``yices-smt2``) dies with it. ``Pool.race`` is the
first-answer portfolio: each solver on workers of its own, the first
definitive answer settles a query, and the others are told to skip it
(``_SKIP``) or are killed.

This module must never produce an answer of its own: a result is what the
solver said in the worker, or "unknown" with the reason it was stopped.
"""

from __future__ import annotations

import gc
import os
import signal
import time
from multiprocessing import connection
from typing import Dict, List, Optional

from . import solvers, z3backend
from ..results import SolverResult

GRACE = 1.0          # seconds past a query's limit before its worker is killed
# In a race, a worker still at a query another solver settled, with queries
# of its own left to settle, is restarted on those after this long (killing
# it at once would chase the fastest solver query by query, a fork each)
REDIRECT = 0.5
# In a race, the other solvers join a query once the leading one has spent
# this long on it (or answered it without settling it): see ``Pool.race``
HEAD = 0.1
_RETIRE = ("retire", None)   # a worker's last message when it must be replaced
_READY = ("ready", None)     # a worker has parsed a batch's formulas and starts its first item
_SKIP = "skip"               # ("skip", [index, ...]) to a worker: settled, do not start them
_SKIPPED = "skipped"         # a worker's answer for an item it did not start


def _own_group() -> None:
    """Make this worker the leader of a process group of its own, so that
    killing it kills the solver processes it started too (yices-smt2): a
    stopped solver leaves no orphan behind."""
    try:
        os.setpgid(0, 0)
    except OSError:
        pass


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
    ("first", solver, Query, timeout) for a first-answer portfolio (the
    result and whether it settles the query, ``solvers.definitive``),
    ("contradictory", "z3", Query, timeout) or ("satisfiable", "z3", Query,
    timeout), the sanity checks' question ("sat", "unsat" or "unknown");
    ``memory_mb`` bounds the solver processes it starts (Yices)."""
    kind, name, q, timeout = item
    try:
        if kind == "first":
            r = solvers.solve(name, q, timeout, memory_mb)
            return r, solvers.definitive(r, q)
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
    if kind == "first":
        return SolverResult("unknown", seconds, reason, solver=name), False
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
    _own_group()
    if memory_mb:
        _bound_memory(memory_mb)
    skipped: set = set()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg[0] == _SKIP:             # late: its items are answered already
            continue
        prepare, batch = msg
        if prepare:
            _prepare(batch)
            conn.send(_READY)
        for i, item in batch:
            # a first-answer portfolio tells us which items another solver
            # settled meanwhile: those are not started
            while conn.poll():
                m = conn.recv()
                if m[0] == _SKIP:
                    skipped.update(m[1])
            if i in skipped:
                skipped.discard(i)
                conn.send((i, _SKIPPED))
                continue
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
        try:                          # (also here: whichever runs first makes the group)
            os.setpgid(self.proc.pid, self.proc.pid)
        except OSError:
            pass
        self.todo: list = []          # [(index, item)] sent, not answered, in order
        self.started = 0.0            # when the worker began todo[0]

    def send(self, batch, prepare: bool = True):
        self.todo = list(batch)
        self.started = time.perf_counter()
        self.conn.send((prepare, self.todo))

    def kill(self):
        # the whole group: the worker and any solver process it started
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (OSError, AttributeError, TypeError):
            pass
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
        self.stopped = 0              # workers of a race stopped once another solver answered
        self._serial = 1 << 40        # race items' indices: never those of ``run``, never reused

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

    def run(self, items, width: Optional[int] = None) -> list:
        """``width``: use only the first that many workers (a portfolio's
        Z3 items go to Z3's, whose parsed formulas they share)."""
        out: list = [None] * len(items)
        indexed = list(enumerate(items))
        # contiguous slices: neighbouring obligations share hypotheses, which
        # a batch pickles once and a worker parses once
        n = min(width or self.jobs, self.jobs, len(indexed)) or 1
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

    def race(self, queries, names, timeout: float, head: Optional[float] = None) -> list:
        """A first-answer portfolio over the solvers ``names`` (the first of
        them leading): a query is settled by the first answer that is
        ``solvers.definitive`` (a literal unsat, or an exact countermodel
        that survives the re-check in exact arithmetic), and the solvers
        still at it are stopped.

        The leading solver gets every query at once; the others join a query
        once the leader has spent ``head`` seconds on it (default ``HEAD``)
        or answered it without settling it ("unknown", a model that is no
        counterexample). On this project's obligations the leader (Z3)
        settles almost every query in milliseconds, and solvers running
        beside it on every query would only take its processor. Each solver
        has workers of its own (``jobs`` / len(names) each). A query no
        answer settles gets ``combine`` of every solver's answer, in the
        order of ``names``; a settling "valid" while another solver's model
        is in hand is still a disagreement (``combine``).

        Workers at a query settled meanwhile are killed with their solver
        processes: at once for the leader (it has its own queries to go on
        with), after ``REDIRECT`` for the others, and at the end every
        worker still at work, so that a race leaves nothing running
        (``stopped`` counts them)."""
        n, m = len(queries), len(names)
        if n == 0:
            return []
        head = HEAD if head is None else head
        per = max(1, self.jobs // m)
        if len(self.workers) < per * m:
            self.workers += [None] * (per * m - len(self.workers))
        base = self._serial
        self._serial += n
        got: List[dict] = [{} for _ in range(n)]         # solver -> SolverResult
        out: list = [None] * n
        joined = [False] * n                             # the others were sent it
        waiting: Dict[int, List[int]] = {k: [] for k in range(per, per * m)}
        size = -(-n // per)
        busy: Dict[int, _Worker] = {}

        def item(i: int, name: str):
            return (base + i, ("first", name, queries[i], timeout))

        def join(i: int, j: int):
            """The other solvers take up query ``i`` (of the leader's slot j)."""
            if joined[i] or out[i] is not None:
                return
            joined[i] = True
            for si in range(1, m):
                waiting[si * per + j].append(i)

        def feed():
            """Idle workers of the other solvers get the queries that wait."""
            for k, todo in waiting.items():
                todo[:] = [i for i in todo if out[i] is None]
                if todo and k not in busy:
                    solvers.load(names[k // per])     # imported here, inherited by forks
                    busy[k] = self._send(k, [item(i, names[k // per]) for i in todo])
                    todo.clear()

        def settle(i: int, first: Optional[str]):
            answers = [(first, got[i][first])] if first else []
            answers += [(nm, got[i][nm]) for nm in names if nm in got[i] and nm != first]
            seconds = answers[0][1].seconds if first else max(r.seconds for _, r in answers)
            out[i] = solvers.combine(answers, seconds)
            for w in busy.values():                    # the others: do not start it
                if any(j == base + i for j, _ in w.todo):
                    try:
                        w.conn.send((_SKIP, [base + i]))
                    except OSError:
                        pass

        def answer(k: int, i: int, name: str, res, definitive: bool):
            if out[i] is not None:
                return
            got[i][name] = res
            if definitive:
                settle(i, name)
            elif len(got[i]) == m:
                settle(i, None)
            elif k < per:
                join(i, k)                             # the leader could not settle it

        def restart(k: int, w: _Worker, prepare: bool):
            """Kill ``w`` and send what it still has to settle to a fresh
            worker (``prepare`` False after a loss: the batch parse may be
            what overran)."""
            w.kill()
            self.workers[k] = None
            busy.pop(k, None)
            rest = [(j, it) for j, it in w.todo[1:] if out[j - base] is None]
            w.todo = []
            if rest:
                busy[k] = self._send(k, rest, prepare)

        def stale(k: int, w: _Worker) -> bool:
            """At a settled query, with others to settle (its own or waiting)."""
            return out[w.todo[0][0] - base] is not None and (
                any(out[j - base] is None for j, _ in w.todo[1:])
                or any(out[i] is None for i in waiting.get(k, ())))

        def wake(k: int, w: _Worker) -> float:
            if stale(k, w):
                return w.started + (0.0 if k < per else REDIRECT)
            i = w.todo[0][0] - base
            t = w.started + w.todo[0][1][3] + GRACE
            return min(t, w.started + head) if k < per and not joined[i] else t

        for j in range(per):
            part = [item(i, names[0]) for i in range(j * size, min(n, (j + 1) * size))]
            if part:
                busy[j] = self._send(j, part)
        if head <= 0:
            for i in range(n):
                join(i, min(i // size, per - 1))
        feed()
        while busy and any(r is None for r in out):
            now = time.perf_counter()
            ready = connection.wait([w.conn for w in busy.values()],
                                    max(0.0, min(wake(k, w) for k, w in busy.items()) - now))
            for k, w in list(busy.items()):
                if busy.get(k) is not w:
                    continue
                if w.conn in ready:
                    try:
                        while w.todo and w.conn.poll():
                            msg = w.conn.recv()
                            if msg == _READY:
                                w.started = time.perf_counter()
                                continue
                            j, res = msg
                            it = w.todo.pop(0)[1]
                            w.started = time.perf_counter()
                            if res != _SKIPPED:
                                answer(k, j - base, it[1], *res)
                    except (EOFError, OSError):
                        j, it = w.todo[0]
                        answer(k, j - base, it[1], _stopped(it, "solver process died", 0.0)[0],
                               False)
                        restart(k, w, prepare=False)
                        continue
                now = time.perf_counter()
                if not w.todo:
                    busy.pop(k, None)
                    if w.conn not in ready and not w.proc.is_alive():
                        self.workers[k] = None
                elif stale(k, w):
                    if now >= wake(k, w):       # at a settled query, with others to settle
                        self.stopped += 1
                        restart(k, w, prepare=True)
                elif now >= w.started + w.todo[0][1][3] + GRACE:
                    j, it = w.todo[0]
                    self.stops += 1
                    answer(k, j - base, it[1], _stopped(it, "timeout", now - w.started)[0], False)
                    restart(k, w, prepare=False)
                elif k < per and now >= w.started + head:
                    join(w.todo[0][0] - base, k)          # the leader is slow on it
            feed()
        for k, w in list(busy.items()):          # settled: stop the solvers still at it
            if w.todo:
                self.stopped += 1
                w.kill()
                self.workers[k] = None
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
