"""The solver processes of one run, as a context manager.

``with SolverPool(solver, jobs, memory_mb) as pool:`` gives ``pool.solve``
(one result per query from the chosen solver or the portfolio: the first
definitive answer, or with ``cross_check`` every solver's, combined) and
``pool.run`` (raw worker items). Worker processes (``worker.Pool``) are
forked on the first query and killed when the ``with`` block ends, so a run
leaves nothing behind and two runs with different settings never share
workers. ``hard = False`` (or a platform without fork) solves in this
process, with the solvers' own soft limits only.

What it must never do: make an answer up. Every result is one solver's, or
"unknown" with the reason it was stopped (``worker``), or the portfolio's
combination of them (``solvers.combine``).
"""

from __future__ import annotations

from typing import List, Optional

from . import solvers, worker


class SolverPool:
    """Which solver answers, how many worker processes, the memory bound
    per process (MB, 0: none), whether limits are hard."""

    def __init__(self, solver: str = "z3", jobs: int = 1, memory_mb: int = 0,
                 hard: bool = True, cross_check: bool = False):
        self.solver, self.jobs, self.memory_mb, self.hard = solver, max(1, jobs), memory_mb, hard
        self.cross_check = cross_check
        self._pool: Optional[worker.Pool] = None
        self._closed = False

    @classmethod
    def of(cls, options) -> "SolverPool":
        """The pool an ``options.Options`` asks for."""
        return cls(options.solver, options.jobs, options.memory_mb, options.hard,
                   options.cross_check)

    def __enter__(self) -> "SolverPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None
        self._closed = True

    @property
    def stops(self) -> int:
        """Workers killed at a time limit so far (for tests and reports)."""
        return self._pool.stops if self._pool is not None else 0

    @property
    def stopped(self) -> int:
        """Solver workers a first-answer portfolio stopped so far."""
        return self._pool.stopped if self._pool is not None else 0

    def _workers(self) -> Optional[worker.Pool]:
        if not self.hard:
            return None
        if self._closed:
            raise RuntimeError("SolverPool used after its with-block")
        if self._pool is None:
            # a portfolio gives each solver workers of its own (items are
            # queued solver by solver): they run side by side, and one that
            # overruns its limit is killed alone, the others' answers kept
            k = len(solvers.available()) if self.solver == "portfolio" else 1
            try:
                self._pool = worker.Pool(self.jobs * max(1, k), self.memory_mb)
            except (ValueError, OSError):   # no fork on this platform: solve here
                self.hard = False
                return None
        return self._pool

    def run(self, items) -> list:
        """One result per ``worker`` item, in order (for a portfolio, on the
        workers of the leading solver: the items here are Z3's)."""
        pool = self._workers()
        if pool is None:
            return [worker.run_item(it, self.memory_mb) for it in items]
        return pool.run(items, width=self.jobs)

    def solve(self, queries, timeout: float) -> list:
        """One result per query from the configured solver. A portfolio in
        worker processes races the available solvers (``worker.Pool.race``):
        the first definitive answer settles a query and the others are
        stopped. With ``cross_check`` it asks every available solver each
        query as items of their own and waits for all, then combines the
        answers per query in the solvers' fixed order (so that the same
        input gives the same report, and every disagreement is seen)."""
        if self.solver != "portfolio" or self._workers() is None:
            return self.run([("solve", self.solver, q, timeout) for q in queries])
        names: List[str] = solvers.available()
        if not self.cross_check:
            return self._pool.race(list(queries), names, timeout)
        flat = self.run([("solve", n, q, timeout) for n in names for q in queries])
        out = []
        for i in range(len(queries)):
            got = [(n, flat[k * len(queries) + i]) for k, n in enumerate(names)]
            out.append(solvers.combine(got, max(r.seconds for _, r in got)))
        return out
