"""Proof rules of dL as obligation generators (trusted core).

Symbolic execution walks the Problem ``assumptions -> [program] post`` with a
*state*: the facts known so far and a *store* mapping each variable to its
current value as a term over symbol versions (``x``, ``x_1``, ...). Old
versions are never overwritten, so every fact about an earlier value stays
true (this is why dW may keep them: they are the ``old()`` ghosts).

- ``x := e`` updates the store; ``x := *`` gives x a fresh symbol (universal);
  ``?F`` adds F as a fact; ``a ++ b`` forks the state (one path per branch).
- Loops: init / step (from an arbitrary state of the invariant, all variables
  the body binds renamed fresh) / use, per branch path.
- ODEs: the ``@invariant`` chain as differential cuts, each by dI with the
  cuts before it (else dbx, else the barrier rule); then the goal by dW
  (fresh evolving symbols, domain and cuts, facts about old versions
  only), else by dI (dbx), else by the barrier rule. Without annotations:
  solve if the ODE is triangular with polynomial solutions, else dI, else dW.

The module builds obligations only; it never calls a solver and never
decides a verdict.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Dict, Optional, Tuple

from .. import caches
from ..errors import Unsupported
from ..frontend import ir, printer
from ..frontend.elaborate import Model
from ..frontend.walk import (bound_vars, children, conj, conjuncts, fresh_name, free_symbols,
                             has_modality, nodes, substitute, term_symbols)
from .lie import (NotDifferentiable, barrier_condition, dbx_condition, di_condition, divisors,
                  to_ir, to_rat)
from .poly import Poly, Rat
from .obligations import AnyOf, FlowCheck, Obligation, Replay, Site, flatten


@dataclass(frozen=True)
class State:
    facts: Tuple[ir.Formula, ...]
    store: Tuple[Tuple[str, ir.Term], ...]      # variable -> current value
    path: Tuple[str, ...]
    exact: bool = True                          # no over-approximation on this path yet
    flow_checks: Tuple[FlowCheck, ...] = ()
    path_len: Optional[int] = None              # facts[:path_len]: this ODE's path condition
    # for replaying the branch in the simulator (never read by the rules)
    replay: Optional[Replay] = None             # the program being replayed, decisions empty
    decisions: Tuple[tuple, ...] = ()

    @property
    def env(self) -> Dict[str, ir.Term]:
        return dict(self.store)

    def assign(self, updates: Dict[str, ir.Term]) -> "State":
        env = self.env
        env.update(updates)
        return replace(self, store=tuple(sorted(env.items())))

    def fact(self, *fs: ir.Formula) -> "State":
        return replace(self, facts=self.facts + tuple(f for f in fs if not isinstance(f, ir.TrueF)))

    def at(self, label: str) -> "State":
        return replace(self, path=self.path + (label,))

    def decide(self, *d) -> "State":
        return replace(self, decisions=self.decisions + (d,)) if self.replay else self


Post = Tuple[ir.Formula, str]   # postcondition still to show, and the rule that closes it


def _modality_under(f) -> str:
    """Why ``f`` (a connective or quantifier with a modality inside) is
    unsupported, naming the first modality in it: a user should see that it
    is, for instance, a diamond under an \\exists (a liveness property)."""
    from ..frontend.walk import nodes
    op = {ir.Exists: "\\exists", ir.Forall: "\\forall", ir.Or: "or (|)", ir.Not: "not (!)",
          ir.Equiv: "equiv (<->)", ir.Imply: "imply (->)", ir.And: "and (&)"}
    where = op.get(type(f), type(f).__name__.lower())
    if isinstance(f, (ir.Exists, ir.Forall)):
        where += " " + ",".join(f.vars)
    m = next((n for n in nodes(f) if isinstance(n, (ir.Box, ir.Diamond))), None)
    if m is None:
        return f"a modality under {where}"
    kind = "diamond modality <" if isinstance(m, ir.Diamond) else "box modality ["
    close = ">" if isinstance(m, ir.Diamond) else "]"
    return f"a {kind}{_short(m.program)}{close} under {where}"


def _short(node, width: int = 32) -> str:
    """A branch's first statement, briefly: names a choice in a branch path."""
    if isinstance(node, ir.Seq):
        node = node.first
    if isinstance(node, ir.ODE):
        # event-triggered models tell their ODEs apart by the domain
        parts = conjuncts(node.domain) if node.domain is not None else []
        # the event condition usually stands last in the domain
        s = "ode" + ("" if not parts else " & " + ("... & " if len(parts) > 1 else "")
                     + printer.formula(parts[-1]))
        width += 12
    else:
        s = printer.program(node).rstrip(";")
    return s if len(s) <= width else s[: width - 3] + "..."


def _find(node, classes):
    """The first node of one of ``classes`` inside ``node``, or None."""
    return next((n for n in nodes(node) if isinstance(n, classes)), None)


_PLAIN_OK: Dict[int, object] = caches.table("rules: plain nodes")     # id -> node already found free of old() and x'


def _plain(node, where: str):
    """Refuse ``old()`` / ``x'`` where the rules give them no meaning. The
    same formula objects come back on every path, so a node found clean is
    remembered (by identity, holding a reference so the id stays valid)."""
    if _PLAIN_OK.get(id(node)) is node:
        return
    hit = _find(node, (ir.Old, ir.Differential))
    if isinstance(hit, ir.Old):
        raise Unsupported(f"old() outside an ODE annotation (in {where})")
    if hit is not None:
        raise Unsupported(f"differential symbol outside an ODE (in {where})")
    if len(_PLAIN_OK) > 100_000:
        _PLAIN_OK.clear()
    _PLAIN_OK[id(node)] = node


class ObligationGenerator:
    def __init__(self, model: Model, synthesis=None):
        self.model = model
        # untrusted proposers (drillsmt.synthesis): their cut chains and loop
        # invariants are only extra alternatives, each proved by these rules
        self.synthesis = synthesis
        self._hinted: dict = {}         # (ODE id, chain key) -> (ODE, annotated ODE)
        self._clocks: set = set()       # names this generator gave to clock ghosts
        self.cut_obligations: dict = {} # (ODE id, path, cut index) -> obligation ids
        self.taken = set(model.names)
        self.count = 0
        self.assumptions: list = []     # top-level antecedents, as written: the precondition
        self.dropped_assumption = False # a modal antecedent was dropped (replays: no initial state)
        self._conditions: dict = {}     # (ODE, formula) -> dI condition, in the ODE's own names
        self._solutions: dict = {}      # ODE -> polynomial solution or None
        self._placeheld: dict = {}      # cut -> the cut with old() as placeholders
        self._suffixes: dict = {}       # obligation number -> extra ids named after it (_extra)
        self._dividing: dict = {}       # id(term) -> (term, does it divide?) for the store's values
        self.sites: list = []           # for the sanity diagnostics only (obligations.Site)

    # ------------------------------------------------------------ helpers
    def _divides(self, t) -> bool:
        """``_divides(t)``, once per store value: the values of a store are
        the same objects on every later obligation of its branch (the term
        is kept with its answer, so that its id stays its own)."""
        hit = self._dividing.get(id(t))
        if hit is None or hit[0] is not t:
            hit = self._dividing[id(t)] = (t, _divides(t))
        return hit[1]

    def fresh(self, base: str) -> str:
        name = fresh_name(base, self.taken)
        self.taken.add(name)
        return name

    def obligation(self, st: State, rule: str, goal: Optional[ir.Formula], *,
                   failure: str = "", note: str = "", exact: Optional[bool] = None) -> Obligation:
        self.count += 1
        if goal is not None and _divides(goal) and not any(self._divides(v) for _, v in st.store):
            # (a division the program made, y := x/x, is no guarded one:
            # a run divides by zero there whatever the goal says)
            st, goal = _introduce(st, goal)
        return Obligation(
            id=f"O{self.count}", rule=rule, branch=" / ".join(st.path) or "(top)",
            hypotheses=st.facts, goal=goal, note=note, failure=failure,
            exact=st.exact if exact is None else exact, flow_checks=st.flow_checks,
            path=st.path_len,
            replay=None if st.replay is None else replace(st.replay, decisions=st.decisions),
        )

    def generate(self) -> list:
        problem = self.model.problem
        return self.decompose(problem, State((), (), ()), "post", top=True)

    # --------------------------------------------------- goal decomposition
    def decompose(self, f: ir.Formula, st: State, rule: str, top: bool = False) -> list:
        env = st.env
        if not has_modality(f):
            _plain(f, "a formula")
            return [self.obligation(st, rule, substitute(f, env))]
        if isinstance(f, ir.And):
            return self.decompose(f.left, st, rule, top) + self.decompose(f.right, st, rule, top)
        if isinstance(f, ir.Imply):
            a = f.left
            if has_modality(a):
                # Dropping an assumption is a sound weakening, but the path
                # no longer describes only real runs.
                st2 = replace(st, exact=False)
                if top:
                    # a replayed start state could break the dropped
                    # assumption: it is then no initial state
                    self.dropped_assumption = True
                return self.decompose(f.right, st2.at("modal assumption dropped"), rule, top)
            _plain(a, "an assumption")
            if top:
                self.assumptions.append(a)
            return self.decompose(f.right, st.fact(substitute(a, env)), rule, top)
        if isinstance(f, ir.Forall):
            ups = {x: ir.Var(self.fresh(x)) for x in f.vars}
            return self.decompose(f.body, st.assign(ups), rule, top)
        if isinstance(f, ir.Box):
            if top:
                self.sites.append(Site("problem", st.path, st.facts))
            if top and st.replay is None and not has_modality(f.body):
                start = self._start(st, f.program)
                if start is not None:
                    st = replace(st, replay=Replay(
                        f.program, start, (), None, f.body,
                        None if self.dropped_assumption else conj(self.assumptions)))
            return self.execute((f.program,), (f.body, rule), st)
        if isinstance(f, ir.Diamond):
            raise Unsupported(f"diamond modality <{_short(f.program)}>")
        raise Unsupported(_modality_under(f))

    def _start(self, st: State, program) -> Optional[Tuple[Tuple[str, str], ...]]:
        """variable -> symbol holding its value, for the variables ``program``
        reads; None if some value is not a plain symbol (no replay then)."""
        env = st.env
        out = []
        for x in sorted(free_symbols(program) & self.model.state_vars):
            v = env.get(x, ir.Var(x))
            if not isinstance(v, ir.Var):
                return None
            out.append((x, v.name))
        return tuple(out)

    # ------------------------------------------------- symbolic execution
    def execute(self, todo: Tuple[ir.Program, ...], post: Post, st: State) -> list:
        if not todo:
            return self.decompose(post[0], st, post[1])
        a, rest = todo[0], todo[1:]
        env = st.env
        if isinstance(a, ir.Assign):
            _plain(a.term, f"{a.var} := ...")
            return self.execute(rest, post, st.assign({a.var: substitute(a.term, env)}))
        if isinstance(a, ir.AssignAny):
            v = self.fresh(a.var)
            return self.execute(rest, post, st.assign({a.var: ir.Var(v)}).decide("any", a.var, v))
        if isinstance(a, ir.Test):
            if has_modality(a.cond):
                raise Unsupported("a modality inside a test")
            _plain(a.cond, "a test")
            at = substitute(a.cond, env)
            if not isinstance(at, ir.TrueF):
                self.sites.append(Site("test", st.path, st.facts, a.cond, at))
            return self.execute(rest, post, st.fact(at))
        if isinstance(a, ir.Seq):
            return self.execute((a.first, a.second) + rest, post, st)
        if isinstance(a, ir.Choice):
            alts, node = [], a
            while isinstance(node, ir.Choice):
                alts.append(node.left)
                node = node.right
            alts.append(node)
            out = []
            name = f"{a.origin} choice" if a.origin else "choice"
            for i, alt in enumerate(alts, 1):
                out += self.execute((alt,) + rest, post,
                                    st.at(f"{name} {i} ({_short(alt)})").decide("choice", i))
            return out
        if isinstance(a, ir.Loop):
            return self.loop(a, rest, post, st)
        if isinstance(a, ir.ODE):
            return self.ode(a, rest, post, st)
        if isinstance(a, ir.ProgramConst):
            raise Unsupported(f"uninterpreted program constant '{a.name}'")
        if isinstance(a, ir.Dual):
            raise Unsupported("hybrid game operator ^@ (dual)")
        raise Unsupported(f"program {type(a).__name__}")

    # -------------------------------------------------------------- loops
    def loop(self, a: ir.Loop, rest, post: Post, st: State) -> list:
        invariants = [_modal_free(j, "a loop invariant") for j in a.invariants]
        for j in invariants:
            _plain(j, "a loop invariant")
        if a.invariants:
            written = self.loop_with(a, conj(invariants), rest, post, st.at("loop"))
            extra = [] if self.synthesis is None else self.synthesis.loop_invariants(
                a, post[0] if not rest else None, tuple(self.assumptions))
            if not extra:
                return written
            options = [("the written invariant", tuple(written))]
            for label, j in extra:
                _plain(j, "a synthesised loop invariant")
                start = self.count
                options.append((label, tuple(_noted(self.loop_with(
                    a, j, rest, post, st.at(f"loop [{label}]")), start, label))))
            return [AnyOf("loop invariant", tuple(options))]
        cands = []
        if not rest and not has_modality(post[0]):
            cands.append(("candidate invariant: the postcondition", post[0]))
        pre = conj(self.assumptions)
        if self.assumptions and all(pre != c for _, c in cands):
            cands.append(("candidate invariant: the precondition", pre))
        if self.synthesis is not None:
            for label, j in self.synthesis.loop_invariants(a, post[0] if not rest else None,
                                                           tuple(self.assumptions)):
                _plain(j, "a synthesised loop invariant")
                if all(j != c for _, c in cands):
                    cands.append((label, j))
        if not cands:
            return [self.obligation(st.at("loop"), "loop", None,
                                    failure="loop without @invariant and no candidate invariant")]
        options = []
        for label, j in cands:
            start = self.count
            goals = self.loop_with(a, j, rest, post, st.at(f"loop [{label}]"))
            if label.startswith("synthesised"):     # say which proposal it was proved under
                goals = _noted(goals, start, label)
            options.append((label, tuple(goals)))
        options = tuple(options)
        return [AnyOf("loop invariant", options)]

    def loop_with(self, a: ir.Loop, inv: ir.Formula, rest, post: Post, st: State) -> list:
        env = st.env
        init = self.obligation(replace(st, replay=None).at("init"), "loop init",
                               substitute(inv, env), exact=False)
        ups = {x: ir.Var(self.fresh(x)) for x in sorted(bound_vars(a.body))}
        sh = replace(st.assign(ups), exact=False)
        sh = sh.fact(substitute(inv, sh.env))
        self.sites.append(Site("invariant", st.path, sh.facts, inv))
        # a step replays the body from the invariant state; that state is an
        # initial state only if the loop is the Problem's whole program
        base, step_st = st.replay, replace(sh, replay=None, decisions=())
        if base is not None:
            start = self._start(sh, a.body)
            if start is not None:
                initial = base.program is a and not rest
                step_st = replace(step_st, replay=Replay(
                    a.body, start, (), inv, base.post if initial else None,
                    base.assumptions if initial else None))
        step = self.execute((a.body,), (inv, "loop step"), step_st.at("step"))
        use_post = (post[0], "loop use") if not rest else post
        use = self.execute(rest, use_post, replace(sh, replay=None, decisions=()).at("use"))
        return [init] + step + use

    # --------------------------------------------------------------- ODEs
    def ode(self, a: ir.ODE, rest, post: Post, st: State) -> list:
        """The ODE as written, then (with synthesis) each proposed cut chain
        as an alternative: the chain becomes the ODE's @invariant, with an
        optional clock ghost ``g' = 1`` for a name no model symbol uses."""
        if self.synthesis is None:
            return self._ode(a, rest, post, st)
        chains = self.synthesis.ode_chains(a, st.path)
        if not chains:
            return self._ode(a, rest, post, st)
        options = [("as written", tuple(self._ode(a, rest, post, st)))]
        for key, label, cuts, clock in chains:
            hit = self._hinted.get((id(a), key))
            if hit is None:
                eqs = a.eqs
                if clock is not None:
                    # a differential ghost g' = 1 (g fresh: nothing reads it) is sound
                    if clock not in self._clocks and (clock in self.model.names
                                                      or clock in self.taken):
                        continue
                    self.taken.add(clock)
                    self._clocks.add(clock)
                    eqs = eqs + ((clock, ir.Number(Fraction(1))),)
                for c in cuts:
                    if has_modality(c):
                        raise Unsupported("a modality in a synthesised cut")
                hit = self._hinted[(id(a), key)] = (a, ir.ODE(eqs, a.domain, tuple(cuts), a.pos))
            node = hit[1]
            start = self.count
            goals = self._ode(node, rest, post, st, origin=(id(a), st.path))
            options.append((label, tuple(_noted(goals, start, label))))
        return [AnyOf("synthesised cuts", tuple(options))]

    def _ode(self, a: ir.ODE, rest, post: Post, st: State, origin=None) -> list:
        env = st.env
        xs = [x for x, _ in a.eqs]
        evolving = {x: self.fresh(x) for x in xs}
        env_f = dict(env)
        env_f.update({x: ir.Var(n) for x, n in evolving.items()})
        for _, rhs in a.eqs:
            _plain(rhs, "an ODE right-hand side")
        if (a.domain is not None and has_modality(a.domain)) or any(map(has_modality, a.invariants)):
            raise Unsupported("a modality in an ODE domain or annotation")
        dom = a.domain if a.domain is not None else ir.TrueF()
        _plain(dom, "an ODE domain")
        dom_f = substitute(dom, env_f)
        self.sites.append(Site("ode", st.path, st.facts, ode=a, env=st.store))
        # Every run of the ODE, even of duration 0, starts inside its domain:
        # the domain at the start is a fact about the old values (as in
        # KeYmaera X's dI, whose initial premise assumes the domain).
        st = st.fact(substitute(dom, env))
        st = replace(st, path_len=len(st.facts))
        last = not rest and not has_modality(post[0])

        # The right-hand side must be defined wherever the ODE may run: its
        # divisors non-zero throughout the domain (the solutions and
        # derivatives cancel c/c to 1 and would hide them).
        rhs_divisors = [d for _, rhs in a.eqs for d in divisors(rhs)]
        # and its rational powers real: b^(1/2) needs b >= 0, which the
        # SMT-LIB writer makes a side condition of any goal holding b^(1/2)
        rhs_roots = [n for _, rhs in a.eqs for n in nodes(rhs) if _is_root(n)]
        defined = []
        if rhs_divisors or rhs_roots:
            goal = conj([ir.Cmp("!=", substitute(d, env_f), ir.Number(Fraction(0)))
                         for d in rhs_divisors]
                        + [ir.Cmp("=", substitute(n, env_f), substitute(n, env_f))
                           for n in rhs_roots])
            defined = [self.obligation(st.fact(dom_f).at("ode: defined"), "ode defined", goal,
                                       exact=False)]

        exp_goals = None
        if not a.invariants:
            solution = self._solution(a)
            if solution is not None:
                dur, r = self.fresh("t"), self.fresh("r")
                sol = {x: substitute(t, {**env, _DURATION: ir.Var(dur)})
                       for x, t in solution.items()}
                return defined + self.solved(sol, dur, r, dom, rhs_divisors, rest, post,
                                             st.decide("ode", dur, ()))
            expsol = exp_solution({x: rhs for x, rhs in a.eqs}) if last else None
            if expsol is not None:
                exp_goals = self.exp_solved(expsol, env, dom, post, st)

        # Derivatives are taken once per ODE in the variables' own names and
        # then instantiated: a Lie derivative commutes with substituting
        # values for the symbols the ODE does not change (the store's old
        # versions, and old(x) placeholders).
        if st.replay is not None:
            st = replace(st, replay=replace(st.replay, flow_state=tuple(sorted(evolving.items()))))
        ghosts = {_old_name(x): env.get(x, ir.Var(x)) for x in free_symbols(a)}
        at_start = {**env, **ghosts}
        along = {**env_f, **ghosts}
        goals, cuts = list(defined), []
        for i, c in enumerate(a.invariants, 1):
            hit = self._placeheld.get(id(c))
            if hit is None:
                hit = self._placeheld[id(c)] = (c, _placeholders(_primes_along(c, a)))
            c0 = hit[1]
            label = f"ode: cut {i} ({_clip(printer.formula(c), 28)})"
            new = self.di(st.at(label), a, c0, at_start, along, dom_f, tuple(cuts))
            if origin is not None:      # which proposed cut each obligation is about
                self.cut_obligations[origin + (i - 1,)] = [o.id for o in flatten(new)]
            goals += new
            cuts.append(substitute(c0, along))
        after = replace(st.assign({x: ir.Var(n) for x, n in evolving.items()}), exact=False)
        after = after.fact(dom_f, *cuts).decide("ode", "", tuple(sorted(evolving.items())))
        if not last:
            return goals + self.execute(rest, post, after.at("ode: dW"))
        parts = conjuncts(post[0])
        _plain(post[0], "a postcondition")
        for k, g in enumerate(parts, 1):
            tag = f" [{k}/{len(parts)}]" if len(parts) > 1 else ""
            dw = (("dW", (self.obligation(after.at(f"ode: dW{tag}"), "dW",
                                          substitute(g, env_f)),)),)
            di = (("dI", tuple(self.di(st.at(f"ode: dI{tag}"), a, g, at_start, along, dom_f,
                                       tuple(cuts), barrier=False))),)
            bar = self.barrier(st.at(f"ode: barrier{tag}"), a, g, at_start, along, dom_f,
                               tuple(cuts))
            bar = (("barrier", bar),) if bar is not None else ()
            # annotated: the paper's strategy is cuts then dW; unannotated: dI
            # first; the barrier rule last
            goals.append(AnyOf("ode goal", (dw + di if a.invariants else di + dw) + bar))
        if exp_goals is not None:
            # the exponential solution, where dI and dW fail (each goal then
            # through solve, with true facts about exp)
            return [AnyOf("ode", (("dI or dW", tuple(goals)),
                                  ("solve (exponential)", tuple(defined + exp_goals))))]
        return goals

    def exp_solved(self, expsol, env, dom, post: Post, st: State) -> list:
        """The postcondition after a flow solved with exponentials: the
        state at a duration t >= 0, the domain at both ends, and for each
        exp(a*t) the facts ``exp_facts`` (true of the real exp)."""
        solution, rates = expsol
        dur = self.fresh("t")
        d = ir.Var(dur)
        sol = {x: substitute(t, {**env, _DURATION: d}) for x, t in solution.items()}
        after = st.assign(sol).fact(ir.Cmp(">=", d, ir.Number(Fraction(0))))
        after = after.fact(substitute(dom, after.env))
        for a_ in rates:
            after = after.fact(*exp_facts(a_, d))
        after = replace(after, exact=False).at("ode: solve (exp)")
        return self.execute((), (post[0], "solve"), after)

    def di(self, st: State, a: ir.ODE, f: ir.Formula, at_start: dict, along: dict,
           dom: ir.Formula, cuts: tuple, barrier: bool = True) -> list:
        """dI for ``f`` (in the ODE's own variable names, old() as
        placeholders): f holds at the start; its condition holds along.
        Where dI fails: dbx, then (``barrier``) the barrier rule."""
        init = self.obligation(st, "dI init", substitute(f, at_start), exact=False)
        cond, darboux, bar = self._condition(a, f)
        hs = st.fact(dom, *cuts)
        if isinstance(cond, str):
            di = self.obligation(st, "dI", None, failure=cond)
        else:
            di = self.obligation(hs, "dI", substitute(cond, along), exact=False)
        options = [("dI", (di,))]
        if darboux is not None:
            # the Darboux inequality with the cofactor the division found
            options.append(("dbx", (self.obligation(hs, "dbx", substitute(darboux, along),
                                                    exact=False),)))
        if barrier and bar is not None:
            options.append(("barrier", (self._extra(hs, "barrier", substitute(bar, along)),)))
        if len(options) == 1:
            return [init, di]
        return [init, AnyOf(" or ".join(label for label, _ in options), tuple(options))]

    def barrier(self, st: State, a: ir.ODE, f: ir.Formula, at_start: dict, along: dict,
                dom: ir.Formula, cuts: tuple) -> Optional[tuple]:
        """The barrier rule alone for ``f`` (its init and its condition), or
        None where it does not apply: for a postcondition, tried after dI
        and dW, so that what they proved keeps its obligations."""
        bar = self._condition(a, f)[2]
        if bar is None:
            return None
        return (self._extra(st, "dI init", substitute(f, at_start)),
                self._extra(st.fact(dom, *cuts), "barrier", substitute(bar, along)))

    def _condition(self, a: ir.ODE, f: ir.Formula) -> tuple:
        """(dI condition or why not, dbx condition or None, barrier condition
        or None) of ``f`` along ``a``, in the ODE's own names, once each."""
        key = (id(a), id(f))                # identity: a deep hash costs more than it saves
        hit = self._conditions.get(key)
        if hit is None:
            field = {x: rhs for x, rhs in a.eqs}
            try:
                cond = di_condition(f, field, frozenset(field))
            except NotDifferentiable as e:
                cond = f"dI not applicable: {e}"
            try:
                darboux = dbx_condition(f, field, frozenset(field), _equations(a.domain))
            except NotDifferentiable:
                darboux = None
            try:
                bar = barrier_condition(f, field, frozenset(field))
            except NotDifferentiable:
                bar = None
            hit = self._conditions[key] = (a, f, cond, darboux, bar)   # a, f kept: ids stay valid
        return hit[2:]

    def _extra(self, st: State, rule: str, goal: ir.Formula) -> Obligation:
        """An obligation of an alternative added after the others (the
        barrier rule), named after the last obligation made (O7 -> O7b,
        O7c): adding it renumbers nothing."""
        ob = self.obligation(st, rule, goal, exact=False)
        self.count -= 1
        k = self._suffixes[self.count] = self._suffixes.get(self.count, 0) + 1
        return replace(ob, id=f"O{self.count}{'bcdefghijklmnopqrstuvwxyz'[k - 1]}")

    def _solution(self, a: ir.ODE):
        """The ODE's polynomial solution in its own names (x for the initial
        value, ``_DURATION`` for the time), cached per ODE; None if it has none."""
        key = id(a)
        if key not in self._solutions:
            field = {x: rhs for x, rhs in a.eqs}
            sol = solve_polynomial(field, {x: ir.Var(x) for x in field}, {x: x for x in field})
            solution = None if sol is None else {
                x: to_ir(substitute_rat(e, {TIME: Rat.var(_DURATION)})) for x, e in sol.items()}
            self._solutions[key] = (a, solution)
        return self._solutions[key][1]

    def solved(self, sol_s, dur: str, r: str, dom, rhs_divisors, rest, post: Post,
               st: State) -> list:
        sol_r = {x: substitute(t, {dur: ir.Var(r)}) for x, t in sol_s.items()}
        after = st.assign(sol_s).fact(ir.Cmp(">=", ir.Var(dur), ir.Number(Fraction(0))))
        after = after.fact(substitute(dom, after.env))
        # a real run stays in the domain, with a defined right-hand side, at all times
        at_r = st.assign(sol_r).env
        along = conj([substitute(dom, at_r)] + [ir.Cmp("!=", substitute(d, at_r),
                                                       ir.Number(Fraction(0)))
                                                for d in rhs_divisors])
        check = FlowCheck(dur, r, along)
        after = replace(after, flow_checks=after.flow_checks + (check,)).at("ode: solve")
        todo = (post[0], "solve") if not rest else post
        ends = self.execute(rest, todo, after)
        if rest or isinstance(dom, ir.TrueF) or has_modality(post[0]):
            return ends
        # KeYmaera X's solve axiom: the domain holds at every time of the
        # flow, \forall s (0 <= s <= t -> Q(x(s))). Tried only where the
        # end points do not suffice (the quantifier costs the solver more),
        # and only where the flow is the last statement (no blow-up).
        s_ = self.fresh("s")
        at_s = st.assign({x: substitute(t, {dur: ir.Var(s_)}) for x, t in sol_s.items()}).env
        zero = ir.Number(Fraction(0))
        whole = ir.Forall((s_,), ir.Imply(
            ir.And(ir.Cmp("<=", zero, ir.Var(s_)), ir.Cmp("<=", ir.Var(s_), ir.Var(dur))),
            substitute(dom, at_s)))
        flow = self.execute(rest, todo, after.fact(whole).at("whole flow"))
        return [AnyOf("solve: domain", (("at the end points", tuple(ends)),
                                        ("at every time of the flow", tuple(flow))))]


def _exp(a: Fraction, t: ir.Term) -> ir.Term:
    return ir.FuncApp("exp", (ir.BinOp("*", ir.Number(a), t),))


def exp_facts(a: Fraction, t: ir.Term) -> list:
    """True facts about E = exp(z), z = a*t, for a duration t >= 0: E > 0,
    E >= 1 + z (every real z), and with the sign of z known from a's:
    z >= 0: E >= 1 + z + z^2/2; z <= 0: E <= 1 + z + z^2/2 (Taylor's
    remainder z^3/6 e^c has z's sign), E * (1 - z) <= 1 (e^(-z) >= 1 - z)
    and E <= 1."""
    e, z = _exp(a, t), ir.BinOp("*", ir.Number(a), t)
    one, zero = ir.Number(Fraction(1)), ir.Number(Fraction(0))
    second = ir.BinOp("+", ir.BinOp("+", one, z),
                      ir.BinOp("*", ir.Number(Fraction(1, 2)), ir.BinOp("^", z, ir.Number(Fraction(2)))))
    facts = [ir.Cmp(">", e, zero), ir.Cmp(">=", e, ir.BinOp("+", one, z))]
    if a > 0:
        facts += [ir.Cmp(">=", e, second), ir.Cmp(">=", e, one)]
    else:
        facts += [ir.Cmp("<=", e, second), ir.Cmp("<=", e, one),
                  ir.Cmp("<=", ir.BinOp("*", e, ir.BinOp("-", one, z)), one)]
    return facts


def exp_solution(field: Dict[str, ir.Term]):
    """The solution of an ODE whose equations are either x' = a*x + b with
    ``a`` a non-zero rational and ``b`` free of every evolving variable, or
    polynomially solvable without reading those x: x(t) =
    (x0 + b/a) exp(a t) - b/a (its derivative a(x0 + b/a) exp(a t) is
    a*x(t) + b, its value at 0 is x0). Returns ({x: x(_DURATION)}, rates)
    or None."""
    xs = frozenset(field)
    exps, rest = {}, {}
    for x, rhs in field.items():
        try:
            e = to_rat(rhs, xs)
        except NotDifferentiable:
            return None
        if _reads_chain(e):
            return None
        a = None
        if not e.den and e.num.degree(x) == 1:
            lin = {m: c for m, c in e.num.terms.items() if dict(m).get(x, 0) == 1}
            if len(lin) == 1 and list(lin)[0] == ((x, 1),):
                a = list(lin.values())[0]
                b = Rat(Poly({m: c for m, c in e.num.terms.items() if m != ((x, 1),)}))
                if b.symbols() & xs:
                    a = None
        if a is not None and a != 0:
            exps[x] = (Fraction(a), to_ir(b))
        else:
            rest[x] = rhs
    if not exps:
        return None
    for x, rhs in rest.items():
        if term_symbols(rhs) & set(exps):
            return None
    out: Dict[str, ir.Term] = {}
    if rest:
        sol = solve_polynomial(rest, {x: ir.Var(x) for x in rest}, {x: x for x in rest})
        if sol is None:
            return None
        out.update({x: to_ir(substitute_rat(e, {TIME: Rat.var(_DURATION)}))
                    for x, e in sol.items()})
    t = ir.Var(_DURATION)
    rates = []
    for x, (a, b) in sorted(exps.items()):
        shift = ir.BinOp("*", ir.Number(1 / a), b)
        out[x] = ir.BinOp("-", ir.BinOp("*", ir.BinOp("+", ir.Var(x), shift), _exp(a, t)), shift)
        if a not in rates:
            rates.append(a)
    return out, rates


_PAIRS = (ir.Cmp, ir.And, ir.Or, ir.Imply, ir.Equiv)
_LEAVES = (ir.Var, ir.Number, ir.TrueF, ir.FalseF)


def _divides(f) -> bool:
    """Does some node of ``f`` divide (a BinOp "/")? The walk of ``nodes``,
    with the common nodes' children read directly (it runs on every goal)."""
    todo = [f]
    while todo:
        n = todo.pop()
        cls = type(n)
        if cls is ir.BinOp:
            if n.op == "/":
                return True
            todo.append(n.left)
            todo.append(n.right)
        elif cls in _PAIRS:
            todo.append(n.left)
            todo.append(n.right)
        elif cls not in _LEAVES:
            todo.extend(children(n))
    return False


def _introduce(st: State, goal: ir.Formula):
    """``H |- A -> B`` as ``H, A |- B`` (implication right, repeated), each
    conjunct of ``A`` a hypothesis of its own: an equivalent obligation in
    which a division-free antecedent (x > 0 in x > 0 -> 1/x > 0) may
    justify the goal's divisors, as the back end accepts divisors only
    from division-free hypotheses. Used where the goal divides."""
    while isinstance(goal, ir.Imply):
        st = st.fact(*conjuncts(goal.left))
        goal = goal.right
    return st, goal


def _modal_free(j: ir.Formula, what: str) -> ir.Formula:
    """An invariant with modalities as the equivalent first-order formula
    dL's equivalence axioms give (``logic.modal``: loop-free programs,
    polynomial flows); unsupported where a modality or a free x' remains."""
    if not has_modality(j):
        return j
    from . import modal          # modal builds on this module's ODE solutions
    r = modal.reduce(modal.with_prime_symbols(j))
    if has_modality(r) or modal.prime_symbols(r):
        raise Unsupported(f"{what} with a modality that dL's equivalence axioms do not "
                          f"remove (a loop, or a flow without polynomial solution, inside it)")
    return r


def _is_root(n) -> bool:
    """``b^(p/q)`` with a non-integer exponent (``backends.smtlib`` writes
    it as a root with the side condition b >= 0)."""
    from ..frontend.walk import constant_value
    if not (isinstance(n, ir.BinOp) and n.op == "^"):
        return False
    e = constant_value(n.right)
    return e is None or e.denominator != 1


_DURATION = "dur#"     # '#' cannot occur in .kyx names: no clash with user symbols


def _old_name(x: str) -> str:
    return f"old#{x}"


def _primes_along(f: ir.Formula, a: ir.ODE) -> ir.Formula:
    """A cut of ``a`` with each ``x'`` of an evolving x read as its
    right-hand side: along the flow (from its start on) x' = f(x), which
    is KeYmaera X's DE axiom ``[x'=f&Q]P <-> [x'=f&Q][x':=f]P``; so the cut
    means the same where it is proved (init, dI) and where it is used.
    Other differential symbols stay (the rules refuse them)."""
    from ..frontend.walk import map_formula_terms, map_term
    field = {x: rhs for x, rhs in a.eqs}
    if not any(isinstance(n, ir.Differential) for n in nodes(f)):
        return f

    def leaf(t):
        if isinstance(t, ir.Differential) and isinstance(t.arg, ir.Var) and t.arg.name in field:
            return field[t.arg.name]
        return None
    return map_formula_terms(f, lambda t: map_term(t, leaf))


def _placeholders(f: ir.Formula) -> ir.Formula:
    """old(x) -> a constant placeholder symbol, so the derivatives treat it as such."""
    from ..frontend.walk import map_formula_terms, map_term

    def leaf(t):
        if isinstance(t, ir.Old):
            if not isinstance(t.arg, ir.Var):
                raise Unsupported("old() of something other than a variable")
            return ir.Var(_old_name(t.arg.name))
        return None
    return map_formula_terms(f, lambda t: map_term(t, leaf))


def _noted(goals, start: int, note: str) -> list:
    """``goals`` with every obligation made after number ``start`` carrying
    ``note`` (which synthesised annotation it was proved under)."""
    out = []
    for g in goals:
        if isinstance(g, Obligation):
            made = int(g.id[1:].rstrip("bcdefghijklmnopqrstuvwxyz"))   # O7b: named after O7
            out.append(replace(g, note=note) if made > start and not g.note else g)
        else:
            out.append(AnyOf(g.label, tuple((lab, tuple(_noted(sub, start, note)))
                                            for lab, sub in g.options)))
    return out


def _clip(s: str, width: int = 40) -> str:
    return s if len(s) <= width else s[: width - 3] + "..."


TIME = "t#"    # "#": never a .kyx identifier


def substitute_rat(e: Rat, env: Dict[str, Rat]) -> Rat:
    """``e`` with the symbols of ``env`` replaced by their values, all at
    once (simultaneously)."""
    def poly(p: Poly) -> Rat:
        out = Rat.const(0)
        for m, c in p.terms.items():
            t = Rat.const(c)
            for v, k in m:
                t = t * (env[v] ** k if v in env else Rat.var(v) ** k)
            out = out + t
        return out
    if not (e.symbols() & set(env)):
        return e
    out = poly(e.num)
    for f, k in e.den:
        out = out / (poly(f) ** k)
    return out


def _integral(e: Rat, t: str) -> Rat:
    """The antiderivative in t vanishing at 0 of a rational function that is
    polynomial in t (its denominator free of t)."""
    out = {}
    for m, c in e.num.terms.items():
        d = dict(m)
        k = d.get(t, 0) + 1
        d[t] = k
        out[tuple(sorted(d.items()))] = c / k
    return Rat(Poly(out)) * Rat(Poly.const(1), e.den)


def _reads_chain(e: Rat) -> bool:
    """Does ``e`` read exp, sin or cos of an evolving term (a "fn#k"
    symbol of ``lie.to_rat``)? Such a symbol changes along the flow although
    no evolving variable is among its symbols: the closed forms here would
    take it for a constant (y' = exp(x), x' = 1 is not y = y0 + exp(x0)*t)."""
    return any(s.startswith("fn#") for s in e.symbols())


def solve_polynomial(field: Dict[str, ir.Term], initial: Dict[str, ir.Term],
                     evolving: Dict[str, str]):
    """Closed form of a triangular ODE with polynomial solutions, or None.

    Solves one equation at a time whose right-hand side depends only on
    already-solved variables: x(t) = x0 + integral_0^t f. Returns
    {variable: rational function (``poly.Rat``) in ``TIME``}, polynomial in
    ``TIME``.
    """
    names = {n: x for x, n in evolving.items()}
    solved: Dict[str, Rat] = {}
    pending = dict(field)
    while pending:
        progress = False
        for n, rhs in list(pending.items()):
            deps = term_symbols(rhs) & set(names)
            if not deps <= set(solved) or n in deps:
                continue
            try:
                e = to_rat(rhs, frozenset(names))
                x0 = to_rat(initial[names[n]])
            except NotDifferentiable:       # e.g. a right-hand side 1/0
                return None
            if _reads_chain(e):
                return None
            try:
                e = substitute_rat(e, {d: solved[d] for d in deps})
            except ZeroDivisionError:
                return None
            if not e.is_polynomial_in([TIME]):
                return None
            solved[n] = x0 + _integral(e, TIME)
            del pending[n]
            progress = True
        if not progress:
            return None
    return {names[n]: e for n, e in solved.items()}


def generate(model: Model) -> list:
    """All goals (obligations and alternatives) of a model, in order."""
    return ObligationGenerator(model).generate()


def _equations(domain) -> Dict[str, ir.Term]:
    """The domain's conjuncts ``x = e`` (x not in e) as x -> e: dbx may pick
    its cofactor with them (``dbx_condition``; the condition it checks is
    not rewritten)."""
    out: Dict[str, ir.Term] = {}
    if domain is None:
        return out
    for c in conjuncts(domain):
        if isinstance(c, ir.Cmp) and c.op == "=":
            for x, e in ((c.left, c.right), (c.right, c.left)):
                if isinstance(x, ir.Var) and x.name not in out \
                        and x.name not in free_symbols(e):
                    out[x.name] = e
                    break
    return out

