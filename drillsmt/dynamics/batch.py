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
from .flows import NUMPY, parametric
from .execute import alternatives
from .simulate import DOMAIN_TOL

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
            alts = alternatives(a)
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


@dataclass(frozen=True)
class _Solved:
    """A conjunct ``L op R`` of the assumptions that is linear in ``var``:
    ``L - R = a*var + b`` with ``a`` and ``b`` free of ``var``."""
    conjunct: ir.Formula
    var: str
    op: str
    a: object                          # sympy expressions over the other names
    b: object
    fa: object                         # the same, lambdified for numpy lanes
    fb: object


def _solvable(assumptions, names) -> List[_Solved]:
    """Each comparison of the assumptions solved for one variable it is
    linear in: the one met in the fewest conjuncts (fixing it breaks the
    fewest others), ties by name, so the plan is deterministic."""
    import sympy
    from ..frontend.walk import conjuncts, free_symbols
    from .arith import to_sympy
    cs = [c for c in conjuncts(assumptions) if isinstance(c, ir.Cmp) and c.op != "!="]
    uses = {n: sum(n in free_symbols(c) for c in cs) for n in names}
    syms = [sympy.Symbol(n, real=True) for n in names]
    out = []
    for c in cs:
        try:
            g = sympy.sympify(to_sympy(c.left) - to_sympy(c.right))
        except (NotSimulable, TypeError, ValueError, ZeroDivisionError):
            continue
        for n in sorted(free_symbols(c) & set(names), key=lambda n: (uses[n], n)):
            x = sympy.Symbol(n, real=True)
            a = sympy.cancel(sympy.diff(g, x))
            b = sympy.cancel(g - a * x)
            if a == 0 or x in a.free_symbols or x in b.free_symbols:
                continue
            out.append(_Solved(c, n, c.op, a, b, sympy.lambdify(syms, a, NUMPY),
                               sympy.lambdify(syms, b, NUMPY)))
            break
    return out


@dataclass
class InitialStates:
    """Lanes of initial states: ``env`` the float values the batch runs
    from, ``started`` the lanes that satisfy the assumptions in floating
    point, and the repairs applied, so that ``exact`` can rebuild a lane's
    state in rationals (where the repaired variable sits exactly on the
    boundary the float lane only approximates)."""
    names: List[str]
    drawn: Dict[str, np.ndarray]
    env: Dict[str, np.ndarray]
    started: np.ndarray
    repairs: list                      # (_Solved, lane mask, offsets) in the order applied
    repaired: int = 0

    def exact(self, lane: int) -> Dict[str, "Fraction"]:
        """A lane's initial state in rationals: its drawn values, then its
        repairs redone exactly."""
        return self.rebuild(self.parameters(lane), lane)

    def parameters(self, lane: int) -> Dict[tuple, "Fraction"]:
        """What a lane's state is made of: the drawn value of each name
        (``("draw", name)``) and the distance of each repair it got from
        its boundary (``("repair", k)``). Shrinking works on these, so that
        a state solved onto a boundary stays on it."""
        from fractions import Fraction
        out = {("draw", n): Fraction(float(self.drawn[n][lane])) for n in self.names}
        for k, (_, mask, off) in enumerate(self.repairs):
            if mask[lane]:
                out[("repair", k)] = Fraction(float(off[lane]))
        return out

    def rebuild(self, params: Dict[tuple, "Fraction"], lane: int) -> Dict[str, "Fraction"]:
        import sympy
        from fractions import Fraction
        vals = {n: params[("draw", n)] for n in self.names}
        for k, (s, mask, _) in enumerate(self.repairs):
            if ("repair", k) not in params:
                continue
            sub = {sympy.Symbol(n, real=True): sympy.Rational(v.numerator, v.denominator)
                   for n, v in vals.items()}
            try:
                a, b = sympy.Rational(s.a.xreplace(sub)), sympy.Rational(s.b.xreplace(sub))
            except (TypeError, ValueError):        # a division by zero at this lane
                continue
            if a == 0:
                continue
            off = params[("repair", k)]
            if s.op in ("<", ">") and off == 0:    # a strict bound is never met on it
                continue
            vals[s.var] = Fraction(int((-b / a).p), int((-b / a).q)) + off
        return vals


def initial_states(names, assumptions, lanes: int, rng, repair: bool = True) -> InitialStates:
    """Random initial states from small numbers. Where a lane misses a
    conjunct of the assumptions that is linear in one of its variables, that
    variable is solved for, vectorised (``a*x + b op 0``), and set on the
    boundary (one lane in three, for non-strict comparisons: where the
    event-triggered models switch) or a drawn distance inside it; three
    passes over the conjuncts, then the lanes that satisfy all of them in
    floating point start. A candidate's state is rebuilt exactly
    (``InitialStates.exact``) and re-checked in rationals before anything
    is confirmed: this only proposes."""
    drawn = {n: rng.choice(_VALUES, lanes) * np.where(rng.random(lanes) < 0.5, 1.0,
                                                      rng.uniform(0.5, 1.5, lanes))
             for n in names}
    env = {n: v.copy() for n, v in drawn.items()}
    repairs: list = []
    if assumptions is None:
        return InitialStates(list(names), drawn, env, np.ones(lanes, dtype=bool), repairs)

    def holds(f):
        with np.errstate(all="ignore"):
            return np.broadcast_to(np.asarray(fformula(f, env, 1e-12), dtype=bool),
                                   (lanes,)).copy()

    plan = _solvable(assumptions, names) if repair else []
    for _ in range(3 if plan else 0):
        for s in plan:
            bad = ~holds(s.conjunct)
            if not bad.any():
                continue
            args = [env[n] for n in names]
            with np.errstate(all="ignore"):
                a = np.broadcast_to(np.asarray(s.fa(*args), dtype=float), (lanes,))
                b = np.broadcast_to(np.asarray(s.fb(*args), dtype=float), (lanes,))
                root = -b / a
            dist = rng.choice(_VALUES[1:], lanes) * rng.uniform(0.5, 1.5, lanes)
            if s.op in ("<=", ">=", "="):
                dist = np.where((rng.random(lanes) < 1 / 3) | (s.op == "="), 0.0, dist)
            # a*x + b <= 0 puts x below the root where a > 0, above it where a < 0
            below = (a > 0) == (s.op in ("<", "<="))
            off = np.where(below, -dist, dist)
            fix = bad & np.isfinite(root) & (a != 0)
            env[s.var] = np.where(fix, root + off, env[s.var])
            repairs.append((s, fix, off))
    started = holds(assumptions)
    touched = np.zeros(lanes, dtype=bool)
    for _, fix, _ in repairs:
        touched |= fix
    return InitialStates(list(names), drawn, env, started, repairs,
                         int((touched & started).sum()))
