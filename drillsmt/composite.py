"""Problems beyond ``assumptions -> [program] post``: modalities under
``& | ! -> <->`` and quantifiers, diamonds, differential symbols ``x'``
(trusted: part of the checker, the only place a verdict is decided).

How. The Problem's ``x'`` become symbols and the modalities of loop-free
programs with polynomial flows are removed by dL's equivalence axioms
(``logic.modal``). What is left is

- first order: the solver decides it. ``proved`` from unsat of its
  negation; ``refuted`` from a state, read off the solver's model, at which
  the solver shows the formula false (the negation of the closed formula
  valid);
- else split into sequents (``logic.sequent``). A sequent is proved by its
  context alone, by one modal succedent ``M`` (``context -> M`` checked
  by the ordinary pipeline, ``checker.check_model``), or by one modal
  antecedent shown false in the context. The Problem is proved when every
  sequent is.

A refutation names a state (exact rationals) and decides *every* atom of
one sequent there: a first-order atom exactly or by the solver on the
closed formula; a box ``[a]P`` true by a proof of ``pin -> [a]P`` (``pin``:
the variables equal to the state's values), false by the pipeline's
confirmed run from that state; a diamond ``<a>P`` true by a witness run
from the state confirmed by the rigorous executor (``dynamics.execute``),
false by a proof of ``pin -> [a]!P``. A modal assumption that is not
decided in that state makes the sequent undecided there: a counterexample
never rests on a dropped assumption.

A diamond in the succedent is proved by a witness only when the context
fixes its start: the solver shows that the context implies each of its
free symbols equal to the witness's start value.

What it must never do: call anything proved that a solver did not show
valid or the executor did not confirm; use a proposer's run (BMC,
simulation) other than through ``execute.confirm``.
"""

from __future__ import annotations

import time
from dataclasses import replace
from fractions import Fraction
from typing import Callable, Dict, List, Optional, Tuple

from . import options as opts
from .backends import z3backend
from .errors import Unsupported
from .frontend import ir, printer
from .frontend.walk import conj, conjuncts, dl_free_vars, free_symbols, has_modality, nodes, substitute
from .logic import evaluate, modal
from .logic.obligations import Obligation
from .logic.sequent import Sequent, TooMany, refutes, sequents
from .results import BUDGET, Value
from .verdict import Counterexample, EntryResult, ObligationResult, Verdict, Witness

# the composite checker's own queries that only look for states and starts
PROBES = frozenset({"sequent context", "candidate start", "at the state",
                    "diamond start fixed"})
MAX_DEPTH = 3             # nested composite checks (quantifiers over modalities)
MAX_INSTANCES = 8         # instances tried for an \exists over a modality
MAX_CANDIDATES = 4        # states tried per sequent to refute it
WITNESS_DEPTH = 8         # loop iterations a BMC witness for a diamond may take


def wanted(problem: ir.Formula) -> bool:
    """Is ``problem`` outside what the box rules take whole? A diamond or
    an ``x'`` anywhere, or a modality under ``| ! <-> \\forall \\exists`` or on
    the left of ``->`` (a ``\\forall`` becomes a fresh symbol by an
    assignment, which bounded model checking can then run)."""
    if any(isinstance(n, ir.Diamond) for n in nodes(problem)) or \
            any(isinstance(n, ir.Differential) for n in modal.outside_annotations(problem)):
        return True

    def bad(f) -> bool:
        if not has_modality(f):
            return False
        if isinstance(f, ir.And):
            return bad(f.left) or bad(f.right)
        if isinstance(f, ir.Imply):
            return has_modality(f.left) or bad(f.right)
        if isinstance(f, ir.Box):
            return bad(f.body)
        return True
    return bad(problem)


def _number(v: Fraction) -> ir.Term:
    return ir.Number(v) if v >= 0 else ir.Neg(ir.Number(-v))


def _pin(state: Dict[str, Fraction], names) -> ir.Formula:
    return conj([ir.Cmp("=", ir.Var(x), _number(state.get(x, Fraction(0))))
                 for x in sorted(names)])


def _closed(f: ir.Formula, state: Dict[str, Fraction]) -> ir.Formula:
    return substitute(f, {x: _number(state.get(x, Fraction(0))) for x in free_symbols(f)})


class _Composite:
    def __init__(self, file, name, model, options: opts.Options, subcheck: Callable,
                 solve: Callable):
        self.file, self.name, self.model, self.options = file, name, model, options
        self.subcheck, self.solve = subcheck, solve
        self.timeout = options.timeout
        self.results: List[ObligationResult] = []
        self.notes: List[str] = []
        self.unsupported: List[str] = []
        self.unknown: List[str] = []
        self.errors: List[str] = []     # a sub-check's error (solvers disagree, a bug)
        self.witnesses: List[Witness] = []   # the confirmed runs of proved diamonds
        self.count = 0
        self.depth = 0
        self.evidence: Dict[ir.Formula, Counterexample] = {}
        self._approximate = False
        self._atoms: Dict[tuple, Optional[bool]] = {}
        self._subs: Dict[ir.Formula, EntryResult] = {}

    # --------------------------------------------------------- solving
    def valid(self, hyps, goal, rule: str, branch: str) -> Tuple[str, tuple]:
        """Ask the solver; record the obligation. (status, model)."""
        self.count += 1
        ob = Obligation(id=f"C{self.count}", rule=rule, branch=branch,
                        hypotheses=tuple(hyps), goal=goal)
        seconds = self._seconds(self.timeout)
        if seconds == 0:      # --max-seconds spent: not asked, so not known
            r = ObligationResult(obligation=ob, status="unknown", seconds=0.0, reason=BUDGET)
        else:
            # through the run's solver pool, as every other obligation: the
            # worker's hard limits, the chosen solver, portfolio cross-checks
            r = self.solve(ob, seconds)
        self.results.append(r)
        self._approximate = r.approximate
        if r.status == "unknown":
            self.unknown.append(f"{rule} on {branch}: {r.reason}")
        return str(r.status), (() if r.approximate else r.model)

    def sub(self, problem: ir.Formula, label: str) -> EntryResult:
        """The ordinary pipeline on ``problem`` (a box under first-order
        assumptions), once per problem."""
        problem = _flat(problem)
        hit = self._subs.get(problem)
        modal_part = problem.right if isinstance(problem, ir.Imply) else problem
        if hit is None and modal.prime_symbols(modal_part):
            # the box rules and the executors read x' as a plain symbol, not
            # as the flow's right-hand side: never hand them one
            why = f"a differential symbol in {_show(modal_part)}"
            self.unsupported.append(why)
            hit = self._subs[problem] = EntryResult(file=self.file, entry=self.name,
                                                    verdict=Verdict.UNSUPPORTED, seconds=0.0,
                                                    message=f"unsupported: {why}")
        if hit is None:
            # fresh symbols (quantified variables) and x' are state of the sub-problem
            extra = free_symbols(problem) - self.model.constants
            hit = self._subs[problem] = self.subcheck(replace(
                self.model, problem=problem, state_vars=self.model.state_vars | extra,
                names=self.model.names | extra))
            for r in hit.obligations:
                ob = replace(r.obligation, id=f"{label}.{r.obligation.id}",
                             branch=f"{label}: {r.obligation.branch}")
                self.results.append(replace(r, obligation=ob))
            if hit.verdict == Verdict.UNSUPPORTED:
                self.unsupported.append(hit.message.removeprefix("unsupported: "))
            elif hit.verdict == Verdict.UNKNOWN:
                self.unknown.append(hit.message)
            elif hit.verdict == Verdict.ERROR:
                self.errors.append(hit.message)
        return hit

    # ---------------------------------------------------- atoms at a state
    def fo_at(self, f: ir.Formula, state) -> Optional[bool]:
        closed = _closed(f, state)
        try:
            return evaluate.formula(closed, {})
        except (evaluate.NotExact, Exception):
            pass
        st, _ = self.valid((), closed, "at the state", "atom")
        if st == "valid":
            return True
        st, _ = self.valid((), ir.Not(closed), "at the state", "atom")
        return False if st == "valid" else None

    def atom_at(self, f: ir.Formula, state) -> Optional[bool]:
        if not has_modality(f):
            return self.fo_at(f, state)
        key = (f, tuple(sorted((k, v) for k, v in state.items() if k in free_symbols(f))))
        if key in self._atoms:
            return self._atoms[key]
        pin = _pin(state, free_symbols(f))
        value: Optional[bool] = None
        if modal.prime_symbols(f):
            self.unsupported.append(f"a differential symbol in {_show(f)} (a loop or a flow "
                                    f"without polynomial solution)")
        elif isinstance(f, (ir.Box, ir.Diamond)) and has_modality(f.body) \
                and _deterministic(f.program):
            # [a]M, <a>M with a of assignments and tests: run a exactly from
            # the state; M decides at the state it ends in (a failed test:
            # no run, the box true and the diamond false)
            after = _run_exact(f.program, state)
            if after is False:
                value = isinstance(f, ir.Box)
            elif after is not None:
                value = self.atom_at(f.body, after)
        elif isinstance(f, ir.Box):
            r = self.sub(ir.Imply(pin, f), f"S{len(self._subs) + 1}")
            value = True if r.verdict == Verdict.PROVED else \
                False if r.verdict == Verdict.REFUTED else None
            if value is False and r.counterexample is not None:
                self.evidence.setdefault(f, r.counterexample)    # the run, for reports
        elif isinstance(f, ir.Diamond):
            if self.witness(f, pin) is not None:
                value = True
            else:
                r = self.sub(ir.Imply(pin, ir.Box(f.program, ir.Not(f.body))),
                             f"S{len(self._subs) + 1}")
                value = False if r.verdict == Verdict.PROVED else None
        elif isinstance(f, (ir.Forall, ir.Exists)) and self.depth < MAX_DEPTH:
            # pin fixes every other free symbol: ``pin -> f`` proved means f
            # true in the state, refuted (a state of pin) means f false there
            r = self.nested(ir.Imply(pin, f))
            value = True if r.verdict == Verdict.PROVED else \
                False if r.verdict == Verdict.REFUTED else None
            if value is None and isinstance(f, ir.Exists):
                # false: \forall x !body, by the rules (\exists on the left)
                if self.nested(ir.Imply(pin, ir.Not(f))).verdict == Verdict.PROVED:
                    value = False
        else:
            self.unsupported.append(f"{_show(f)} (a quantifier over a modality the sequent "
                                    f"rules cannot open)")
        self._atoms[key] = value
        return value

    def witness(self, f: ir.Diamond, pin: ir.Formula):
        """A run of ``f.program`` from the state ``pin`` fixes that ends in
        ``f.body``, confirmed by the rigorous executor; None if none found."""
        from .dynamics import execute
        if modal.prime_symbols(f):
            self.unsupported.append(f"a differential symbol in {_show(f)}")
            return None
        if has_modality(f.body):
            self.unsupported.append(f"a modality inside the diamond {_show(f)}")
            return None
        for start, decisions, trace in self._proposals(f, pin):
            c = execute.confirm(f.program, dict(start), decisions, reaches=f.body,
                                assumptions=pin)
            if c.ok and c.initial is True:
                text = f"witness run confirmed {c.why}: " + _run_text(start, decisions, c)
                self.notes.append(f"diamond {_show(f)}: {text}")
                self.witnesses.append(self._witness(f, pin, start, decisions, text, trace))
                return start, decisions, c
        return None

    def _witness(self, f: ir.Diamond, pin: ir.Formula, start, decisions, text,
                 trace=None) -> Witness:
        """The report's view of a confirmed witness: the float run for the
        plot (advice: None when the simulator cannot follow it). ``trace``:
        that run as its proposer simulated it already (bmc's, of this very
        program, start and decisions), else simulated here; none without
        ``options.traces``."""
        from .dynamics import bmc
        if trace is None and self.options.traces:
            trace = bmc.float_trace(f.program, start, decisions)
        return Witness(diamond=printer.formula(f), text=text, trace=trace,
                       model=replace(self.model, problem=ir.Imply(pin, ir.Box(f.program,
                                                                               f.body))))

    def _proposals(self, f: ir.Diamond, pin: ir.Formula):
        """Candidate runs (untrusted): bounded model checking toward the
        goal, then a simulation that follows the controller (deep loops).
        Each is (start, decisions, float trace or None)."""
        from .dynamics import bmc
        model = replace(self.model, problem=ir.Imply(pin, ir.Box(f.program, ir.TrueF())))
        try:
            r = bmc.run(model, max(WITNESS_DEPTH, self.options.bmc_depth), reach=f.body,
                        timeout=min(self.timeout, self.options.bmc_timeout),
                        seconds=self.options.bmc_seconds, trace=self.options.traces)
            if r.status == bmc.FOUND:
                yield tuple(r.start), tuple(r.decisions), r.trace
            else:
                self.notes.append(f"diamond {_show(f)}: bmc: {r.explanation}")
        except Unsupported as e:
            self.notes.append(f"diamond {_show(f)}: bmc not run ({e.construct})")
        except Exception as e:       # a proposer bug decides nothing
            self.notes.append(f"diamond {_show(f)}: bmc failed ({type(e).__name__}: {e})")
        try:
            from .dynamics import witness
            t1 = time.perf_counter()
            found = witness.propose(self.model, f.program, pin, f.body,
                                    seconds=self._seconds(max(self.options.bmc_seconds,
                                                              10 * self.timeout)))
            if found is not None:
                self.notes.append(f"diamond {_show(f)}: the forward simulation proposed a run "
                                  f"in {time.perf_counter() - t1:.1f} s")
        except ImportError:
            found = None
        except Exception as e:
            self.notes.append(f"diamond {_show(f)}: simulation failed ({type(e).__name__}: {e})")
            found = None
        if found is not None:
            yield found[0], found[1], None

    # ------------------------------------------------------- a sequent
    def prove(self, i: int, s: Sequent) -> Tuple[bool, List[Dict[str, Fraction]]]:
        """Is sequent ``i`` proved? Also returns candidate states that may
        refute it (from the solver's and the pipeline's counterexamples)."""
        label = f"sequent {i}"
        # a modal assumption used as far as it is decided: what it implies
        # at once (its zero-iteration or duration-zero case) joins the context
        ctx = conj([s.context] + [c for c in map(_at_once, s.modal_antecedent)
                                  if c is not None])
        cands: List[Dict[str, Fraction]] = []
        st, model = self.valid((ctx,), ir.FalseF(), "sequent context", label)
        if st == "valid":
            return True, []
        if st == "invalid" and not self._approximate:
            cands.append(_state(model))
        # a diamond is false only where its goal is false at the start, a
        # box true only where its goal holds there: states to try first
        for m in s.modal_succedent + s.modal_antecedent:
            goal = m.body if isinstance(m, ir.Diamond) == (m in s.modal_antecedent) \
                else ir.Not(m.body)
            if isinstance(m, (ir.Box, ir.Diamond)) and not has_modality(m.body):
                st2, model2 = self.valid((ctx, goal), ir.FalseF(), "candidate start", label)
                if st2 == "invalid" and not self._approximate:
                    cands.insert(0, _state(model2))
        for kind, m, positive in s.ways():
            if positive and isinstance(m, ir.Box):
                if modal.prime_symbols(m):
                    self.unsupported.append(f"a differential symbol in {_show(m)}")
                    continue
                r = self.sub(ir.Imply(ctx, m), f"S{len(self._subs) + 1}")
                if r.verdict == Verdict.PROVED:
                    return True, []
                if has_modality(m.body) and self.diamond_valid(ctx, m, model):
                    return True, []
                if r.counterexample is not None and r.counterexample.state:
                    cands.insert(0, {n: v.rational for n, v in r.counterexample.state
                                     if v.rational is not None})
            elif positive and isinstance(m, ir.Diamond):
                if self.diamond_valid(ctx, m, model):
                    return True, []
            elif not positive and isinstance(m, ir.Diamond):
                r = self.sub(ir.Imply(ctx, ir.Box(m.program, ir.Not(m.body))),
                             f"S{len(self._subs) + 1}")
                if r.verdict == Verdict.PROVED:
                    return True, []
                if has_modality(m.body) and self.diamond_valid(ctx, m, model, want=False):
                    return True, []
            elif not positive and isinstance(m, ir.Box):
                if not has_modality(m.body):
                    if self.diamond_valid(ctx, ir.Diamond(m.program, ir.Not(m.body)), model):
                        return True, []
                elif self.diamond_valid(ctx, m, model, want=False):
                    return True, []
            elif positive and isinstance(m, ir.Exists):
                if self.instances(ctx, m):
                    return True, []
        return False, cands

    def _seconds(self, want: float) -> float:
        """``want`` seconds, or what the run's budget (--max-seconds) leaves."""
        left = self.options.left() if hasattr(self.options, "left") else None
        return want if left is None else max(0.0, min(want, left))

    def nested(self, problem: ir.Formula) -> EntryResult:
        """A composite check of ``problem`` inside this one (quantifier
        instances, quantified atoms at a state); what it tried is kept."""
        inner = _Composite(self.file, self.name, self.model, self.options, self.subcheck,
                           self.solve)
        inner.depth = self.depth + 1
        inner.count = self.count
        inner._subs = self._subs
        r = inner.run(problem, time.perf_counter())
        self.count = inner.count
        label = f"N{self.depth + 1}"
        for x in inner.results:
            self.results.append(replace(x, obligation=replace(
                x.obligation, branch=f"{label}: {x.obligation.branch}")))
        self.notes += inner.notes
        self.unsupported += inner.unsupported
        self.unknown += inner.unknown
        self.errors += inner.errors
        return r

    def instances(self, ctx: ir.Formula, f: ir.Exists) -> bool:
        """``ctx -> \\exists x body`` from one instance ``ctx -> [x := c]body``,
        with c a number or symbol of the context or the body (or 0, 1)."""
        if self.depth >= MAX_DEPTH or len(f.vars) != 1:
            return False
        x = f.vars[0]
        cands: List[ir.Term] = [ir.Number(Fraction(0)), ir.Number(Fraction(1))]
        for g in (ctx, f.body):
            for n in nodes(g):
                if isinstance(n, ir.Number) and n not in cands:
                    cands.append(n)
        for y in sorted(free_symbols(ctx) | (free_symbols(f.body) - {x})):
            cands.append(ir.Var(y))
        # after those: the equilibria of the body's flows (the rest point of
        # x' = r + x^2 for "some f: x = f stays so")
        cands = cands[:MAX_INSTANCES] + [e for e in _equilibria(f.body) if e not in cands]
        for c in cands:
            inst = _instance(x, c, f.body)
            if self.nested(ir.Imply(ctx, inst)).verdict == Verdict.PROVED:
                self.notes.append(f"\\exists {x}: proved by the instance {x} = "
                                  f"{printer.term(c)}")
                return True
        return False

    def diamond_valid(self, ctx: ir.Formula, m: ir.Formula, model, want: bool = True) -> bool:
        """``ctx -> m`` (``want`` False: ``ctx -> !m``) valid: ``ctx`` fixes
        every free variable of ``m`` to the value of the solver's model, and
        ``m`` is decided that way in that state (for a diamond: a witness
        runs from there)."""
        if not model:
            return False
        state = _state(model)
        # what the diamond's truth depends on (dL's free variables: the
        # coincidence lemma); a variable written before it is read needs no value
        names = dl_free_vars(m)
        for x in sorted(names):
            st, _ = self.valid((ctx,), ir.Cmp("=", ir.Var(x), _number(state.get(x, Fraction(0)))),
                               "diamond start fixed", _show(m))
            if st != "valid":
                return False
        if want and isinstance(m, ir.Diamond) and not has_modality(m.body):
            return self.witness(m, _pin(state, names)) is not None
        return self.atom_at(m, {x: state.get(x, Fraction(0)) for x in free_symbols(m)}) is want

    def refute(self, s: Sequent, cands) -> Optional[Dict[str, Fraction]]:
        names = set()
        for f in s.antecedent + s.succedent:
            names |= free_symbols(f)
        seen = []
        for c in cands[:MAX_CANDIDATES]:
            state = {x: c.get(x, Fraction(0)) for x in sorted(names)}
            if state in seen:
                continue
            seen.append(state)
            atoms = s.antecedent + s.succedent
            value = {}
            for k, f in enumerate(atoms):
                value[k] = self.atom_at(f, state)
                want = k < len(s.antecedent)
                if value[k] is not want:
                    break
            if refutes(s, value):
                return state
        return None

    # ------------------------------------------------------- the whole
    def run(self, problem: ir.Formula, t0: float) -> EntryResult:
        f = modal.reduce(modal.with_prime_symbols(problem), self.model.names)
        if not has_modality(f):
            return self.first_order(f, t0)
        try:
            seqs = sequents(f, self.model.names)
        except TooMany as e:
            return self.result(Verdict.UNSUPPORTED, f"unsupported: {e}", t0)
        open_ = []
        for i, s in enumerate(seqs, 1):
            ok, cands = self.prove(i, s)
            if ok:
                continue
            state = self.refute(s, cands)
            if state is not None:
                return self.refuted(i, s, state, t0)
            open_.append(i)
        if not open_:
            return self.result(Verdict.PROVED, f"proved: all {len(seqs)} sequent"
                               f"{'s' * (len(seqs) != 1)} of the Problem proved", t0)
        if self.unsupported:
            return self.result(Verdict.UNSUPPORTED, f"unsupported: {self.unsupported[0]}", t0)
        if self.unknown:
            return self.result(Verdict.UNKNOWN, f"unknown: sequent {open_[0]}: "
                                                f"{self.unknown[0]}", t0)
        return self.result(Verdict.UNPROVED, f"unproved: sequent {open_[0]} of {len(seqs)} "
                                             f"neither proved nor refuted", t0)

    def first_order(self, f: ir.Formula, t0: float) -> EntryResult:
        # ``H1 -> H2 -> G`` is asked as hypotheses H1, H2 and goal G: the same
        # validity question, but the back end's divisor rule (a divisor is
        # non-zero where the hypotheses without division say so) sees
        # ``b > 0`` of ``b > 0 -> x/b <= y`` as a hypothesis
        hyps, goal = [], f
        while isinstance(goal, ir.Imply):
            hyps += conjuncts(goal.left)
            goal = goal.right
        st, model = self.valid(tuple(hyps), goal, "dL axioms, first order", "(top)")
        if st == "valid":
            return self.result(Verdict.PROVED, "proved: the modalities reduced by dL's "
                                               "equivalence axioms; the first-order rest valid", t0)
        if st == "invalid" and not self._approximate:
            state = {x: _state(model).get(x, Fraction(0)) for x in sorted(free_symbols(f))}
            if self.fo_at(f, state) is False:
                return self.refuted(0, Sequent((), (f,)), state, t0)
        if st == "unknown":
            return self.result(Verdict.UNKNOWN, f"unknown: {self.unknown[0]}", t0)
        return self.result(Verdict.UNPROVED, "unproved: the first-order formula is not valid, "
                                             "and no state was confirmed to falsify it", t0)

    def refuted(self, i: int, s: Sequent, state, t0) -> EntryResult:
        where = f"sequent {i}" if i else "the first-order form"
        fresh = dict(s.fresh)
        shown = ", ".join(f"{x} = {v}" for x, v in sorted(state.items())) or \
            "(any: the formula is closed)"
        why = (f"in the state {shown} the Problem is false: every assumption of {where} "
               f"holds and every goal fails, each decided there (first-order parts by "
               f"exact evaluation or the solver on the closed formula, boxes by a proof "
               f"or a confirmed run from that state, diamonds by a confirmed witness or a "
               f"proof of the box of the negation)")
        if fresh:
            why += "; " + ", ".join(f"{y} is the value of the quantified {x}"
                                    for y, x in sorted(fresh.items()))
        run = next((self.evidence[a] for a in s.succedent if a in self.evidence), None)
        cex = Counterexample(obligation=where, branch=where,
                             state=tuple((n, Value.of(v)) for n, v in sorted(state.items())),
                             genuine=True, explanation=why,
                             initial=tuple(sorted(state)), classification="genuine counterexample",
                             replay_explanation=why if run is None else
                             f"{why}; the box's run: {run.replay_explanation or run.explanation}",
                             run=None if run is None else run.run,
                             violated="" if run is None else run.violated,
                             final=() if run is None else run.final)
        return self.result(Verdict.REFUTED, f"refuted: the Problem is false in the state "
                                             f"{shown} ({where}: every atom decided there)",
                           t0, cex)

    def result(self, verdict, message, t0, cex=None) -> EntryResult:
        if self.errors:
            # a solver is wrong somewhere, or drillsmt is: nothing is claimed
            verdict, message, cex = Verdict.ERROR, f"error: {self.errors[0]}", None
        results = self.results
        if verdict == Verdict.PROVED:
            # the probes and the ways that failed were tried, not taken: the
            # proof is the valid obligations (and the witnesses in the notes)
            results = [r if r.status == "valid" else replace(r, used=False) for r in results]
        else:
            # the probes only looked for states and starts: not failures
            results = [replace(r, used=False) if r.obligation.rule in PROBES
                       and r.status != "valid" else r for r in results]
        return EntryResult(file=self.file, entry=self.name, verdict=verdict,
                           seconds=time.perf_counter() - t0, message=message,
                           obligations=tuple(results), counterexample=cex,
                           notes=tuple(dict.fromkeys(self.notes)),
                           timeout=self.timeout, seed=z3backend.SEED,
                           witnesses=tuple(self.witnesses) if verdict == Verdict.PROVED
                           else ())


def _at_once(m: ir.Formula) -> Optional[ir.Formula]:
    """A first-order consequence of a modal assumption: ``[a*]P`` gives P
    (zero iterations), ``[{x'=f & Q}]P`` gives ``Q -> P`` (duration 0);
    None where there is none here (or P is not first order)."""
    if not isinstance(m, ir.Box) or has_modality(m.body) or modal.prime_symbols(m):
        return None
    if isinstance(m.program, ir.Loop):
        return m.body
    if isinstance(m.program, ir.ODE):
        dom = m.program.domain
        return m.body if dom is None else ir.Imply(dom, m.body)
    return None


def _deterministic(a) -> bool:
    """Only assignments and tests: one run at most from any state."""
    if isinstance(a, ir.Seq):
        return _deterministic(a.first) and _deterministic(a.second)
    return isinstance(a, (ir.Assign, ir.Test)) and not (
        isinstance(a, ir.Test) and has_modality(a.cond)) and not (
        isinstance(a, ir.Assign) and modal.is_prime(a.var))


def _run_exact(a, state):
    """The state after the deterministic program ``a`` in exact arithmetic,
    False when a test fails (no run), None when not exactly computable."""
    env = dict(state)
    todo = [a]
    try:
        while todo:
            b = todo.pop(0)
            if isinstance(b, ir.Seq):
                todo[:0] = [b.first, b.second]
            elif isinstance(b, ir.Assign):
                env[b.var] = evaluate.term(b.term, env)
            elif not evaluate.formula(b.cond, env):
                return False
    except (evaluate.NotExact, KeyError, ZeroDivisionError):
        return None
    return env


MAX_EQUILIBRIA = 4       # rest points tried as instances of an \exists


def _equilibria(f: ir.Formula) -> List[ir.Term]:
    """The zeros c of a right-hand side ``x' = p(x)`` of a flow in ``f``, p
    of degree 1 or 2 in x alone (its coefficients free of the flow's
    variables), as terms of the constants: -b/a, and (-b -+ (b^2 -
    4*a*c)^(1/2))/(2*a). Only proposals: an instance is proved or not by
    the rules, a root's radicand and a divisor are side conditions there."""
    from .logic.lie import NotDifferentiable, to_ir, to_rat
    from .logic.poly import Rat
    out: List[ir.Term] = []
    for n in nodes(f):
        if not isinstance(n, ir.ODE):
            continue
        ev = frozenset(x for x, _ in n.eqs)
        for x, rhs in n.eqs:
            try:
                p = to_rat(rhs, ev)
            except NotDifferentiable:
                continue
            if not p.is_polynomial_in(ev) or (p.symbols() & ev) - {x} or p.degree(x) not in (1, 2) \
                    or any(n.startswith("fn#") for n in p.symbols()):     # exp(x) is no constant
                continue
            k = p.degree(x)
            cs = [p.coeff(x, i) for i in range(k + 1)]
            if k == 1:
                roots = [-cs[0] / cs[1]]
            else:
                c0, b, a = cs
                disc = to_ir(b * b - Rat.const(4) * a * c0)
                half = [to_ir(-b / (Rat.const(2) * a)), to_ir(Rat.const(1) / (Rat.const(2) * a))]
                root = ir.BinOp("^", disc, ir.Number(Fraction(1, 2)))
                spread = root if half[1] == ir.Number(Fraction(1)) else \
                    ir.BinOp("*", half[1], root)
                if half[0] == ir.Number(Fraction(0)):
                    roots = [ir.Neg(spread), spread]
                else:
                    roots = [ir.BinOp(op, half[0], spread) for op in "-+"]
            roots = [to_ir(r) if isinstance(r, Rat) else r for r in roots]
            for r in roots:
                if r not in out:
                    out.append(r)
    return out[:MAX_EQUILIBRIA]


def _instance(x: str, c: ir.Term, body: ir.Formula) -> ir.Formula:
    """``body`` with x read as ``c``: an assignment in front (axiom [:=])."""
    from .logic.sequent import assigned
    return assigned(x, c, body)


def _flat(f: ir.Formula) -> ir.Formula:
    """``[a][b]P`` as ``[a;b]P`` (axiom [;]), so that bounded model checking,
    which runs one program, can run it."""
    if isinstance(f, ir.Imply):
        return ir.Imply(f.left, _flat(f.right))
    while isinstance(f, ir.Box) and isinstance(f.body, ir.Box):
        f = ir.Box(ir.Seq(f.program, f.body.program), f.body.body)
    return f


MAX_SHOWN = 12          # decisions of a witness spelled out in its note


def _run_text(start, decisions, c) -> str:
    """A witness run for people: start, decisions (the first few), flows,
    the final state of the variables the goal reads."""
    loops = [d[1] for d in decisions if d[0] == "loop"]
    shown = []
    for d in decisions[:MAX_SHOWN]:
        if d[0] == "choice":
            shown.append(f"choice {d[1]}")
        elif d[0] == "any":
            shown.append(f"{d[1]} := {d[2]}")
        elif d[0] == "ode":
            shown.append(f"flow {d[1]}")
        elif d[0] == "loop":
            shown.append(f"{d[1]} iteration{'s' * (d[1] != 1)}")
    more = len(decisions) - MAX_SHOWN
    steps = len(c.steps)
    total = sum((st.duration for st in c.steps), Fraction(0))
    return (f"from {', '.join(f'{k} = {v}' for k, v in start) or 'any state'}; "
            + (f"{loops[0]} loop iteration{'s' * (loops[0] != 1)}, " if loops else "")
            + f"{steps} flow{'s' * (steps != 1)} lasting {total} time units in all; decisions: "
            + ", ".join(shown) + (f", ... ({more} more)" if more > 0 else "")
            + "; final state: " + ", ".join(f"{k} = {v}" for k, v in c.final))


def _state(model) -> Dict[str, Fraction]:
    return {n: v.rational for n, v in model if v.rational is not None}


def _show(f, width: int = 60) -> str:
    s = printer.formula(f)
    return s if len(s) <= width else s[: width - 3] + "..."


def check(file: str, name: str, model, options: opts.Options, pool, t0: float,
          subcheck: Callable, solve: Callable) -> EntryResult:
    """The verdict of a Problem that ``wanted`` says is composite.
    ``subcheck(model)``: the ordinary pipeline on a model (a box under
    first-order assumptions); ``solve(obligation, seconds)``: its
    ObligationResult, from the run's solver pool."""
    c = _Composite(file, name, model, options, subcheck, solve)
    try:
        return c.run(model.problem, t0)
    except Unsupported as e:
        return c.result(Verdict.UNSUPPORTED, f"unsupported: {e.construct}", t0)
