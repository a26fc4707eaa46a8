"""What the logic hands to a solver: named first-order obligations.

An ``Obligation`` is a sequent ``hypotheses -> goal`` over the reals, named by
the rule that produced it and the branch path it lies on. ``AnyOf`` groups
alternatives (dW, else dI; or candidate loop invariants): the group holds if
every obligation of one option holds. A ``failed`` obligation records a rule
that could not even be applied (dI on a formula of the wrong shape, a loop
without invariant): it can never be valid.

These are frozen data; nothing here talks to a solver.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Tuple, Union

from ..frontend import ir


@dataclass(frozen=True)
class FlowCheck:
    """For a solved ODE on an exact path: the domain must hold on all of
    [0, duration], not only at the end, for a counterexample to be real.
    ``domain_at`` is the domain along the flow with ``time`` free."""
    duration: str
    time: str
    domain_at: ir.Formula


@dataclass(frozen=True)
class Replay:
    """How to re-run an obligation's branch with the true dynamics.

    Not part of the proof: the simulator reads it to replay a solver's model
    (``dynamics.replay``). ``decisions`` are in execution order:
    ``("choice", k)`` (the k-th alternative, 1-based, of a flattened
    choice), ``("any", x, symbol)`` (x := * took the symbol's value) and
    ``("ode", duration symbol or "", ((x, symbol at the end), ...))``.
    """
    program: ir.Program                     # the loop body (a step), or the Problem's program
    start: Tuple[Tuple[str, str], ...]      # variable -> symbol holding its value at the start
    decisions: Tuple[tuple, ...]
    invariant: Optional[ir.Formula]         # what one run must keep (the loop invariant)
    post: Optional[ir.Formula]              # the Problem's postcondition
    assumptions: Optional[ir.Formula]       # None: the start is not an initial state
    # for an obligation about a state along an ODE (dI, dW): the symbols of
    # that state; the replay also tries it as a start
    flow_state: Tuple[Tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Obligation:
    id: str
    rule: str
    branch: str
    hypotheses: Tuple[ir.Formula, ...]
    goal: Optional[ir.Formula]
    note: str = ""
    failure: str = ""                 # non-empty: the rule did not apply, never valid
    exact: bool = False               # invalid + confirmed model = a real counterexample
    flow_checks: Tuple[FlowCheck, ...] = ()
    # The first ``path`` hypotheses are the path condition shared by all the
    # obligations of one ODE on one branch (None: all of them). If those
    # alone are contradictory the branch is infeasible and the obligation
    # valid; the checker tests that once per branch.
    path: Optional[int] = None
    replay: Optional[Replay] = field(default=None, compare=False)


@dataclass(frozen=True)
class Site:
    """A point of the symbolic execution, recorded for the sanity
    diagnostics (``drillsmt.sanity``), never read by the rules.

    ``kind`` is ``"problem"`` (the start of a top-level box: ``facts`` are the
    assumptions), ``"invariant"`` (a loop step's start: the facts end with
    the invariant), ``"test"`` (``facts`` are those before the test
    ``formula``, ``at`` is the test on the current values) or ``"ode"``
    (``facts`` are those before the domain is assumed, ``ode`` the ODE,
    ``env`` the values of the variables at its start). ``path`` is the branch
    path, as in ``Obligation.branch``.
    """
    kind: str
    path: Tuple[str, ...]
    facts: Tuple[ir.Formula, ...]
    formula: Optional[ir.Formula] = None
    at: Optional[ir.Formula] = None
    ode: Optional[ir.ODE] = None
    env: Tuple[Tuple[str, ir.Term], ...] = ()


@dataclass(frozen=True)
class AnyOf:
    """Alternatives, tried in order: ``(label, goals)`` pairs."""
    label: str
    options: Tuple[Tuple[str, Tuple["Goal", ...]], ...]


Goal = Union[Obligation, AnyOf]


def flatten(goals) -> list:
    """Every obligation in a goal tree, in order."""
    out = []
    for g in goals:
        if isinstance(g, Obligation):
            out.append(g)
        else:
            for _, sub in g.options:
                out.extend(flatten(sub))
    return out
