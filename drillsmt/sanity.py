"""Sanity of a proof: is a proved entry vacuous?

A proof of ``assumptions -> [program] post`` says nothing when no run gets
anywhere: the assumptions are unsatisfiable, the loop invariant is false
together with them, a controller test can never pass, or an ODE cannot run.
For a proved entry this module asks Z3, from the points the symbolic
execution recorded (``logic.obligations.Site``, on the branches of the proof
that was used, named as in the obligation table):

- the assumptions are satisfiable;
- the facts at the start of a loop step (assumptions about the initial
  state, the invariant about an arbitrary state, sharing the constants) are
  satisfiable;
- every test passes from some state satisfying the facts before it (from
  the invariant, after the branch's earlier tests and assignments);
- every ODE runs for a positive duration from some start reachable on some
  branch: the domain holds there and a *sufficient* condition for it to
  hold on some [0, e], e > 0, is satisfiable (see ``_runs``).

What a status means, and what justifies it:

- ``vacuous``: only on an unsat answer. Every fact recorded holds in every
  real run (tests, assignments, the invariant, and for facts after an ODE
  the proof's cuts, which a proved entry has proved), so unsat means no run
  reaches the point. An ODE is ``vacuous`` when at every reachable start its
  domain is false (unsat), or a *necessary* condition to stay in the domain
  for positive time fails (unsat; ``_stays``).
- ``ok``: a sat answer whose model is a real one (no uninterpreted stand-ins,
  no division by zero). After an earlier ODE the facts over-approximate the
  reachable states (cuts), so there ``ok`` says "not shown unreachable".
- ``not shown``: an ODE whose sufficient condition found no start, while the
  necessary one did not rule it out: we cannot tell, and say so.
- ``unknown``: the solver did not decide (timeout): neither fine nor vacuous.

This module must never decide or change a verdict and never claim a proof
sound: its findings are diagnostics beside the verdict. It only reads the
recorded sites and the obligation results, and asks satisfiability queries.
"""

from __future__ import annotations

import time
from fractions import Fraction
from typing import Dict, List, Optional, Sequence, Tuple

from .backends import z3backend
from .frontend import ir, printer
from .frontend.walk import conj, substitute
from .logic.lie import NotDifferentiable, divisors, lie_derivative, to_rat
from .logic.obligations import Site
from .results import SanityStatus, SolverResult
from .verdict import ObligationResult, Sanity, SanityItem

TIMEOUT = 2.0        # seconds per query, at most: sanity must not dominate `check`
BUDGET = 10.0        # seconds per entry: later questions are answered "unknown" (a safety
                     # cap for pathological entries; the models take a few milliseconds)
DEPTH = 3            # Lie derivatives tried for a non-strict domain atom at its boundary

OK, VACUOUS, NOT_SHOWN, UNKNOWN = (SanityStatus.OK, SanityStatus.VACUOUS,    # the vocabulary's
                                   SanityStatus.NOT_SHOWN, SanityStatus.UNKNOWN)
_ZERO = ir.Number(Fraction(0))


def _clip(s: str, width: int = 70) -> str:
    return s if len(s) <= width else s[: width - 3] + "..."


class _Asker:
    """Satisfiability queries, counted, with results remembered: a sat
    answer for some facts also answers every prefix of them (tuples of the
    very same formula objects, as the symbolic execution builds them)."""

    def __init__(self, timeout: float, session, unsat=(), run=None):
        self.timeout, self.session, self.run = timeout, session, run
        self.queries, self.spent = 0, 0.0
        self.sat: List[tuple] = []
        # facts known unsatisfiable (and so is every extension of them):
        # the checker's infeasible branches, and our own unsat answers
        self.unsat: List[tuple] = list(unsat)
        # answers asked ahead in one batch (``prefetch``): (facts, answer,
        # seconds), and their seconds not yet counted in ``spent``
        self.ready: List[tuple] = []
        self.prepaid = 0.0

    def covered(self, hyps: tuple, sat=None) -> bool:
        """Do facts known satisfiable (``sat``, default ``self.sat``) extend
        ``hyps``?"""
        n = len(hyps)
        return any(len(h) >= n and all(a is b for a, b in zip(hyps, h))
                   for h in (self.sat if sat is None else sat))

    def refuted(self, hyps: tuple, unsat=None) -> bool:
        """Is a prefix of ``hyps`` known unsatisfiable (``unsat``, default
        ``self.unsat``)?"""
        n = len(hyps)
        return any(len(u) <= n and all(a is b or a == b for a, b in zip(u, hyps))
                   for u in (self.unsat if unsat is None else unsat))

    def prefetch(self, questions, later: bool = False) -> None:
        """Ask ``questions`` (tuples of facts) in one batch of the solver
        processes, before ``ask`` needs them: one round trip instead of one
        each. Only at the start (nothing spent yet), and only where
        ``ask`` would query now; the answers wait in ``ready`` and are
        counted (``queries``, ``spent``) when ``ask`` takes them, so the
        items and counts are those of asking one by one. The batch's time
        is charged to the budget (``spent``) at once, so a pathological
        batch ends the later questions early, never later. ``later``: also
        after questions were asked (while the budget lasts), for questions
        that the answers so far leave open."""
        if self.run is None or (self.spent > 0 and not later) \
                or self.spent + self.prepaid >= BUDGET:
            return
        # answers already asked ahead count here as known (not in ``ask``,
        # which takes them in order): a question they settle is not asked
        sat = self.sat + [h for h, a, _ in self.ready if a == "sat"]
        unsat = self.unsat + [h for h, a, _ in self.ready if a == "unsat"]
        todo, seen = [], {tuple(map(id, h)) for h, _, _ in self.ready}
        for hyps in questions:
            key = tuple(map(id, hyps))
            if not hyps or key in seen or self.covered(hyps, sat) or self.refuted(hyps, unsat):
                continue
            q = self.session.query(hyps, ir.FalseF())
            if isinstance(q, SolverResult):
                continue
            seen.add(key)
            todo.append((key, hyps, q))
        if len(todo) < 2:
            return
        limit = min(self.timeout, BUDGET - self.spent - self.prepaid)   # what is left of it
        t0 = time.perf_counter()
        answers = self.run([("satisfiable", "z3", q, limit) for _, _, q in todo])
        seconds = time.perf_counter() - t0
        self.ready += [(hyps, ans, seconds / len(todo)) for (_, hyps, _), ans in zip(todo, answers)]
        self.prepaid += seconds

    def ask(self, hyps: tuple) -> str:
        """"sat", "unsat" or "unknown". A model that needs a stand-in for a
        built-in or a division by zero is no witness: "unknown"."""
        if not hyps:
            return "sat"
        if self.covered(hyps):
            return "sat"
        if self.refuted(hyps):
            return "unsat"
        if self.spent + self.prepaid >= BUDGET:
            return "unknown"
        hit = self._take(hyps)
        if hit is not None:
            self.queries += 1
            self.spent += hit[2]
            self.prepaid -= hit[2]
            return self._record(hyps, hit[1])
        self.queries += 1
        t0 = time.perf_counter()
        limit = min(self.timeout, BUDGET - self.spent - self.prepaid)
        if self.run is None:
            ans = z3backend.satisfiable(hyps, limit, self.session)
        else:
            # in the checker's solver processes: under their hard time bound,
            # and where the shared hypotheses are parsed already
            q = self.session.query(hyps, ir.FalseF())
            ans = "unknown" if isinstance(q, SolverResult) else \
                self.run([("satisfiable", "z3", q, limit)])[0]
        self.spent += time.perf_counter() - t0
        return self._record(hyps, ans)

    def _take(self, hyps: tuple):
        """The answer asked ahead for these very facts (equal formulas: a
        condition built again is a new object), taken out; or None."""
        for k, hit in enumerate(self.ready):
            h = hit[0]
            if len(h) == len(hyps) and all(a is b or a == b for a, b in zip(h, hyps)):
                return self.ready.pop(k)
        return None

    def _record(self, hyps: tuple, ans: str) -> str:
        if ans == "unsat":
            self.unsat.append(hyps)
        elif ans == "sat":
            self.sat.append(hyps)
        return ans


def _where(path: Tuple[str, ...]) -> str:
    return " / ".join(path) or "(top)"


def _on_proof(sites: Sequence[Site], results: Sequence[ObligationResult]) -> List[Site]:
    """The sites on branches of the proof that was used: a site whose path
    no used obligation extends lies in an alternative that was not taken
    (another candidate invariant)."""
    used = [r.obligation.branch for r in results if r.used]
    out = []
    for s in sites:
        w = " / ".join(s.path)
        if not w or any(b == w or b.startswith(w + " / ") for b in used):
            out.append(s)
    return out


def check(sites: Sequence[Site], results: Sequence[ObligationResult], timeout: float,
          session=None, run=None) -> Sanity:
    """The sanity items of a proved entry. ``run``: the checker's way to
    solve items (``backends.worker.run_item``'s form) in its solver
    processes; None: in this process."""
    t0 = time.perf_counter()
    # the checker showed these branch prefixes (facts up to an ODE's domain
    # at its start) contradictory (that reason is given for nothing else):
    # no need to ask again
    infeasible = {id(r.obligation.hypotheses[r.obligation.path - 1]): r.obligation
                  for r in results if r.reason.startswith("infeasible branch") and r.obligation.path}
    asker = _Asker(min(timeout, TIMEOUT), session or z3backend.Session(),
                   [ob.hypotheses[:ob.path] for ob in infeasible.values()], run)
    sites = _on_proof(sites, results)
    items: List[SanityItem] = []
    # ODEs first: their queries hold the longest facts, and a sat one
    # answers the tests and invariants before it on its branch.
    odes: Dict[int, List[Site]] = {}
    for s in sites:
        if s.kind == "ode":
            odes.setdefault(id(s.ode), []).append(s)
    flows = {k: [_Flow.at(s) for s in group] for k, group in odes.items()}
    # the first question of each ODE (usually its answer) in one batch
    first = [_ordered(fl, asker)[0] for fl in flows.values() if fl]
    asker.prefetch([fl.base + (fl.runs(0),) for fl in first if fl.runs(0) is not None])
    # A test is one node of the program; the paths through earlier choices
    # reach it in several states. Case splits decided by an earlier choice
    # (u := 0, then the sign of u - friction) fail on some paths by design:
    # a test is flagged only if it passes on none.
    tests: Dict[int, List[Site]] = {}
    for s in sites:
        if s.kind == "test":
            tests.setdefault(id(s.formula), []).append(s)
    problems, seen = [], set()
    for s in sites:
        if s.kind == "problem" and s.facts not in seen:
            seen.add(s.facts)
            problems.append(s)
    invariants = [s for s in sites if s.kind == "invariant"]
    ode_items = [_ode_item(group, asker, flows[k]) for k, group in odes.items()]
    # then the first question of each assumption, invariant and test that
    # the ODEs' answers leave open, in a second batch: the questions asked
    # below one by one, in their order (shorter facts first, so that none
    # of them settles another that is asked before it)
    asker.prefetch([s.facts for s in problems] + [s.facts for s in invariants] +
                   [_longest(g).facts + (_longest(g).at,) for g in tests.values()], later=True)
    for s in problems:
        items.append(_plain_item("assumptions", s, asker, printer.formula(conj(s.facts))
                                 if s.facts else "true"))
    for s in invariants:
        items.append(_plain_item("invariant", s, asker, printer.formula(s.formula)))
    tests_ok = unreached = 0
    for group in tests.values():
        item = _test_item(group, asker)
        if item is None:
            tests_ok += 1
        elif item.status == "skip":
            unreached += 1
        else:
            items.append(item)
    items += ode_items
    return Sanity(tuple(items), len(tests), tests_ok, asker.queries, time.perf_counter() - t0,
                  unreached)


def _plain_item(check: str, s: Site, asker: _Asker, what: str) -> SanityItem:
    ans = asker.ask(s.facts)
    noun = "the assumptions" if check == "assumptions" else \
        "the loop invariant together with the assumptions"
    if ans == "sat":
        return SanityItem(check, _where(s.path), _clip(what), OK, f"{noun}: satisfiable")
    if ans == "unsat":
        return SanityItem(check, _where(s.path), _clip(what), VACUOUS,
                          f"{noun}: unsatisfiable (Z3: unsat), so every obligation after them "
                          f"holds vacuously")
    return SanityItem(check, _where(s.path), _clip(what), UNKNOWN,
                      f"{noun}: the solver did not decide satisfiability")


def _longest(group: List[Site]) -> Site:
    """The site of a test that ``_test_item`` asks first."""
    return sorted(group, key=lambda s: -len(s.facts))[0]


def _test_item(group: List[Site], asker: _Asker) -> Optional[SanityItem]:
    """None if the test passes on some path reaching it; an item if it
    passes on none (or that is undecided); a "skip" item if no path reaches
    it at all (the facts before it are unsatisfiable everywhere: an earlier
    item names the cause)."""
    # longest facts first: a sat answer there answers the shorter ones
    group = sorted(group, key=lambda s: -len(s.facts))
    what = "?" + _clip(printer.formula(group[0].formula))
    answers = []
    for s in group:
        ans = asker.ask(s.facts + (s.at,))
        if ans == "sat":
            return None
        answers.append(ans)
    reached, undecided = None, False
    for s, ans in zip(group, answers):
        if ans == "unknown":
            undecided = True
            continue
        before = asker.ask(s.facts)
        if before == "sat" and reached is None:
            reached = s
        undecided = undecided or before == "unknown"
    if undecided:
        return SanityItem("test", _where(group[0].path), what, UNKNOWN,
                          "the solver did not decide whether this test can pass")
    if reached is None:
        return SanityItem("test", _where(group[0].path), what, "skip")
    paths = f"on all {len(group)} paths reaching it" if len(group) > 1 else "on the path reaching it"
    return SanityItem("test", _where(reached.path), what, VACUOUS,
                      f"this test can never pass {paths} (Z3: unsat with the facts before it, "
                      f"which are satisfiable here): the branches through it are unreachable and "
                      f"their obligations hold vacuously")


# ------------------------------------------------------------------ ODEs
def _ordered(flows: List["_Flow"], asker: _Asker) -> List["_Flow"]:
    """The starts in the order ``_ode_item`` tries them: those known to be
    infeasible last (they cost no query, and need none once another start
    shows the ODE running)."""
    return sorted(flows, key=lambda fl: asker.refuted(fl.plain))


def _ode_item(group: List[Site], asker: _Asker, flows=None) -> SanityItem:
    a = group[0].ode
    what = _clip("{" + printer.program(a).strip().strip("{};").strip() + "}", 80)
    # Cheapest first on each start: the strict interior of the domain (no
    # derivative), then boundary atoms with one, two, ... Lie derivatives.
    starts, verdicts = [], []
    flows = _ordered([_Flow.at(s) for s in group] if flows is None else flows, asker)
    for fl in flows:
        s = fl.site
        r = fl.runs(0)
        if r is not None and asker.ask(fl.base + (r,)) == "sat":
            return SanityItem("ode", _where(s.path), what, OK, _RUNS)
        b = asker.ask(fl.plain)
        if b != "sat":
            verdicts.append("no start" if b == "unsat" else UNKNOWN)
            continue
        for k in range(1, DEPTH + 1):
            r2 = fl.runs(k)
            if r2 is None or r2 == r:
                break
            r = r2
            if asker.ask(fl.base + (r,)) == "sat":
                return SanityItem("ode", _where(s.path), what, OK, _RUNS)
        starts.append(fl)
    # Nothing shown: is it justified to say it cannot run for positive time?
    for fl in starts:
        stays = fl.stays()
        # without the divisors asked non-zero: a start where one vanishes
        # then counts as one that may run (Z3's x/0 is any value), so that
        # the flag never rests on that extra assumption
        n = asker.ask(fl.plain + (stays,)) if stays is not None else "sat"
        verdicts.append("zero time" if n == "unsat" else NOT_SHOWN if n == "sat" else UNKNOWN)
    where = _where(group[0].path)
    if verdicts and all(v == "no start" for v in verdicts):
        return SanityItem("ode", where, what, VACUOUS,
                          "the domain is false at every start reachable on every branch "
                          "(Z3: unsat): the ODE never runs, and what follows it holds "
                          "vacuously")
    if verdicts and all(v in ("no start", "zero time") for v in verdicts):
        return SanityItem("ode", where, what, VACUOUS,
                          "the ODE can only run for duration 0: at every reachable start that "
                          "satisfies the domain, some domain atom is on its boundary and leaves "
                          "it at once (its first non-zero Lie derivative has the wrong sign; "
                          "Z3: unsat)")
    if UNKNOWN in verdicts and NOT_SHOWN not in verdicts:
        return SanityItem("ode", where, what, UNKNOWN,
                          "the solver did not decide whether the ODE can run")
    return SanityItem("ode", where, what, NOT_SHOWN,
                      "positive duration not shown: reachable starts satisfy the domain, but "
                      "the sufficient condition checked (strict interior, or the first "
                      f"non-zero of up to {DEPTH} Lie derivatives positive on a boundary) "
                      "holds at none of them; this is no claim that it cannot run")


_RUNS = ("runs for a positive duration from some reachable start on this branch (shown: the "
         "domain holds there, each atom strictly or, on its boundary, with a positive first "
         "non-zero Lie derivative or one vanishing identically; or the start is an equilibrium)")


def _ev(x: str) -> str:
    return f"ev#{x}"       # '#': never a .kyx name, so no clash with the start's symbols


class _Flow:
    """An ODE at one start: its domain and field with the values of the
    variables it does not change substituted (they are fixed along it, so
    cancellations such as acc = -B in vel*(acc/B + 1) show a derivative
    that vanishes), the evolving variables as placeholders; Lie derivatives
    taken lazily and shared by every start with the same fixed values."""

    _shared: Dict[tuple, dict] = {}

    def __init__(self, s: Site, dom, field, at_start, plain, base, memo):
        self.site, self.dom, self.field, self.at_start = s, dom, field, at_start
        self.plain, self.base, self.memo = plain, base, memo

    @classmethod
    def at(cls, s: Site) -> "_Flow":
        from .frontend.walk import free_symbols
        a, env = s.ode, dict(s.env)
        domain = a.domain if a.domain is not None else ir.TrueF()
        xs = [x for x, _ in a.eqs]
        fixed = {y: env[y] for y in free_symbols(a) if y not in xs and y in env}
        to_ph = {**fixed, **{x: ir.Var(_ev(x)) for x in xs}}
        dom = substitute(domain, to_ph)
        field = {_ev(x): substitute(rhs, to_ph) for x, rhs in a.eqs}
        key = (id(a), dom, tuple(sorted(field.items(), key=lambda kv: kv[0])))
        memo = cls._shared.get(key)
        if memo is None:
            if len(cls._shared) > 10_000:
                cls._shared.clear()
            memo = cls._shared[key] = {"ode": a}    # a kept: its id stays valid
        at_start = {_ev(x): env.get(x, ir.Var(x)) for x in xs}
        defined = [ir.Cmp("!=", substitute(d, at_start), _ZERO)
                   for d in divisors(dom) + [d for t in field.values() for d in divisors(t)]]
        # ``plain`` decides the flags ("no start", and with the necessary
        # condition "zero time"): unsat there holds whatever x/0 means. The
        # sufficient condition is asked with ``base``, every divisor non-zero
        # at the start: a solution exists and every term is smooth only where
        # they are defined.
        plain = s.facts + (substitute(domain, env),)
        return cls(s, dom, field, at_start, plain, plain + tuple(defined), memo)

    def lie(self, t: ir.Term) -> ir.Term:
        key = ("lie", t)
        if key not in self.memo:
            self.memo[key] = lie_derivative(t, self.field)
        return self.memo[key]

    def runs(self, depth: int) -> Optional[ir.Formula]:
        key = ("runs", depth)
        if key not in self.memo:
            try:
                f = _runs(_nnf(self.dom), self, depth)
            except NotDifferentiable:
                f = None
            # or the start is an equilibrium: the solution stays there (it
            # is unique where the right-hand side is defined), and so does
            # the domain, which holds at the start
            rest = conj([ir.Cmp("=", t, _ZERO) for t in self.field.values()])
            self.memo[key] = rest if f is None else ir.Or(f, rest)
        f = self.memo[key]
        return None if f is None else substitute(f, self.at_start)

    def stays(self) -> Optional[ir.Formula]:
        if "stays" not in self.memo:
            try:
                f = _stays(_nnf(self.dom), self)
            except NotDifferentiable:
                f = None
            self.memo["stays"] = f
        f = self.memo["stays"]
        return None if f is None else substitute(f, self.at_start)


_FLIP = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "=": "!=", "!=": "="}


def _nnf(f: ir.Formula, neg: bool = False) -> Optional[ir.Formula]:
    """Negation normal form over comparisons; None outside that fragment."""
    if isinstance(f, ir.TrueF):
        return ir.FalseF() if neg else f
    if isinstance(f, ir.FalseF):
        return ir.TrueF() if neg else f
    if isinstance(f, ir.Cmp):
        return ir.Cmp(_FLIP[f.op], f.left, f.right) if neg else f
    if isinstance(f, ir.Not):
        return _nnf(f.arg, not neg)
    if isinstance(f, (ir.And, ir.Or)):
        l, r = _nnf(f.left, neg), _nnf(f.right, neg)
        if l is None or r is None:
            return None
        both = isinstance(f, ir.And) != neg
        return ir.And(l, r) if both else ir.Or(l, r)
    if isinstance(f, ir.Imply):
        return _nnf(ir.Or(ir.Not(f.left), f.right), neg)
    if isinstance(f, ir.Equiv):
        return _nnf(ir.Or(ir.And(f.left, f.right), ir.And(ir.Not(f.left), ir.Not(f.right))), neg)
    return None


def _atom(c: ir.Cmp) -> Tuple[ir.Term, str]:
    """p and rel with c equivalent to ``p rel 0``, rel in > >= = !=."""
    if c.op in (">", ">="):
        return ir.BinOp("-", c.left, c.right), c.op
    if c.op in ("<", "<="):
        return ir.BinOp("-", c.right, c.left), {"<": ">", "<=": ">="}[c.op]
    return ir.BinOp("-", c.left, c.right), c.op


def _is_zero(t: ir.Term) -> bool:
    return isinstance(t, ir.Number) and t.value == 0


def _runs(f: Optional[ir.Formula], fl: _Flow, depth: int) -> Optional[ir.Formula]:
    """A sufficient condition, at the start, for ``f`` to hold on some
    [0, e] with e > 0 (the right-hand side defined at the start, so that a
    solution exists and every term is smooth near it):

    - ``p > 0``, ``p != 0``: p at the start (continuity);
    - ``p >= 0``: p > 0, or p = 0 and the first non-zero of p', p'', ...
      (up to ``depth``) positive; a derivative that vanishes identically
      (after the fixed values are substituted) keeps p constant from there;
    - ``p = 0``: p = 0 with p' identically 0;
    - conjunctions and disjunctions of these.
    None (nothing shown) for anything else."""
    if f is None or isinstance(f, ir.FalseF):
        return None
    if isinstance(f, ir.TrueF):
        return f
    if isinstance(f, (ir.And, ir.Or)):
        l, r = _runs(f.left, fl, depth), _runs(f.right, fl, depth)
        if isinstance(f, ir.And):
            return None if l is None or r is None else ir.And(l, r)
        return r if l is None else l if r is None else ir.Or(l, r)
    if not isinstance(f, ir.Cmp):
        return None
    p, rel = _atom(f)
    to_rat(p, frozenset(fl.field))       # raises if p is no smooth term of the state
    if rel in (">", "!="):
        return ir.Cmp(rel, p, _ZERO)
    if rel == "=":
        return ir.Cmp("=", p, _ZERO) if _is_zero(fl.lie(p)) else None
    return _nondecreasing(p, fl, depth)


def _nondecreasing(q: ir.Term, fl: _Flow, depth: int) -> ir.Formula:
    """Sufficient for q >= 0 on some [0, e]: q > 0, or q = 0 and the same
    for q' (q' >= 0 there makes q grow from 0); q identically 0."""
    if _is_zero(q):
        return ir.TrueF()
    strict = ir.Cmp(">", q, _ZERO)
    if depth == 0:
        return strict
    return ir.Or(strict, ir.And(ir.Cmp("=", q, _ZERO), _nondecreasing(fl.lie(q), fl, depth - 1)))


def _stays(f: Optional[ir.Formula], fl: _Flow, depth: int = DEPTH) -> Optional[ir.Formula]:
    """A necessary condition, at a start where ``f`` holds, for ``f`` to
    hold on some (0, e): along a solution of a polynomial or rational ODE
    every term is analytic, so each atom has one sign on some (0, e), and a
    disjunction holding there has a disjunct holding there. For
    ``p > 0``/``p >= 0``: the first non-zero of p, p', p'', ... (up to
    ``depth``, the last one only >= 0) is not negative (if it is, p goes
    negative at once); ``p = 0``: p', p'', ... are 0 too; ``p != 0``:
    nothing. None (no necessary condition known: nothing can be flagged)
    outside this."""
    if f is None:
        return None
    if isinstance(f, (ir.TrueF, ir.FalseF)):
        return f
    if isinstance(f, (ir.And, ir.Or)):
        l, r = _stays(f.left, fl, depth), _stays(f.right, fl, depth)
        if l is None or r is None:
            return None
        return ir.And(l, r) if isinstance(f, ir.And) else ir.Or(l, r)
    if not isinstance(f, ir.Cmp):
        return None
    p, rel = _atom(f)
    to_rat(p, frozenset(fl.field))       # raises if p is no smooth term of the state
    if rel == "!=":
        return ir.TrueF()
    if rel == "=":
        zeros, q = [], p
        for _ in range(depth + 1):
            if _is_zero(q):
                break
            zeros.append(ir.Cmp("=", q, _ZERO))
            q = fl.lie(q)
        return conj(zeros)
    return _not_decreasing(p, fl, depth)


def _not_decreasing(q: ir.Term, fl: _Flow, depth: int) -> ir.Formula:
    """Necessary for q >= 0 on some (0, e), given q >= 0 at the start."""
    if _is_zero(q):
        return ir.TrueF()
    if depth == 0:
        return ir.Cmp(">=", q, _ZERO)
    return ir.Or(ir.Cmp(">", q, _ZERO),
                 ir.And(ir.Cmp("=", q, _ZERO), _not_decreasing(fl.lie(q), fl, depth - 1)))
