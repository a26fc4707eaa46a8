"""The rigorous executor: the one place a run of a hybrid program is
re-checked before it may refute a Problem (the refuting side of the
trusted core, see docs/ARCHITECTURE.md).

``run(program, start, decisions)`` executes ``program`` from the exact
state ``start`` with every open decision given, in execution order:

- ``("choice", k)``: alternative ``k`` (1-based) of a choice ``a ++ b ++ ...``;
- ``("any", var, value)``: the value of ``var := *``;
- ``("ode", tau, ...)``: the duration of a flow (extra fields are the
  caller's: BMC keeps the flow's key there);
- ``("loop", n)``: the number of iterations of a loop;
- ``("ode-root", lo, hi)``: the run's last flow stops at a time t* in
  ``[lo, hi]`` (rationals, ``0 <= lo < hi``) where an equation of the
  goal crosses zero: a violation that lasts one instant (``x != 2`` failing
  at t = sqrt(2)). The domain must hold on the whole of ``[0, hi]``;
  nothing may run after that flow; the goal counts as violated only when
  some comparison ``L op R`` of it has ``L - R`` (continuous along the
  closed form) of certainly opposite signs at ``lo`` and ``hi``, so that
  it is 0 at some t* there (the intermediate value theorem), and the goal
  is certainly false with that comparison read at ``L = R`` and every
  other one enclosed over ``[lo, hi]``.

Decisions are read strictly: a missing decision, one of another kind than
the program needs, a choice index outside ``1..len(alternatives)``, a
negative duration, a loop count that is not a natural number, a value that
is not exact (a float) and decisions left over at the end all reject the
run. Nothing falls back to a default: a default would run a program other
than the one the proposer described. A test must be *certainly* true; a
flow's evolution domain must hold on the whole of ``[0, tau]`` (Z3 over
the rationals for polynomial flows from a rational state, interval
subdivision with mpmath for exponential ones), and a flow of duration 0
needs its domain at its start only. Values are ``Fraction`` while
arithmetic is exact and outward-rounded ``mpmath.iv`` intervals after an
exponential flow (``rigorous``); comparisons are three-valued and only a
certain answer counts.

``confirm`` runs and then decides a goal at the end: that a formula is
certainly false there (a violation) or certainly true (a reachability
witness), and whether the start satisfies the assumptions.

Everything that proposes runs (the replay of a solver's model, the
falsification search, Hypothesis fuzzing and its batch phase, bounded model
checking) comes here; none of them may call a run confirmed on its own.

What it must never do: decide anything on floats (no numpy, no scipy, no
float simulation is imported here), fall back to a default decision, or
say a run is confirmed when any check was undecided.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Dict, List, Optional, Sequence, Tuple

from mpmath import iv

from ..frontend import ir, printer
from ..frontend.walk import conj, conjuncts, constant_value, nodes, substitute, term_symbols
from ..logic.lie import NotDifferentiable, lie_derivative, to_ir, to_rat
from . import rigorous
from .closedform import TIME, exact_closed_form, inputs_of
from .rigorous import Interval, NotRigorous, NotSimulable, rcmp, rformula, rterm

MAX_ITERATIONS = 100_000     # a loop count beyond this is no run a proposer meant
MAX_PIECES = 4000            # interval pieces to show an exponential flow's domain
DOMAIN_SECONDS = 10          # Z3's limit on a polynomial flow's domain check


class Rejected(Exception):
    """The run is not confirmed: the decisions do not fit the program, a
    test or a domain is false or undecided, or a value cannot be enclosed."""


class FlowLeftDomain(Rejected):
    """A flow's domain does not hold on the whole of ``[0, tau]``. Carries
    the flow, its start state, its duration and its decision, so that a
    proposer (BMC) can add the instant where the domain fails."""

    def __init__(self, why: str, *, ode: ir.ODE, env: Dict[str, object], tau: Fraction,
                 decision: tuple):
        super().__init__(why)
        self.ode, self.env, self.tau, self.decision = ode, env, tau, decision


@dataclass(frozen=True, kw_only=True)
class FlowStep:
    """One flow of a confirmed run: its iteration of the outermost loop,
    when it started, how long it lasted, the state at its end (as text)."""
    iteration: int
    start_time: Fraction
    duration: Fraction
    state: Tuple[Tuple[str, str], ...]


@dataclass(frozen=True, kw_only=True)
class Run:
    """The end of a rigorous run: the final state (exact or intervals) and
    each flow taken."""
    final: Tuple[Tuple[str, object], ...]
    steps: Tuple[FlowStep, ...]
    root: Optional["RootStop"] = None       # the last flow stops at a crossing

    @property
    def env(self) -> Dict[str, object]:
        return dict(self.final)

    @property
    def exact(self) -> bool:
        return all(isinstance(v, Fraction) for _, v in self.final)

    @property
    def arithmetic(self) -> str:
        return ("in exact rational arithmetic" if self.exact
                else "with interval arithmetic (mpmath, outward rounding)")


@dataclass(frozen=True, kw_only=True)
class Confirmation:
    """What ``confirm`` found. ``ok``: the run is valid and the goal holds at
    its end for certain; ``initial``: the start satisfies the assumptions
    (None: none given, or undecided); ``refutes`` is the conjunction a
    counterexample needs."""
    ok: bool
    why: str                                    # how it was confirmed, or why not
    final: Tuple[Tuple[str, str], ...] = ()     # the final state, as text
    steps: Tuple[FlowStep, ...] = ()
    violated: str = ""                          # a conjunct of the formula false at the end
    initial: Optional[bool] = None
    left_domain: Optional[FlowLeftDomain] = None
    run: Optional[Run] = None

    @property
    def refutes(self) -> bool:
        return self.ok and self.initial is True


def show_value(v) -> str:
    """A rigorous value as text: a fraction, or an interval "[lo, hi]" with
    outward-rounded ends."""
    if isinstance(v, Fraction):
        return str(v)
    return iv.nstr(v, 17)


def alternatives(a: ir.Program) -> List[ir.Program]:
    """The alternatives of a (right-nested) choice ``a ++ b ++ c``, in the
    order written; decisions number them from 1."""
    alts = []
    while isinstance(a, ir.Choice):
        alts.append(a.left)
        a = a.right
    return alts + [a]


def problem_parts(problem: ir.Formula):
    """``A1 -> A2 -> [program] P`` as (assumptions, program, post), or None."""
    assumptions = []
    f = problem
    while isinstance(f, ir.Imply):
        assumptions.append(f.left)
        f = f.right
    if not isinstance(f, ir.Box):
        return None
    return conj(assumptions), f.program, f.body


# ------------------------------------------------------------ the run
def _exact(x, what: str) -> Fraction:
    # bool is an int; a float is no exact value (it is a proposer's rounding)
    if isinstance(x, bool) or not isinstance(x, (Fraction, int)):
        raise Rejected(f"{what} is not an exact rational ({type(x).__name__})")
    return Fraction(x)


def _start_value(x):
    if isinstance(x, Interval):
        return x
    return _exact(x, "a start value")


@dataclass(frozen=True)
class RootStop:
    """A last flow stopped somewhere in ``[lo, hi]``: its closed form, the
    state where it started, and the interval."""
    form: object                       # closedform.ExactForm
    start: Tuple[Tuple[str, object], ...]
    lo: Fraction
    hi: Fraction


class _Decisions:
    def __init__(self, decisions: Sequence[tuple]):
        self.queue = list(decisions)
        self.root: Optional[RootStop] = None

    def peek_kind(self) -> Optional[str]:
        d = self.queue[0] if self.queue else None
        return d[0] if isinstance(d, tuple) and d else None

    def next(self, kind: str) -> tuple:
        if not self.queue:
            raise Rejected(f"no decision for a {kind} (the decisions ran out)")
        d = self.queue[0]
        if not isinstance(d, tuple) or not d or d[0] != kind:
            head = d[0] if isinstance(d, tuple) and d else repr(d)
            raise Rejected(f"the decisions do not fit the program: a {head} decision "
                           f"where the program has a {kind}")
        if len(d) < (3 if kind == "any" else 2):
            raise Rejected(f"a {kind} decision without its value")
        return self.queue.pop(0)


def run(program: ir.Program, start: Dict[str, object], decisions: Sequence[tuple]) -> Run:
    """Execute ``program`` rigorously from ``start`` with every decision
    given (see the module docstring). Raises ``Rejected`` (or its
    ``FlowLeftDomain``) when the run is not certainly a run."""
    env = {k: _start_value(v) for k, v in start.items()}
    src = _Decisions(decisions)
    steps: List[FlowStep] = []
    clock = [Fraction(0)]
    try:
        _execute(program, env, src, steps, clock, 0, True)
    except (NotRigorous, NotSimulable, ZeroDivisionError, OverflowError) as e:
        raise Rejected(f"not rigorously executable: {e}") from None
    except RecursionError:
        # a closed form too deep for the recursive walkers (substitute, to_rat)
        raise Rejected("not rigorously executable: a term too deeply nested") from None
    if src.queue:
        raise Rejected(f"the decisions do not fit the program: {len(src.queue)} left over")
    return Run(final=tuple(sorted(env.items())), steps=tuple(steps), root=src.root)


_STATEMENTS = (ir.Assign, ir.AssignAny, ir.Test, ir.ODE)


def _execute(a, env, src: _Decisions, steps, clock, iteration: int, top: bool):
    if src.root is not None and isinstance(a, _STATEMENTS):
        raise Rejected("a flow stopped at a crossing must end the run")
    if isinstance(a, ir.Assign):
        env[a.var] = rigorous.rterm(a.term, env)
    elif isinstance(a, ir.AssignAny):
        d = src.next("any")
        env[a.var] = _exact(d[2], f"the value for {a.var} := *")
    elif isinstance(a, ir.Test):
        r = rformula(a.cond, env)
        if r is not True:
            raise Rejected(f"test `{printer.formula(a.cond)}` is "
                           f"{'false' if r is False else 'undecided'} in the rigorous run")
    elif isinstance(a, ir.Seq):
        _execute(a.first, env, src, steps, clock, iteration, top)
        _execute(a.second, env, src, steps, clock, iteration, top)
    elif isinstance(a, ir.Choice):
        alts = alternatives(a)
        k = src.next("choice")[1]
        # alts[k - 1] with k = 0 would run the last alternative
        if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= len(alts):
            raise Rejected(f"a choice outside the program's alternatives ({k!r} of "
                           f"{len(alts)})")
        _execute(alts[k - 1], env, src, steps, clock, iteration, top)
    elif isinstance(a, ir.Loop):
        n = src.next("loop")[1]
        if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= MAX_ITERATIONS:
            raise Rejected(f"a loop count out of range ({n!r})")
        for i in range(n):
            # the outermost loop numbers the flows' iterations
            _execute(a.body, env, src, steps, clock, i + 1 if top else iteration, False)
    elif isinstance(a, ir.ODE) and src.peek_kind() == "ode-root":
        d = src.queue.pop(0)
        if len(d) < 3:
            raise Rejected("an ode-root decision without its interval")
        lo, hi = _exact(d[1], "a crossing's lower end"), _exact(d[2], "a crossing's upper end")
        if not 0 <= lo < hi:
            raise Rejected("a crossing interval must have 0 <= lo < hi")
        before = dict(env)
        try:
            flow(a, env, hi)          # the domain on the whole of [0, hi]
        except FlowLeftDomain as e:
            raise FlowLeftDomain(str(e), ode=a, env=before, tau=hi, decision=d) from None
        ins = inputs_of(a)
        cf = exact_closed_form(a, {n: before[n] for n in ins})
        span = iv.mpf([rigorous.to_interval(lo).a, rigorous.to_interval(hi).b])
        at = {x: before[x] for x, _ in cf.exprs}
        at[TIME.name] = span
        env.update({x: rterm(e, at) for x, e in cf.exprs})   # enclosures over [lo, hi]
        src.root = RootStop(cf, tuple(sorted(before.items())), lo, hi)
        steps.append(FlowStep(iteration=iteration, start_time=clock[0], duration=hi,
                              state=tuple(sorted((k, show_value(v)) for k, v in env.items()))))
    elif isinstance(a, ir.ODE):
        d = src.next("ode")
        tau = _exact(d[1], "a flow duration")
        if tau < 0:
            raise Rejected("a negative flow duration")
        before = dict(env)
        try:
            flow(a, env, tau)
        except FlowLeftDomain as e:
            raise FlowLeftDomain(str(e), ode=a, env=before, tau=tau, decision=d) from None
        steps.append(FlowStep(iteration=iteration, start_time=clock[0], duration=tau,
                              state=tuple(sorted((k, show_value(v)) for k, v in env.items()))))
        clock[0] += tau
    else:
        raise Rejected(f"cannot re-check {type(a).__name__} rigorously")


# ------------------------------------------------------------ flows
def flow(a: ir.ODE, env: Dict[str, object], tau: Fraction) -> None:
    """Advance ``env`` along ``a`` for ``tau`` (>= 0), with the domain
    certainly true on the whole of ``[0, tau]``; else raise."""
    dom = a.domain if a.domain is not None else ir.TrueF()

    def left(why):
        return FlowLeftDomain(why, ode=a, env=dict(env), tau=tau, decision=("ode", tau))

    if rformula(dom, env) is not True:
        why = "the domain does not hold at the start of a flow"
        # a flow of duration 0 is no flow to refine an instant of
        raise Rejected(why) if tau == 0 else left(why)
    if tau == 0:
        return                       # a flow of duration 0 changes nothing
    ins = inputs_of(a)
    if any(not isinstance(env.get(n), Fraction) for n in ins):
        raise Rejected("a flow's inputs are not exact")
    cf = exact_closed_form(a, {n: env[n] for n in ins})
    if cf is None:
        raise Rejected("the flow has no verified closed form (numeric only)")
    xs = [x for x, _ in cf.exprs]
    missing = [x for x in xs if x not in env]
    if missing:
        raise Rejected(f"no value for {', '.join(missing)} at the start of a flow")
    base = {x: env[x] for x in xs}
    if isinstance(dom, ir.TrueF):
        pass                         # no domain to show on [0, tau]
    elif cf.kind == "polynomial" and all(isinstance(v, Fraction) for v in base.values()):
        _domain_exact(cf, dom, env, tau, left)
    else:
        _domain_intervals(cf, dom, env, tau, left)
    at = dict(base)
    at[TIME.name] = tau
    new = {x: rterm(e, at) for x, e in cf.exprs}
    env.update(new)


def _domain_exact(cf, dom, env, tau, left):
    """Polynomial flow, rational start: Z3 decides dom on all of [0, tau]."""
    from ..backends import z3backend       # here: the float simulator imports this module
    r = "r#replay"
    sub = {x: ir.Number(v) for x, v in env.items() if isinstance(v, Fraction)}
    sub[TIME.name] = ir.Var(r)
    along = {}
    for x, e in cf.exprs:
        e = substitute(e, sub)
        try:                       # expanded: a polynomial in the time
            along[x] = to_ir(to_rat(e))
        except NotDifferentiable:
            along[x] = e
    fixed = {k: ir.Number(v) for k, v in env.items() if isinstance(v, Fraction)}
    fixed.update(along)
    goal = substitute(dom, fixed)
    rv = ir.Var(r)
    res = z3backend.check_valid((ir.Cmp(">=", rv, ir.Number(Fraction(0))),
                                 ir.Cmp("<=", rv, ir.Number(tau))), goal, DOMAIN_SECONDS)
    if res.status != "valid":
        raise left("the flow leaves its domain before the stopping time (Z3)")


def _along(cf, n: ir.Cmp) -> ir.Term:
    """``L - R`` of a comparison along a closed form: a term in the time."""
    return substitute(ir.BinOp("-", n.left, n.right), dict(cf.exprs))


def _time_derivative(g: ir.Term) -> Optional[ir.Term]:
    """d/dt of a term in the time (exact: lie's rational functions, exp by
    the chain rule), or None where it is no rational function of the time
    and its exponentials."""
    try:
        return lie_derivative(g, {TIME.name: ir.Number(Fraction(1))})
    except (NotDifferentiable, ZeroDivisionError):
        return None


def _domain_intervals(cf, dom, env, tau, left):
    """Exponential flow: cover [0, tau] by pieces on each of which the
    domain holds for certain. Each comparison ``L op R`` of the domain
    becomes g(t) = L - R along the closed form; on a piece [a, b] g is
    enclosed both directly and in mean-value form g(a) + [0, b-a]*g'([a, b]),
    which decides a constraint the flow starts on (g(0) = 0, g' >= 0) where
    the direct enclosure cannot. The direct enclosure is always computed
    (it raises where g divides by an interval around 0), so the mean-value
    form never speaks for a g undefined on the piece."""
    atoms = {}
    for n in nodes(dom):
        if isinstance(n, ir.Cmp) and id(n) not in atoms:
            g = _along(cf, n)
            atoms[id(n)] = (n, g, _time_derivative(g))

    def decide(a: Fraction, b: Fraction):
        t_iv = iv.mpf([rigorous.to_interval(a).a, rigorous.to_interval(b).b])
        at_piece, at_a = dict(env), dict(env)
        at_piece[TIME.name], at_a[TIME.name] = t_iv, a
        width = rigorous.to_interval(b - a)
        signs = {}
        for key, (n, g, dg) in atoms.items():
            direct = rcmp(n.op, rterm(g, at_piece), Fraction(0))
            if direct is None and dg is not None:
                direct = rcmp(n.op, rigorous.radd(rterm(g, at_a),
                                                  rigorous.rmul(iv.mpf([0, width.b]),
                                                                rterm(dg, at_piece))),
                              Fraction(0))
            signs[key] = direct
        return _with_atoms(dom, signs)

    todo = [(Fraction(0), tau)]
    pieces = 0
    while todo:
        lo, hi = todo.pop()
        pieces += 1
        if pieces > MAX_PIECES:
            raise left("could not show the domain on the whole flow within "
                       f"{MAX_PIECES} interval pieces")
        r = decide(lo, hi)
        if r is True:
            continue
        if r is False:             # outside for certain on this whole piece
            raise left("the flow is outside its domain at some time before the stop")
        if hi - lo < tau / 2 ** 40:
            raise left("the domain is undecided at some time of the flow (touches its boundary)")
        mid = (lo + hi) / 2
        todo += [(mid, hi), (lo, mid)]


def _with_atoms(f, signs):
    """Three-valued truth of ``f`` given each comparison's value by identity."""
    if isinstance(f, ir.Cmp):
        return signs[id(f)]
    if isinstance(f, ir.TrueF):
        return True
    if isinstance(f, ir.FalseF):
        return False
    if isinstance(f, ir.Not):
        v = _with_atoms(f.arg, signs)
        return None if v is None else not v
    if isinstance(f, (ir.And, ir.Or, ir.Imply)):
        a, b = _with_atoms(f.left, signs), _with_atoms(f.right, signs)
        if isinstance(f, ir.Imply):
            a = None if a is None else not a
        if isinstance(f, ir.And):
            return False if False in (a, b) else True if a is True and b is True else None
        return True if True in (a, b) else False if a is False and b is False else None
    raise NotRigorous(f"cannot decide a {type(f).__name__} in a domain")


# ------------------------------------------------------ confirmation
def confirm(program: ir.Program, start: Dict[str, object], decisions: Sequence[tuple], *,
            violates: Optional[ir.Formula] = None, reaches: Optional[ir.Formula] = None,
            assumptions: Optional[ir.Formula] = None) -> Confirmation:
    """Run rigorously and decide the goal at the end: ``violates`` certainly
    false there, or ``reaches`` certainly true (exactly one of them). With
    ``assumptions`` the start is checked too (``Confirmation.initial``); a
    counterexample needs ``refutes``. Never raises for a bad run: the
    reason is in ``why`` (and a domain left mid-flow in ``left_domain``)."""
    if (violates is None) == (reaches is None):
        raise ValueError("confirm needs exactly one of violates= and reaches=")
    initial = None
    if assumptions is not None:
        try:
            initial = rformula(assumptions, start)
        except (NotRigorous, NotSimulable, ZeroDivisionError):
            initial = None
    try:
        r = run(program, start, decisions)
    except FlowLeftDomain as e:
        return Confirmation(ok=False, why=str(e), initial=initial, left_domain=e)
    except Rejected as e:
        return Confirmation(ok=False, why=str(e), initial=initial)
    env = r.env
    final = tuple((k, show_value(v)) for k, v in r.final)
    goal = violates if violates is not None else reaches
    want = violates is None
    if r.root is not None:
        if violates is None:
            return Confirmation(ok=False, why="a crossing stop shows violations only",
                                final=final, steps=r.steps, initial=initial, run=r)
        try:
            hit = _violated_at_crossing(r.root, violates)
        except (NotRigorous, NotSimulable, ZeroDivisionError, RecursionError) as e:
            hit = None
            why = f"the goal cannot be decided at the crossing: {e}"
        else:
            why = "no comparison of the goal certainly crosses zero on the interval"
        if hit is None:
            return Confirmation(ok=False, why=why, final=final, steps=r.steps,
                                initial=initial, run=r)
        return Confirmation(ok=True, why=f"{r.arithmetic}, {hit}", final=final,
                            steps=r.steps, violated=printer.formula(violates),
                            initial=initial, run=r)
    try:
        v = rformula(goal, env)
    except (NotRigorous, NotSimulable, ZeroDivisionError) as e:
        return Confirmation(ok=False, why=f"the goal cannot be decided: {e}", final=final,
                            steps=r.steps, initial=initial, run=r)
    if v is not want:
        why = ("interval bounds too wide to decide" if v is None
               else "the formula holds there" if violates is not None
               else "the final state is not in the goal")
        return Confirmation(ok=False, why=why, final=final, steps=r.steps, initial=initial,
                            run=r)
    violated = ""
    if violates is not None:
        bad = [c for c in conjuncts(violates) if _false(c, env)]
        violated = printer.formula(bad[0]) if bad else printer.formula(violates)
    return Confirmation(ok=True, why=r.arithmetic, final=final, steps=r.steps,
                        violated=violated, initial=initial, run=r)


def _continuous(g: ir.Term) -> bool:
    """Is ``g`` (a term in the time) certainly continuous in it: no division
    by anything that depends on the time, no power but natural numbers of
    what does, only exp as a function?"""
    for n in nodes(g):
        if isinstance(n, ir.BinOp) and n.op in ("/", "^"):
            timed = TIME.name in term_symbols(n.right if n.op == "/" else n.left)
            if n.op == "/" and timed:
                return False
            if n.op == "^":
                k = constant_value(n.right)
                if k is None or k.denominator != 1 or (k < 0 and timed):
                    return False
        if isinstance(n, ir.FuncApp) and n.name != "exp":
            return False
    return True


def _violated_at_crossing(root: RootStop, f: ir.Formula) -> Optional[str]:
    """How ``f`` is certainly false at some instant of ``[root.lo, root.hi]``
    (the intermediate value theorem on one comparison), or None."""
    start = dict(root.start)
    span = iv.mpf([rigorous.to_interval(root.lo).a, rigorous.to_interval(root.hi).b])
    atoms = []
    for n in nodes(f):
        if isinstance(n, ir.Cmp) and all(n is not m for m, _ in atoms):
            atoms.append((n, _along(root.form, n)))

    def at(t):
        e = dict(start)
        e[TIME.name] = t
        return e
    over = {id(n): rcmp(n.op, rterm(g, at(span)), Fraction(0)) for n, g in atoms}
    at_zero = {"=": True, "<=": True, ">=": True, "!=": False, "<": False, ">": False}
    for n, g in atoms:
        if not _continuous(g):
            continue
        a, b = rterm(g, at(root.lo)), rterm(g, at(root.hi))
        crosses = (rcmp("<", a, Fraction(0)) is True and rcmp(">", b, Fraction(0)) is True) \
            or (rcmp(">", a, Fraction(0)) is True and rcmp("<", b, Fraction(0)) is True)
        if not crosses:
            continue
        signs = dict(over)
        signs[id(n)] = at_zero[n.op]
        if _with_atoms(f, signs) is False:
            return (f"`{printer.term(n.left)} - ({printer.term(n.right)})` changes sign on "
                    f"[{root.lo}, {root.hi}], so `{printer.formula(n)}` is decided at its "
                    f"zero there, where the goal is false")
    return None


@dataclass(frozen=True, kw_only=True)
class Witness:
    """A run that refutes a Problem, as data: the program, its start, its
    decisions, the formula it violates at the end and the assumptions its
    start satisfies. Proposers attach one to what they found; the checker
    calls ``recheck`` on it before it says ``refuted``."""
    program: ir.Program
    start: Tuple[Tuple[str, object], ...]
    decisions: Tuple[tuple, ...]
    violates: ir.Formula
    assumptions: Optional[ir.Formula]


def recheck(w: Witness) -> Confirmation:
    """``confirm`` on a witness: ``.refutes`` is the answer."""
    return confirm(w.program, dict(w.start), w.decisions, violates=w.violates,
                   assumptions=w.assumptions)


def _false(f, env) -> bool:
    try:
        return rformula(f, env) is False
    except (NotRigorous, NotSimulable, ZeroDivisionError):
        return False
