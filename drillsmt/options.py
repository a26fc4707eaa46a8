"""The options a run carries: defaults, and the frozen ``Options`` a command
builds once from its arguments and passes down to the checker and engines.

What it is for: one place where the run's settings live (CrossHair keeps its
options in one frozen object, too). ``check --timeout 5 --bmc 0`` becomes
``Options(timeout=5, bmc_depth=0)``; nothing downstream reads a module global
for a setting, so two checks with different options in one process cannot
leak into each other.

What it must never do: import an engine, a solver or anything but the
standard library. The command line builds every parser from these defaults
without loading Z3, sympy, numpy or Hypothesis.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from typing import Optional

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# the models of ``check all``: in a checkout its encodings/ (the source), in
# an installed drillsmt the copy the wheel ships as drillsmt/models (setup.py)
CHECKOUT = os.path.isfile(os.path.join(ROOT, "pyproject.toml")) \
    and os.path.isdir(os.path.join(ROOT, "encodings"))
ENCODINGS = os.path.join(ROOT, "encodings") if CHECKOUT \
    else os.path.join(os.path.dirname(os.path.abspath(__file__)), "models")

# The reader, the rules and the SMT-LIB writer recurse over the IR, and
# chains such as a 1000-conjunct assumption or 1000 statements in sequence
# nest that deep: Python's default limit (1000) is too small for them.
# Tested up to 20000 levels without exhausting the C stack.
RECURSION_LIMIT = 20_000

# check
DEFAULT_TIMEOUT = 10.0    # seconds per obligation
SEARCH_SECONDS = 20.0     # per entry: a safety cap on the search (its budget counts runs)
BMC_DEPTH = 10            # cap on the loop iterations check deepens to on entries not proved (0: no BMC)
BMC_QUERIES = 24          # per entry: Z3 queries of the iterative deepening (a counted budget)
BMC_SECONDS = 6.0         # per entry, only a safety cap
BMC_TIMEOUT = 2.0         # per query over symbolic constants (then pinned constants)
REPLAY_SECONDS = 5.0      # per replay: a safety net (sympy can take long on a hard flow)
REPLAY_BUDGET = 15.0      # per entry, likewise: normal replays take milliseconds
SYNTHESIS_TIMEOUT = 2.0   # seconds per obligation while synthesising (at most timeout)
SYNTHESIS_OBLIGATIONS = 10_000   # per entry: obligations generated (a counted budget)
SYNTHESIS_SECONDS = 60.0  # per entry, only a safety cap

# solvers (``backends.solvers`` holds the back ends behind these names)
SOLVERS = ("z3", "cvc5", "yices")
SOLVER_CHOICES = SOLVERS + ("portfolio",)

# fuzz (``dynamics.fuzz`` has the same defaults; tests/test_commands.py keeps
# them equal)
FUZZ_EXAMPLES = 200
FUZZ_LANES = 4000
FUZZ_DEPTH = 3
FUZZ_SEED = 0

# bmc (the command; ``check`` uses BMC_DEPTH above)
BMC_COMMAND_DEPTH = 5
BMC_COMMAND_TIMEOUT = 20.0

# bench
BENCH_REPEATS = 3
BENCH_TIMEOUT = 2.0
BENCH_RESULTS = os.path.join(ROOT, "benchmarks", "results")


@dataclass(frozen=True)
class Options:
    """How one ``check`` run decides its entries.

    ``timeout``: solver seconds per obligation. ``search``: cap in seconds on
    the falsification search per entry not proved (0: none). ``bmc_depth``:
    cap on the loop iterations of bounded model checking on entries not
    proved (0: none): the depth grows from 0 while ``bmc_queries`` Z3
    queries last (a counted budget), each entry capped at ``bmc_seconds``
    (a safety net) and each query at ``bmc_timeout``. ``replay_seconds`` / ``replay_budget``: per replay and
    per entry. ``explain``: replays may integrate flows numerically (for a
    report; never refutes). ``sanity``: vacuity diagnostics on proved
    entries. ``solver``: one of ``SOLVER_CHOICES``; ``cross_check``: a
    portfolio waits for every solver and makes each disagreement an error
    (False: the first definitive answer wins); ``memory_mb``: bound per
    solver process (0: none); ``jobs``: worker processes; ``hard``: time
    limits enforced by killing workers (False: solve in this process).
    ``synthesis``: on entries not proved as written, try the synthesis
    layer's proposals (each re-proved by the rules), within
    ``synthesis_timeout`` per obligation, ``synthesis_obligations`` generated
    and ``synthesis_seconds`` (a safety cap) per entry;
    ``ignore_annotations``: check as if there were no ``@invariant``
    annotations and no Tactic.
    ``traces``: simulate the float runs of counterexamples found by bounded
    model checking (``Counterexample.run``: JSON, ``-v``, reports) and of
    diamond witnesses (plots, with ``explain``); the checker's verdicts and
    messages never read them.
    ``report_dir`` / ``certificate``: where the command writes them (None:
    not written); the checker never reads them. ``deadline``: the run's
    budget (``check --max-seconds``), see ``within_budget``.
    """
    timeout: float = DEFAULT_TIMEOUT
    search: float = SEARCH_SECONDS
    bmc_depth: int = BMC_DEPTH
    bmc_queries: int = BMC_QUERIES
    bmc_seconds: float = BMC_SECONDS
    bmc_timeout: float = BMC_TIMEOUT
    replay_seconds: float = REPLAY_SECONDS
    replay_budget: float = REPLAY_BUDGET
    explain: bool = False
    sanity: bool = True
    solver: str = "z3"
    cross_check: bool = False
    memory_mb: int = 0
    jobs: int = 1
    hard: bool = True
    synthesis: bool = False
    synthesis_timeout: float = SYNTHESIS_TIMEOUT
    synthesis_seconds: float = SYNTHESIS_SECONDS
    synthesis_obligations: int = SYNTHESIS_OBLIGATIONS
    ignore_annotations: bool = False
    traces: bool = True
    report_dir: Optional[str] = None
    certificate: Optional[str] = None
    # the whole run's wall-clock budget (``--max-seconds``): a time.monotonic()
    # instant after which nothing new is solved; what is left is unknown
    # (reason: budget). 0: no budget.
    deadline: float = 0.0

    def left(self) -> Optional[float]:
        """Seconds left of the run's budget (None: no budget; 0 when spent)."""
        if not self.deadline:
            return None
        import time
        return max(0.0, self.deadline - time.monotonic())

    def within_budget(self) -> "Options":
        """A copy whose per-phase caps (timeout, search, BMC, replays,
        synthesis) end no later than the budget does."""
        left = self.left()
        if left is None:
            return self
        cap = max(left, 0.01)
        return replace(self, timeout=min(self.timeout, cap), search=min(self.search, left),
                       bmc_seconds=min(self.bmc_seconds, cap),
                       bmc_timeout=min(self.bmc_timeout, cap),
                       replay_budget=min(self.replay_budget, left),
                       synthesis_seconds=min(self.synthesis_seconds, left))

    def __post_init__(self):
        # programming errors, not user errors: the commands check their
        # arguments and print the documented messages before building this
        if not self.timeout > 0:
            raise ValueError(f"Options: timeout must be positive, not {self.timeout}")
        if self.search < 0 or self.bmc_depth < 0 or self.memory_mb < 0 or self.jobs < 1:
            raise ValueError(f"Options: search, bmc_depth, memory_mb must be 0 or more and "
                             f"jobs at least 1: {self}")
        if self.solver not in SOLVER_CHOICES:
            raise ValueError(f"Options: unknown solver {self.solver!r}")

    def but(self, **changes) -> "Options":
        """A copy with ``changes`` (``None`` values ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})


DEFAULT = Options()
