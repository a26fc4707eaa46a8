"""Replay of a failed obligation with the true dynamics, and its classification.

An invalid obligation comes with a solver model: a state where the rule's
premise fails. The obligation carries how its branch was reached
(``obligations.Replay``): the program (the loop body for a step), which
symbol holds each variable's value at the start, and the decisions taken
on the branch. Replaying runs that branch from the model's start state in
the simulator, with the true flow instead of the proof's cuts, for as long
as the ODE's domain allows (every such state is a possible end of the
body), and checks the loop invariant and the Problem's postcondition along
it. The classification says what the failure means:

- ``genuine counterexample``: the start state satisfies the Problem's
  assumptions and the run violates its postcondition. Re-checked
  rigorously before it is said: the start state, every test, the state at
  the chosen stopping time, and the domain on the whole flow, in rational
  arithmetic (polynomial flows; the domain by Z3 over [0, t]) or with
  mpmath intervals (exponential flows; the domain by interval subdivision).
  Only this class refutes a Problem.
- ``genuine step violation``: the true run from this state breaks the loop
  invariant (or the postcondition, from a state that is not initial): the
  invariant is not inductive, but that alone refutes nothing.
- ``weak proof``: the true run keeps the invariant; the cut or invariant the
  proof used is too weak (e.g. a quadratic position bound that overshoots
  where the true flow turns).
- ``not replayed``: no recipe (a loop's use, an init), or the model is not
  a concrete run (irrational values, numeric-only flows for an exact claim).
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass, field
from fractions import Fraction
from typing import Dict, List, Optional, Tuple

from ..frontend import ir, printer
from ..frontend.walk import conjuncts, free_symbols
from ..logic.obligations import Obligation
from ..results import Classification
from . import execute
from .arith import NotRigorous, NotSimulable, fformula
from .flows import closed_form, inputs_of
from .simulate import DOMAIN_TOL, Given, Point, Simulator, Trace

GENUINE, STEP, WEAK, NONE = (Classification.GENUINE, Classification.STEP,   # the vocabulary's
                             Classification.WEAK, Classification.NONE)

DEFAULT_CONSTANT = Fraction(1)      # a constant the obligation does not mention


@dataclass(frozen=True)
class Replayed:
    """A replay's classification and what it says; the rest by keyword."""
    classification: str
    explanation: str
    _: KW_ONLY
    trace: Optional[Trace] = None
    confirmed: bool = False                    # the violation was re-checked rigorously
    violated: str = ""                         # the conjunct that fails, in .kyx notation
    at_time: Optional[float] = None            # when, on the trace's clock
    start: Tuple[Tuple[str, Fraction], ...] = ()
    final: Tuple[Tuple[str, str], ...] = ()    # the violating state, rigorously (exact or interval)
    defaults: Tuple[str, ...] = ()             # constants the model left open, taken as 1
    # a genuine counterexample's run as data, for the checker's own re-check
    witness: Optional[execute.Witness] = field(default=None, compare=False, repr=False)


class ReplayDecisions(Given):
    """The branch's decisions with the solver's values; an ODE runs to the
    end of its domain when it is the body's last statement (any stopping
    time is a run), else for the model's duration (its clock's advance)."""

    def __init__(self, recipe_decisions, values: Dict[str, Fraction]):
        self.values = values
        super().__init__(recipe_decisions)

    def value(self, var, env):
        d = self._next("any")
        return (self.values.get(d[2], Fraction(0)),) if d else (Fraction(0),)

    def duration(self, ode, env, last):
        d = self._next("ode")
        if d is None or last:
            return None
        dur, ends = d[1], dict(d[2])
        if dur and dur in self.values:
            return max(0.0, float(self.values[dur]))
        for x, rhs in ode.eqs:
            if isinstance(rhs, ir.Number) and rhs.value == 1 and ends.get(x) in self.values:
                return max(0.0, float(self.values[ends[x]] - Fraction(env[x])))
        return None


def _robustly_false(f: ir.Formula, env) -> bool:
    return not bool(fformula(f, env, DOMAIN_TOL))


def _violations(trace: Trace, f: ir.Formula):
    """End-capable points where ``f`` fails beyond rounding, first first."""
    out = []
    for i, p in enumerate(trace.points):
        if p.end and _robustly_false(f, {k: float(v) for k, v in p.state}):
            out.append(i)
    return out


def failing_conjunct(f: ir.Formula, env) -> str:
    """The first conjunct of ``f`` that fails beyond rounding at the float
    state ``env``, in .kyx notation (all of ``f`` if none does alone): for
    explanations; the verdict never reads it."""
    for c in conjuncts(f):
        if _robustly_false(c, env):
            return printer.formula(c)
    return printer.formula(f)


_RANK = {GENUINE: 3, STEP: 2, WEAK: 1, NONE: 0}


def replay(ob: Obligation, model: Tuple[Tuple[str, object], ...], constants,
           horizon: float = 10.0, numeric: bool = True) -> Replayed:
    """Replay ``ob`` from its solver ``model`` (name -> Value) and classify.

    For an obligation about a state along an ODE, that state is tried as a
    start too (the loop body re-run from it): the solver's model says
    most about that state, and a run from it that satisfies the Problem's
    assumptions is as real as any."""
    first = _replay(ob, model, constants, horizon, False, numeric)
    if first.classification == GENUINE or ob.replay is None or not ob.replay.flow_state:
        return first
    second = _replay(ob, model, constants, horizon, True, numeric)
    # only a real run counts from there: the state along the flow breaks
    # the goal by construction, so a step violation from it says nothing
    return second if second.classification == GENUINE else first


def start_env(rec, values: Dict[str, object], constants, from_flow: bool = False):
    """The state a replay starts from: the constants and the start variables
    from the solver's ``values`` (symbol -> value); constants the model
    leaves open are 1, other open names 0. Returns (env, defaulted
    constants), or (None, ()) where ``from_flow`` and the flow state is open."""
    env: Dict[str, object] = {}
    defaults = []
    for c in sorted(constants):
        if c in values:
            env[c] = values[c]
        else:
            env[c] = DEFAULT_CONSTANT
            defaults.append(c)
    for x, sym in rec.start:
        env[x] = values.get(sym, Fraction(0))
    if from_flow:
        for x, sym in rec.flow_state:
            if sym not in values:
                return None, ()
            env[x] = values[sym]
    for f in (rec.invariant, rec.post, rec.assumptions):
        if f is not None:
            for x in sorted(free_symbols(f)):
                env.setdefault(x, values.get(x, Fraction(0)))
    return env, tuple(defaults)


def _replay(ob: Obligation, model, constants, horizon: float, from_flow: bool,
            numeric: bool) -> Replayed:
    rec = ob.replay
    if rec is None:
        why = {"loop init": "an init obligation: the assumptions do not imply the invariant",
               "loop use": "a use obligation: the invariant does not imply the postcondition"}
        return Replayed(NONE, why.get(ob.rule, "this obligation has no branch to replay"))
    values: Dict[str, Fraction] = {}
    durations = {d[1] for d in rec.decisions if d[0] == "ode" and d[1]}
    for name, v in model:
        if v.rational is None and name in durations:
            # an irrational stopping time (a flow stopped on x = 2 at t =
            # sqrt 2): only a guide for the simulated run; the crossing is
            # found again as a root for the executor
            try:
                values[name] = Fraction(v.decimal.lstrip("~"))
                continue
            except ValueError:
                pass
        if v.rational is None:
            return Replayed(NONE, f"the value of {name} is irrational; no exact replay")
        values[name] = v.rational
    env, defaults = start_env(rec, values, constants, from_flow)
    if env is None:
        return Replayed(NONE, "the model leaves the state along the flow open")
    checks = [f for f in (rec.invariant, rec.post) if f is not None]
    known = [float(v) for d in rec.decisions if d[0] == "ode" and d[1] in values
             for v in (values[d[1]],)]
    span = max([horizon] + [2 * k for k in known])
    start = tuple(sorted(env.items()))
    base = dict(start=start, defaults=defaults)
    try:
        sim = Simulator(ReplayDecisions(rec.decisions, values), span, numeric)
        sim.watch = tuple(checks)
        # a loop step may stop before its body runs; a whole program may not
        trace = sim.run(rec.program, dict(env), 1, initial_end=rec.invariant is not None)
    except (NotSimulable, NotRigorous, ValueError, ZeroDivisionError, OverflowError) as e:
        return Replayed(NONE, f"the branch cannot be simulated: {e}", **base)
    if trace.status != "completed":
        return Replayed(WEAK, "the true run from the solver's state does not take this branch "
                              "(a test after a flow fails): the obligation's state is not reached "
                              "by the true dynamics", trace=trace, **base)
    duration = trace.points[-1].time
    post_bad = _violations(trace, rec.post) if rec.post is not None else []
    if not post_bad and rec.post is not None and rec.assumptions is not None:
        # where floats cannot tell: near-margin states and single-instant
        # crossings go to the rigorous executor (which alone decides)
        found = _exact_first(rec, env, trace)
        if found is not None:
            c, ran, ds, i, how = found
            return _genuine(rec, env, trace, ran, ds, c.violated, f"{how}; confirmed {_how(c)}",
                            trace.points[i].time, c.final, base)
    inv_bad = _violations(trace, rec.invariant) if rec.invariant is not None else []
    if post_bad:
        i = post_bad[0]
        p = trace.points[i]
        what = failing_conjunct(rec.post, {k: float(v) for k, v in p.state})
        c, ran, ds = confirm_at(rec.program, env, trace, i, rec.post, rec.assumptions)
        ok, why, final = c.ok, (_how(c) if c.ok else c.why), c.final
        if c.refutes:
            return _genuine(rec, env, trace, ran, ds, what,
                            f"from t = {onset(trace, i, rec.post):.6g}; confirmed {why}",
                            p.time, final, base)
        # the executor decided the assumptions at the start too (c.initial)
        reason = ("the start state is not an initial state of the Problem"
                  if c.initial is False
                  else "the start state's assumptions could not be decided"
                  if c.initial is None
                  else f"the rigorous re-check did not confirm it ({why})")
        return Replayed(STEP, f"the true run from this state violates `{what}` from "
                              f"t = {onset(trace, i, rec.post):.6g}, but {reason}", trace=trace,
                        confirmed=ok, violated=what, at_time=p.time, final=final, **base)
    if inv_bad:
        i = inv_bad[0]
        p = trace.points[i]
        what = failing_conjunct(rec.invariant, {k: float(v) for k, v in p.state})
        ok, why, final = confirm_point(rec.program, env, trace, i, rec.invariant)
        how = f"confirmed {why}" if ok else f"seen numerically ({why})"
        return Replayed(STEP, f"the true run from this invariant state breaks `{what}` from "
                              f"t = {onset(trace, i, rec.invariant):.6g} ({how}): the invariant "
                              f"is not inductive",
                        trace=trace, confirmed=ok, violated=what, at_time=p.time, final=final,
                        **base)
    kept = ", ".join(f"`{printer.formula(f)}`" for f in checks) or "the goal"
    return Replayed(WEAK, f"the true run from the solver's state keeps {kept} at all "
                          f"{sum(p.end for p in trace.points)} states it can stop in over "
                          f"{duration:.6g} time units; the {_what(ob)} is too weak",
                    trace=trace, **base)


def onset(trace: Trace, i: int, f: ir.Formula) -> float:
    """When ``f`` first fails before recorded point ``i`` (on the trace's
    clock): bisection on the flow between the last recorded state where it
    holds and ``i``. Floats, for the explanation; the verdict does not use it."""
    p = trace.points[i]
    if p.flow < 0 or i == 0:
        return p.time
    q = trace.points[i - 1]
    if q.flow != p.flow or _robustly_false(f, {k: float(v) for k, v in q.state}):
        return p.time
    rec = trace.flows[p.flow]
    start = dict(rec.start)
    ins = inputs_of(rec.ode)
    try:
        cf = closed_form(rec.ode, {n: Fraction(start[n]) if isinstance(start[n], Fraction)
                                   else Fraction(repr(float(start[n]))) for n in ins})
    except (NotSimulable, ValueError, TypeError):
        cf = None
    if cf is None:
        return p.time
    t0 = next(x.time for x in trace.points if x.flow == p.flow)
    base = {k: float(v) for k, v in start.items()}
    xs = {x: float(start[x]) for x, _ in rec.ode.eqs}
    lo, hi = q.time - t0, p.time - t0
    for _ in range(60):
        mid = (lo + hi) / 2
        if not lo < mid < hi:
            break
        env = dict(base)
        env.update({x: float(v[0]) for x, v in cf.at([mid], xs).items()})
        if _robustly_false(f, env):
            hi = mid
        else:
            lo = mid
    if hi <= 1e-9 * max(1.0, p.time - t0):
        return t0                   # from the flow's start, up to rounding
    return t0 + hi


def _what(ob: Obligation) -> str:
    if ob.rule == "dW":
        return "domain and cuts the proof kept (dW)"
    if ob.rule in ("dI", "dbx", "barrier", "dI init"):
        return f"induction step of the cut or invariant ({ob.rule})"
    if ob.rule == "solve":
        return ("solved flow's obligation (it holds on every true run from this state; "
                "the failing model is no run, e.g. a domain checked only at the flow's end)")
    return f"invariant or cut used by {ob.rule}"


# ---------------------------------------------------- rigorous re-check
def confirm_point(program, env: Dict[str, Fraction], trace: Trace, index: int,
                  f: ir.Formula):
    """Re-run the trace's decisions rigorously (``execute.confirm``),
    stopping at point ``index``, and decide whether ``f`` is false there.
    Returns (ok, how, final). This only turns the float trace into exact
    decisions (rational stopping times near the float one, the loop's
    iteration count); the executor decides."""
    c, _, _ = confirm_at(program, env, trace, index, f)
    return c.ok, (_how(c) if c.ok else c.why), c.final


def confirm_at(program, env: Dict[str, Fraction], trace: Trace, index: int, f: ir.Formula,
               assumptions: Optional[ir.Formula] = None):
    """``confirm_point`` in full: (confirmation, program, decisions), the
    program and exact decisions the executor ran (for a ``Witness``)."""
    p = trace.points[index]
    decisions = list(trace.decisions)
    # a loop at the top runs as many iterations as the point's: its count is
    # a decision of the run like any other
    head = [("loop", p.iteration)] if isinstance(program, ir.Loop) else []
    if p.flow >= 0:
        # the run ends on flow p.flow at local time p.time - its start
        k = [i for i, d in enumerate(decisions) if d[0] == "ode"][p.flow]
        earlier = [_exact_decision(d, False) for d in decisions[:k]]
        c = execute.Confirmation(ok=False, why="no stopping time tried")
        ds: list = []
        for tau in _times(_local(trace, p), trace, p):
            ds = head + earlier + [("ode", tau)]
            c = execute.confirm(program, env, ds, violates=f, assumptions=assumptions)
            if c.ok:
                return c, program, ds
        return execute.Confirmation(ok=False, why=c.why, initial=c.initial), program, ds
    if index == 0 and not isinstance(program, ir.Loop):
        # the body stops before it runs: the run is the start state alone
        program, decisions = ir.Test(ir.TrueF()), []
    elif p.decided >= 0:
        decisions = decisions[:p.decided]      # the run up to this point only
    ds = head + [_exact_decision(d, True) for d in decisions]
    return execute.confirm(program, env, ds, violates=f, assumptions=assumptions), program, ds


NEAR_MARGIN = 1e-9         # relative: a state this close to failing is checked exactly
MAX_NEAR = 6               # near-margin states re-checked per replay


def _near_margin(trace: Trace, f: ir.Formula) -> List[int]:
    """End-capable points where ``f`` holds in floats but not beyond a
    margin far above rounding: the exact answer may differ (a bound missed
    by 1e-17). The last such point of each flow first (the float run stops
    there on a domain's end), then the others, at most ``MAX_NEAR``."""
    near = [i for i, p in enumerate(trace.points)
            if p.end and not bool(fformula(f, {k: float(v) for k, v in p.state}, -NEAR_MARGIN))]
    last = []
    for i in near:
        fl = trace.points[i].flow
        if last and trace.points[last[-1]].flow == fl and fl >= 0:
            last[-1] = i
        else:
            last.append(i)
    order = last + [i for i in near if i not in last]
    return order[:MAX_NEAR]


def _exact_first(rec, env, trace: Trace):
    """A violation the float run could not see, confirmed by the executor:
    (confirmation, program, decisions, point index, how) or None."""
    for i in _near_margin(trace, rec.post):
        c, ran, ds = confirm_at(rec.program, env, trace, i, rec.post, rec.assumptions)
        if c.refutes:
            return c, ran, ds, i, "at a state the float run put within rounding of the bound"
    from . import roots
    for k, fl in enumerate(trace.flows):
        idx = [i for i, p in enumerate(trace.points) if p.flow == k and p.end]
        if not idx:
            continue
        i = idx[-1]
        p = trace.points[i]
        decisions = list(trace.decisions)
        head = [("loop", p.iteration)] if isinstance(rec.program, ir.Loop) else []
        odes = [j for j, d in enumerate(decisions) if d[0] == "ode"]
        if k >= len(odes):
            break
        earlier = [_exact_decision(d, False) for d in decisions[:odes[k]]]
        try:
            at0 = execute.run(rec.program, env, head + earlier + [("ode", Fraction(0))])
        except execute.Rejected:
            continue
        start = at0.env
        ins = inputs_of(fl.ode)
        if any(not isinstance(start.get(n), Fraction) for n in ins):
            continue
        from .closedform import exact_closed_form
        form = exact_closed_form(fl.ode, {n: start[n] for n in ins})
        if form is None:
            continue
        horizon = Fraction(repr(float(_local(trace, p)))).limit_denominator(10 ** 12)
        for d in roots.crossings(form, start, rec.post, horizon):
            ds = head + earlier + [d]
            c = execute.confirm(rec.program, env, ds, violates=rec.post,
                                assumptions=rec.assumptions)
            if c.refutes:
                where = (f"at the crossing time in [{d[1]}, {d[2]}] (isolated as a root)"
                         if d[0] == "ode-root" else f"at the crossing time {d[1]}")
                return c, rec.program, ds, i, where
    return None


def _genuine(rec, env, trace: Trace, ran, ds, violated, how: str, at_time, final,
             base: dict) -> "Replayed":
    """The replay of a run the executor confirmed to violate the
    postcondition: its witness (program, start, decisions) and what it says."""
    witness = execute.Witness(program=ran, start=tuple(sorted(env.items())),
                              decisions=tuple(ds), violates=rec.post,
                              assumptions=rec.assumptions)
    return Replayed(GENUINE,
                    f"from a state satisfying the Problem's assumptions, the true run of this "
                    f"branch violates `{violated}` {how}", trace=trace, confirmed=True,
                    violated=violated, at_time=at_time, final=final, witness=witness, **base)


def _how(c) -> str:
    return c.why + ", with the domain checked on the whole flow"


def _exact_decision(d: tuple, decimal_durations: bool) -> tuple:
    """A float trace's decision as the executor reads it: exact values.
    Durations become the shortest decimal of the float (the last flow of a
    run: ``_times``) or, before the stopping flow, the float's exact value;
    a float ``:= *`` value its exact value."""
    if d[0] == "ode" and isinstance(d[1], float):
        return ("ode", Fraction(repr(d[1])) if decimal_durations else Fraction(d[1]))
    if d[0] == "any" and isinstance(d[2], float):
        return ("any", d[1], Fraction(d[2]))
    return d


def _local(trace: Trace, p: Point) -> float:
    first = next(q for q in trace.points if q.flow == p.flow)
    return p.time - first.time


def _times(t: float, trace: Trace, p: Point) -> List[Fraction]:
    """Rational stopping times near the float one: the violation lies in an
    open set, so a nearby rational inside the domain usually shows it too."""
    out = []
    for scale in (1, 1 - 1e-9, 1 - 1e-6, 1 - 1e-3, 0.999 * 0.99):
        x = Fraction(repr(float(t * scale))).limit_denominator(10 ** 12)
        if x >= 0 and x not in out:
            out.append(x)
    return out
