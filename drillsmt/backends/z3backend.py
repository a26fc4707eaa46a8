"""Z3 back end: validity of first-order obligations (trusted core).

Validity of ``hypotheses -> goal`` is checked as unsatisfiability of
``hypotheses & (!goal | d1 = 0 | ... )`` where d1, ... are the divisors met
in the obligation: one query shows both that the goal follows and that
nothing is divided by zero. (Z3 treats ``a/0`` as an arbitrary value; without
the side condition it would prove things KeYmaera X would not.) A model
with a zero divisor is reported as a missing side condition, never as a
counterexample.

The obligation goes to Z3 as SMT-LIB text (``smtlib``), which Z3 parses in
C++: building the same terms through the Python API costs more than
deciding most of these obligations.

Solver choice: obligations without quantifiers or uninterpreted symbols are
QF_NRA, decided by nlsat (complete for QF_NRA: cylindrical algebraic
decomposition driven by model search) behind cheap preprocessing that
removes the equalities tests and assignments leave (simplify,
propagate-values, solve-eqs). Two plain tactic pipelines are used instead of
SolverFor("QF_NRA"), which pays a portfolio set-up of about 2 ms on every
query, more than most obligations take: a lean one that proves, and, only
when it cannot decide (it gives no models), Z3's qfnra-nlsat. Quantified or
uninterpreted queries use the general solver. Transcendental built-ins
(exp, sin, ...) are uninterpreted: "valid" for every function is valid for
exp, so "valid" stays sound, but such a model is no counterexample
(``approximate``).

Seeds and resource limits are set here, and only here.
"""

from __future__ import annotations

import time
from fractions import Fraction
from typing import Optional, Tuple

import z3

from .. import caches
from ..frontend import ir
from ..results import Query, SolverResult, Status, Value, decimal
from . import smtlib

SEED = 0
z3.set_param("smt.random_seed", SEED)
z3.set_param("sat.random_seed", SEED)
z3.set_param("nlsat.seed", SEED)

VERSION = z3.get_version_string()
# Two pipelines around the same decision procedure (nlsat):
# _PROVE is lean (purify divisions, clause form, nlsat) and settles the
# usual, valid obligation fastest, but cannot hand back a model, so a
# satisfiable query comes back "unknown"; only then _MODEL (Z3's
# qfnra-nlsat with equation solving) runs to decide it and give the model.
# _PROVE gets half the time limit, so that a query it struggles with still
# gets a chance with _MODEL.
_PROVE = z3.Then("simplify", "propagate-values", "solve-eqs", "purify-arith", "tseitin-cnf",
                 "nlsat")
_MODEL = z3.Then("simplify", "propagate-values", "solve-eqs", "qfnra-nlsat")


# the result types are the vocabulary's (``drillsmt.results``); named here
# too, as they always were
__all__ = ["SEED", "VERSION", "Value", "SolverResult", "Query", "Session", "check_valid", "prepare", "model_holds",
           "contradictory", "contradictory_query", "solve", "satisfiable"]


def _result(status, seconds, reason="", model=(), approximate=False) -> SolverResult:
    return SolverResult(status, seconds, reason, model, approximate, f"z3 {VERSION}")


class Session:
    """Translations shared by the obligations of one entry: neighbouring
    branches share most hypotheses (the very same IR objects), each is
    written as SMT-LIB once."""

    def __init__(self):
        self.writer = smtlib.Writer()

    def formula(self, f: ir.Formula) -> smtlib.Text:
        return self.writer.formula(f)

    def query(self, hypotheses, goal: ir.Formula):
        """The Query, or a SolverResult "unknown" if it is not first-order.
        Hypotheses are split into their conjuncts, so that the ones without
        division can be told apart (see ``_assertions``)."""
        try:
            return Query(tuple(smtlib.conjunct_texts(self.writer, hypotheses)),
                         self.writer.formula(goal))
        except smtlib.NotFirstOrder as e:
            return _result(Status.UNKNOWN, 0.0, f"unsupported: {e}")


# Parsed ASTs, per process, by text and declarations: every formula is parsed
# by Z3 once and reused by all later queries that contain it.
_ASTS: dict = caches.table("z3: parsed assertions")
_ASTS_LIMIT = 50_000


def _ast(smt: str, texts) -> z3.BoolRef:
    key = (smt, texts[0].funs if len(texts) == 1 else frozenset().union(*(t.funs for t in texts)))
    a = _ASTS.get(key)
    if a is None:
        if len(_ASTS) > _ASTS_LIMIT:
            _ASTS.clear()
        [a] = z3.parse_smt2_string(f"{smtlib.declarations(texts)}\n(assert {smt})")
        _ASTS[key] = a
    return a


_PREPARE_CHARS = 200_000      # SMT-LIB characters parsed per call of ``prepare``
_PREPARE_CALLS = 10           # calls per ``prepare`` at most (the rest: ``_ast``, one by one)


def _signatures(t) -> dict:
    """SMT-LIB symbol -> what its declaration declares, for the texts of ``t``."""
    out = {smtlib.symbol(c): "Real" for c in t.consts}
    out.update((b, "Real") for b in t.bound)
    out.update((smtlib.symbol(n), (arity, sort)) for n, arity, sort in t.funs)
    return out


def prepare(queries) -> int:
    """Parse the hypotheses and goals of ``queries`` that are not parsed yet,
    many per call of Z3's parser: each call costs about half a millisecond
    before it reads a character, more than most formulas take to parse, so
    one call per formula (``_ast``) spends a few tenths of a second on
    ``check all``. The ASTs are the very ones ``_ast`` would make (Z3 shares
    equal terms), stored under the same keys. Texts whose symbols are
    declared differently elsewhere in the batch (a name as a constant here
    and a function there) are left to ``_ast``. Returns how many were
    parsed. A failure parses nothing here: ``_ast`` then parses each alone."""
    todo, seen, decl = [], set(), {}
    clash = set()
    for q in queries:
        for t in list(q.hypotheses) + [q.goal]:
            key = (t.smt, t.funs)
            if key in seen or key in _ASTS:
                continue
            seen.add(key)
            sig = _signatures(t)
            for name, d in sig.items():
                if decl.setdefault(name, d) != d:
                    clash.add(name)
            todo.append((key, t, sig))
    todo = [(k, t) for k, t, sig in todo if not clash.intersection(sig)]
    done, k = 0, 0
    for _ in range(_PREPARE_CALLS):
        if k >= len(todo):
            break
        chunk, size = [], 0
        while k < len(todo) and (not chunk or size + len(todo[k][1].smt) <= _PREPARE_CHARS):
            chunk.append(todo[k])
            size += len(todo[k][1].smt)
            k += 1
        texts = [t for _, t in chunk]
        try:
            asts = z3.parse_smt2_string(smtlib.declarations(texts) + "\n" +
                                        "\n".join(f"(assert {t.smt})" for t in texts))
        except z3.Z3Exception:
            continue
        if len(asts) != len(chunk):
            continue
        if len(_ASTS) + len(chunk) > _ASTS_LIMIT:
            _ASTS.clear()
        for j, (key, _) in enumerate(chunk):
            _ASTS[key] = asts[j]
        done += len(chunk)
    return done


# And, Or and Not of Boolean ASTs of the main context: the same C calls as
# z3.And, z3.Or and z3.Not, without their per-argument casts and sort checks
# (about a tenth of a query's Python time)
def _array(args):
    arr = (z3.Ast * len(args))()
    for k, a in enumerate(args):
        arr[k] = a.as_ast()
    return arr


def _and(args) -> z3.BoolRef:
    ctx = args[0].ctx
    return z3.BoolRef(z3.Z3_mk_and(ctx.ref(), len(args), _array(args)), ctx)


def _or(args) -> z3.BoolRef:
    ctx = args[0].ctx
    return z3.BoolRef(z3.Z3_mk_or(ctx.ref(), len(args), _array(args)), ctx)


def _not(a: z3.BoolRef) -> z3.BoolRef:
    return z3.BoolRef(z3.Z3_mk_not(a.ctx.ref(), a.as_ast()), a.ctx)


def _add(s: z3.Solver, assertions) -> None:
    """``s.add(*assertions)`` without z3.py's per-argument casts and sort
    checks (a quarter of the Python time of a query of ~1 ms): the same C
    calls in the same order, for assertions that are Boolean ASTs of the
    solver's context, as ``_assertions`` builds them."""
    ctx, solver = s.ctx.ref(), s.solver
    for a in assertions:
        z3.Z3_solver_assert(ctx, solver, a.as_ast())


def _solver(quantified: bool, uninterpreted: bool, timeout_s: float, tactic=_MODEL) -> z3.Solver:
    s = z3.Solver() if quantified or uninterpreted else tactic.solver()
    s.set("timeout", max(1, int(timeout_s * 1000)))
    return s


def check_valid(hypotheses, goal: ir.Formula, timeout_s: float = 10.0,
                session: Optional[Session] = None) -> SolverResult:
    """Is ``/\\ hypotheses -> goal`` valid over the reals, every divisor
    non-zero?"""
    q = (session or Session()).query(hypotheses, goal)
    return q if isinstance(q, SolverResult) else solve(q, timeout_s)


def contradictory(hypotheses, timeout_s: float, session: Session) -> Tuple[bool, float]:
    """Are the hypotheses unsatisfiable (so that any goal follows)? Only an
    unsat answer counts; anything else is "no". Returns (answer, seconds)."""
    q = session.query(hypotheses, ir.FalseF())
    if isinstance(q, SolverResult):
        return False, 0.0
    return contradictory_query(q, timeout_s)


def contradictory_query(q: Query, timeout_s: float) -> Tuple[bool, float]:
    """``contradictory`` for a Query whose goal is ignored (picklable, so
    that it can run in a worker process)."""
    t0 = time.perf_counter()
    if any(t.quantified or t.uninterpreted for t in q.hypotheses):
        return False, time.perf_counter() - t0
    s = _solver(False, False, timeout_s, _PROVE)
    _add(s, _assertions(list(q.hypotheses), None)[0])
    return s.check() == z3.unsat, time.perf_counter() - t0


def _assertions(hs, goal, dropped=()):
    """What must be unsatisfiable for ``hs -> goal`` to be valid with every
    divisor non-zero (``goal`` None: for ``hs`` to be contradictory); the
    divisors of the texts ``dropped`` (hypotheses left out) count too.

    Z3 gives x/0 one fixed value, so hypotheses that divide by zero can be
    contradictory for that reason alone (1/y > 1/(y*y) with y = 0), and
    prove anything. Divisors are therefore justified only by the hypotheses
    without division (H0), and the rest (H1) count only where every divisor
    is non-zero:  H0 & ((H1 & !goal) | d1 = 0 | d2 = 0 | ...).
    Returns (assertions, [(divisor as text, "divisor = 0" AST)])."""
    texts = hs + ([goal] if goal is not None else [])
    divisors: dict = {}
    for t in texts + list(dropped):
        for shown, smt in t.divisors:
            divisors.setdefault(smt, shown)
    zeros = [(shown, _ast(f"(= {smt} 0.0)", texts + list(dropped)))
             for smt, shown in divisors.items()]
    plain = [_ast(h.smt, [h]) for h in hs if not h.divisors]
    plain += [_ast(fact, texts) for fact in smtlib.root_facts(texts)]    # roots' definitions
    dividing = [_ast(h.smt, [h]) for h in hs if h.divisors]
    if goal is not None:
        dividing.append(_not(_ast(goal.smt, [goal])))
    if not zeros:
        return plain + dividing, []
    core = _and(dividing) if dividing else z3.BoolVal(True)
    return plain + [_or([core] + [z for _, z in zeros])], zeros


def solve(q: Query, timeout_s: float) -> SolverResult:
    t0 = time.perf_counter()
    hs, g = list(q.hypotheses), q.goal
    texts = hs + [g]
    quantified = any(t.quantified for t in texts)
    uninterpreted = any(t.uninterpreted for t in texts)
    if quantified and not uninterpreted:
        r = _without_foralls(hs, g, timeout_s / 4, t0)
        if r is not None:
            return r
        timeout_s -= time.perf_counter() - t0
    assertions, zeros = _assertions(hs, g)
    plain = not (quantified or uninterpreted)
    s = _solver(quantified, uninterpreted, timeout_s / 2 if plain else timeout_s, _PROVE)
    _add(s, assertions)
    r = s.check()
    if r == z3.unknown and plain:
        remaining = timeout_s - (time.perf_counter() - t0)
        if remaining > 0:
            s = _solver(quantified, uninterpreted, remaining, _MODEL)
            _add(s, assertions)
            r = s.check()
    if r == z3.unknown:
        return _result(Status.UNKNOWN, time.perf_counter() - t0, s.reason_unknown() or "unknown")
    if r == z3.unsat:
        return _result(Status.VALID, time.perf_counter() - t0)
    m = s.model()
    values = _model_values(m, texts)
    zero = [shown for shown, eq in zeros if z3.is_true(m.eval(eq, model_completion=True))]
    seconds = time.perf_counter() - t0
    if zero:
        # A hypothesis whose divisor may be zero says nothing where it is:
        # the query without those hypotheses (fewer hypotheses: a proof
        # there is a proof here) may still be valid. A zero divisor of the
        # goal is the goal's own missing side condition.
        kept = [h for h in hs if not any(shown in zero for shown, _ in h.divisors)]
        remaining = timeout_s - seconds
        if len(kept) < len(hs) and not any(shown in zero for shown, _ in g.divisors) \
                and remaining > 0:
            r = solve(Query(tuple(kept), g), remaining)
            if r.status == Status.VALID:
                return _result(Status.VALID, time.perf_counter() - t0)
        # The countermodel divides by zero: a missing side condition, not a
        # counterexample to the goal.
        return _result(Status.INVALID, seconds, f"divisor {', '.join(zero)} is not proved non-zero",
                            values, True)
    return _result(Status.INVALID, seconds, "", values, uninterpreted)


def _without_foralls(hs, g, timeout_s: float, t0: float) -> Optional[SolverResult]:
    """Decide a query whose only quantifiers are universal hypotheses
    (``\\forall s (0 <= s & s <= t -> Q(s))``, the solve rule's domain at
    every time of the flow) without the general solver's quantifier search,
    which is slow on them and whose outcome follows the process's history.
    The query without those hypotheses is quantifier-free:
    - unsat there is unsat with them too (fewer hypotheses, every divisor
      of the whole query, theirs too, required non-zero): valid;
    - a model there with no divisor zero that satisfies each dropped
      hypothesis is a model of the whole query: invalid, with that model. That it satisfies
      ``\\forall s B(s)`` is itself a quantifier-free question: with the
      model's rational values put in, ``!B(s)`` must be unsatisfiable in
      the bound variables alone.
    Anything else (an existential, a goal with a quantifier, a bound
    variable under a division, a root, an irrational value, an unknown):
    None, and the general solver gets the query."""
    if g.quantified:
        return None
    foralls = [h for h in hs if h.quantified]
    if any(h.bound or h.facts for h in foralls):      # (roots: their facts, kept simple)
        return None
    asts = [_ast(h.smt, [h]) for h in foralls]
    if not all(z3.is_quantifier(a) and a.is_forall() for a in asts):
        return None
    rest = [h for h in hs if not h.quantified]
    everything = hs + [g]
    # without the dropped hypotheses, but with their divisors as a way out
    # too: the whole query's assertions imply these
    assertions, zeros = _assertions(rest, g, dropped=foralls)
    s = _solver(False, False, timeout_s, _MODEL)
    _add(s, assertions)
    r = s.check()
    if r == z3.unsat:
        return _result(Status.VALID, time.perf_counter() - t0)
    if r != z3.sat:
        return None
    m = s.model()
    if any(z3.is_true(m.eval(z, model_completion=True)) for _, z in zeros):
        return None          # a divisor's way out: the general solver says what it means
    pairs = []
    for name in sorted(set().union(*(t.consts for t in everything))):
        v = m.eval(_const(name), model_completion=True)
        if not z3.is_rational_value(v):
            return None
        pairs.append((_const(name), v))
    for a in asts:
        inside = [z3.Const(a.var_name(i), a.var_sort(i)) for i in range(a.num_vars())]
        # de Bruijn index 0 is the last bound variable
        body = z3.substitute_vars(a.body(), *reversed(inside))
        check = _solver(False, False, max(0.001, timeout_s - (time.perf_counter() - t0)), _MODEL)
        check.add(z3.Not(z3.substitute(body, *pairs) if pairs else body))
        if check.check() != z3.unsat:
            return None
    return _result(Status.INVALID, time.perf_counter() - t0, "", _model_values(m, everything))


_CONSTS: dict = caches.table("z3: real constants by name")


def _const(name: str) -> z3.ArithRef:
    c = _CONSTS.get(name)
    if c is None:
        c = _CONSTS[name] = z3.Real(smtlib.symbol(name).strip("|"))
    return c


def _model_values(m: z3.ModelRef, texts) -> Tuple[Tuple[str, "Value"], ...]:
    names = set()
    for t in texts:
        names |= t.consts
    return tuple((name, _value(m.eval(_const(name), model_completion=True)))
                 for name in sorted(names))


def _value(v) -> Value:
    if z3.is_rational_value(v):
        # the numeral's exact text ("p/q" or "p"), read without z3.py's
        # numerator and denominator objects
        q = Fraction(z3.Z3_get_numeral_string(v.ctx_ref(), v.as_ast()))
        return Value.of(q)
    if z3.is_algebraic_value(v):
        approx = v.approx(20)
        q = Fraction(approx.numerator_as_long(), approx.denominator_as_long())
        return Value(v.sexpr(), "~" + decimal(q), None)
    return Value(str(v), str(v), None)


def model_holds(q: Query, model) -> bool:
    """Does ``model`` (name -> ``Value``, any solver's) satisfy the query's
    negation in exact arithmetic: every hypothesis true, the goal false and
    every divisor non-zero? The portfolio's re-check of a countermodel
    (``solvers.definitive``). Each formula gets the model's rationals
    substituted and is simplified by Z3 to ``true`` or ``false`` (ground
    rational arithmetic is exact); anything else, a value missing or
    irrational, a quantifier or an uninterpreted symbol, is "no"."""
    hs, g = list(q.hypotheses), q.goal
    texts = hs + [g]
    if any(t.quantified or t.uninterpreted for t in texts):
        return False
    env = dict(model)
    names = set().union(*(t.consts for t in texts))
    pairs = []
    for name in sorted(names):
        v = env.get(name)
        if v is None or v.rational is None:
            return False
        r = v.rational
        pairs.append((_const(name), z3.RealVal(f"{r.numerator}/{r.denominator}")))

    def value(a):
        return z3.simplify(z3.substitute(a, *pairs)) if pairs else z3.simplify(a)
    divisors = {smt for t in texts for _, smt in t.divisors}
    true = [_ast(h.smt, [h]) for h in hs] + [_ast(f, texts) for f in smtlib.root_facts(texts)]
    true.append(_not(_ast(g.smt, [g])))
    zero = [_ast(f"(= {smt} 0.0)", texts) for smt in sorted(divisors)]
    return all(z3.is_true(value(a)) for a in true) and all(z3.is_false(value(z)) for z in zero)


def satisfiable(hypotheses, timeout_s: float, session: Optional[Session] = None) -> str:
    """Are the hypotheses satisfiable together? For diagnostics (the sanity
    checks), which need three answers where ``contradictory`` gives two:
    "unsat" only on Z3's unsat (with the divisor rule of ``_assertions``,
    so whatever x/0 means); "sat" only with a real witness (no uninterpreted
    stand-ins, no divisor zero in the model); else "unknown". One pipeline,
    the one that gives models: a satisfiable query is the usual case here,
    and the lean _PROVE would only come back "unknown" on it."""
    q = (session or Session()).query(hypotheses, ir.FalseF())
    if isinstance(q, SolverResult):
        return "unknown"
    return satisfiable_query(q, timeout_s)


def satisfiable_query(q: Query, timeout_s: float) -> str:
    """``satisfiable`` for a Query whose goal is ignored (picklable, so that
    it can run in a worker process, where the hypotheses' ASTs are usually
    parsed already by the obligations that share them)."""
    hs = list(q.hypotheses)
    quantified = any(t.quantified for t in hs)
    uninterpreted = any(t.uninterpreted for t in hs)
    assertions, zeros = _assertions(hs, None)
    s = _solver(quantified, uninterpreted, timeout_s, _MODEL)
    _add(s, assertions)
    r = s.check()
    if r == z3.unsat:
        return "unsat"
    if r == z3.sat and not uninterpreted:
        m = s.model()
        if not any(z3.is_true(m.eval(eq, model_completion=True)) for _, eq in zeros):
            return "sat"
    return "unknown"
