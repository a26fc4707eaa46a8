"""Witness runs for diamonds ``<{body}*>goal`` that take many iterations
(a proposer: untrusted).

What it is for. Bounded model checking unrolls a loop a few times; a
controller that needs thousands of control periods to reach its goal (the
drill reaching d - 0.1 mm at about 1 mm/s, 5 ms a period) is beyond it.
This proposer runs the loop forward from the start one iteration at a time:
in each iteration it takes the first decisions, in a fixed preference
order, that the rigorous executor accepts for the body (choices in the
order written; ``x := *`` the value of the parameter file's inputs scaled
by 1000, 100, 10 and 1, then a few small numbers; a flow the longest candidate duration its domain
allows: the constants and numbers its domain compares with, then 1 and
1/10), and stops as soon as the goal certainly holds. It gives up after
``STALL`` iterations in a row that do not bring the goal closer than ever
before (its robustness, the signed distance of ``dynamics.arith``, in
floats: advice only), so that a goal the run passes by or never nears
costs a few hundred iterations, not ``MAX_ITERATIONS``.

What it must never do: decide anything. Its answer is a start and the
decisions; the composite checker re-runs them with ``execute.confirm``
from the start, and only that confirmation counts.
"""

from __future__ import annotations

import itertools
import math
import time
from fractions import Fraction
from typing import Dict, Iterator, List, Optional, Tuple

from ..frontend import ir
from ..frontend.walk import conjuncts, nodes
from . import execute
from .rigorous import NotRigorous, NotSimulable, rformula, rterm

MAX_ITERATIONS = 20_000
STALL = 500             # iterations without getting closer to the goal: give up
SECONDS = 300.0
SMALL = (Fraction(1), Fraction(0), Fraction(10), Fraction(1, 10))
SCALES = (1000, 100, 10, 1)


def _distance(goal: ir.Formula, env) -> Optional[float]:
    """The goal's robustness at ``env`` in floats (None where it has none)."""
    from .arith import robustness
    try:
        r = robustness(goal, {k: float(v) for k, v in env.items()})
    except Exception:        # intervals, functions, overflow: no measure, no stop
        return None
    return r if math.isfinite(r) else None


def pinned(pin: ir.Formula) -> Optional[Dict[str, Fraction]]:
    """``x1 = c1 & x2 = c2 & ...`` as a state, or None."""
    out = {}
    for c in conjuncts(pin):
        if not (isinstance(c, ir.Cmp) and c.op == "=" and isinstance(c.left, ir.Var)):
            return None
        try:
            v = rterm(c.right, {})
        except Exception:
            return None
        if not isinstance(v, Fraction):
            return None
        out[c.left.name] = v
    return out


def _inputs(model) -> Dict[str, Fraction]:
    """The parameter file's ``x := *`` values for this model, if one fits."""
    try:
        from . import parameters
        sets = parameters.load()
        ps = parameters.for_model(model.constants, sets)
        return dict(getattr(ps, "inputs", {}) or {})
    except Exception:          # no parameters: the small numbers only
        return {}


def _durations(ode: ir.ODE, env) -> List[Fraction]:
    """Candidate durations, longest first: values the domain compares a
    variable with (a clock bound ``t <= T`` with t := 0 before), then 1, 1/10."""
    out = []
    dom = ode.domain if ode.domain is not None else ir.TrueF()
    for n in nodes(dom):
        if isinstance(n, ir.Cmp) and n.op in ("<=", "<"):
            try:
                lo, hi = rterm(n.left, env), rterm(n.right, env)
            except Exception:
                continue
            if isinstance(lo, Fraction) and isinstance(hi, Fraction) and hi > lo:
                # just short of the bound: an interval enclosure cannot
                # decide t <= T at t = T exactly
                out.append((hi - lo) * (1 - Fraction(1, 10 ** 6)))
    if not out:
        out = [Fraction(1), Fraction(1, 10)]
    return sorted(set(out), reverse=True)


def _paths(a, env, inputs) -> Iterator[List[tuple]]:
    """Decision lists for one run of ``a``, in preference order (static:
    a flow's durations are read from the state at the body's start)."""
    if isinstance(a, (ir.Assign, ir.Test)):
        yield []
    elif isinstance(a, ir.AssignAny):
        # the parameter file's input scaled down from a thousandfold: the
        # largest the body's tests allow wins, so that the run is short
        vals = ([inputs[a.var] * k for k in SCALES] if a.var in inputs else []) + list(SMALL)
        for v in dict.fromkeys(vals):
            yield [("any", a.var, v)]
    elif isinstance(a, ir.Seq):
        for p in _paths(a.first, env, inputs):
            for q in _paths(a.second, env, inputs):
                yield p + q
    elif isinstance(a, ir.Choice):
        for k, alt in enumerate(execute.alternatives(a), 1):
            for p in _paths(alt, env, inputs):
                yield [("choice", k)] + p
    elif isinstance(a, ir.ODE):
        for tau in _durations(a, env):
            yield [("ode", tau)]
    elif isinstance(a, ir.Loop):
        yield [("loop", 0)]
    else:
        return


def _clock_reset(body) -> Dict[str, Fraction]:
    """Variables set to a number before a flow (``t := 0``): the state the
    domain's bounds are read in."""
    return {n.var: n.term.value for n in nodes(body)
            if isinstance(n, ir.Assign) and isinstance(n.term, ir.Number)}


def propose(model, program, pin: ir.Formula, goal: ir.Formula,
            seconds: float = SECONDS) -> Optional[Tuple[tuple, tuple]]:
    """(start, decisions) of a run of ``program`` (a loop) from the state
    ``pin`` fixes that ends in ``goal``, or None."""
    start = pinned(pin)
    if start is None or not isinstance(program, ir.Loop):
        return None
    inputs = _inputs(model)
    deadline = time.perf_counter() + seconds
    body = program.body
    env: Dict[str, object] = dict(start)
    decisions: List[tuple] = []
    flows = any(isinstance(n, ir.ODE) for n in nodes(body))
    best, stalled = -math.inf, 0
    for n in range(MAX_ITERATIONS + 1):
        try:
            if rformula(goal, env) is True:
                return tuple(sorted(start.items())), (("loop", n),) + tuple(decisions)
        except (NotRigorous, NotSimulable, ZeroDivisionError, KeyError):
            pass
        closer = _distance(goal, env)
        if closer is None or closer > best:
            best, stalled = (best if closer is None else closer), 0
        else:
            stalled += 1
            if stalled >= STALL:
                return None
        if time.perf_counter() > deadline:
            return None
        at = {**env, **_clock_reset(body)}
        step = None
        for ds in itertools.islice(_paths(body, at, inputs), 256):
            if flows and not any(d[0] == "ode" and d[1] > 0 for d in ds):
                continue        # no time passes: no progress toward the goal
            try:
                r = execute.run(body, env, ds)
            except execute.Rejected:
                continue
            except (KeyError, TypeError):
                return None
            step = (ds, r.env)
            break
        if step is None:
            return None
        decisions += step[0]
        env = step[1]
    return None
