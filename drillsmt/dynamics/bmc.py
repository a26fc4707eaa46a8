"""Bounded model checking: real runs of a Problem that break its postcondition
(or reach a goal), found by Z3 on an unrolling of the program.

What it is for. ``A -> [prog] P``: the program is unrolled symbolically (one
SSA version per assignment, a selector variable per choice, a duration per
flow, loops unrolled) and Z3 is asked for a run that starts in ``A`` and
ends in ``!P`` (or in a goal, for reachability witnesses). Depth ``j`` means
exactly ``j`` iterations of the outermost loop (inner loops up to the
maximum depth); depths 0, 1, ..., K are asked in turn, so the first run
found is a shortest one. "At any point, also inside a flow" needs nothing
more: an ODE may stop at any time, so a run whose last flow stops at the
violating instant is a run.

Flows. Each ODE is solved once with its inputs symbolic (``closedform.solve_cases``,
IR closed forms):
- polynomial closed forms are encoded exactly;
- exponential ones (``exp(a*t)``, the angular models) get a fresh variable
  ``E`` per exponential with sound polynomial bounds from Taylor's theorem
  with the Lagrange remainder: for ``z <= 0``
  ``P_{2m+1}(z) <= E <= P_{2m}(z)`` and ``E * P_{2m}(-z) <= 1``; for
  ``z >= 0`` ``E >= P_{2m+1}(z)`` and ``E * (1 - z^(2m+2)/(2m+2)!) <= P_{2m+1}(z)``;
  always ``E > 0``. ``m`` is raised when a candidate does not confirm
  ("tightened on demand").
Domain along the flow: the encoding requires the domain at the flow's start
and end, and at every instant a refinement added for that flow instance
(CEGAR). A candidate is then confirmed by the rigorous executor, which
checks the domain on the whole interval ``[0, t]``: Z3 over rationals for
polynomial flows, interval subdivision with mpmath for exponential ones
(``execute.run``). Where that check fails, the instant at which the float
solution leaves the domain is added as a constraint on that flow instance,
both as an absolute time (``t >= s -> Q(x(s))``) and relative to the
duration (``Q(x(theta*t))``), and Z3 is asked again. Every added constraint
is a necessary condition of a real run, so the encoding stays an
over-approximation of the real runs.

Hard queries. Over symbolic constants, exponentials with symbolic rates
(the angular models) are often beyond Z3 within seconds; there the same
depth is retried with constants fixed (``pin_schedule``). A run found so is
confirmed like any other; an unsat answer with fixed constants settles
nothing, so the depth stays inconclusive. Queries have time limits, so on a
loaded machine a depth may come out inconclusive that settles elsewhere;
the answers given are the same whenever they are given (Z3's seeds are
fixed in z3backend).

What it must never do: call anything "proved", or report a run that was not
confirmed. A run is reported only after the rigorous re-execution from an
initial state (exact rationals; intervals for exp) shows every test, the
domain on every whole flow, the assumptions at the start and the violation
(or the goal) at the end. Z3's answer only proposes candidates. "No
counterexample up to depth K" is said only when Z3 answered unsat for every
depth of the over-approximation (runs that divide by zero are outside it,
and it relies on the closed forms' divisors being non-zero, which the
result lists); otherwise the result is "inconclusive" from the first depth
that was not settled.
"""

from __future__ import annotations

import math
import time
from dataclasses import KW_ONLY, dataclass, field, replace
from fractions import Fraction
from typing import Dict, List, Optional, Tuple

from .. import caches
from ..backends import z3backend
from ..errors import Unsupported
from ..frontend import ir, printer
from ..frontend.walk import conj, constant_value, free_symbols, nodes, substitute
from ..results import BmcStatus
from . import execute
from .closedform import TIME, inputs_of, solve_cases
from .execute import FlowStep as Step, alternatives, problem_parts
from .rigorous import NotSimulable

# numpy, the float simulator and its closed forms (sympy's lambdify) are
# imported where a float is computed (``_violation_instant``,
# ``float_trace``): the search and its confirmation need none of them

DEFAULT_DEPTH = 5
QUERY_TIMEOUT = 20.0       # seconds per Z3 query
MAX_ROUNDS = 8             # refinements (domain instants, Taylor order) per depth
TAYLOR_M = (1, 2, 4, 7)   # P_{2m}, P_{2m+1}: degrees 3, 5, 9, 15

FOUND, NONE_UP_TO, INCONCLUSIVE = BmcStatus.FOUND, BmcStatus.NONE_UP_TO, BmcStatus.INCONCLUSIVE


@dataclass
class BmcResult:
    status: str                     # found | none | inconclusive
    depth: int                      # found: the run's depth; none: K; inconclusive: first open depth
    explanation: str
    _: KW_ONLY
    start: Tuple[Tuple[str, Fraction], ...] = ()
    decisions: Tuple[tuple, ...] = ()
    steps: Tuple[Step, ...] = ()
    final: Tuple[Tuple[str, str], ...] = ()
    how: str = ""                   # how it was confirmed
    per_depth: List[dict] = field(default_factory=list)
    divisors: Tuple[str, ...] = ()  # closed-form divisors assumed non-zero
    trace: object = None            # a float simulator Trace of the run, for plots
    seconds: float = 0.0
    violated: str = ""              # the postcondition's conjunct that fails at the end
    # a counterexample's run as data, for the checker's own re-check
    witness: Optional[execute.Witness] = field(default=None, compare=False, repr=False)

    def to_json(self) -> dict:
        return {
            "status": self.status, "depth": self.depth, "explanation": self.explanation,
            "start": {k: str(v) for k, v in self.start},
            "decisions": [[str(x) for x in d] for d in self.decisions],
            "steps": [{"iteration": s.iteration, "start_time": str(s.start_time),
                       "start_time_decimal": float(s.start_time),
                       "duration": str(s.duration), "duration_decimal": float(s.duration),
                       "state": dict(s.state)} for s in self.steps],
            "final": dict(self.final), "confirmed": self.how,
            "per_depth": self.per_depth, "closed_form_divisors": list(self.divisors),
            "seconds": round(self.seconds, 4),
            **({"violated": self.violated} if self.violated else {}),
        }


# ------------------------------------------------------------ flows
_SOLVED: Dict[int, tuple] = caches.table("bmc: solved ODEs")


def _solution(ode: ir.ODE):
    """The cases of x(t) for each evolving x with the inputs symbolic
    (``closedform.solve_cases``: the general solution where its divisors
    are non-zero, and a solution for each divisor's zero), and whether
    they cover every input value; cached."""
    hit = _SOLVED.get(id(ode))
    if hit is None or hit[0] is not ode:
        try:
            sol = solve_cases({x: rhs for x, rhs in ode.eqs}, [x for x, _ in ode.eqs])
        except (NotSimulable, ZeroDivisionError, TypeError, ValueError):
            sol = None
        hit = _SOLVED[id(ode)] = (ode, sol)
    if hit[1] is None:
        raise Unsupported(f"bmc: a flow without a closed form: {printer.program(ode)}")
    return hit[1]


def _taylor(z: ir.Term, k: int) -> ir.Term:
    out: ir.Term = ir.Number(Fraction(1))
    for i in range(1, k + 1):
        out = ir.BinOp("+", out, ir.BinOp("*", ir.Number(Fraction(1, math.factorial(i))),
                                          ir.BinOp("^", z, ir.Number(Fraction(i)))))
    return out


def exp_bounds(e: ir.Term, z: ir.Term, m: int) -> ir.Formula:
    """Sound polynomial constraints relating ``e`` to exp(z) (see the module
    docstring): every real z and e = exp(z) satisfy them."""
    zero, one = ir.Number(Fraction(0)), ir.Number(Fraction(1))
    nz = ir.Neg(z)
    lo, hi = _taylor(z, 2 * m + 1), _taylor(z, 2 * m)
    neg = conj([ir.Cmp("<=", lo, e), ir.Cmp("<=", e, hi),
                ir.Cmp("<=", ir.BinOp("*", e, _taylor(nz, 2 * m)), one)])
    n = 2 * m + 1
    rem = ir.BinOp("-", one, ir.BinOp("*", ir.Number(Fraction(1, math.factorial(n + 1))),
                                      ir.BinOp("^", z, ir.Number(Fraction(n + 1)))))
    pos = conj([ir.Cmp(">=", e, _taylor(z, n)),
                ir.Cmp("<=", ir.BinOp("*", e, rem), _taylor(z, n)),
                ir.Cmp("<=", ir.BinOp("*", e, _taylor(nz, n)), one)])
    return conj([ir.Cmp(">", e, zero), ir.Imply(ir.Cmp("<=", z, zero), neg),
                 ir.Imply(ir.Cmp(">=", z, zero), pos)])


class _Encoder:
    """The unrolling as IR formulas for z3backend; a decision script to read
    a run back from a model."""

    def __init__(self, depth: int, max_depth: int, instants, m: int, split: bool = True):
        self.depth, self.max_depth, self.instants, self.m = depth, max_depth, instants, m
        self.split = split              # False: the general closed form only, divisors != 0
        self.splittable = False         # some flow has cases the general form leaves out
        self.count = 0
        self.side: List[ir.Formula] = []        # exp bounds, divisor conditions
        self.divisors: Dict[str, ir.Term] = {}
        self.exps = 0
        self.first_loop = True

    def fresh(self, base: str) -> str:
        self.count += 1
        return f"{base}#{self.count}"

    def term(self, t, env):
        return substitute(t, env)

    # closed form (IR) -> solver IR, exponentials replaced by bounded variables
    def sym(self, e: ir.Term, env, at: ir.Term, cache, local=None):
        """The closed-form term ``e`` with the time as ``at``, the initial
        values and inputs from ``env`` and each ``exp`` a fresh variable
        bounded by ``exp_bounds``. ``local``: where a case's own
        constraints go; a divisor then becomes a fresh inverse ``i`` with
        ``d * i = 1`` there (so that the case holds only where d != 0, and
        no x/0 enters the query)."""
        if isinstance(e, ir.Number):
            return e
        if isinstance(e, ir.Var):
            if e.name == TIME.name:
                return at
            return env.get(e.name, e)
        if isinstance(e, ir.Neg):
            return ir.Neg(self.sym(e.arg, env, at, cache, local))
        if isinstance(e, ir.BinOp) and e.op in ("+", "-", "*"):
            return ir.BinOp(e.op, self.sym(e.left, env, at, cache, local),
                            self.sym(e.right, env, at, cache, local))
        if isinstance(e, ir.BinOp) and e.op == "^":
            n = constant_value(e.right)
            if n is None or n.denominator != 1:
                raise Unsupported("bmc: a power with a non-integer exponent in a closed form")
            base = self.sym(e.left, env, at, cache, local)
            if n >= 0:
                return ir.BinOp("^", base, ir.Number(Fraction(n)))
            return self._inverse(ir.BinOp("^", base, ir.Number(Fraction(-n))), local)
        if isinstance(e, ir.BinOp) and e.op == "/":
            num = self.sym(e.left, env, at, cache, local)
            inv = self._inverse(self.sym(e.right, env, at, cache, local), local)
            if isinstance(inv, ir.BinOp) and inv.op == "/":
                return ir.BinOp("/", num, inv.right)
            return ir.BinOp("*", num, inv)
        if isinstance(e, ir.FuncApp) and e.name == "exp" and len(e.args) == 1:
            z = self.sym(e.args[0], env, at, cache, local)
            key = printer.term(z)
            if key not in cache:
                ev = ir.Var(self.fresh("exp"))
                zv = ir.Var(self.fresh("z"))
                self.side.append(ir.Cmp("=", zv, z))
                self.side.append(exp_bounds(ev, zv, self.m))
                self.exps += 1
                cache[key] = ev
            return cache[key]
        what = e.name if isinstance(e, ir.FuncApp) else type(e).__name__
        raise Unsupported(f"bmc: cannot encode {what} in a closed form")

    def _inverse(self, d: ir.Term, local):
        """1/d: a fresh variable with d * i = 1 in ``local``, or the division."""
        if local is not None:
            inv = ir.Var(self.fresh("inv"))
            local.append(ir.Cmp("=", ir.BinOp("*", d, inv), ir.Number(Fraction(1))))
            return inv
        return ir.BinOp("/", ir.Number(Fraction(1)), d)

    def program(self, a, env, path):
        """(formula, env, script) for running ``a`` from ``env``."""
        T = ir.TrueF()
        if isinstance(a, ir.Assign):
            v = self.term(a.term, env)
            env = dict(env)
            if isinstance(v, (ir.Number, ir.Var)):
                env[a.var] = v
                return T, env, None
            x = ir.Var(self.fresh(a.var))
            env[a.var] = x
            return ir.Cmp("=", x, v), env, None
        if isinstance(a, ir.AssignAny):
            x = self.fresh(a.var)
            env = dict(env)
            env[a.var] = ir.Var(x)
            return T, env, ("any", a.var, x)
        if isinstance(a, ir.Test):
            return self.term(a.cond, env), env, None
        if isinstance(a, ir.Seq):
            f1, env, s1 = self.program(a.first, env, path + (0,))
            f2, env, s2 = self.program(a.second, env, path + (1,))
            return ir.And(f1, f2), env, ("seq", s1, s2)
        if isinstance(a, ir.Choice):
            alts = alternatives(a)
            sel = self.fresh("choice")
            outs = [self.program(b, env, path + (("c", k),)) for k, b in enumerate(alts)]
            changed = sorted({x for _, e2, _ in outs for x in e2 if e2[x] != env.get(x)})
            merged = dict(env)
            for x in changed:
                merged[x] = ir.Var(self.fresh(x))
            disj = None
            for k, (f, e2, _) in enumerate(outs):
                eqs = [ir.Cmp("=", merged[x], e2.get(x, ir.Var(x))) for x in changed]
                g = conj([ir.Cmp("=", ir.Var(sel), ir.Number(Fraction(k + 1))), f] + eqs)
                disj = g if disj is None else ir.Or(disj, g)
            return disj, merged, ("choice", sel, [s for _, _, s in outs])
        if isinstance(a, ir.Loop):
            exact = self.first_loop
            self.first_loop = False
            n = self.depth if exact else self.max_depth
            envs, forms, scripts = [env], [], []
            for i in range(n):
                f, e2, s = self.program(a.body, envs[-1], path + (("l", i),))
                forms.append(f)
                envs.append(e2)
                scripts.append(s)
            if exact:
                return conj(forms), envs[-1], ("loop", None, n, scripts)
            cnt = self.fresh("iterations")
            changed = sorted({x for e2 in envs for x in e2 if e2[x] != env.get(x)})
            merged = dict(env)
            for x in changed:
                merged[x] = ir.Var(self.fresh(x))
            parts = []
            for i, f in enumerate(forms):
                parts.append(ir.Imply(ir.Cmp(">=", ir.Var(cnt), ir.Number(Fraction(i + 1))), f))
            disj = None
            for i, e2 in enumerate(envs):
                eqs = [ir.Cmp("=", merged[x], e2.get(x, ir.Var(x))) for x in changed]
                g = conj([ir.Cmp("=", ir.Var(cnt), ir.Number(Fraction(i)))] + eqs)
                disj = g if disj is None else ir.Or(disj, g)
            return conj(parts + [disj]), merged, ("loop", cnt, n, scripts)
        if isinstance(a, ir.ODE):
            return self.flow(a, env, path)
        raise Unsupported(f"bmc: cannot unroll {type(a).__name__}")

    def flow(self, a: ir.ODE, env, path):
        cases, open_ = _solution(a)
        self.splittable = self.splittable or len(cases) > 1
        if not self.split:
            # the general case alone, as one formula with its divisions (the
            # caller requires every divisor non-zero)
            cases, open_ = cases[:1], cases[0].nonzero
        key = path
        dur = ir.Var(self.fresh("dur"))
        dom = a.domain if a.domain is not None else ir.TrueF()
        zero = ir.Number(Fraction(0))

        def state_at(sol, at, local):
            cache = {}
            return {x: self.sym(sol[x], env, at, cache, local) for x, _ in a.eqs}

        def dom_at(st):
            e2 = dict(env)
            e2.update(st)
            return self.term(dom, e2)

        parts = [ir.Cmp(">=", dur, zero), self.term(dom, env)]
        new = dict(env)
        for x, _ in a.eqs:
            new[x] = ir.Var(self.fresh(x))
        parts.append(self.term(dom, new))
        # one disjunct per case of the closed form (c = 0 and c != 0 for
        # x' = c*x + b): each with its own exact solution and conditions
        alts = []
        general = not self.split
        for case in cases:
            local: Optional[List[ir.Formula]] = None if general else []
            conds = [ir.Cmp("=", env.get(s_, ir.Var(s_)), self.sym(v, env, zero, {}, local))
                     for s_, v in case.zero]
            conds += [] if general else [ir.Cmp("!=", self.sym(d, env, zero, {}, local), zero)
                                         for d in case.nonzero]
            end = state_at(case.solution, dur, local)
            eqs = [ir.Cmp("=", new[x], v) for x, v in end.items()]
            inst = []
            for kind, s in sorted(self.instants.get(key, ())):
                if kind == "abs":
                    inst.append(ir.Imply(ir.Cmp(">=", dur, ir.Number(s)),
                                         dom_at(state_at(case.solution, ir.Number(s), local))))
                else:
                    inst.append(dom_at(state_at(case.solution,
                                                ir.BinOp("*", ir.Number(s), dur), local)))
            alts.append(conj(conds + (local or []) + eqs + inst))
        # runs where an unsplit divisor is zero are outside the encoding
        for d in open_:
            t = self.sym(d, env, zero, {}, [])
            self.divisors.setdefault(printer.term(t), t)
        disj = alts[0]
        for f in alts[1:]:
            disj = ir.Or(disj, f)
        parts.append(disj)
        return conj(parts), new, ("ode", key, dur.name, a)


def _divisors_of(fs) -> Dict[str, ir.Term]:
    out = {}
    for f in fs:
        for n in nodes(f):
            if isinstance(n, ir.BinOp) and n.op == "/":
                out.setdefault(printer.term(n.right), n.right)
    return out


# ---------------------------------------------------- reading a model
def _rational(v) -> Fraction:
    if v.rational is not None:
        return v.rational
    s = v.decimal.lstrip("~")
    return Fraction(s)


def _decision_vars(script) -> List[str]:
    """The solver variables of a decision script, in program order."""
    out: List[str] = []
    todo = [script]
    while todo:
        sc = todo.pop(0)
        if sc is None:
            continue
        if sc[0] == "seq":
            todo[:0] = [sc[1], sc[2]]
        elif sc[0] in ("any", "ode"):
            out.append(sc[2])
        elif sc[0] == "choice":
            out.append(sc[1])
            todo[:0] = list(sc[2])
        elif sc[0] == "loop":
            todo[:0] = list(sc[3])
    return out


def _decisions(script, vals, out):
    if script is None:
        return
    kind = script[0]
    if kind == "seq":
        _decisions(script[1], vals, out)
        _decisions(script[2], vals, out)
    elif kind == "any":
        out.append(("any", script[1], vals.get(script[2], Fraction(0))))
    elif kind == "choice":
        k = int(vals.get(script[1], Fraction(1)))
        out.append(("choice", k))
        _decisions(script[2][k - 1], vals, out)
    elif kind == "loop":
        _, cnt, n, scripts = script
        k = n if cnt is None else int(vals.get(cnt, Fraction(0)))
        out.append(("loop", k))
        for s in scripts[:k]:
            _decisions(s, vals, out)
    elif kind == "ode":
        out.append(("ode", max(Fraction(0), vals.get(script[2], Fraction(0))), script[1],
                    script[3]))


# ------------------------------------------------ rigorous re-execution
def _violation_instant(ode, env, tau) -> Optional[Fraction]:
    """Where the float solution of a flow first leaves its domain, or None."""
    import numpy as np
    from . import arith
    from .arith import fformula
    from .flows import closed_form
    try:
        cf = closed_form(ode, {n: Fraction(env[n]) if isinstance(env[n], Fraction)
                               else Fraction(arith.decimal(env[n])) for n in inputs_of(ode)})
    except (NotSimulable, ValueError, TypeError, KeyError):
        cf = None
    if cf is None or tau <= 0:
        return None
    ts = np.linspace(0.0, float(tau), 513)
    fenv = {k: arith.decimal(v) for k, v in env.items()}
    vals = cf.at(ts, fenv)
    e2 = dict(fenv)
    e2.update(vals)
    dom = ode.domain if ode.domain is not None else ir.TrueF()
    ok = np.broadcast_to(np.asarray(fformula(dom, e2)), ts.shape)
    bad = np.nonzero(~ok)[0]
    i = int(bad[0]) if len(bad) else 256
    return Fraction(repr(float(ts[i]))).limit_denominator(10 ** 6)


def _confirm(program, start, decisions, assumptions, goal_false, goal_true):
    """Re-run from ``start`` with the rigorous executor (``execute.confirm``):
    the assumptions at the start, every decision read strictly, every test,
    the domain on every whole flow, the goal at the end."""
    queue = [d[:3] if d[0] == "ode" else d for d in decisions]
    if goal_false is not None:
        c = execute.confirm(program, dict(start), queue, violates=goal_false,
                            assumptions=assumptions)
    else:
        c = execute.confirm(program, dict(start), queue, reaches=goal_true,
                            assumptions=assumptions)
    if c.initial is not True:
        return replace(c, ok=False, left_domain=None,
                       why="the start state does not satisfy the assumptions exactly")
    if c.ok:
        return replace(c, why=c.why + ", every test and the domain on every whole flow "
                                      "re-checked")
    return c


def float_trace(program, start, decisions):
    """The run in floats through the simulator, for plots and reports."""
    from .simulate import Given, Simulator
    loops = [d[1] for d in decisions if d[0] == "loop"]
    rest = [(d[0], float(d[1])) if d[0] == "ode" else d for d in decisions if d[0] != "loop"]

    class _G(Given):
        def iterations(self, loop):
            return loops.pop(0) if loops else 0

    try:
        n = loops.pop(0) if isinstance(program, ir.Loop) and loops else 1
        sim = Simulator(_G(rest), 1e9, numeric=False)
        return sim.run(program, {k: v for k, v in start}, n)
    except Exception:         # a plot is advice: losing it loses nothing
        return None


# ------------------------------------------------------------- driver
PIN_VALUE = Fraction(1)
PIN_TIMEOUT = 10.0        # per pinned query


def pin_schedule(constants, limit: int = 6):
    """Constant valuations to try where the query over symbolic constants is
    too hard for Z3 (the angular models: exponentials with symbolic rates):
    every constant fixed to 1, then every constant but one (in name order,
    the first ``limit``). Polynomial queries in the state alone are far
    easier, and the initial state stays free (a threshold such as d matters
    only through d - pos). Only a way to find candidates: a run found with
    pinned constants is as real as any (it is confirmed the same way), but an
    unsat answer with pinned constants shows nothing about other values."""
    cs = sorted(constants)
    if not cs:
        return []
    out = [{c: PIN_VALUE for c in cs}]
    for c in cs[:limit]:
        out.append({k: PIN_VALUE for k in cs if k != c})
    return out


class _Ctx:
    def __init__(self, model, program, assumptions, post, reach, depth, names, timeout):
        self.model, self.program, self.assumptions = model, program, assumptions
        self.post, self.reach, self.depth, self.names = post, reach, depth, names
        self.timeout = timeout
        self.instants: Dict[tuple, set] = {}
        self.divisors: Dict[str, ir.Term] = {}
        self.exps = False           # some flow has an exponential solution
        self.splittable = False     # some closed form has cases beside the general one
        self.possible: Dict[tuple, bool] = {}      # (constant, value) -> allowed by the assumptions
        self.queries = 0            # Z3 queries asked so far (the counted budget)
        self.budget = 0             # at most this many (0: no limit)

    @property
    def spent(self) -> bool:
        return bool(self.budget) and self.queries >= self.budget


def _attempt(ctx: _Ctx, j: int, pin, timeout: float, deadline: float, split: bool = True):
    """One depth, refined until Z3 says unsat, a candidate confirms, or the
    refinements run out. Returns (status, rounds, note, found) with status
    unsat | found | inconclusive and found = (start, decisions, steps, final, how)."""
    level, rounds = 0, 0
    note = ""
    fixes: Dict[str, Fraction] = {}   # irrational model values pinned to rationals
    no_fixes = False
    while True:
        if deadline and time.perf_counter() > deadline:
            return "inconclusive", rounds, "time cap reached", None
        if ctx.spent:
            return "inconclusive", rounds, f"query budget ({ctx.budget} Z3 queries) spent", None
        rounds += 1
        enc = _Encoder(j, ctx.depth, ctx.instants, TAYLOR_M[level], split)
        env0 = {x: ir.Var(x) for x in ctx.names}
        f, env, script = enc.program(ctx.program, env0, ())
        goal = substitute(ctx.reach, env) if ctx.reach is not None \
            else ir.Not(substitute(ctx.post, env))
        hyps = [ctx.assumptions, f, goal] + enc.side
        hyps += [ir.Cmp("=", ir.Var(k), ir.Number(v)) for k, v in sorted((pin or {}).items())]
        hyps += [ir.Cmp("=", ir.Var(k), ir.Number(v)) for k, v in sorted(fixes.items())]
        if split or not enc.splittable:
            ctx.divisors.update(enc.divisors)
        ctx.splittable = ctx.splittable or enc.splittable
        ctx.exps = ctx.exps or enc.exps > 0
        # runs that divide by zero are no runs: excluding them keeps the
        # solver from "finding" one through x/0 (z3backend's convention)
        hyps += [ir.Cmp("!=", d, ir.Number(Fraction(0)))
                 for _, d in sorted(_divisors_of(hyps).items())]
        left = timeout if not deadline else max(0.5, min(timeout, deadline - time.perf_counter()))
        ctx.queries += 1
        res = z3backend.check_valid(tuple(hyps), ir.FalseF(), left)
        if res.status == "valid" and fixes:
            # unsat only with the rationalised values: that settles nothing
            fixes.clear()
            no_fixes = True
            note = "no run with rational values near the solver's"
            if enc.exps and level + 1 < len(TAYLOR_M) and rounds < MAX_ROUNDS:
                level += 1
                continue
            return "inconclusive", rounds, f"candidate not confirmed: {note}", None
        if res.status == "valid":
            # the general form alone leaves out a closed form's zero cases
            settled = split or not enc.splittable
            return ("unsat" if settled else "unsat-general"), rounds, note, None
        if res.status != "invalid" or not res.model:
            return "inconclusive", rounds, f"Z3: {res.status} ({res.reason})", None
        try:
            vals = {n: _rational(v) for n, v in res.model}
        except (ValueError, ZeroDivisionError):
            return "inconclusive", rounds, "a model value could not be read", None
        start = tuple((x, vals.get(x, Fraction(0))) for x in ctx.names)
        decisions: List[tuple] = []
        _decisions(script, vals, decisions)
        outcome, tried = _try_confirm(ctx.program, start, decisions, ctx.assumptions,
                                      None if ctx.reach is not None else ctx.post, ctx.reach)
        if outcome.ok:
            return "found", rounds, "", (start, tuple(tried), outcome.steps, outcome.final,
                                         outcome.why, outcome.violated)
        # irrational values (a flow stopped exactly on an event surface) were
        # read as nearby rationals, which may miss the surface: pin the first
        # such value, in run order, to its rational (a duration slightly
        # shorter) and let Z3 choose the rest of the run around it
        irr = [n for n, v in res.model if v.rational is None]
        if irr and not no_fixes and rounds < MAX_ROUNDS + 4:
            order = list(ctx.names) + _decision_vars(script)
            first = next((n for n in order if n in irr and n not in fixes), None)
            if first is not None:
                q = vals[first]
                fixes[first] = q * (1 - Fraction(1, 10 ** 9)) if first.startswith("dur#") else q
                note = "an irrational value was pinned to a rational"
                continue
        gone = outcome.left_domain
        if gone is None:
            note = outcome.why
        else:                      # a flow left its domain: block that instant
            s = _violation_instant(gone.ode, gone.env, gone.tau)
            new = set()
            if s is not None:
                new.add(("abs", s))
                if gone.tau > 0:
                    new.add(("rel", (s / gone.tau).limit_denominator(10 ** 6)))
            have = ctx.instants.setdefault(gone.decision[2], set())
            if not new - have:
                # the float solution shows no new instant (a boundary touch
                # within rounding): require the domain on a finer grid
                new = {("rel", Fraction(k, 8)) for k in range(1, 8)}
            if new - have and rounds < MAX_ROUNDS:
                have |= new
                note = "a flow left its domain mid-flow: that instant is now required"
                continue
            note = "a flow left its domain mid-flow, and no new instant was found"
        if enc.exps and level + 1 < len(TAYLOR_M) and rounds < MAX_ROUNDS:
            level += 1             # the exp enclosure may be what is too loose
            continue
        return "inconclusive", rounds, f"candidate not confirmed: {note}", None


def run(model, depth: int = DEFAULT_DEPTH, reach: Optional[ir.Formula] = None,
        timeout: float = QUERY_TIMEOUT, seconds: float = 0.0, min_depth: int = 0,
        pin: bool = True, queries: int = 0, on_depth=None, trace: bool = True) -> BmcResult:
    """Search for a run of depth ``min_depth`` .. ``depth`` that violates the
    postcondition (``reach`` None) or ends in ``reach``: iterative
    deepening, each depth asked in turn while the budget lasts.
    ``queries``: the counted budget, Z3 queries in all (refinements and
    pinned retries included; 0: none), so that how deep a run gets does not
    depend on the machine's speed where the queries are decided quickly;
    ``seconds``: an overall cap (0: none), only a safety net; ``timeout``:
    per query over symbolic constants; ``pin``: where that query is not
    decided, try ``pin_schedule``; ``on_depth(row)``: called with each
    depth's row as it completes. ``trace``: simulate the run found in floats
    (``float_trace``, for plots and JSON); False: ``BmcResult.trace`` is None."""
    t0 = time.perf_counter()
    deadline = t0 + seconds if seconds else 0.0
    parts = problem_parts(model.problem)
    if parts is None:
        raise Unsupported("bmc: the Problem is not of the form assumptions -> [program] post")
    assumptions, program, post = parts
    from ..frontend.walk import has_modality
    if has_modality(assumptions) or has_modality(post) or \
            (reach is not None and has_modality(reach)):
        raise Unsupported("bmc: a modality in the assumptions or the postcondition")
    names = sorted(model.constants | model.state_vars
                   | free_symbols(assumptions) | free_symbols(post)
                   | (free_symbols(reach) if reach is not None else set()))
    ctx = _Ctx(model, program, assumptions, post, reach, depth, names, timeout)
    ctx.budget = max(0, queries)
    # the zero cases of the closed forms (c = 0) that the assumptions allow:
    # pinned first at every depth
    zeros = []
    if pin:
        for n in nodes(program):
            if isinstance(n, ir.ODE):
                try:
                    cases, _ = _solution(n)
                except Unsupported:
                    continue
                for case in cases:
                    for s_, v in case.zero:
                        c = constant_value(v)
                        q = {s_: c} if c is not None else None
                        if q and s_ in model.constants and q not in zeros and \
                                _possible(ctx, s_, q[s_]):
                            zeros.append(q)
    if not any(isinstance(n, ir.Loop) for n in nodes(program)):
        depth = min_depth = 0       # without a loop every depth is the same query
    per_depth: List[dict] = []
    what = "a reachability witness" if reach is not None else "a counterexample"
    settled = min_depth - 1          # every depth up to here: unsat over symbolic constants
    open_note = ""
    for j in range(min_depth, depth + 1):
        td = time.perf_counter()
        # first, where a closed form has a zero case (c = 0 for x' = c*x + b)
        # the assumptions allow, that case pinned (a polynomial query, quick);
        # then the general closed forms alone (the query Z3 finds easiest);
        # then, where a closed form has cases, the query with every case,
        # which alone can settle the depth
        found = None
        row = {"depth": j}
        for p in zeros:
            if (deadline and time.perf_counter() > deadline) or ctx.spent:
                break
            st0, _, _, found = _attempt(ctx, j, p, min(timeout, PIN_TIMEOUT), deadline)
            row["pinned_tries"] = row.get("pinned_tries", 0) + 1
            if st0 == "found":
                row["pinned"] = {k: str(v) for k, v in sorted(p.items())}
                break
            found = None
        if found is not None:
            status, rounds, note = "found", 0, ""
        else:
            status, rounds, note, found = _attempt(ctx, j, None, timeout, deadline, split=False)
        row.update(status=status, rounds=rounds)
        # pinning pays where exponentials with symbolic rates make the query
        # hard; polynomial queries that Z3 cannot settle stay as hard pinned.
        # First the constants at a closed form's zero case, with every case
        # encoded (c = 0: the exponential vanishes, the query is polynomial),
        # then the usual schedule on the general forms
        if status == "inconclusive" and pin and ctx.exps:
            for p, split in [(q, False) for q in pin_schedule(model.constants) if q]:
                if (deadline and time.perf_counter() > deadline) or ctx.spent:
                    break
                st2, r2, n2, found = _attempt(ctx, j, p, min(timeout, PIN_TIMEOUT), deadline,
                                              split=split)
                row["pinned_tries"] = row.get("pinned_tries", 0) + 1
                if st2 == "found":
                    status = "found"
                    row["pinned"] = {k: str(v) for k, v in sorted(p.items())}
                    break
        if status != "found" and ctx.splittable and not (
                (deadline and time.perf_counter() > deadline) or ctx.spent):
            st2, r2, n2, found = _attempt(ctx, j, None, timeout, deadline, split=True)
            row["cases"] = st2
            if st2 in ("found", "unsat"):
                status = st2
            elif status == "unsat-general":
                status, note = "inconclusive", n2
        if status == "unsat-general":       # the zero cases were not asked: open
            status, note = "inconclusive", "a closed form's zero cases were not asked (budget)"
        row["status"] = status
        row["seconds"] = round(time.perf_counter() - td, 4)
        if note and status != "found":
            row["note"] = note
        per_depth.append(row)
        if on_depth is not None:
            on_depth(row)
        if status == "found":
            start, decisions, steps, final, how, violated = found
            tr = float_trace(program, start, decisions) if trace else None
            pinned = (" (found with some constants fixed: "
                      + ", ".join(f"{k} = {v}" for k, v in row["pinned"].items()) + ")"
                      if "pinned" in row else "")
            return BmcResult(FOUND, j, f"{what} of depth {j} (loop iterations){pinned}, "
                                       f"confirmed {how}",
                             start=start, decisions=decisions, steps=steps, final=final,
                             how=how, per_depth=per_depth, divisors=tuple(sorted(ctx.divisors)),
                             trace=tr, seconds=time.perf_counter() - t0,
                             violated=violated if reach is None else "",
                             witness=None if reach is not None else execute.Witness(
                                 program=program, start=tuple(start),
                                 decisions=tuple(decisions), violates=post,
                                 assumptions=assumptions))
        if status == "unsat" and settled == j - 1:
            settled = j
        elif status != "unsat" and not open_note:
            open_note = f"depth {j}: {note}"
        if deadline and time.perf_counter() > deadline:
            open_note = open_note or f"the time cap ({seconds:g} s) was reached at depth {j}"
            break
        if ctx.spent:
            open_note = open_note or (f"the budget of {ctx.budget} Z3 queries was spent at "
                                      f"depth {j}")
            break
    last = per_depth[-1]["depth"] if per_depth else depth
    if settled == depth:
        return BmcResult(NONE_UP_TO, depth,
                         f"no {what[2:]} up to depth {depth} (loop iterations); "
                         f"this is a bounded search, not a proof"
                         + _divisor_caveat(ctx, assumptions, model.constants),
                         per_depth=per_depth, divisors=tuple(sorted(ctx.divisors)),
                         seconds=time.perf_counter() - t0)
    up_to = (f"no {what[2:]} up to depth {settled}" if settled >= min_depth
             else f"no depth settled")
    return BmcResult(INCONCLUSIVE, settled + 1,
                     f"inconclusive: {up_to}; searched to depth {last} without a confirmed "
                     f"run ({open_note})",
                     per_depth=per_depth, divisors=tuple(sorted(ctx.divisors)),
                     seconds=time.perf_counter() - t0)


def _possible(ctx: _Ctx, name: str, value: Fraction) -> bool:
    """Do the assumptions allow the constant ``name`` to be ``value`` (a
    zero case's pin; c > 0 assumed rules out c = 0)? One cheap query per
    constant, remembered."""
    key = (name, value)
    if key not in ctx.possible:
        ctx.queries += 1
        res = z3backend.check_valid((ctx.assumptions, ir.Cmp("=", ir.Var(name), ir.Number(value))),
                                    ir.FalseF(), 1.0)
        ctx.possible[key] = res.status != "valid"
    return ctx.possible[key]


def _divisor_caveat(ctx, assumptions, constants) -> str:
    """The closed forms divide by their coefficients (``c``, ``Jr``): runs
    where one is zero are outside the encoding. Say so unless the
    assumptions make each non-zero."""
    open_ = []
    for shown, d in sorted(ctx.divisors.items()):
        if not free_symbols(d) <= set(constants) or z3backend.check_valid(
                (assumptions,), ir.Cmp("!=", d, ir.Number(Fraction(0))), 2.0).status != "valid":
            open_.append(shown)
    one = len(open_) == 1
    return (f" (runs where {', '.join(open_)} {'is' if one else 'are'} zero are not covered: "
            f"the closed forms divide by {'it' if one else 'them'})") if open_ else ""


def _try_confirm(program, start, decisions, assumptions, post, reach):
    """Confirm a candidate; rational approximations of irrational durations
    are tried slightly shorter too (a boundary stop may overshoot by rounding).
    Returns (confirmation, decisions): the first confirmed one, else the
    first that failed otherwise than by a flow leaving its domain, else the
    first of those (its ``left_domain`` says where)."""
    first_fail = None
    last = None
    for scale in (Fraction(1), 1 - Fraction(1, 10 ** 9), 1 - Fraction(1, 10 ** 6)):
        ds = [("ode", d[1] * scale, d[2], d[3]) if d[0] == "ode" else d for d in decisions]
        c = _confirm(program, dict(start), ds, assumptions, post, reach)
        if c.ok:
            return c, [d[:3] if d[0] == "ode" else d for d in ds]
        if c.left_domain is not None:
            first_fail = first_fail or (c, ds)
            continue
        last = last or (c, ds)
    if post is not None and decisions and decisions[-1][0] == "ode":
        found = _crossing(program, start, decisions, assumptions, post)
        if found is not None:
            return found
    if first_fail is not None and last is None:
        return first_fail
    return last


def _crossing(program, start, decisions, assumptions, post):
    """The run with its last flow stopped where an equation of ``post`` is
    zero (``roots``: a single-instant violation at an irrational time,
    which no rational duration shows), if the executor confirms one."""
    from .closedform import exact_closed_form
    from . import roots
    last = decisions[-1]
    ode, dur = last[3], last[1]
    try:
        at0 = execute.run(program, dict(start), [d[:3] if d[0] == "ode" else d
                                                 for d in decisions[:-1]]
                          + [("ode", Fraction(0))])
    except execute.Rejected:
        return None
    env = at0.env
    ins = inputs_of(ode)
    if any(not isinstance(env.get(n), Fraction) for n in ins):
        return None
    form = exact_closed_form(ode, {n: env[n] for n in ins})
    if form is None:
        return None
    head = [d[:3] if d[0] == "ode" else d for d in decisions[:-1]]
    for d in roots.crossings(form, env, post, 2 * dur + 1):
        c = _confirm(program, dict(start), head + [d], assumptions, post, None)
        if c.ok:
            return c, head + [d]
    return None
