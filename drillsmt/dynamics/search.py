"""Falsification: search near a solver's model for a real run that fails.

A solver's model of a failed obligation is one point where the rule's
premise fails; with cuts and invariants in the proof it is often not on a
true run, and its replay keeps the property. A real counterexample may
still lie close by: the same branch, other constants, another start state,
other values for ``:= *``. This module looks for one by optimisation, as
falsifiers of hybrid systems do (robustness-guided search): it maximises
how badly the Problem's postcondition fails along the true run of the
branch, penalised by how badly the start state misses the Problem's
assumptions, with a seeded (1+1) evolution strategy in log-space around
the model.

Runs here are float-only (``Simulator(fast=True)``, the parametric closed
form of each flow): this module decides nothing. What it returns is a
candidate model, in rationals, that the caller replays with
``replay.replay``, whose rigorous re-check alone can call it genuine.
"""

from __future__ import annotations

import math
import random
import time
from fractions import Fraction
from typing import Dict, Optional

import numpy as np

from ..results import Value, decimal as _decimal
from ..frontend import ir
from ..logic.obligations import Obligation
from .arith import NotRigorous, NotSimulable, fterm, robustness  # noqa: F401 - search.robustness
from .replay import ReplayDecisions, start_env
from .simulate import Simulator

SEED = 20261213
RESTART = 30            # evaluations without progress before a restart
PENALTY = 1e6           # a start state outside the assumptions scores below any run


def _free_symbols(ob: Obligation, constants):
    """The values the search may change: constants, the start state and the
    branch's decisions (``:= *`` values, durations)."""
    rec = ob.replay
    names = set(constants) | {sym for _, sym in rec.start}
    for d in rec.decisions:
        if d[0] == "any":
            names.add(d[2])
        elif d[0] == "ode" and d[1]:
            names.add(d[1])
    return sorted(names)


def _score(ob: Obligation, values: Dict[str, float], constants, horizon: float) -> float:
    rec = ob.replay
    env, _ = start_env(rec, values, constants)
    env = {k: float(v) for k, v in env.items()}
    if rec.assumptions is not None:
        r = robustness(rec.assumptions, env)
        if not r >= 0:          # also nan: outside the assumptions, no run counts
            return -PENALTY - (min(-r, PENALTY) if r == r else PENALTY)
    sim = Simulator(ReplayDecisions(rec.decisions, values), horizon, numeric=False, fast=True)
    sim.watch = (rec.post,)
    missed = []                 # how far the tests that blocked the branch were from passing
    sim.on_block = lambda cond, state: missed.append(robustness(cond, state))
    trace = sim.run(rec.program, dict(env), 1, initial_end=rec.invariant is not None)
    if trace.status != "completed":
        m = max([x for x in missed if x == x] or [-PENALTY])
        return -3 * PENALTY + max(m, -PENALTY)
    worst = -math.inf
    for p in trace.points:
        if p.end:
            r = robustness(rec.post, dict(p.state))
            if r == r:
                worst = max(worst, -r)
    return min(worst, PENALTY / 2)


def _simplify(found: Dict[str, float], names, score) -> Dict[str, float]:
    """Shrink a find towards round numbers (as Hypothesis shrinks): each
    value in turn is replaced by the simplest of a few nearby rationals that
    keeps the run failing. A person reads 1/2 more easily than 993157/405190."""
    cur = dict(found)
    for _ in range(2):
        changed = False
        for n in names:
            x = cur[n]
            options = []
            for den in (1, 2, 4, 10, 100):
                for q in (math.floor(x * den) / den, math.ceil(x * den) / den):
                    if q != x and q not in options:
                        options.append(q)
            for q in options:
                trial = dict(cur)
                trial[n] = q
                if score(trial) > 0:
                    cur, changed = trial, True
                    break
        if not changed:
            break
    return cur


def _initial_base(ob: Obligation, base: Dict[str, float], names) -> Optional[Dict[str, float]]:
    """A second place to start from: the solver's model with the start
    state replaced by one that satisfies the Problem's assumptions (a Z3
    model of them over the branch's start symbols), or None. A loop step's
    model is an invariant state, often no initial state, and every run that
    refutes must start in one."""
    rec = ob.replay
    from ..backends import z3backend
    from ..frontend.walk import substitute
    init = substitute(rec.assumptions, {x: ir.Var(sym) for x, sym in rec.start})
    try:
        res = z3backend.check_valid((init,), ir.FalseF(), 1.0)
    except Exception:           # advice: a failure here loses a start, nothing else
        return None
    if res.status != "invalid" or res.approximate or not res.model:
        return None
    out = dict(base)
    changed = False
    for n, v in res.model:
        if n in out and v.rational is not None and float(v.rational) != out[n]:
            out[n] = float(v.rational)
            changed = True
    return out if changed else None


def _evolve(base, score, names, rng, evaluations: int, deadline: float):
    """The (1+1) evolution strategy from ``base``: a point whose score is
    positive (a failing run from an initial state), or None."""
    best_s = score(base)
    best = dict(base)
    sigma = 1.0
    since = 0                   # evaluations since the last improvement
    start, start_s = dict(best), best_s
    for _ in range(evaluations):
        if best_s > 0 or time.perf_counter() > deadline:
            break
        if since > RESTART:     # stuck in a local optimum: start again from the model
            best, best_s, sigma, since = dict(start), start_s, 1.0, 0
        since += 1
        cand = dict(best)
        k = max(1, int(rng.expovariate(1 / 2)))     # change a few values at a time
        for n in rng.sample(names, min(k, len(names))):
            x = cand[n]
            u = rng.random()
            if u < 0.15:            # snap to a simple rational: equalities, readable values
                cand[n] = float(Fraction(x).limit_denominator(rng.choice((1, 2, 10, 100, 1000))))
            elif x == 0 or u < 0.25:
                cand[n] = x + rng.gauss(0, sigma) * max(abs(x), 1.0)
            else:
                cand[n] = x * math.exp(rng.gauss(0, sigma))
        s = score(cand)
        if s > best_s:
            best, best_s, since = cand, s, 0
            sigma = min(sigma * 1.5, 3.0)
        else:
            sigma = max(sigma * 0.98, 0.02)
    return best if best_s > 0 else None


def falsify(ob: Obligation, model, constants, evaluations: int = 500, seed: int = SEED,
            seconds: float = 5.0, horizon: float = 10.0) -> Optional[tuple]:
    """A model (name -> Value, rationals) near ``model`` whose float run of
    the branch violates the postcondition from a state satisfying the
    assumptions, or None. Only a proposal: the caller must replay it.

    The budget is a number of simulated runs, so that the answer does not
    depend on the machine's speed; ``seconds`` only caps pathological cases."""
    rec = ob.replay
    if rec is None or rec.post is None or rec.assumptions is None:
        return None
    base: Dict[str, float] = {}
    for name, v in model:
        if v.rational is not None:
            base[name] = float(v.rational)
    names = _free_symbols(ob, constants)
    if not names:
        return None
    for n in names:
        base.setdefault(n, 1.0 if n in constants else 0.0)
    rng = random.Random(seed)
    deadline = time.perf_counter() + seconds

    def score(vals):
        try:
            with np.errstate(all="ignore"):
                s = _score(ob, vals, constants, horizon)
        except (NotSimulable, NotRigorous, ValueError, ZeroDivisionError, OverflowError,
                TypeError):
            return -5 * PENALTY
        return s if s == s else -5 * PENALTY

    try:
        with np.errstate(all="ignore"):
            first = _score(ob, base, constants, horizon)
    except (NotSimulable, NotRigorous, ValueError, ZeroDivisionError, OverflowError, TypeError):
        return None             # no fast flow for this branch (no closed form): no search
    best = _evolve(base, score, names, rng, evaluations, deadline)
    if best is None and first == first and -2 * PENALTY <= first <= -PENALTY:
        # the model's start is no initial state: start again from one
        again = _initial_base(ob, base, names)
        if again is not None and time.perf_counter() < deadline:
            best = _evolve(again, score, names, rng, evaluations, deadline)
    if best is None:
        return None
    best = _simplify(best, names, score)
    # rationals with small denominators: readable, and exact for the replay
    out = dict((n, v) for n, v in model)
    for n, x in best.items():
        q = Fraction(x).limit_denominator(10 ** 6)
        out[n] = Value(str(q), _decimal(q), q)
    return tuple(sorted(out.items()))
