"""Verdicts and result records.

``Verdict`` (from ``results``, the vocabulary module) is ordered by
precedence: when an archive's entries are summarised, the highest verdict
present decides the exit code. Results are
frozen dataclasses so that nothing downstream (reports, CLI) can change a
verdict after the checker decided it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional, Tuple

from .logic.obligations import Obligation
# the ordered verdict and the exit codes live in the vocabulary module;
# imported from here as well, as they always were
from .results import (EXIT_ERROR, EXIT_FAILED, EXIT_PROVED, EXIT_UNDECIDED,  # noqa: F401
                      Status, Value, Verdict, exit_code)


@dataclass(frozen=True, kw_only=True)
class ObligationResult:
    """One obligation's answer. Built by keyword, as ``Counterexample`` and
    ``EntryResult`` are (several fields of the same types are easy to swap)."""
    obligation: Obligation
    status: Status                    # valid | invalid | unknown | failed
    seconds: float
    reason: str = ""
    model: Tuple[Tuple[str, Value], ...] = ()
    option: str = ""                  # which alternative this obligation belonged to
    used: bool = True                 # False: an alternative that was tried and not taken
    solver: str = ""
    approximate: bool = False         # the model is no counterexample (stand-ins, x/0)

    def __post_init__(self):
        object.__setattr__(self, "status", Status(self.status))    # a plain string reads as one


@dataclass(frozen=True, kw_only=True)
class Counterexample:
    """What a failed entry shows: a state and what it means. Built by
    keyword (a dozen fields of similar types are too easy to swap)."""
    obligation: str                   # obligation id
    branch: str
    state: Tuple[Tuple[str, Value], ...]
    genuine: bool                     # confirmed run of the Problem (verdict refuted)
    explanation: str
    initial: Tuple[str, ...] = ()     # which names of ``state`` are the initial state
    durations: Tuple[str, ...] = ()   # which are the durations of solved ODEs
    # the replay with the true dynamics (dynamics.replay): its class, what it
    # says, and the run itself (a simulator Trace) for reports and plots
    classification: str = ""
    replay_explanation: str = ""
    run: Any = field(default=None, compare=False, repr=False)
    violated: str = ""
    # the violating state of a replayed run, as re-checked (exact values or
    # outward-rounded intervals, as text)
    final: Tuple[Tuple[str, str], ...] = ()


@dataclass(frozen=True)
class SanityItem:
    """One sanity check of a proved entry (``drillsmt.sanity``)."""
    check: str                        # assumptions | invariant | test | ode
    where: str                        # the branch path, as in the obligation table
    what: str                         # the formula, test or ODE in .kyx notation
    status: str                       # ok | vacuous | not shown | unknown
    explanation: str = ""


@dataclass(frozen=True)
class Sanity:
    """Is a proof vacuous? Diagnostics only: they never change a verdict.
    ``items`` lists every assumption, invariant and ODE check and every
    test that is not shown passable; ``tests``/``tests_ok`` count the tests,
    ``tests_unreached`` those no path reaches (an earlier item is the cause)."""
    items: Tuple[SanityItem, ...]
    tests: int = 0
    tests_ok: int = 0
    queries: int = 0
    seconds: float = 0.0
    tests_unreached: int = 0

    @property
    def vacuous(self) -> bool:
        return any(i.status == "vacuous" for i in self.items)


@dataclass(frozen=True, kw_only=True)
class EntryResult:
    """One entry's verdict and what it rests on (built by keyword)."""
    file: str
    entry: str
    verdict: Verdict
    seconds: float
    message: str
    obligations: Tuple[ObligationResult, ...] = ()
    counterexample: Optional[Counterexample] = None
    notes: Tuple[str, ...] = ()
    sanity: Optional[Sanity] = None   # computed for proved entries only
    # how the obligations were solved: seconds per obligation and the
    # solver's random seed (None: nothing was solved, e.g. a parse error)
    timeout: Optional[float] = None
    seed: Optional[int] = None
