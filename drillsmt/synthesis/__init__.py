"""Synthesis: untrusted proposers of differential cuts and loop invariants.

When an entry is not proved as written (or with ``--ignore-annotations``,
as if it had no ``@invariant`` and no Tactic), the checker asks this layer
for candidates: cut chains for each ODE (``odecuts``: bounds linear or
polynomial in time along triangular chains, sign splits, linear first
integrals, event surfaces, the invariants the program must keep, guarded by
the tests' cases), loop invariants (``loops``), and the formula arguments of
the entry's Tactic (``tactics``).

Nothing proposed here is believed. The trusted rules (``logic.rules``) take
a candidate chain as the ODE's ``@invariant`` — each cut proved by dI/dbx
from the cuts before it, then the goal by dW/dI — and a candidate loop
invariant with its init, step and use obligations, all solved by Z3 like
any written annotation; a clock ghost ``g' = 1`` is added by the rules
themselves, only under a name no model symbol uses. So a wrong proposal
(a false cut, a non-inductive invariant, a bad cofactor) can only fail:
it can never make an entry ``proved``. This module must never decide a
verdict, call a solver, or hand the rules anything but formulas.

Houdini: a chain starts with every candidate; after each round the checker
reports which cuts failed on which branch (``refine``: a cut fails when its
dI init fails or every alternative after it, dI and dbx, does), those are
dropped there, and the round is repeated until the entry is proved,
nothing changes, or the round limit (``MAX_ROUNDS``) is reached. A round
that proves nothing new goes to the next tier of candidates at once
(dropping more cuts only weakens the hypotheses). Failure is cheap: the
checker caches answers up to a renaming of the symbols, and an entry may
ask ``query_budget`` new queries (an unknown answer counted ten times),
which grows with the obligations left unproved as written; the time cap
per entry only guards against pathological cases. Candidates come from
``odecuts`` (time, first integrals, ``darboux`` polynomials, invariant
lines and level sets of integrals and Lyapunov-like shapes (``levelsets``),
bounds, interval boxes over a bounded time horizon (``horizon``), ``barrier``
certificates, event surfaces, targets), filtered by simulated
runs (``sampling``) where the Problem is ``pre -> [ode] post``. Candidate order
is fixed (the program's order, then sorted names), so two runs propose the
same chains.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Dict, List, Optional, Tuple

from ..frontend import ir, printer
from ..frontend.walk import bound_vars, conj, conjuncts, free_symbols, nodes
from . import loops, odecuts, tactics

MAX_ROUNDS = 6          # Houdini rounds per entry
BASE_QUERIES = 150     # new solver queries per entry: a base ...
QUERIES_PER_GOAL = 30   # ... and this many per obligation left unproved as written,
MAX_QUERIES = 600       # ... at most (model 4 without annotations needs about 320)
MAX_CUTS = 40           # candidates per ODE
MAX_FIRST_TIER = 28     # ... of them in the first tier at most
MAX_DEFERRED = 8        # ... and this many more computed later (fitted certificates)
CLOCK = "t__syn"        # the clock ghost's name (the rules refuse it if taken)
# what each tier of odecuts.propose holds
TECHNIQUES = ("first integrals or hinted cuts", "bound cuts in time",
              "event surfaces and targets", "guarded targets")


def query_budget(left: int, cap: int) -> int:
    """How many new solver queries the rounds of one entry may ask: a
    counted budget (the same on any machine) that grows with the
    obligations left unproved as written, at most ``cap``. An entry whose
    proposals all fail stops here instead of timing out round after round."""
    return min(cap, MAX_QUERIES, BASE_QUERIES + QUERIES_PER_GOAL * max(1, left))


def strip_annotations(model, keep=None):
    """The model as if it had no ``@invariant`` annotations and no Tactic
    (removing hints only weakens what the rules are given: sound).
    ``keep(annotations)``, called on each loop's and ODE's annotations in
    program order, returns those to keep instead (none by default)."""
    if keep is None:
        def keep(fs):
            return ()

    def prog(a):
        if isinstance(a, ir.Seq):
            return replace(a, first=prog(a.first), second=prog(a.second))
        if isinstance(a, ir.Choice):
            return replace(a, left=prog(a.left), right=prog(a.right))
        if isinstance(a, ir.Loop):
            inv = keep(a.invariants)
            return replace(a, body=prog(a.body), invariants=inv)
        if isinstance(a, ir.ODE):
            return replace(a, invariants=keep(a.invariants))
        if isinstance(a, ir.Dual):
            return replace(a, program=prog(a.program))
        return a

    def fml(f):
        if isinstance(f, (ir.Box, ir.Diamond)):
            return replace(f, program=prog(f.program), body=fml(f.body))
        if isinstance(f, ir.Not):
            return replace(f, arg=fml(f.arg))
        if isinstance(f, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
            return replace(f, left=fml(f.left), right=fml(f.right))
        if isinstance(f, (ir.Forall, ir.Exists)):
            return replace(f, body=fml(f.body))
        return f
    return replace(model, problem=fml(model.problem), entry=replace(model.entry, tactics=()))


def kyx(cuts, clock: Optional[str] = None) -> str:
    """A chain as .kyx text, pasteable after the ODE."""
    s = "@invariant(" + ", ".join(printer.formula(c) for c in cuts) + ")"
    if clock:
        s += f" with the clock ghost {clock}' = 1 added to the ODE"
    return s


class Synthesizer:
    """The proposals for one model, and their Houdini state."""

    def __init__(self, model, shared_definitions=(), text: str = ""):
        self.model = model
        self.facts = _Facts(model)
        self.hints = tactics.hints(model, shared_definitions, text)
        self._cands: Dict[int, tuple] = {}          # ODE id -> (ODE, clock, ghost?, cuts)
        self._alive: Dict[tuple, Tuple[int, ...]] = {}   # (ODE id, path) -> cut indices
        self._offered: Dict[tuple, Tuple[int, ...]] = {}  # ... -> the chain last offered
        self._loops: Dict[int, tuple] = {}
        self._ctx: Dict[int, odecuts.Context] = {}   # ODE id -> its proposers' context
        self.tier = 0                                # the candidate tiers offered so far
        self._how: Dict[str, list] = {}              # label -> techniques

    # ------------------------------------------------------------ ODEs
    def _candidates(self, a: ir.ODE):
        hit = self._cands.get(id(a))
        if hit is None:
            clock = next((x for x, rhs in a.eqs if isinstance(rhs, ir.Number)
                          and rhs.value == 1), None)
            ghost = clock is None
            if ghost:
                clock = CLOCK
            # the cuts written on this ODE come first: untrusted like the rest
            # as separate cuts of the chain, conjunct by conjunct: each is
            # then proved with the ones before it (a conjunction written as
            # one cut is proved by dI/dbx without any of its parts)
            ctx = self.facts.context(a, [c for j in list(a.invariants) + self.hints.cuts
                                         for c in conjuncts(j)])
            try:
                tiers = odecuts.propose(a, clock, ctx)
            except Exception:        # a proposer bug loses its proposals, nothing else
                tiers = []
            cuts, tier_of = [], []
            for k, t in enumerate(tiers):
                # the first tier leaves room for the later ones (many Darboux
                # sign cuts would otherwise crowd out every bound and box)
                cap = MAX_FIRST_TIER if k == 0 else MAX_CUTS
                for c in t[:max(0, min(cap, MAX_CUTS) - len(cuts))]:
                    cuts.append(c)
                    tier_of.append(k)
            tags = tuple(ctx.tags.get(printer.formula(c), TECHNIQUES[min(k, len(TECHNIQUES) - 1)])
                         for c, k in zip(cuts, tier_of))
            hit = self._cands[id(a)] = (a, clock, ghost, tuple(cuts), tuple(tier_of), tags)
            self._ctx[id(a)] = ctx
            if self.tier >= 1:
                self._more(id(a))
        return hit

    def _more(self, key) -> None:
        """Append an ODE's deferred candidates (``odecuts.Context.deferred``:
        the fitted barrier certificates) to its list, with their tiers: the
        indices of the others stay as they are."""
        ctx = self._ctx.get(key)
        if ctx is None or ctx.deferred is None:
            return
        fn, ctx.deferred = ctx.deferred, None
        try:
            more = fn()
        except Exception:        # a proposer bug loses its proposals, nothing else
            return
        a, clock, ghost, cuts, tier_of, tags = self._cands[key]
        cuts, tier_of, tags = list(cuts), list(tier_of), list(tags)
        for k in sorted(more):
            for c in more[k][:max(0, MAX_CUTS + MAX_DEFERRED - len(cuts))]:
                cuts.append(c)
                tier_of.append(k)
                tags.append(ctx.tags.get(printer.formula(c), TECHNIQUES[k]))
        self._cands[key] = (a, clock, ghost, tuple(cuts), tuple(tier_of), tuple(tags))

    def escalate(self) -> bool:
        """Offer the next tier of candidates on every branch (the cuts
        dropped so far stay dropped). False when there is none."""
        if self.tier + 1 >= odecuts.TIERS:
            return False
        self.tier += 1
        if self.tier == 1:
            for key in list(self._cands):
                self._more(key)
        for key in list(self._alive):
            tier_of = self._cands[key[0]][4]
            new = tuple(i for i, k in enumerate(tier_of) if k == self.tier)
            self._alive[key] = tuple(sorted(self._alive[key] + new))
        return True

    def ode_chains(self, a: ir.ODE, path) -> list:
        """[(key, label, cuts, clock ghost or None)] for this ODE on this
        branch: the chain of the candidates still alive there."""
        _, clock, ghost, cuts, tier_of, tags = self._candidates(a)
        if not cuts:
            return []
        alive = self._alive.setdefault(
            (id(a), path), tuple(i for i, k in enumerate(tier_of) if k <= self.tier))
        if not alive:
            return []
        # chain order: by tier, then as proposed (deferred candidates are
        # appended to the list but belong before the later tiers)
        alive = tuple(sorted(alive, key=lambda i: (tier_of[i], i)))
        if ghost:
            # the ghost's own cut g >= old(g) only serves cuts that use g
            rest = [i for i in alive if i != 0]
            if not any(clock in free_symbols(cuts[i]) for i in rest):
                alive = tuple(rest)
        if not alive:
            return []
        # what is offered, by position in the chain: ``refine`` reads the
        # failures by that position (the ghost's own cut may be left out)
        self._offered[(id(a), path)] = alive
        chain = tuple(cuts[i] for i in alive)
        uses_clock = ghost and any(clock in free_symbols(c) for c in chain)
        g = clock if uses_clock else None
        label = "synthesised " + kyx(chain, g)
        self._how[label] = sorted({tags[i] for i in alive if i != 0 or not ghost})
        return [(alive, label, chain, g)]

    def techniques(self, labels) -> list:
        """Which proposers the chains and invariants named by ``labels`` came from."""
        out = set()
        for lab in labels:
            out.update(self._how.get(lab, ()))
        return sorted(out)

    def refine(self, failed) -> bool:
        """Drop the cuts that failed: ``failed`` holds (ODE id, path, index
        in the chain offered there). True if some chain changed."""
        changed = False
        by_key: Dict[tuple, set] = {}
        for ode_id, path, k in failed:
            by_key.setdefault((ode_id, path), set()).add(k)
        for key, ks in by_key.items():
            alive, offered = self._alive.get(key), self._offered.get(key)
            if alive is None or offered is None:
                continue
            gone = {offered[j] for j in ks if j < len(offered)}
            keep = tuple(i for i in alive if i not in gone)
            if keep != alive:
                self._alive[key] = keep
                changed = True
        return changed

    # ----------------------------------------------------------- loops
    def loop_invariants(self, a: ir.Loop, post: Optional[ir.Formula], assumptions) -> list:
        """Candidate invariants for a loop, by tier (``loops.propose``'s
        stages: each candidate multiplies the body's obligations in every
        round it is offered in): the levels of conserved quantities first,
        then everything, then the generic combinations only; the hinted
        ones from the first tier on when the Tactic names some."""
        stage = min(self.tier, 2) if not self.hints.invariants else max(1, min(self.tier, 2))
        hit = self._loops.get((id(a), stage))
        if hit is None:
            try:
                cands = loops.propose(a, post, assumptions, self.hints.invariants, stage)
            except Exception:        # a proposer bug loses its proposals, nothing else
                cands = []
            hit = self._loops[(id(a), stage)] = (a, [(f"synthesised loop invariant "
                                             f"@invariant({printer.formula(j)})", j)
                                            for j in cands])
            for label, _ in hit[1]:
                self._how[label] = ["loop invariant pool"]
        return hit[1]


class _Facts:
    """What the model says about its symbols, statically: the signs the
    precondition gives constants, the tests' cases, the formulas to keep."""

    def __init__(self, model):
        self.model = model
        pre, post, loops_, tests = [], [], [], []
        f = model.problem
        while isinstance(f, (ir.Imply, ir.Forall)):
            if isinstance(f, ir.Forall):
                f = f.body
                continue
            pre += conjuncts(f.left)
            f = f.right
        for n in nodes(model.problem):
            if isinstance(n, ir.Box) and not any(isinstance(m, (ir.Box, ir.Diamond))
                                                  for m in nodes(n.body)):
                post += conjuncts(n.body)
            elif isinstance(n, ir.Loop):
                for j in n.invariants:
                    loops_ += conjuncts(j)
            elif isinstance(n, ir.Test):
                tests.append(n.cond)
        self.pre, self.post, self.invariants, self.tests = pre, post, loops_, tests
        # the precondition's equations between symbols no program changes
        # (b = 2*s): the proposers read the field with them put in, so that
        # a Darboux polynomial that exists only under them is found (the
        # rules still have the equation as a fact, and check every cut)
        bound = set()
        for n in nodes(model.problem):
            if isinstance(n, (ir.Box, ir.Diamond)):
                bound |= bound_vars(n.program)
        self.equal: Dict[str, ir.Term] = {}
        for c in pre:
            if isinstance(c, ir.Cmp) and c.op == "=":
                for x, e in ((c.left, c.right), (c.right, c.left)):
                    if isinstance(x, ir.Var) and x.name not in bound | set(self.equal) \
                            and not free_symbols(e) & (bound | {x.name} | set(self.equal)):
                        self.equal[x.name] = e
                        break

    def context(self, a: ir.ODE, hint_cuts) -> odecuts.Context:
        ev = frozenset(x for x, _ in a.eqs)
        const = frozenset(s for f in self.pre for s in free_symbols(f)) - ev
        signs = odecuts.signs_from(self.pre, const)
        targets = []
        for j in self.invariants + self.post + self.pre:
            if free_symbols(j) & ev and j not in targets:
                targets.append(j)
        guards = []
        for t in self.tests:
            for case in _cases(t):
                if case not in guards and not (free_symbols(case) & ev) and \
                        not isinstance(case, ir.TrueF):
                    guards.append(case)
        problem = self._barrier_problem(a)
        # (only for ``pre -> [ode] post``: inside a program, the proposals the
        # numbers change (bounds, guarded targets) fared worse in the corpus)
        return odecuts.Context(signs, targets, guards[:6], list(hint_cuts), problem,
                               equal=dict(self.equal) if problem is not None else {})

    def _barrier_problem(self, a: ir.ODE):
        """(precondition conjuncts, postcondition) when the Problem is
        ``pre -> [a] post`` with ``a`` its whole program."""
        f = self.model.problem
        while isinstance(f, (ir.Imply, ir.Forall)):
            f = f.body if isinstance(f, ir.Forall) else f.right
        if isinstance(f, ir.Box) and f.program is a and \
                not any(isinstance(n, (ir.Box, ir.Diamond)) for n in nodes(f.body)):
            return (list(self.pre), f.body)
        return None


def _cases(f: ir.Formula) -> list:
    """The disjuncts of a test (each a case the controller distinguishes)."""
    if isinstance(f, ir.Or):
        return _cases(f.left) + _cases(f.right)
    return [f]
