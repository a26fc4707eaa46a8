"""Vectorised batch simulation: many runs of one program in numpy arrays.

Every variable holds one array with a lane per run. Assignments and tests
act on all lanes at once (a failed test kills its lanes); a choice sends
each lane to a randomly drawn alternative and merges the results; ``x :=
*`` draws a value per lane; an ODE uses the flow's parametric closed form
(``flows.parametric``) evaluated for all lanes on a grid of times, each
lane running for a random fraction of the horizon, or up to the last grid
time inside its domain. Loops at the top run a fixed number of iterations.

Every decision is recorded per lane, so that a lane that breaks the
watched formula can be re-run alone with the per-run simulator (``Given``)
and re-checked rigorously: this module only proposes candidates, in
floating point; it decides nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional

import numpy as np

from ..frontend import ir
from .arith import NotSimulable, fformula, fterm
from .flows import parametric
from .simulate import DOMAIN_TOL, _flatten

GRID = 32              # time samples per flow and lane
_VALUES = np.array([0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0])


@dataclass
class BatchResult:
    lanes: int
    started: np.ndarray               # lanes whose initial state satisfies the assumptions
    alive: np.ndarray                 # lanes whose run was not blocked
    violated: np.ndarray              # lanes that broke the watched formula at a sample
    steps: int                        # closed-loop steps: alive lanes x loop iterations
    events: list                      # (kind, lane mask, values) in program order

    def decisions(self, lane: int) -> List[tuple]:
        """The decisions of one lane, as ``simulate.Given`` reads them."""
        out = []
        for kind, mask, vals in self.events:
            if mask[lane]:
                if kind == "choice":
                    out.append(("choice", int(vals[lane]) + 1))
                elif kind == "any":
                    out.append(("any", vals[0], float(vals[1][lane])))
                else:
                    out.append(("ode", float(vals[lane])))
        return out


class BatchSimulator:
    def __init__(self, lanes: int, seed: int = 0, horizon: float = 10.0):
        self.n = lanes
        self.rng = np.random.default_rng(seed)
        self.horizon = horizon
        self.watch: Optional[ir.Formula] = None
        self.events: list = []

    def _holds(self, f, env, tol=DOMAIN_TOL, shape=None):
        with np.errstate(all="ignore"):
            return np.broadcast_to(np.asarray(fformula(f, env, tol), dtype=bool),
                                   shape or (self.n,))

    def _exec(self, a: ir.Program, env: Dict[str, np.ndarray], alive: np.ndarray):
        if isinstance(a, ir.Assign):
            env = dict(env)
            with np.errstate(all="ignore"):
                env[a.var] = np.broadcast_to(np.asarray(fterm(a.term, env), dtype=float),
                                             (self.n,)).copy()
            return env, alive
        if isinstance(a, ir.AssignAny):
            env = dict(env)
            v = self.rng.choice(_VALUES, self.n) * np.where(self.rng.random(self.n) < 0.5, 1.0,
                                                            self.rng.uniform(0.5, 1.5, self.n))
            env[a.var] = v
            self.events.append(("any", alive.copy(), (a.var, v)))
            return env, alive
        if isinstance(a, ir.Test):
            return env, alive & self._holds(a.cond, env)
        if isinstance(a, ir.Seq):
            env, alive = self._exec(a.first, env, alive)
            return self._exec(a.second, env, alive)
        if isinstance(a, ir.Choice):
            alts = _flatten(a)
            # every alternative runs on every lane; each lane then takes one
            # of those it survived, at random (backtracking, vectorised)
            results = []
            for alt in alts:
                mark = len(self.events)
                e_k, a_k = self._exec(alt, env, alive)
                results.append((e_k, a_k, self.events[mark:]))
                del self.events[mark:]
            ok = np.stack([a_k for _, a_k, _ in results])            # (alts, lanes)
            score = np.where(ok, self.rng.random(ok.shape), -1.0)
            pick = np.argmax(score, axis=0)
            out_alive = ok.any(axis=0)
            self.events.append(("choice", alive & out_alive, pick))
            out_env = dict(env)
            for k, (e_k, a_k, evs) in enumerate(results):
                take = out_alive & (pick == k)
                for x, v in e_k.items():
                    out_env[x] = np.where(take, v, out_env.get(x, np.full(self.n, np.nan)))
                for kind, mask, vals in evs:          # the decisions of the branch taken
                    self.events.append((kind, mask & take, vals))
            return out_env, out_alive
        if isinstance(a, ir.ODE):
            return self._flow(a, env, alive)
        raise NotSimulable(f"cannot batch {type(a).__name__}")

    def _flow(self, a: ir.ODE, env, alive):
        pf = parametric(a)
        if pf is None:
            raise NotSimulable("no parametric closed form: not batched")
        xs = [x for x, _ in a.eqs]
        dom = a.domain if a.domain is not None else ir.TrueF()
        alive = alive & self._holds(dom, env, 0.0)
        dur = self.rng.uniform(0.0, self.horizon, self.n)
        frac = np.linspace(0.0, 1.0, GRID + 1)
        ts = dur[None, :] * frac[:, None]                        # (GRID+1, lanes)
        args = [env[x] for x in xs] + [env[n] for n in pf.inputs]
        with np.errstate(all="ignore"):
            vals = pf.fn(ts, *args)
        grid_env = dict(env)
        grid_env.update({x: np.broadcast_to(np.asarray(v, dtype=float), ts.shape)
                         for x, v in zip(xs, vals)})
        inside = self._holds(dom, grid_env, 0.0, ts.shape)
        # each lane stops at the last grid time before its domain first fails
        first_out = np.where(inside.all(axis=0), GRID + 1, np.argmin(inside, axis=0))
        last = np.maximum(first_out - 1, 0)
        if self.watch is not None:
            ok = self._holds(self.watch, grid_env, DOMAIN_TOL, ts.shape)
            upto = np.arange(GRID + 1)[:, None] <= last[None, :]
            # an event, so that a choice keeps it only for the lanes that took this branch
            self.events.append(("violated", alive & (upto & ~ok).any(axis=0), None))
        lanes = np.arange(self.n)
        self.events.append(("ode", alive.copy(), ts[last, lanes]))
        out = dict(env)
        for x in xs:
            out[x] = grid_env[x][last, lanes].copy()
        return out, alive

    def run(self, program: ir.Program, env: Dict[str, np.ndarray], started: np.ndarray,
            iterations: int, watch: Optional[ir.Formula] = None) -> BatchResult:
        """``iterations`` runs of a top-level loop's body (or the program once)."""
        self.watch = watch
        alive = started.copy()
        body, n = (program.body, iterations) if isinstance(program, ir.Loop) else (program, 1)
        steps = 0
        for _ in range(n):
            env, alive = self._exec(body, env, alive)
            steps += int(alive.sum())
            if watch is not None:
                self.events.append(("violated", alive & ~self._holds(watch, env), None))
        violated = np.zeros(self.n, dtype=bool)
        for kind, mask, _ in self.events:
            if kind == "violated":
                violated |= mask
        return BatchResult(self.n, started, alive, violated, steps,
                           [e for e in self.events if e[0] != "violated"])


def initial_states(names, assumptions, lanes: int, rng):
    """Random initial states from small numbers; returns (env, started):
    the lanes whose state satisfies the assumptions (float check; the
    rigorous re-check of a candidate checks them again exactly)."""
    env = {n: rng.choice(_VALUES, lanes) * np.where(rng.random(lanes) < 0.5, 1.0,
                                                    rng.uniform(0.5, 1.5, lanes))
           for n in names}
    started = np.ones(lanes, dtype=bool)
    if assumptions is not None:
        with np.errstate(all="ignore"):
            started = np.broadcast_to(np.asarray(fformula(assumptions, env, 0.0), dtype=bool),
                                      (lanes,)).copy()
    return env, started
