"""The vocabulary of results, shared by every layer: verdicts, statuses,
classifications, model values, solver results and queries.

What it is for: one set of words for what the checker, the back ends, the
dynamics and the reports say about an obligation or an entry (pySMT keeps one
vocabulary for every solver in the same way). The back ends all speak it, so
none of them imports another for its types.

Statuses and classifications are ``str`` enums: each member equals, prints
and serialises to JSON as the very string it stood for before (``"valid"``,
``"genuine counterexample"``), so that output stays byte-identical and code
that compares with strings keeps working.

What it must never do: import anything of drillsmt or beyond the standard
library, or decide anything. Result records are frozen: nothing downstream
can change a verdict after the checker decided it.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from fractions import Fraction
from typing import Optional, Tuple


BUDGET = "budget"     # the reason given for what --max-seconds left undecided


class Verdict(enum.IntEnum):
    """An entry's verdict, ordered by precedence: when an archive's entries
    are summarised, the highest verdict present decides the exit code."""
    PROVED = 0       # every obligation valid
    UNKNOWN = 1      # a solver could not decide (timeout, incomplete)
    UNPROVED = 2     # an obligation is invalid or a rule did not apply; no real run found
    REFUTED = 3      # a real counterexample to the Problem, confirmed exactly
    UNSUPPORTED = 4  # a construct outside the fragment
    ERROR = 5        # the entry or file could not be read

    def __str__(self) -> str:
        return self.name.lower()


# Exit codes (documented in the README).
EXIT_PROVED, EXIT_FAILED, EXIT_ERROR, EXIT_UNDECIDED = 0, 1, 2, 3
EXIT_INTERRUPTED = 130           # Ctrl-C, as shells report SIGINT


def exit_code(verdicts) -> int:
    vs = set(verdicts)
    if Verdict.ERROR in vs:
        return EXIT_ERROR
    if Verdict.REFUTED in vs or Verdict.UNPROVED in vs:
        return EXIT_FAILED
    if Verdict.UNKNOWN in vs or Verdict.UNSUPPORTED in vs:
        return EXIT_UNDECIDED
    return EXIT_PROVED


class _Word(str, enum.Enum):
    """A word of the vocabulary: equal to, printed as and serialised as its
    string (``"valid"``), whatever the Python version's enum formatting."""

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    def __repr__(self) -> str:
        return f"{type(self).__name__}.{self.name}"


class Status(_Word):
    """What a solver (or a rule) said about one obligation."""
    VALID = "valid"          # unsat of hypotheses & !goal (every divisor non-zero)
    INVALID = "invalid"      # a model of hypotheses & !goal
    UNKNOWN = "unknown"      # timeout, incomplete, unsupported, stopped
    FAILED = "failed"        # the rule did not apply (no formula to solve)


class Classification(_Word):
    """What the replay of an invalid obligation's model with the true
    dynamics found (``dynamics.replay``)."""
    GENUINE = "genuine counterexample"      # a real run from an initial state breaks the Problem
    STEP = "genuine step violation"         # a real step from an invariant state breaks it
    WEAK = "weak proof"                     # the run is fine: the proof was too weak
    NONE = "not replayed"                   # no replay (budget, no model, not simulable)


class BmcStatus(_Word):
    """The outcome of bounded model checking (``dynamics.bmc``)."""
    FOUND = "found"                  # a run confirmed rigorously
    NONE_UP_TO = "none"              # no run up to the depth (a bounded search, no proof)
    INCONCLUSIVE = "inconclusive"    # some depth not settled, or outside what BMC unrolls


class SanityStatus(_Word):
    """One vacuity check of a proved entry (``drillsmt.sanity``)."""
    OK = "ok"
    VACUOUS = "vacuous"
    NOT_SHOWN = "not shown"
    UNKNOWN = "unknown"


def decimal(q: Fraction, digits: int = 12) -> str:
    """A rational for people: the integer, or ``digits`` significant digits."""
    if q.denominator == 1:
        return str(q.numerator)
    return f"{float(q):.{digits}g}"


@dataclass(frozen=True)
class Value:
    """A model value: exact (``p/q``, or Z3's root object for an algebraic
    number) and a decimal for people; ``rational`` is None when irrational."""
    exact: str
    decimal: str
    rational: Optional[Fraction]

    @classmethod
    def of(cls, q: Fraction) -> "Value":
        """The value of a rational."""
        return cls(str(q), decimal(q), q)


@dataclass(frozen=True)
class SolverResult:
    """One solver's answer to one query. ``status`` is a ``Status`` (a plain
    string given is read as one)."""
    status: Status
    seconds: float
    reason: str = ""                   # why unknown, or which divisor may be zero
    model: Tuple[Tuple[str, Value], ...] = ()
    approximate: bool = False          # the model is no counterexample (stand-ins, /0)
    solver: str = "z3"

    def __post_init__(self):
        object.__setattr__(self, "status", Status(self.status))


@dataclass(frozen=True)
class Query:
    """One validity question as SMT-LIB pieces (``backends.smtlib.Text``
    for each hypothesis and the goal): picklable, so that it can be solved
    in another process."""
    hypotheses: Tuple[object, ...]
    goal: object
