"""Running hybrid programs from concrete states: the simulator.

A run executes the IR directly. Assignments and tests are evaluated as
they stand; what the program leaves open is asked of a *decision source*:
which alternative of a choice ``a ++ b``, which value for ``x := *``, how long
an ODE runs, how many times a loop repeats. A test that fails ends that
alternative, and the executor backtracks to the last open decision (depth
first), so a source may propose values freely: ``wob := *; ?(guard)`` under
a source proposing the nominal weight on bit first and 0 next behaves like
the controller a modeller has in mind.

Flows use ``flows.closed_form`` where there is one, else scipy. The domain
is located by sampling the flow densely and bisecting between the last
sample inside and the first outside (the event), so a run stops where its
domain ends. A domain left and re-entered between two samples is missed;
that only affects plots and searches, never a verdict: a run that is to
refute a Problem is re-checked rigorously by ``execute``.

Values stay exact ``Fraction`` while only rational arithmetic happened
(discrete steps from a rational state); a flow makes them floats. The
trace records every state with its time, and whether the loop body could
end there (every state along an ODE that is the body's last statement is
such a state, since the ODE may stop at any time).

This module decides nothing; it never calls a solver. numpy is imported
where a flow is sampled: a discrete run (exact values) needs none.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Dict, Iterable, List, Optional, Tuple

from ..frontend import ir, printer
from . import arith
from .arith import NotSimulable, fformula, fterm
from .execute import alternatives, problem_parts  # noqa: F401  (problem_parts: re-exported)
from .flows import NumericFlow, closed_form, defined, inputs_of, parametric

SAMPLES = 400          # samples per flow to locate the domain's end
PLOT_POINTS = 120      # states recorded per flow


# ------------------------------------------------------------------ trace
@dataclass(frozen=True)
class Point:
    time: float
    state: Tuple[Tuple[str, object], ...]
    label: str                       # the statement that produced this state
    end: bool = False                # the loop body may end here
    iteration: int = 0
    flow: int = -1                   # index of the flow this point lies on, -1: discrete
    decided: int = -1                # decisions taken before this point (-1: not recorded)

    def env(self) -> Dict[str, object]:
        return dict(self.state)


@dataclass(frozen=True)
class FlowRecord:
    """One ODE segment of a run, enough to re-check it rigorously."""
    ode: ir.ODE
    start: Tuple[Tuple[str, object], ...]       # the state where it began
    duration: float
    kind: str                                   # polynomial | exponential | numeric
    stop: str                                   # "duration" | "domain" | "horizon"
    iteration: int = 0


@dataclass(frozen=True)
class Trace:
    points: Tuple[Point, ...]
    decisions: Tuple[tuple, ...]     # what was decided, concretely, in execution order
    flows: Tuple[FlowRecord, ...]
    status: str                      # "completed" | "blocked" (no alternative passes its tests)
    iterations: int = 0
    message: str = ""

    def series(self, name: str) -> Tuple[np.ndarray, np.ndarray]:
        import numpy as np
        ts = [p.time for p in self.points if name in dict(p.state)]
        vs = [float(dict(p.state)[name]) for p in self.points if name in dict(p.state)]
        return np.array(ts), np.array(vs)

    @property
    def final(self) -> Dict[str, object]:
        return self.points[-1].env() if self.points else {}


# ------------------------------------------------------- decision sources
class Decisions:
    """Where a run's open decisions come from. Each method returns the
    candidates to try, in order; the executor backtracks through them."""

    def choice(self, n: int, node: ir.Choice, env) -> Iterable[int]:
        return range(1, n + 1)

    def value(self, var: str, env) -> Iterable[object]:
        return (Fraction(0),)

    def duration(self, ode: ir.ODE, env, last: bool) -> Optional[float]:
        """None: until the domain ends (or the horizon)."""
        return None

    def iterations(self, loop: ir.Loop) -> int:
        return 1


class Policy(Decisions):
    """A plausible controller: alternatives in the order written, ``x := *``
    tries the given input value first (``inputs``), then 0, then seeded
    random values; every ODE runs until its domain ends or ``max_duration``."""

    def __init__(self, inputs: Dict[str, object] = None, seed: int = 0, tries: int = 3,
                 max_duration: Optional[float] = None, iterations: int = 10,
                 random_order: bool = False):
        self.inputs = dict(inputs or {})
        self.rng = random.Random(seed)
        self.tries, self.max_duration = tries, max_duration
        self.n_iterations, self.random_order = iterations, random_order

    def choice(self, n, node, env):
        order = list(range(1, n + 1))
        if self.random_order:
            self.rng.shuffle(order)
        return order

    def value(self, var, env):
        out = [self.inputs[var]] if var in self.inputs else []
        out.append(Fraction(0))
        out += [Fraction(round(self.rng.uniform(-10, 10), 3)) for _ in range(self.tries)]
        return out

    def duration(self, ode, env, last):
        return self.max_duration

    def iterations(self, loop):
        return self.n_iterations


class Given(Decisions):
    """Replays recorded decisions in order; once they run out, falls back to
    ``Decisions`` defaults (alternatives in order, ODEs to their domain's end).
    For float runs only: the rigorous re-check (``execute.run``) reads
    decisions strictly and never falls back."""

    def __init__(self, decisions: Iterable[tuple], fallback: Decisions = None):
        self.queue = list(decisions)
        self.fallback = fallback or Decisions()

    def _next(self, kind):
        if self.queue and self.queue[0][0] == kind:
            return self.queue.pop(0)
        if self.queue:
            raise NotSimulable(f"replay expected a {self.queue[0][0]} decision, "
                               f"the program has a {kind}")
        return None

    def choice(self, n, node, env):
        d = self._next("choice")
        return (d[1],) if d else self.fallback.choice(n, node, env)

    def value(self, var, env):
        d = self._next("any")
        return (d[2],) if d else self.fallback.value(var, env)

    def duration(self, ode, env, last):
        d = self._next("ode")
        if d is None:
            return self.fallback.duration(ode, env, last)
        return d[1]

    def iterations(self, loop):
        if self.queue and self.queue[0][0] == "loop":
            return self.queue.pop(0)[1]
        return self.fallback.iterations(loop)


# ------------------------------------------------------------- executor
@dataclass
class _Chain:
    """An immutable sequence that grows at the end in O(1): a run branches
    at every choice (backtracking keeps the old one), and a long run would
    copy its whole history at each step with tuples."""
    __slots__ = ("items", "prev", "size")

    def __init__(self, items: tuple = (), prev: Optional["_Chain"] = None):
        self.items, self.prev = items, prev
        self.size = len(items) + (prev.size if prev is not None else 0)

    def add(self, items: tuple) -> "_Chain":
        return _Chain(items, self) if items else self

    def __len__(self) -> int:
        return self.size

    def tuple(self) -> tuple:
        parts, c = [], self
        while c is not None:
            parts.append(c.items)
            c = c.prev
        return tuple(x for part in reversed(parts) for x in part)


@dataclass
class _Run:
    env: Dict[str, object]
    time: float
    points: _Chain
    decisions: _Chain
    flows: _Chain

    def then(self, env=None, point: Point = None, decision=None, flow=None, points=(),
             time=None) -> "_Run":
        pts = self.points.add(((point,) if point else ()) + tuple(points))
        return _Run(dict(self.env) if env is None else env,
                    self.time if time is None else time, pts,
                    self.decisions.add((decision,) if decision else ()),
                    self.flows.add((flow,) if flow else ()))

    def trace(self, status: str, iterations: int, message: str = "") -> "Trace":
        return Trace(self.points.tuple(), self.decisions.tuple(), self.flows.tuple(), status,
                     iterations, message)


def _scalar(v):
    """Keep exact values exact; numpy scalars become floats."""
    if isinstance(v, (Fraction, int)):
        return Fraction(v)
    return float(v)


def _value(t: ir.Term, env):
    """A term's value: exact while everything is rational, else a float."""
    if all(isinstance(v, Fraction) for v in env.values()):
        try:
            return arith.rterm(t, env) if _exact_ok(t) else _scalar(fterm(t, env))
        except arith.NotRigorous:
            pass
    return _scalar(fterm(t, env))


def _exact_ok(t) -> bool:
    from ..frontend.walk import nodes
    return not any(isinstance(n, ir.FuncApp) for n in nodes(t))


DOMAIN_TOL = 1e-12      # relative to the rounding scale of a comparison (arith.fmag)


def _holds(f: ir.Formula, env, tol: float = 0.0) -> bool:
    if all(isinstance(v, Fraction) for v in env.values()):
        try:
            r = arith.rformula(f, env)
            if r is not None:
                return r
        except arith.NotRigorous:
            pass
    return bool(fformula(f, {k: float(v) for k, v in env.items()}, tol))


def _refine(holds, lo: float, hi: float):
    """Narrow [lo, hi], ``holds`` true at lo and false at hi, to the first
    change: 64-fold per round, vectorised, to float resolution in 9 rounds
    where bisection needs 60 calls."""
    import numpy as np
    for _ in range(9):
        if not hi > lo or np.nextafter(lo, hi) >= hi:
            break
        sub = np.linspace(lo, hi, 65)
        ok = holds(sub)
        j = int(np.argmin(ok)) if not ok.all() else 64
        if j == 0:
            break
        lo, hi = sub[j - 1], (sub[j] if j < 64 else hi)
    return lo, hi


def _atoms(f: ir.Formula):
    """The comparisons of ``f`` whose slack can be watched (under and only)."""
    if isinstance(f, ir.And):
        return _atoms(f.left) + _atoms(f.right)
    if isinstance(f, ir.Cmp) and f.op in ("<", "<=", ">", ">="):
        return [f]
    return []


def _slack(c: ir.Cmp, env):
    import numpy as np
    a, b = fterm(c.left, env), fterm(c.right, env)
    return np.asarray(b - a if c.op in ("<", "<=") else a - b, dtype=float)


def _minima(slack, ts) -> List[float]:
    """Times of the interior local minima of ``slack`` over the samples
    ``ts``, each refined by zooming in on a vectorised grid (three rounds of
    33 points: about 1e-4 of a sample spacing, in 3 calls rather than the
    30 of a scalar minimiser)."""
    import numpy as np
    with np.errstate(all="ignore"):
        s = np.broadcast_to(slack(ts), np.shape(ts))
    if len(ts) < 3 or not np.isfinite(s).all():
        return []
    idx = np.nonzero((s[1:-1] <= s[:-2]) & (s[1:-1] <= s[2:]) & (s[1:-1] < s[0]))[0] + 1
    out = []
    for k in idx[:8]:                      # a few dips at most: this is for plots and replays
        lo, hi = float(ts[k - 1]), float(ts[k + 1])
        best = float(ts[k])
        for _ in range(3):
            grid = np.linspace(lo, hi, 33)
            with np.errstate(all="ignore"):
                v = np.broadcast_to(slack(grid), np.shape(grid))
            if not np.isfinite(v).all():
                break
            j = int(np.argmin(v))
            best = float(grid[j])
            lo, hi = float(grid[max(j - 1, 0)]), float(grid[min(j + 1, 32)])
        out.append(best)
    return out


def _first_dip(inside, slacks, ts):
    """The first (inside sample, outside time) pair where some slack dips
    below the domain between samples that are all inside, or None."""
    import numpy as np
    best = None
    for slack in slacks:
        for t in _minima(slack, ts):
            if not inside(np.array([t]))[0]:
                k = int(np.searchsorted(ts, t)) - 1
                if best is None or t < best[1]:
                    best = (float(ts[max(k, 0)]), t)
    return best


class Simulator:
    """Executes programs of one model (its constants fixed in ``constants``)."""

    def __init__(self, decisions: Decisions, horizon: float = 10.0, numeric: bool = True,
                 fast: bool = False):
        self.decisions = decisions
        self.numeric = numeric
        # fast: float search only; flows from the parametric closed form,
        # no exact arithmetic (a verdict never rests on a fast run)
        self.fast = fast
        self.on_block = None        # called with (test, state) where a test fails
        self.watch: Tuple[ir.Formula, ...] = ()   # properties whose closest approach is recorded
        self.plot_points = PLOT_POINTS
        self.horizon = horizon
        self.iteration = 0

    # the continuation-passing executor: yields every way ``todo`` can run
    def _exec(self, todo: tuple, run: _Run, last: bool):
        if not todo:
            yield run
            return
        a, rest = todo[0], todo[1:]
        here_last = last and not rest
        if isinstance(a, ir.Assign):
            env = dict(run.env)
            env[a.var] = _value(a.term, run.env)
            yield from self._exec(rest, run.then(env, self._point(run, env, a, here_last)), last)
        elif isinstance(a, ir.AssignAny):
            for v in self.decisions.value(a.var, run.env):
                env = dict(run.env)
                env[a.var] = _scalar(v)
                yield from self._exec(rest, run.then(env, self._point(run, env, a, here_last),
                                                     ("any", a.var, env[a.var])), last)
        elif isinstance(a, ir.Test):
            if _holds(a.cond, run.env, DOMAIN_TOL):
                if here_last:         # the run may end right after a test: record that state
                    run = run.then(point=self._point(run, run.env, a, True))
                yield from self._exec(rest, run, last)
            elif self.on_block is not None:
                self.on_block(a.cond, run.env)
        elif isinstance(a, ir.Seq):
            yield from self._exec((a.first, a.second) + rest, run, last)
        elif isinstance(a, ir.Choice):
            alts = alternatives(a)
            for k in self.decisions.choice(len(alts), a, run.env):
                yield from self._exec((alts[k - 1],) + rest, run.then(decision=("choice", k)),
                                      last)
        elif isinstance(a, ir.Loop):
            n = self.decisions.iterations(a)
            # recorded, so that the run can be re-checked (execute reads
            # every loop count from its decisions)
            yield from self._exec((a.body,) * n + rest, run.then(decision=("loop", n)), last)
        elif isinstance(a, ir.ODE):
            dur = self.decisions.duration(a, run.env, here_last)
            flown = self._flow(a, run, dur, here_last)
            if flown is not None:
                yield from self._exec(rest, flown, last)
        else:
            raise NotSimulable(f"cannot simulate {type(a).__name__}")

    def _point(self, run, env, a, end):
        label = printer.program(a).rstrip(";") if not isinstance(a, ir.ODE) else "flow"
        return Point(run.time, tuple(sorted(env.items())), label, end, self.iteration,
                     decided=len(run.decisions))

    def _flow(self, a: ir.ODE, run: _Run, duration, last: bool) -> Optional[_Run]:
        import numpy as np
        env = run.env
        xs = [x for x, _ in a.eqs]
        dom = a.domain if a.domain is not None else ir.TrueF()
        if not _holds(dom, env, 0.0 if self.fast else DOMAIN_TOL):
            return None                       # an ODE whose domain is false has no run
        ins = inputs_of(a)
        for n in ins:
            if n not in env:
                raise NotSimulable(f"no value for {n}")
        pf = parametric(a) if self.fast else None
        if pf is not None:
            if not defined(a, {n: float(env[n]) for n in ins}):
                return None
            cf = pf.bind({n: env[n] for n in ins})
            exact_in = {n: float(env[n]) for n in ins}
        else:
            exact_in = {n: env[n] if isinstance(env[n], Fraction)
                        else Fraction(repr(float(env[n]))) for n in ins}
            if not defined(a, exact_in):
                return None                       # x/0 on the right: no run
            cf = closed_form(a, exact_in)
        if cf is None and not self.numeric:
            raise NotSimulable("the flow has no closed form (numerical replay: use --report)")
        horizon = float(duration) if duration is not None else self.horizon
        start = {x: env[x] for x in xs}
        flow = cf if cf is not None else NumericFlow(a, exact_in, start, horizon)
        kind = cf.kind if cf is not None else "numeric"
        fenv = {k: float(v) for k, v in env.items()}

        def dom_at(ts):
            vals = flow.at(ts, start)
            e = dict(fenv)
            e.update(vals)
            return np.broadcast_to(np.asarray(fformula(dom, e, DOMAIN_TOL), dtype=bool),
                                   np.shape(ts))

        limit = horizon if cf is not None else min(horizon, flow.end)
        ts = np.linspace(0.0, limit, SAMPLES + 1)
        inside = dom_at(ts)
        stop = "duration" if duration is not None else "horizon"
        end = limit

        def strict_at(ts_):
            vals = flow.at(ts_, start)
            e = dict(fenv)
            e.update(vals)
            return np.broadcast_to(np.asarray(fformula(dom, e), dtype=bool), np.shape(ts_))

        def slack_at(f, ts_):
            vals = flow.at(ts_, start)
            e = dict(fenv)
            e.update(vals)
            return _slack(f, e)

        if not inside[0]:
            end, stop = 0.0, "domain"          # rounding puts the start just outside
        else:
            first = int(np.argmin(inside)) if not inside.all() else None
            upto = first if first is not None else SAMPLES
            # a dip below the domain between two samples: refine each local
            # minimum of each atom's slack before the first sample outside
            dip = _first_dip(lambda ts_: dom_at(ts_), [lambda ts_, c=c: slack_at(c, ts_)
                                                        for c in _atoms(dom)], ts[:upto + 1])
            if dip is not None:
                lo, hi = dip
            elif first is not None:
                lo, hi = ts[first - 1], ts[first]
            if dip is not None or first is not None:
                lo, hi = _refine(dom_at, lo, hi)
                end, stop = lo, "domain"
                # end where the domain holds without the slack, if a point
                # close by does: the next flow then starts inside, and float
                # noise along a flow resting on the boundary stays in the slack
                back = np.linspace(max(0.0, lo - (ts[1] - ts[0])), lo, 65)
                strict = strict_at(back)
                if strict.any() and not strict[-1]:
                    j = int(np.nonzero(strict)[0][-1])
                    end = float(_refine(strict_at, back[j], back[j + 1])[0])
        if cf is None and flow.end < horizon and stop != "domain":
            stop = "horizon"
        # the times where a watched property comes closest to failing are
        # recorded too, so that a crossing between plot points is seen
        extra = []
        if self.watch and end > 0:
            dense = np.linspace(0.0, end, SAMPLES + 1)
            for f in self.watch:
                for c in _atoms(f):
                    extra += _minima(lambda ts_, c=c: slack_at(c, ts_), dense)
        plot_ts = np.unique(np.concatenate([np.linspace(0.0, end, self.plot_points), [end],
                                            np.asarray(extra, dtype=float)]))
        vals = flow.at(plot_ts, start)
        index = len(run.flows)
        pts = []
        for i, t in enumerate(plot_ts):
            e = dict(fenv)
            e.update({x: float(vals[x][i]) for x in xs})
            pts.append(Point(run.time + float(t), tuple(sorted(e.items())), "flow",
                             last, self.iteration, index))
        new_env = dict(fenv)
        new_env.update({x: float(vals[x][-1]) for x in xs})
        if end == 0.0:
            new_env = dict(env)              # a flow of duration 0 changes nothing
        rec = FlowRecord(a, tuple(sorted(env.items())), float(end), kind, stop, self.iteration)
        return run.then(new_env, points=pts, decision=("ode", float(end)), flow=rec,
                        time=run.time + float(end))

    def run(self, program: ir.Program, env: Dict[str, object], iterations: int = 1,
            initial_end: Optional[bool] = None) -> Trace:
        """Run ``program``; a loop at its top runs ``iterations`` times, each
        iteration on its own (no backtracking into earlier iterations).
        ``initial_end``: the program may stop in its initial state (a loop:
        zero iterations; a loop body replayed from an invariant state);
        by default only when ``program`` is a loop."""
        env = {k: _scalar(v) for k, v in env.items()}
        if initial_end is None:
            initial_end = isinstance(program, ir.Loop)
        run = _Run(env, 0.0, _Chain((Point(0.0, tuple(sorted(env.items())), "initial state",
                                           initial_end, decided=0),)), _Chain(), _Chain())
        body, n = (program.body, iterations) if isinstance(program, ir.Loop) else (program, 1)
        done = 0
        for i in range(n):
            self.iteration = i + 1
            nxt = next(self._exec((body,), run, True), None)
            if nxt is None:
                return run.trace("blocked", done,
                                 f"iteration {i + 1}: no alternative passes its tests")
            run = nxt
            done += 1
        return run.trace("completed", done)


# -------------------------------------------------------------- models
def simulate(model, values: Dict[str, object], decisions: Decisions = None,
             iterations: int = 10, horizon: float = 10.0) -> Trace:
    """Run a model's Problem program from ``values`` (constants and the
    initial state)."""
    parts = problem_parts(model.problem)
    if parts is None:
        raise NotSimulable("the Problem is not of the form assumptions -> [program] post")
    _, program, _ = parts
    sim = Simulator(decisions or Policy(iterations=iterations), horizon)
    return sim.run(program, values, iterations)
