"""Hypothesis search for unsafe runs of a model: an independent check of
every proof, and a fast way to find real crossings.

The engine (this module) is apart from the strategies it draws with
(``_Draws``): Hypothesis chooses the constants and the initial state, then
every open decision of the run as the simulator meets it: which
alternative of a ``++``, the value of an ``x := *`` (several candidates, so
that the simulator's backtracking finds one that passes the next test),
how long an ODE runs (until its domain ends, which is where the
event-triggered models live, or a drawn fraction of the horizon), and how
many loop iterations. A run whose end-capable states break the
postcondition (or the annotated loop invariant) beyond rounding is a
candidate; Hypothesis shrinks it to few iterations and round numbers, and
the shrunk run is re-checked rigorously (``replay.confirm_point``: exact
rationals, or mpmath intervals with the domain checked on the whole flow).
Only a confirmed violation of the postcondition from a state satisfying the
assumptions is a counterexample; one that does not confirm is reported as
a numerical artefact.

Initial states are drawn per variable from small rationals, with the sign
and order facts of the assumptions (``x > 0``, ``y >= x``) used to draw in
range, and the rest filtered; the acceptance rate is measured and
reported. The engine never proves anything: "no violation in N runs" is
said as such.
"""

from __future__ import annotations

import time
import math
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Dict, List, Optional, Tuple

import numpy as np
from hypothesis import HealthCheck, Phase, Verbosity, given, settings, seed as hseed
from hypothesis import strategies as st
from hypothesis.errors import Unsatisfiable

from ..backends import z3backend
from ..frontend import ir
from ..frontend.walk import conjuncts, free_symbols
from .arith import NotRigorous, NotSimulable, fformula, rformula
from .simulate import Decisions, Simulator, Trace, problem_parts

DEFAULT_EXAMPLES = 200
DEFAULT_LANES = 4000    # the batch phase of the default budget (0: Hypothesis only)
DEFAULT_DEPTH = 3
DEFAULT_SEED = 0
HORIZON = 10.0
# The budget of shrinking a find, kept by the search itself (``_ShrinkBudget``):
# at most this many failing runs after the first (each a successful shrink,
# since Hypothesis's shrinker only tries simpler inputs), which keeps the
# result deterministic, and a wall-clock safety net, which does not but only
# fires on a pathological shrink; then the find is kept as shrunk so far
HYPOTHESIS_SHRINKS = 60
HYPOTHESIS_SHRINK_SECONDS = 120
ZERO_TOL = 1e-12        # relative to the largest quantity of a run: indistinguishable from 0
FUZZ_TOL = 1e-9         # relative to the run's scale: what float flows cannot tell apart

_SMALL = [Fraction(n) for n in (0, 1, 2, 3, 5, 10)] + [Fraction(1, 2), Fraction(1, 4),
                                                      Fraction(3, 2), Fraction(1, 10)]


class _FloatOnly(Exception):
    """A violation seen in floating point that the rigorous re-check does
    not confirm (a run through an event surface, a boundary touched)."""

    def __init__(self, kind: str, values, trace: Trace, index: int, why: str):
        super().__init__(kind)
        self.kind, self.values, self.trace, self.index, self.why = kind, values, trace, index, why


class _Found(Exception):
    """Raised inside the Hypothesis test on a violation, so that it shrinks."""

    def __init__(self, kind: str, values, trace: Trace, index: int):
        super().__init__(kind)
        self.kind, self.values, self.trace, self.index = kind, values, trace, index


class _BudgetSpent(BaseException):
    """Raised inside the Hypothesis test once shrinking has spent its
    budget. Not an ``Exception``: Hypothesis treats only ``Exception``,
    ``SystemExit`` and ``GeneratorExit`` as test failures, and lets any
    other ``BaseException`` (as ``KeyboardInterrupt``) end the run at once;
    the best failure seen so far is then the result (tests/test_fuzz.py
    checks that Hypothesis still lets it through)."""


class _ShrinkBudget:
    """Counts the failing runs of one campaign: the first failure starts
    the clock; ``check`` (at the end of every run) raises ``_BudgetSpent``
    after ``shrinks`` more failures or ``seconds`` of shrinking. Keeps the
    last confirmed find and the last float-only one, the simplest so far:
    Hypothesis's shrinker only tries inputs simpler than its current best."""

    def __init__(self, shrinks: int, seconds: float, deadline: float = 0.0):
        self.shrinks, self.seconds = shrinks, seconds
        self.deadline = deadline      # the command's --max-seconds (time.monotonic(); 0: none)
        self.failures = 0
        self.since: Optional[float] = None
        self.found: Optional["_Found"] = None
        self.float_only: Optional["_FloatOnly"] = None

    def check(self) -> None:
        """At the end of every run: raise ``_BudgetSpent`` once spent."""
        if self.since is not None and (self.failures > self.shrinks or
                                       time.perf_counter() - self.since > self.seconds):
            raise _BudgetSpent()
        if self.deadline and time.monotonic() > self.deadline:
            raise _BudgetSpent()

    def fail(self, e: Exception) -> Exception:
        if self.since is None:
            self.since = time.perf_counter()
        else:
            self.failures += 1
        if isinstance(e, _Found):
            self.found = e
        else:
            self.float_only = e
        return e


def _magnitudes():
    """Rationals a person reads easily first (Hypothesis shrinks towards the
    first alternatives and small integers), then finer ones."""
    return st.one_of(st.sampled_from(_SMALL),
                     st.fractions(min_value=0, max_value=20, max_denominator=100))


def _signed():
    return st.one_of(_magnitudes(), _magnitudes().map(lambda q: -q))


def _sign_facts(assumptions: Optional[ir.Formula]) -> Dict[str, str]:
    """Which names the assumptions make positive or non-negative."""
    out: Dict[str, str] = {}
    if assumptions is None:
        return out
    for c in conjuncts(assumptions):
        if not isinstance(c, ir.Cmp):
            continue
        for var, other, op in ((c.left, c.right, c.op), (c.right, c.left, _flip(c.op))):
            if isinstance(var, ir.Var) and isinstance(other, ir.Number) and other.value == 0:
                if op == ">":
                    out[var.name] = "pos"
                elif op == ">=" and out.get(var.name) != "pos":
                    out[var.name] = "nonneg"
    return out


def _flip(op: str) -> str:
    return {"<": ">", ">": "<", "<=": ">=", ">=": "<="}.get(op, op)


class _Draws(Decisions):
    """Decisions drawn by Hypothesis (its ``data`` object)."""

    def __init__(self, data, depth: int, tries: int = 3):
        self.data, self.depth, self.tries = data, depth, tries
        self.steps = 0

    def choice(self, n, node, env):
        first = self.data.draw(st.integers(1, n), label="choice")
        return [first] + [k for k in range(1, n + 1) if k != first]

    def value(self, var, env):
        return [self.data.draw(_signed(), label=f"{var} := *") for _ in range(self.tries)]

    def duration(self, ode, env, last):
        self.steps += 1
        how = self.data.draw(st.sampled_from(["domain end", "fraction"]), label="flow")
        if how == "domain end":
            return None
        return float(self.data.draw(st.fractions(0, 1, max_denominator=100), label="t")) * HORIZON

    def iterations(self, loop):
        return self.data.draw(st.integers(1, self.depth), label="iterations")


@dataclass(frozen=True, kw_only=True)
class Violation:
    kind: str                            # "postcondition" | "invariant"
    confirmed: bool                      # re-checked rigorously
    explanation: str
    values: Tuple[Tuple[str, Fraction], ...]   # constants and initial state
    trace: Trace = field(compare=False, repr=False)
    violated: str = ""
    at_time: float = 0.0
    index: int = -1                      # the trace point where it is violated

    def decisions(self) -> list:
        """The run's decisions up to the violation (a batch run records a
        whole campaign's worth, the violation may come earlier)."""
        ds = list(self.trace.decisions)
        if not 0 <= self.index < len(self.trace.points):
            return ds
        p = self.trace.points[self.index]
        if p.flow >= 0:
            odes = [k for k, d in enumerate(ds) if d[0] == "ode"]
            return ds[:odes[p.flow] + 1] if p.flow < len(odes) else ds
        return ds[:p.decided] if p.decided >= 0 else ds


@dataclass(frozen=True, kw_only=True)
class FuzzResult:
    file: str
    entry: str
    examples: int                        # runs tried (accepted initial states)
    drawn: int                           # initial states drawn (accepted or not)
    steps: int                           # flows simulated
    seconds: float
    seed: int
    violation: Optional[Violation] = None
    artefacts: int = 0                   # float violations that did not confirm
    repaired: int = 0                    # accepted starts that were solved into the assumptions
    engine: str = "hypothesis"           # the phase that found the violation (or ran last)
    lanes: int = 0                       # batch lanes run (0: no batch phase)
    phases: Tuple[str, ...] = ("hypothesis",)
    message: str = ""
    # runs and seconds to the first confirmed violation, before shrinking
    examples_to_find: Optional[int] = None
    seconds_to_find: Optional[float] = None

    @property
    def acceptance(self) -> float:
        return self.examples / self.drawn if self.drawn else 0.0


def loop_invariant(program: ir.Program) -> Optional[ir.Formula]:
    """The annotated invariant of the program's one top-level loop (its
    ``@invariant`` conjuncts joined), or None: none annotated, or not
    exactly one loop at the top."""
    loops = [program] if isinstance(program, ir.Loop) else []
    if isinstance(program, ir.Seq):
        a, rest = program.first, program.second
        while True:
            if isinstance(a, ir.Loop):
                loops.append(a)
            if not isinstance(rest, ir.Seq):
                if isinstance(rest, ir.Loop):
                    loops.append(rest)
                break
            a, rest = rest.first, rest.second
    if len(loops) != 1 or not loops[0].invariants:
        return None
    inv = loops[0].invariants[0]
    for f in loops[0].invariants[1:]:
        inv = ir.And(inv, f)
    return inv


def _first_false(f: Optional[ir.Formula], trace: Trace, ends: List[int]) -> Optional[int]:
    """The first end-capable point where ``f`` fails beyond rounding, all
    points evaluated at once (numpy arrays)."""
    if f is None or not ends:
        return None
    names = {k for i in ends for k, _ in trace.points[i].state}
    env = {}
    for n in names:
        env[n] = np.array([float(dict(trace.points[i].state).get(n, np.nan)) for i in ends])
    # each value's rounding is that of the largest it took in the run, and a
    # value below the rounding of the run's largest quantity is zero (w = 0
    # held exactly is computed as -7e-18 by a closed form with u/c in it)
    scale = {n: float(np.nanmax(np.abs(v))) if np.isfinite(v).any() else 0.0
             for n, v in env.items()}
    floor = ZERO_TOL * max([1.0] + [x for x in scale.values() if np.isfinite(x)])
    env = {n: np.where(np.abs(v) < floor, 0.0, v) for n, v in env.items()}
    ok = np.broadcast_to(np.asarray(fformula(f, env, FUZZ_TOL, scale), dtype=bool),
                         (len(ends),))
    bad = np.nonzero(~ok)[0]
    return ends[int(bad[0])] if len(bad) else None


def fuzz_model(model, examples: int = DEFAULT_EXAMPLES, seed: int = DEFAULT_SEED,
               depth: int = DEFAULT_DEPTH, file: str = "", invariant: bool = True,
               deadline: float = 0.0, on_example=None) -> FuzzResult:
    """Search ``model``'s Problem for a run violating its postcondition (or
    its annotated loop invariant) with ``examples`` Hypothesis examples.
    ``deadline`` (time.monotonic(), 0: none): the campaign ends after the
    run going on then, like a spent shrinking budget; ``on_example()`` is
    called after every run (a progress bar)."""
    from . import replay as rp
    t0 = time.perf_counter()
    parts = problem_parts(model.problem)
    if parts is None:
        return FuzzResult(file=file, entry=model.name, examples=0, drawn=0, steps=0,
                          seconds=0.0, seed=seed,
                          message="not fuzzed: the Problem is not assumptions -> [program] post")
    assumptions, program, post = parts
    inv = loop_invariant(program) if invariant else None
    names = sorted((set(model.constants) | set(model.state_vars) | free_symbols(assumptions))
                   - set(model.functions))
    signs = _sign_facts(assumptions)
    stats = {"drawn": 0, "accepted": 0, "steps": 0, "artefacts": 0, "repaired": 0, "boundary": 0}
    found: List[_Found] = []
    artefacts: list = []
    budget = _ShrinkBudget(HYPOTHESIS_SHRINKS, HYPOTHESIS_SHRINK_SECONDS, deadline)

    def value_for(n):
        s = signs.get(n)
        if s == "pos":
            return _magnitudes().filter(lambda q: q > 0)
        if s == "nonneg":
            return _magnitudes()
        return _signed()

    strategies = {n: value_for(n) for n in names}

    boundaries = [c for c in conjuncts(assumptions)
                  if isinstance(c, ir.Cmp) and c.op in ("<=", ">=")]

    def solve_for(values, x, extra=()):
        fixed = [ir.Cmp("=", ir.Var(n), ir.Number(v)) for n, v in sorted(values.items())
                 if n != x]
        res = z3backend.check_valid(tuple(fixed) + (assumptions,) + tuple(extra), ir.FalseF(),
                                    0.5)
        if res.status != "invalid" or res.approximate:
            return None
        got = dict(res.model).get(x)
        if got is None or got.rational is None:
            return None
        out = dict(values)
        out[x] = got.rational
        return out

    def on_boundary(values, data):
        """A start on the boundary of a non-strict assumption (M = d for
        M <= d): where event-triggered models switch, and where their bugs
        live. One drawn variable is solved for with Z3."""
        c = data.draw(st.sampled_from(boundaries), label="boundary")
        free = sorted(free_symbols(c) & set(values))
        if not free:
            return None
        x = data.draw(st.sampled_from(free), label="solve for")
        return solve_for(values, x, (ir.Cmp("=", c.left, c.right),))

    def repaired(values, data):
        """Where a drawn state misses the assumptions, free one variable of
        a failing conjunct (drawn) and let Z3 solve the assumptions for it
        with the others fixed: most draws then become usable."""
        bad = []
        for c in conjuncts(assumptions):
            try:
                if rformula(c, values) is not True:
                    bad.append(c)
            except (NotRigorous, NotSimulable, ZeroDivisionError):
                return None
        free = sorted({x for c in bad for x in free_symbols(c)} & set(values))
        if not free:
            return None
        x = data.draw(st.sampled_from(free), label="solve for")
        return solve_for(values, x)

    def run_one(values, data):
        stats["drawn"] += 1
        if boundaries and data.draw(st.integers(0, 2), label="start on a boundary") == 2:
            b = on_boundary(values, data)
            if b is not None:
                values = b
                stats["boundary"] += 1
        try:
            ok = rformula(assumptions, values)
        except (NotRigorous, NotSimulable, ZeroDivisionError):
            ok = None
        if ok is not True:
            values = repaired(values, data) if ok is False else None
            if values is None:
                from hypothesis import assume
                assume(False)
            stats["repaired"] += 1
        stats["accepted"] += 1
        draws = _Draws(data, depth)
        try:
            sim = Simulator(draws, HORIZON, numeric=False, fast=True)
            sim.plot_points = 24           # the closest approaches are added (watch)
            sim.watch = tuple(x for x in (post, inv) if x is not None)
            trace = sim.run(program, dict(values),
                            draws.iterations(None) if isinstance(program, ir.Loop) else 1)
        except (NotSimulable, NotRigorous, ValueError, ZeroDivisionError, OverflowError):
            return
        finally:
            stats["steps"] += draws.steps
        ends = [i for i, p in enumerate(trace.points) if p.end]
        for kind, f in (("postcondition", post), ("invariant", inv)):
            i = _first_false(f, trace, ends)
            if i is not None:
                # confirmed here, so that Hypothesis shrinks real violations
                # only, never towards a float artefact on a boundary
                ok, why, _ = rp.confirm_point(program, dict(values), trace, i, f)
                if ok:
                    if "first" not in stats:        # before shrinking: the cost of a find
                        stats["first"] = (stats["accepted"], time.perf_counter() - t0)
                    raise budget.fail(_Found(kind, values, trace, i))
                # a float-only violation is a failure too, so that Hypothesis
                # shrinks it: the smaller runs it tries on the way (fewer
                # switches on event surfaces, round numbers) often confirm,
                # and are kept as a failure of their own
                stats["artefacts"] += 1
                raise budget.fail(_FloatOnly(kind, values, trace, i, why))

    # quiet: Hypothesis's own messages (its shrinking-time warning) are not
    # the user's concern; the result says what was found
    @settings(max_examples=examples, database=None, deadline=None, derandomize=False,
              verbosity=Verbosity.quiet,
              phases=[Phase.generate, Phase.shrink], report_multiple_bugs=True,
              suppress_health_check=list(HealthCheck))
    @hseed(seed)
    @given(st.fixed_dictionaries(strategies), st.data())
    def search(values, data):
        try:
            run_one(values, data)
        finally:
            # after the run has drawn everything it draws (Hypothesis checks
            # that a run draws the same from the same choices), so that
            # ending the campaign here replaces its outcome consistently
            if on_example is not None:
                on_example()
            budget.check()

    try:
        search()
    except _BudgetSpent:
        # shrinking a find for minutes would make the default budget
        # unusable; a partly shrunk find is still a confirmed one
        if budget.found is not None:
            found.append(budget.found)
        elif budget.float_only is not None:
            e = budget.float_only
            artefacts.append((e.kind, e.values, e.trace, e.index, e.why))
    except _Found as e:
        found.append(e)
    except _FloatOnly as e:
        artefacts.append((e.kind, e.values, e.trace, e.index, e.why))
    except BaseExceptionGroup as g:      # several distinct failures: prefer a confirmed one
        confirmed, other = g.split(_Found)
        if confirmed is not None:
            found.append(confirmed.exceptions[0])
        floats = other.split(_FloatOnly)[0] if other is not None else None
        if floats is not None:
            e = floats.exceptions[0]
            artefacts.append((e.kind, e.values, e.trace, e.index, e.why))
        rest = other.split(_FloatOnly)[1] if other is not None else None
        if rest is not None:
            raise rest
    except Unsatisfiable:
        # every draw missed the assumptions, even after repair: said as such
        # below (no accepted example), never as "no violation"
        pass
    seconds = time.perf_counter() - t0
    if not stats["accepted"] and not found:
        return FuzzResult(file=file, entry=model.name, examples=0, drawn=stats["drawn"],
                          steps=0, seconds=seconds, seed=seed,
                          message="no drawn initial state satisfied the assumptions (they may "
                                  "be unsatisfiable): nothing was run")
    base = dict(file=file, entry=model.name, examples=stats["accepted"], drawn=stats["drawn"],
                steps=stats["steps"], seconds=seconds, seed=seed, repaired=stats["repaired"])
    from .replay import failing_conjunct
    if not found:
        if not artefacts:
            return FuzzResult(**base)
        kind, values, trace, i, why = artefacts[0]
        f = post if kind == "postcondition" else inv
        p = trace.points[i]
        what = failing_conjunct(f, {k: float(v) for k, v in p.state})
        expl = (f"a float run violates `{what}` ({kind}) at t = {p.time:.6g}, but the rigorous "
                f"re-check does not confirm it ({why}): a numerical artefact")
        return FuzzResult(**base, artefacts=stats["artefacts"], message=expl)
    e = found[0]
    f = post if e.kind == "postcondition" else inv
    p = e.trace.points[e.index]
    what = failing_conjunct(f, {k: float(v) for k, v in p.state})
    ok, why, _ = rp.confirm_point(program, dict(e.values), e.trace, e.index, f)
    when = rp.onset(e.trace, e.index, f)
    vals = tuple(sorted(e.values.items()))
    if ok:
        expl = (f"from a state satisfying the Problem's assumptions the run violates "
                f"`{what}` ({e.kind}) from t = {when:.6g}; confirmed {why}")
    else:                      # cannot happen: only confirmed finds are raised
        expl = f"the shrunk run no longer confirms ({why})"
    first = stats.get("first", (None, None))
    return FuzzResult(**base, violation=Violation(kind=e.kind, confirmed=ok, explanation=expl,
                                                  values=vals, trace=e.trace, violated=what,
                                                  at_time=when, index=e.index),
                      artefacts=stats["artefacts"], examples_to_find=first[0],
                      seconds_to_find=first[1])


def _confirmed_run(program, assumptions, post, vals, decisions, depth):
    """The rigorous check of one run from ``vals`` with recorded decisions:
    (trace, index, how) when it is a confirmed violation, else None."""
    from . import replay as rp
    from .simulate import Given
    try:
        if assumptions is not None and rformula(assumptions, vals) is not True:
            return None
        tr = Simulator(Given(decisions), HORIZON, numeric=False).run(program, dict(vals), depth)
    except (NotSimulable, NotRigorous, ValueError, ZeroDivisionError, OverflowError):
        return None
    i = _first_false(post, tr, [k for k, p in enumerate(tr.points) if p.end])
    if i is None:
        return None
    ok, why, _ = rp.confirm_point(program, dict(vals), tr, i, post)
    return (tr, i, why) if ok else None


SHRINK_TRIALS = 150         # re-runs a batch find's shrinking may spend (deterministic)
SHRINK_SECONDS = 30.0       # and a wall-clock safety net


def _shrink(check, params, best):
    """A batch find made readable, as Hypothesis would: each parameter of
    the run (a drawn value, a repaired value's distance from its boundary,
    a ``:= *`` value) in turn replaced by the simplest nearby number (0, integers,
    halves, quarters, tenths) for which ``check`` still gives a confirmed
    violation. Every accepted step is re-confirmed rigorously, so shrinking
    can cost a find readability but never soundness."""
    t0 = time.perf_counter()
    cur = dict(params)
    trials = 0
    for _ in range(2):
        changed = False
        for key in sorted(cur, key=repr):
            x = cur[key]
            options = [Fraction(0)] if x != 0 else []
            for den in (1, 2, 4, 10):
                for q in (Fraction(math.floor(x * den), den), Fraction(math.ceil(x * den), den)):
                    if q != x and q not in options:
                        options.append(q)
            for q in options:
                trials += 1
                if trials > SHRINK_TRIALS or time.perf_counter() - t0 > SHRINK_SECONDS:
                    return best
                trial = dict(cur)
                trial[key] = q
                got = check(trial)
                if got is not None:
                    cur, changed, best = trial, True, got
                    break
        if not changed:
            break
    return best


def fuzz_campaign(model, examples: int = DEFAULT_EXAMPLES, seed: int = DEFAULT_SEED,
                  depth: int = DEFAULT_DEPTH, file: str = "",
                  lanes: int = DEFAULT_LANES, deadline: float = 0.0,
                  on_example=None) -> FuzzResult:
    """The default budget of ``fuzz``: ``examples`` Hypothesis examples
    (shrunk finds, postcondition and loop invariant), then, when they find
    no confirmed violation of the postcondition, a batch of ``lanes``
    vectorised runs (``batch_campaign``; programs without a parametric
    closed form are not batched). Both phases only propose; each find is
    confirmed rigorously. The result's counts add up both phases.
    ``deadline``, ``on_example``: as ``fuzz_model`` (a spent deadline also
    skips the batch phase)."""
    if examples <= 0:
        return batch_campaign(model, lanes, seed, depth, file)
    r = fuzz_model(model, examples, seed, depth, file, deadline=deadline,
                   on_example=on_example)
    if lanes <= 0 or (r.violation is not None and r.violation.confirmed
                      and r.violation.kind == "postcondition") \
            or (deadline and time.monotonic() > deadline):
        return r
    b = batch_campaign(model, lanes, seed, depth, file)
    seconds = r.seconds + b.seconds
    if b.violation is None:
        note = " ".join(m for m in (r.message, b.message) if m)
        return replace(r, examples=r.examples + b.examples, drawn=r.drawn + b.drawn,
                       steps=r.steps + b.steps, artefacts=r.artefacts + b.artefacts,
                       seconds=seconds, lanes=b.lanes or lanes, message=note,
                       phases=("hypothesis", "batch"))
    return replace(b, phases=("hypothesis", "batch"), examples=r.examples + b.examples, drawn=r.drawn + b.drawn,
                   steps=r.steps + b.steps, seconds=seconds, artefacts=r.artefacts + b.artefacts,
                   examples_to_find=r.examples + (b.examples_to_find or 0),
                   seconds_to_find=r.seconds + (b.seconds_to_find or b.seconds))


def batch_campaign(model, lanes: int = DEFAULT_LANES, seed: int = DEFAULT_SEED,
                   depth: int = DEFAULT_DEPTH, file: str = "", candidates: int = 10) -> FuzzResult:
    """``fuzz --batch``: one vectorised run of ``lanes`` random runs
    (``dynamics.batch``, initial states repaired into the assumptions),
    then up to ``candidates`` lanes that broke the postcondition rebuilt in
    rationals, re-run alone from their recorded decisions and re-checked
    rigorously; the first confirmed one is shrunk and is the violation."""
    from . import batch
    from . import replay as rp
    t0 = time.perf_counter()
    parts = problem_parts(model.problem)
    if parts is None:
        return FuzzResult(file=file, entry=model.name, examples=0, drawn=0, steps=0,
                          seconds=0.0, seed=seed,
                          message="not fuzzed: the Problem is not assumptions -> [program] post")
    assumptions, program, post = parts
    names = sorted((set(model.constants) | set(model.state_vars)) - set(model.functions))
    rng = np.random.default_rng(seed)
    init = batch.initial_states(names, assumptions, lanes, rng)
    try:
        r = batch.BatchSimulator(lanes, seed).run(program, init.env, init.started, depth, post)
    except NotSimulable as e:
        return FuzzResult(file=file, entry=model.name, examples=0, drawn=lanes, steps=0,
                          seconds=time.perf_counter() - t0, seed=seed,
                          message=f"not batched: {e}", engine="batch", lanes=lanes,
                          phases=("batch",))
    found, artefacts, first = None, 0, None
    for lane in np.nonzero(r.violated)[0][:candidates]:
        # the float check let the lane start and fail; only the exact run counts
        vals = init.exact(int(lane))
        got = _confirmed_run(program, assumptions, post, vals, r.decisions(int(lane)), depth)
        if got is None:
            artefacts += 1
            continue
        first = time.perf_counter() - t0
        decisions = r.decisions(int(lane))

        def check(params, lane=int(lane), decisions=decisions):
            v = init.rebuild(params, lane)
            # the `:= *` values are shrunk too; durations are not (most stop
            # at an event, which moves with the state)
            ds = [("any", d[1], float(params[("any", k)])) if ("any", k) in params else d
                  for k, d in enumerate(decisions)]
            got = _confirmed_run(program, assumptions, post, v, ds, depth)
            return None if got is None else (v,) + got
        params = dict(init.parameters(int(lane)))
        params.update({("any", k): Fraction(d[2]) for k, d in enumerate(decisions)
                       if d[0] == "any"})
        found = _shrink(check, params, (vals,) + got)
        break
    base = dict(file=file, entry=model.name, examples=int(init.started.sum()), drawn=lanes,
                steps=r.steps, seconds=time.perf_counter() - t0, seed=seed, artefacts=artefacts,
                repaired=init.repaired, engine="batch", lanes=lanes,
                phases=("batch",))
    if found is None:
        msg = (f"batch: {int(r.violated.sum())} lanes broke the postcondition in floating "
               f"point, none of the {artefacts} re-checked confirmed" if r.violated.any() else "")
        return FuzzResult(**base, message=msg)
    from .replay import failing_conjunct
    vals, tr, i, why = found
    p = tr.points[i]
    what = failing_conjunct(post, {k: float(v) for k, v in p.state})
    when = rp.onset(tr, i, post)
    expl = (f"from a state satisfying the Problem's assumptions the run violates `{what}` "
            f"(postcondition) from t = {when:.6g}; confirmed {why}")
    return FuzzResult(**base, violation=Violation(kind="postcondition", confirmed=True,
                                                  explanation=expl,
                                                  values=tuple(sorted(vals.items())), trace=tr,
                                                  violated=what, at_time=when, index=i),
                      examples_to_find=int(init.started.sum()), seconds_to_find=first)
