"""From an archive to verdicts: the only place a verdict is decided.

Reads a file, elaborates each entry, asks the logic for its goals, asks the
back end about each obligation, and decides the entry's verdict by the rules
in ``verdict.Verdict``. ``refuted`` needs a run confirmed rigorously from
an initial state (a replayed solver model, a search find, or a bounded
model checking run, ``dynamics.bmc``, tried on entries not proved), or an
obligation on an exact path (no invariant, cut or weakening on it) whose
solver model is rational, makes every hypothesis true and the goal false in
exact arithmetic, and whose solved flows keep their domain on the whole
interval. Reports and the CLI only read the results.

Run state is explicit: the settings come in one frozen ``options.Options``
(timeout, search, BMC depth, solver, memory, jobs, budgets, synthesis), the
solver processes in a ``backends.pool.SolverPool`` the caller opens (a call
without one opens and closes its own), and each entry's replay budget is
an object of that entry. Nothing here writes a module global at run time.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
import threading
import time
import warnings
from dataclasses import replace
from fractions import Fraction
from typing import Dict, List, Optional, Tuple

from . import options as opts
from .backends import solvers, z3backend
from .backends.pool import SolverPool
from .errors import DrillsmtError, KyxSyntaxError, Unsupported
from .frontend import ir
from .frontend.elaborate import elaborate
from .frontend.parser import parse_archive
from .frontend.walk import substitute
from .logic import evaluate
from .logic.obligations import Obligation, flatten
from .logic.rules import ObligationGenerator
from .results import BUDGET, SolverResult, Value
from .verdict import Counterexample, EntryResult, ObligationResult, Sanity, SanityItem, Verdict

__all__ = ["Options", "SolverPool", "ReplayBudget", "check_file", "check_text", "check_entry",
           "read_text", "solve_all", "confirm"]

Options = opts.Options
# the defaults, for callers that name them here (``options`` holds them)
DEFAULT_TIMEOUT = opts.DEFAULT_TIMEOUT
SEARCH_SECONDS = opts.SEARCH_SECONDS


def read_text(path: str) -> str:
    if os.path.isdir(path):
        raise DrillsmtError(f"{path}: is a directory, expected a .kyx file")
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as e:
        raise DrillsmtError(f"{path}: cannot read: {e.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        text = data[: e.start].decode("utf-8", "replace")
        line = text.count("\n") + 1
        col = e.start - (text.rfind("\n") + 1) + 1
        shown = data.decode("utf-8", "replace").split("\n")[line - 1].rstrip("\r")
        raise KyxSyntaxError(path, line, col, "UTF-8 text",
                             f"byte 0x{data[e.start]:02x}", shown,
                             "save the file as UTF-8") from None


def _options(options: Optional[opts.Options], **given) -> opts.Options:
    """``options`` (default: the defaults) with the settings given as plain
    arguments (None: not given) on top."""
    return (options or opts.DEFAULT).but(**given)


@contextlib.contextmanager
def _pool_for(options: opts.Options, pool: Optional[SolverPool]):
    """The caller's pool, or one of our own for the duration of the call."""
    if pool is not None:
        yield pool
        return
    with SolverPool.of(options) as own:
        yield own


def check_file(path: str, timeout: Optional[float] = None, explain: Optional[bool] = None,
               search: Optional[float] = None, synthesis: Optional[bool] = None,
               ignore_annotations: Optional[bool] = None, *,
               options: Optional[opts.Options] = None,
               pool: Optional[SolverPool] = None, only=None) -> List[EntryResult]:
    """Check every entry of the archive at ``path`` with ``options`` (the
    plain arguments, where given, override its fields) and the solver
    processes of ``pool`` (default: a pool for this call). ``explain`` also lets
    the replay of failed obligations integrate flows numerically where they
    have no closed form: that classifies more failures for a report but
    can never refute (only exact and interval re-checks do), so plain
    ``check`` skips it and stays fast. ``search``: a cap in seconds per entry
    on the falsification search near the solver's models (0: none); the
    search itself counts runs, not seconds, so that it is deterministic.
    ``only(name)``: check only the entries whose name it accepts (default:
    every entry)."""
    t0 = time.perf_counter()
    try:
        text = read_text(path)
    except DrillsmtError as e:
        return [EntryResult(file=path, entry="", verdict=Verdict.ERROR,
                            seconds=time.perf_counter() - t0, message=str(e))]
    return check_text(text, path, timeout, explain, search, synthesis=synthesis,
                      ignore_annotations=ignore_annotations, options=options, pool=pool,
                      only=only)


RECURSION_LIMIT = opts.RECURSION_LIMIT     # see options: deep inputs recurse deeply


@contextlib.contextmanager
def _deep_inputs():
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, RECURSION_LIMIT))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def _too_deep(file: str, t0: float, entry: str = "") -> EntryResult:
    what = f'entry "{entry}"' if entry else "the archive"
    return EntryResult(file=file, entry=entry, verdict=Verdict.ERROR,
                       seconds=time.perf_counter() - t0,
                       message=f"{file}: {what} is nested too deeply for drillsmt (more than "
                               f"about {RECURSION_LIMIT} levels of nested formulas, programs or "
                               f"terms; each '&', '|', ';' and parenthesis adds one): split it, "
                               f"e.g. into Definitions")


def check_text(text: str, file: str = "<string>", timeout: Optional[float] = None,
               explain: Optional[bool] = None, search: Optional[float] = None,
               sanity: Optional[bool] = None, bmc: Optional[bool] = None,
               synthesis: Optional[bool] = None, ignore_annotations: Optional[bool] = None, *,
               options: Optional[opts.Options] = None, pool: Optional[SolverPool] = None,
               only=None):
    """Check every entry of an archive text, or those ``only`` accepts
    (``check_file`` for the rest; ``bmc=False`` is ``bmc_depth=0``)."""
    options = _options(options, timeout=timeout, explain=explain, search=search, sanity=sanity,
                       bmc_depth=0 if bmc is False else None, synthesis=synthesis,
                       ignore_annotations=ignore_annotations)
    t0 = time.perf_counter()
    with _deep_inputs(), _pool_for(options, pool) as pool:
        try:
            archive = parse_archive(text, file, recover=True)
        except DrillsmtError as e:
            return [EntryResult(file=file, entry="", verdict=Verdict.ERROR,
                                seconds=time.perf_counter() - t0, message=str(e))]
        except RecursionError:
            return [_too_deep(file, t0)]
        except Exception as e:  # a bug in the front end: this file fails, the others run
            return [EntryResult(file=file, entry="", verdict=Verdict.ERROR,
                                seconds=time.perf_counter() - t0,
                                message=f"{file}: internal error (please report): "
                                        f"{type(e).__name__}: {e}")]
        out = []
        for e in archive.in_order():
            if only is not None and not only(e.name):
                continue
            t1 = time.perf_counter()
            if isinstance(e, ir.BrokenEntry):     # not read: an error, the others go on
                out.append(EntryResult(file=file, entry=e.name, verdict=Verdict.ERROR, seconds=0.0,
                                       message=e.message))
                continue
            if options.left() == 0:               # --max-seconds spent: not checked
                out.append(EntryResult(file=file, entry=e.name, verdict=Verdict.UNKNOWN,
                                       seconds=0.0, message=f"unknown: {BUDGET} (not checked)"))
                continue
            try:
                out.append(check_entry(file, text, archive, e, options, pool))
            except RecursionError:
                out.append(_too_deep(file, t1, e.name))
        return out


def check_entry(file: str, text: str, archive: ir.Archive, entry: ir.Entry,
                options: opts.Options = opts.DEFAULT,
                pool: Optional[SolverPool] = None) -> EntryResult:
    """The verdict of one entry of ``archive`` (``check_text``).
    ``options.synthesis``: when the entry is not proved as written, try the
    synthesis layer's proposals (each re-proved by the rules).
    ``options.ignore_annotations``: check as if the entry had no
    ``@invariant`` annotations and no Tactic."""
    if pool is None:
        with SolverPool.of(options) as own:
            return check_entry(file, text, archive, entry, options, own)
    options = options.within_budget()     # each phase ends by the run's deadline
    timeout = options.timeout
    t0 = time.perf_counter()
    try:
        model = elaborate(entry, file, text, archive.shared_definitions)
    except Unsupported as e:
        return EntryResult(file=file, entry=entry.name, verdict=Verdict.UNSUPPORTED,
                           seconds=time.perf_counter() - t0, message=f"unsupported: {e.construct}")
    except DrillsmtError as e:
        return EntryResult(file=file, entry=entry.name, verdict=Verdict.ERROR,
                           seconds=time.perf_counter() - t0, message=str(e))
    except RecursionError:
        raise                # too deep: check_text says so
    except Exception as e:  # a bug in drillsmt: say so, never "proved"
        return EntryResult(file=file, entry=entry.name, verdict=Verdict.ERROR,
                           seconds=time.perf_counter() - t0,
                           message=f"internal error (please report): {type(e).__name__}: {e}")
    if options.ignore_annotations:
        from .synthesis import strip_annotations
        model = strip_annotations(model)
    from . import composite
    if composite.wanted(model.problem):
        # modalities under connectives, diamonds, x': decomposed into
        # sequents whose modal atoms come back here (check_model)
        session = z3backend.Session()
        return composite.check(file, entry.name, model, options, pool, t0,
                               lambda m: check_model(file, text, archive, entry.name, m,
                                                     options, pool),
                               lambda ob, seconds: solve_all([ob], seconds, session, pool)[0])
    return check_model(file, text, archive, entry.name, model, options, pool, t0)


def check_model(file: str, text: str, archive: ir.Archive, name: str, model,
                options: opts.Options, pool: SolverPool,
                t0: Optional[float] = None) -> EntryResult:
    """The verdict of an elaborated model (``check_entry``; the composite
    checker also asks it about each modal atom of a decomposed Problem)."""
    timeout = options.timeout
    t0 = time.perf_counter() if t0 is None else t0
    try:
        generator = ObligationGenerator(model)
        goals = generator.generate()
    except Unsupported as e:
        return EntryResult(file=file, entry=name, verdict=Verdict.UNSUPPORTED,
                           seconds=time.perf_counter() - t0, message=f"unsupported: {e.construct}")
    except RecursionError:
        raise                # too deep: check_text says so
    except Exception as e:  # a bug in drillsmt: say so, never "proved"
        return EntryResult(file=file, entry=name, verdict=Verdict.ERROR,
                           seconds=time.perf_counter() - t0,
                           message=f"internal error (please report): {type(e).__name__}: {e}")
    session = z3backend.Session()
    cache = SynthesisCache() if options.synthesis else None   # reused by the rounds
    ok, results, notes, _ = _solve_goals(goals, timeout, session, pool, cache,
                                         deadline=options.deadline)
    bounded = _once(lambda: _bounded(model, options.within_budget())
                    if options.left() != 0 else (None, f"bmc: not run ({BUDGET})")) \
        if options.bmc_depth > 0 else None
    confirmed: Dict[int, Tuple[bool, str]] = {}
    # A solver's countermodel that the exact re-check confirms as a real run
    # refutes the entry (``_decide`` returns on it before anything else):
    # neither bounded model checking nor synthesis can change that verdict,
    # so neither is run (BMC alone costs its imports, about half a second)
    if not ok and options.synthesis and options.left() != 0 \
            and not _confirmed_refutation(results, confirmed) \
            and not (bounded and bounded()[0] is not None):
        # Untrusted proposals, each re-proved by the rules; on failure the
        # entry is decided on the goals as written. Bounded model checking
        # goes first: on an unsafe model it finds the run in about a second,
        # where synthesis would spend its whole budget before giving up.
        found = _synthesise(model, archive, text, options.within_budget(), session, pool, t0,
                            cache, results)
        if found is not None:
            generator, results, notes = found
    decided = _decide(file, name, results, notes, time.perf_counter() - t0, model.names,
                      model.constants, options.within_budget(), bounded, confirmed)
    if decided.verdict in (Verdict.UNPROVED, Verdict.UNKNOWN) and options.left() == 0:
        # --max-seconds cut a phase short (synthesis, BMC, search, replays):
        # not decided, whatever the phases that ran said
        decided = replace(decided, verdict=Verdict.UNKNOWN,
                          message=f"unknown: {BUDGET} (spent before the entry was decided; "
                                  f"so far {decided.message})")
    if options.sanity and decided.verdict == Verdict.PROVED and options.left() != 0:
        decided = replace(decided, sanity=_sanity(generator.sites, decided.obligations, timeout,
                                                  session, pool))
    return replace(decided, seconds=time.perf_counter() - t0,   # with replays and search
                   timeout=timeout, seed=z3backend.SEED)




def _solve_goals(goals, timeout: float, session, pool: SolverPool, cache=None,
                 deadline: float = 0.0):
    """Solve a goal tree: (ok, results, notes, solved by id). ``deadline``
    (time.monotonic(), 0: none): obligations not solved by then are
    unknown (reason ``BUDGET``), never valid."""
    solved: Dict[str, ObligationResult] = _infeasible_branches(goals, timeout, session, pool)
    # Solve the goal tree in rounds: each round solves every obligation that
    # the tree needs next (an AnyOf's later option only once the earlier
    # ones failed), all at once, so that they can run in parallel. The
    # outcome is the same as solving one by one in order.
    while True:
        notes: List[str] = []
        needed: List[Obligation] = []
        ok, results = _walk(goals, solved, needed, notes)
        if not needed:
            break
        step = len(needed) if not deadline else 4 * pool.jobs   # a budget: small batches
        for k in range(0, len(needed), step):
            batch = needed[k:k + step]
            left = deadline - time.monotonic() if deadline else timeout
            if left <= 0:
                for ob in batch:
                    solved[ob.id] = ObligationResult(obligation=ob, status="unknown", seconds=0.0,
                                                     reason=BUDGET)
                continue
            for ob, res in zip(batch, solve_all(batch, min(timeout, left), session, pool,
                                                cache)):
                solved[ob.id] = res
    return ok, results, notes, solved


# The synthesis budget per entry (options.Options) is counted (rounds,
# obligations generated), so that the outcome does not depend on the
# machine's load; its seconds are only a safety cap.


def _synthesise(model, archive, text, options: opts.Options, session, pool: SolverPool,
                t0: float, cache: Optional["SynthesisCache"] = None, written=()):
    """Ask the synthesis layer (untrusted) for cut chains and loop
    invariants and prove them with the trusted rules, Houdini style:
    drop the cuts that failed and try again. Returns (generator, results,
    notes) of a proof, or None. Only the rules' obligations, solved here
    like any others, can make the entry proved."""
    from . import synthesis as sy
    try:
        proposer = sy.Synthesizer(model, archive.shared_definitions, text)
    except Exception:            # a proposer bug: no synthesis, nothing else lost
        return None
    limit = min(options.timeout, options.synthesis_timeout)
    cache = SynthesisCache() if cache is None else cache
    # a counted budget of new solver queries, scaled by what is left to prove
    left = len({r.obligation.id for r in written if r.used and r.status != "valid"})
    cache.allowance = cache.asked + sy.query_budget(left, options.synthesis_obligations)
    start = time.perf_counter()
    generated = 0
    for _ in range(sy.MAX_ROUNDS):
        if cache.asked >= cache.allowance:
            return None
        asked, valid = cache.asked, cache.valid()
        if time.perf_counter() - start > options.synthesis_seconds:
            return None
        try:
            generator = ObligationGenerator(model, proposer)
            goals = generator.generate()
        except Exception:        # a proposal the rules refuse, or a proposer bug
            return None
        generated += len(flatten(goals))
        if time.perf_counter() - start > options.synthesis_seconds \
                or generated > options.synthesis_obligations:
            return None
        ok, results, notes, solved = _solve_goals(goals, limit, session, pool, cache,
                                                  deadline=options.deadline)
        if ok:
            used = []
            for r in results:
                n = r.obligation.note
                if r.used and n.startswith("synthesised") and n not in used:
                    used.append(n)
            notes = notes + [f"{n} (proved by the rules above)" for n in used]
            how = proposer.techniques(used)
            if how:
                notes.append("synthesis techniques: " + ", ".join(how))
            return generator, results, notes
        failed = [origin for origin, ids in generator.cut_obligations.items()
                  if _cut_failed(ids, solved)]
        dropped = proposer.refine(failed)
        # a round that proved nothing new: dropping more of the same cuts
        # only weakens the hypotheses, so only new candidates can help
        fruitless = cache.asked == asked or cache.valid() == valid
        if (fruitless or not dropped) and not proposer.escalate():
            return None
    return None


def _cut_failed(ids, solved) -> bool:
    """A proposed cut failed: its dI init (the first of its obligations,
    ``rules.di``) or every one of its alternatives after it (dI, dbx)."""
    def bad(i):
        return i in solved and solved[i].status != "valid"
    return bool(ids) and (bad(ids[0]) or (len(ids) > 1 and all(bad(i) for i in ids[1:])))


def _sanity(sites, results, timeout: float, session, pool: SolverPool) -> Sanity:
    """Is the proof vacuous (drillsmt.sanity)? Diagnostics beside the
    verdict: computed only for proved entries, and a failure inside them
    loses the diagnostics, never the verdict."""
    from . import sanity
    try:
        return sanity.check(sites, results, timeout, session, run=pool.run)
    except Exception as e:     # a bug in a diagnostic must not change a verdict
        return Sanity((SanityItem("error", "", "", sanity.UNKNOWN,
                                  f"sanity not checked: internal error "
                                  f"{type(e).__name__}: {e}"),))


def witnessed(witness) -> bool:
    """A run proposed by replay, search or BMC refutes the Problem only if
    the rigorous executor, called here, confirms its witness: the proposers
    are outside the trusted core (docs/ARCHITECTURE.md)."""
    if witness is None:
        return False
    from .dynamics import execute
    return execute.recheck(witness).refutes


def _once(fn):
    """``fn`` called at most once; later calls return its first answer."""
    memo: list = []

    def call():
        if not memo:
            memo.append(fn())
        return memo[0]
    return call


def _bounded(model, options: opts.Options):
    """Bounded model checking (dynamics.bmc, iterative deepening to at most
    ``options.bmc_depth`` loop iterations within ``options.bmc_queries``) on an entry that is not proved and whose solver models
    replayed to no real run. Returns (counterexample, message) for a run
    confirmed from an initial state, else (None, note): what BMC could say,
    never a proof."""
    if options.bmc_depth <= 0:
        return None, ""
    from .dynamics import bmc
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = bmc.run(model, options.bmc_depth,
                        timeout=min(options.timeout, options.bmc_timeout),
                        seconds=options.bmc_seconds, queries=options.bmc_queries,
                        trace=options.traces)
    except Unsupported as e:
        return None, f"bmc: not run ({e.construct})"
    except Exception as e:    # BMC is a search: a bug in it must not change a verdict
        return None, f"bmc: failed ({type(e).__name__}: {e})"
    if r.status != bmc.FOUND:
        return None, f"bmc: {r.explanation}"
    if not witnessed(r.witness):
        return None, "bmc: a run was found but the rigorous executor did not confirm it"
    from .dynamics import replay as rp
    state = tuple((n, _value(v)) for n, v in r.start)
    runs = f"{r.depth} loop iteration{'s' * (r.depth != 1)}"
    cex = Counterexample(obligation="bmc", branch=f"a run of {runs}", state=state,
                         genuine=True, explanation=r.explanation,
                         initial=tuple(n for n, _ in state), classification=rp.GENUINE,
                         replay_explanation=r.explanation, run=r.trace, violated=r.violated,
                         final=r.final)
    return cex, (f"refuted: bounded model checking found a real run that violates "
                 f"`{r.violated}` after {runs} ({r.explanation})")


def solve_all(obligations: List[Obligation], timeout: float, session, pool: SolverPool,
              cache: Optional[dict] = None) -> List[ObligationResult]:
    """``cache``: query -> answer, shared by the rounds of a synthesis (the
    same SMT-LIB question gets the same answer)."""
    out: List[Optional[ObligationResult]] = [None] * len(obligations)
    work = []
    for i, ob in enumerate(obligations):
        if ob.failure:
            out[i] = ObligationResult(obligation=ob, status="failed", seconds=0.0,
                                      reason=ob.failure)
            continue
        q = session.query(ob.hypotheses, ob.goal)
        if isinstance(q, SolverResult):
            out[i] = ObligationResult(obligation=ob, status=q.status, seconds=q.seconds,
                                      reason=q.reason, solver=q.solver)
        else:
            work.append((i, q))
    if cache is not None:
        # keyed up to a renaming of the symbols (the rounds of a synthesis
        # name their fresh symbols afresh); a hit under another naming
        # keeps its status, never its model (that names other symbols)
        keys = [query_key(q) for _, q in work]
        todo, seen = [], set()
        for (_, q), k in zip(work, keys):
            if k not in cache and k not in seen:
                seen.add(k)
                todo.append((k, q))
        if cache.allowance is not None:
            todo = todo[:max(0, cache.allowance - cache.asked)]
        for (k, q), r in zip(todo, pool.solve([q for _, q in todo], timeout)):
            cache[k] = (q, r)
            # an answer that is not known (a timeout, mostly) cost the
            # whole time limit: it counts as many
            cache.asked += 1 if r.status != "unknown" else cache.unknown_cost
        answers = []
        for (_, q), k in zip(work, keys):
            if k not in cache:      # over the budget: not asked, so not known
                answers.append(SolverResult("unknown", 0.0, "not asked: the entry's "
                                            "synthesis budget is spent"))
                continue
            q0, r = cache[k]
            answers.append(r if q0 == q else replace(r, model=()))
    else:
        answers = pool.solve([q for _, q in work], timeout)
    for (i, _), r in zip(work, answers):
        ob = obligations[i]
        out[i] = ObligationResult(obligation=ob, status=r.status, seconds=r.seconds,
                                  reason=r.reason, model=r.model, solver=r.solver,
                                  approximate=r.approximate)
    return out


class SynthesisCache(dict):
    """Solver answers by ``query_key``, shared by the solve as written and
    the synthesis rounds of one entry; ``allowance``: how many queries the
    rounds may ask in all (None: no limit), ``asked``: how many they did,
    an unknown answer counted ``unknown_cost`` times."""

    def __init__(self):
        super().__init__()
        self.allowance: Optional[int] = None
        self.asked = 0
        self.unknown_cost = 10

    def valid(self) -> int:
        return sum(1 for _, r in self.values() if r.status == "valid")


_SYMBOL = re.compile(r"\|[^|]*\||\$[^\s()|]+")


def query_key(q) -> tuple:
    """``q`` with its symbols renamed in the order they first occur: equal
    keys are the same question up to a consistent renaming of its symbols,
    so they have the same answer. Every symbol is one whole token (``$x``,
    or ``|...|`` when quoted: ``backends.smtlib.symbol``) and distinct
    tokens get distinct names, so two different questions never share a
    key."""
    from .backends.smtlib import symbol
    names: Dict[str, str] = {}

    def sym(m):
        t = m.group(0)
        n = names.get(t)
        if n is None:
            n = names[t] = f"$v{len(names)}"
        return n

    def ren(text: str) -> str:
        return _SYMBOL.sub(sym, text)
    out = []
    for t in list(q.hypotheses) + [q.goal]:
        out.append((ren(t.smt), tuple(ren(f) for f in t.facts),
                    tuple(sorted((ren(symbol(f)), a, srt) for f, a, srt in t.funs))))
    return tuple(out)


def _infeasible_branches(goals, timeout: float, session,
                         pool: SolverPool) -> Dict[str, ObligationResult]:
    """Obligations valid because their branch is infeasible.

    About half the branches of a controller are contradictory (a test that
    cannot pass together with the domain at the start of the ODE, a sign
    case that cannot occur). All obligations of one ODE on one branch share
    their path condition (``Obligation.path``); one query per branch shows it
    unsatisfiable, which makes each of them valid without solving it.
    """
    groups: Dict[tuple, List[Obligation]] = {}
    for ob in flatten(goals):
        if ob.path is None or ob.failure:
            continue
        prefix = ob.hypotheses[:ob.path]
        groups.setdefault(tuple(map(id, prefix)), []).append(ob)
    out: Dict[str, ObligationResult] = {}
    asked = []
    for obs in groups.values():
        if len(obs) < 3:            # not worth an extra query
            continue
        q = session.query(obs[0].hypotheses[:obs[0].path], ir.FalseF())
        if not isinstance(q, SolverResult):
            asked.append((obs, q))
    answers = pool.run([("contradictory", "z3", q, timeout) for _, q in asked])
    for (obs, _), (unsat, seconds) in zip(asked, answers):
        if not unsat:
            continue
        why = f"infeasible branch: its path condition is contradictory (one query for " \
              f"{len(obs)} obligations)"
        for k, ob in enumerate(obs):
            out[ob.id] = ObligationResult(obligation=ob, status="valid",
                                          seconds=seconds if k == 0 else 0.0, reason=why,
                                          solver=f"z3 {z3backend.VERSION}")
    return out


def _walk(goals, solved: Dict[str, ObligationResult], needed: List[Obligation],
          notes: List[str], option: str = ""):
    """Evaluate a goal tree against the results so far. Returns (ok, results)
    where ok is True, False, or None while some obligation is still
    unsolved (it is added to ``needed``). An AnyOf takes its first option
    whose obligations are all valid; options tried before it are kept,
    marked unused."""
    ok, out = True, []
    for g in goals:
        if isinstance(g, Obligation):
            res = solved.get(g.id)
            if res is None:
                needed.append(g)
                ok = None
                continue
            out.append(replace(res, option=option))
            if res.status != "valid" and ok is not None:
                ok = False
            continue
        tried, chosen, pending = [], None, False
        for label, sub in g.options:
            sub_ok, sub_res = _walk(sub, solved, needed, notes, label)
            if sub_ok is None:
                pending = True
                break
            if sub_ok:
                chosen = (label, sub_res)
                break
            tried.append((label, sub_res))
        if pending:
            ok = None
        elif chosen is not None:
            out += [replace(r, used=False) for _, rs in tried for r in rs]
            out += chosen[1]
            if g.label == "loop invariant":
                notes.append(f"loop invariant: used {chosen[0]}")
            elif tried:
                notes.append(f"{g.label}: {', '.join(t for t, _ in tried)} failed, "
                             f"{chosen[0]} proved it")
        else:
            if ok is not None:
                ok = False
            for _, rs in tried:
                out += rs
    return ok, out


MAX_REPLAYS = 6        # invalid obligations replayed per entry, in order


def _decide(file: str, name: str, results: List[ObligationResult], notes: List[str],
            seconds: float, source_names=frozenset(), constants=frozenset(),
            options: opts.Options = opts.DEFAULT, bounded=None,
            confirmed: Optional[Dict[int, Tuple[bool, str]]] = None) -> EntryResult:
    """The entry's verdict from its obligations' results. ``confirmed``:
    the exact re-checks (``confirm``) already made, by the result's id."""
    confirmed = {} if confirmed is None else confirmed
    counts: Dict[str, int] = {}
    for n in notes:
        counts[n] = counts.get(n, 0) + 1
    notes = [n if k == 1 else f"{n} ({k} times)" for n, k in counts.items()]
    clash = [r for r in results if r.reason.startswith(solvers.DISAGREE)]
    if clash:
        # a solver is wrong somewhere: nothing about this entry can be trusted
        c = clash[0]
        return EntryResult(file=file, entry=name, verdict=Verdict.ERROR, seconds=seconds,
                           message=f"error: {c.obligation.id} {c.obligation.rule} on "
                                   f"{c.obligation.branch}: {c.reason}",
                           obligations=tuple(results), counterexample=None, notes=tuple(notes))
    live = [r for r in results if r.used]
    bad = [r for r in live if r.status in ("invalid", "failed")]
    unknown = [r for r in live if r.status == "unknown"]
    replays = {}
    explain, search = options.explain, options.search
    budget = ReplayBudget(options.replay_budget, options.replay_seconds)   # this entry's

    def cex_of(r, genuine, why, from_replay=False):
        rep = replays.get(r.obligation.id)
        state, initial = r.model, _initial(r.model, source_names)
        durations = tuple(fc.duration for fc in r.obligation.flow_checks)
        if from_replay and rep is not None and rep.classification == "genuine counterexample":
            # a replayed run: its own start state is the counterexample (the
            # solver's model stays with the obligation's result)
            state = tuple((n, _value(v)) for n, v in rep.start)
            initial, durations = tuple(n for n, _ in state), ()
        return Counterexample(obligation=r.obligation.id, branch=r.obligation.branch,
                              state=state, genuine=genuine, explanation=why, initial=initial,
                              durations=durations,
                              classification=rep.classification if rep else "",
                              replay_explanation=rep.explanation if rep else "",
                              run=rep.trace if rep else None,
                              violated=rep.violated if rep else "",
                              final=rep.final if rep else ())

    invalid = _invalid(results)
    for r in invalid:
        genuine, why = _confirm_once(r, confirmed)
        if genuine:
            rep = _replay(r, constants, explain, budget)
            if rep is None or rep.classification != "genuine counterexample":
                # the exact check decides; the sampled replay may miss a
                # violation that lasts an instant (x != 0 failing at one t)
                from .dynamics import replay as rp
                seen = f" (the simulator's replay: {rep.explanation})" if rep is not None else ""
                rep = replace(rep, classification=rp.GENUINE, final=(),
                              explanation=f"confirmed in exact arithmetic from the obligation's "
                                          f"model: {why}{seen}") if rep is not None else \
                    rp.Replayed(rp.GENUINE, f"confirmed in exact arithmetic: {why}")
            replays[r.obligation.id] = rep
            return EntryResult(file=file, entry=name, verdict=Verdict.REFUTED, seconds=seconds,
                               message=f"refuted: {r.obligation.rule} on {r.obligation.branch} "
                                       f"has a real counterexample ({why})",
                               obligations=tuple(results), counterexample=cex_of(r, True, why),
                               notes=tuple(notes))
    # Replay the solver's models with the true dynamics: a run from an
    # initial state that breaks the postcondition, re-checked rigorously,
    # refutes the Problem even where the proof used cuts.
    def refuted_by(r, rep, how):
        replays[r.obligation.id] = rep
        return EntryResult(file=file, entry=name, verdict=Verdict.REFUTED, seconds=seconds,
                           message=f"refuted: {how} {r.obligation.id} {r.obligation.rule} on "
                                   f"{r.obligation.branch} with the true dynamics gives a real "
                                   f"counterexample: "
                                   f"{rep.explanation}",
                           obligations=tuple(results),
                           counterexample=cex_of(r, True, rep.explanation, True),
                           notes=tuple(notes))

    def genuine(rep):
        return rep is not None and rep.classification == "genuine counterexample" \
            and rep.confirmed and witnessed(rep.witness)

    for r in invalid[:MAX_REPLAYS]:
        rep = replays[r.obligation.id] = _replay(r, constants, explain, budget)
        if genuine(rep):
            return refuted_by(r, rep, "replaying")
    for r, rep in _other_models(invalid[:MAX_REPLAYS], replays, constants, explain,
                                 budget):
        if genuine(rep):
            return refuted_by(r, rep, "replaying another model of")
    # bounded model checking before the search: it looks for a real run from
    # the Problem's assumptions directly, where the search only perturbs
    # the solver's models (``bounded``: from check_entry, with the model)
    if bad and bounded is not None:
        cex, said = bounded()
        if cex is not None:
            return EntryResult(file=file, entry=name, verdict=Verdict.REFUTED, seconds=seconds,
                               message=said, obligations=tuple(results), counterexample=cex,
                               notes=tuple(notes))
        if said:
            notes = notes + [said]
    for r, rep in _searched(invalid, replays, constants, explain, search, budget):
        if genuine(rep):
            return refuted_by(r, rep, "a search near the solver's model of")
    if bad:
        first = next((r for r in bad if r.status == "invalid"), bad[0])
        cex = None
        if first.status == "invalid":
            _, why = _confirm_once(first, confirmed)
            cex = cex_of(first, False, why)
        what = first.reason or ("invalid" if first.status == "invalid" else "failed")
        return EntryResult(file=file, entry=name, verdict=Verdict.UNPROVED, seconds=seconds,
                           message=f"unproved: {first.obligation.id} {first.obligation.rule} on "
                                   f"{first.obligation.branch}: {what}",
                           obligations=tuple(results), counterexample=cex, notes=tuple(notes))
    if unknown:
        u = unknown[0]
        return EntryResult(file=file, entry=name, verdict=Verdict.UNKNOWN, seconds=seconds,
                           message=f"unknown: {u.obligation.id} {u.obligation.rule} on "
                                   f"{u.obligation.branch}: {u.reason}",
                           obligations=tuple(results), counterexample=None, notes=tuple(notes))
    return EntryResult(file=file, entry=name, verdict=Verdict.PROVED, seconds=seconds,
                       message=f"proved: {len(live)} obligations valid",
                       obligations=tuple(results), counterexample=None, notes=tuple(notes))


def _failure_modes(goal) -> list:
    """Formulas each of which implies that ``goal`` fails, one per way it
    can fail: a conjunct, or one side of an equation. The solver picks one
    way; the true run may break the property only on another."""
    if isinstance(goal, ir.And):
        return _failure_modes(goal.left) + _failure_modes(goal.right)
    if isinstance(goal, ir.Cmp) and goal.op == "=":
        return [ir.Cmp("<", goal.left, goal.right), ir.Cmp(">", goal.left, goal.right)]
    return [ir.Not(goal)]


MAX_OTHER_MODELS = 8


def _initial_start(ob: Obligation):
    """The Problem's assumptions about the obligation's start state, or None
    where that start is not an initial state (a loop step's start is any
    invariant state: asking for an initial one looks for a real run)."""
    rec = ob.replay
    if rec is None or rec.assumptions is None:
        return None
    return substitute(rec.assumptions, {x: ir.Var(sym) for x, sym in rec.start})


def _other_models(invalid, replays, constants, explain, budget: "ReplayBudget"):
    """For obligations whose replay found no real counterexample, ask for
    other models and replay them (a few queries at most): first ones whose
    start state is initial, for the whole failure and then for each way the
    goal can fail (a conjunct, a side of an equation); then ones for each
    way to fail from any start. The solver picks one model; the true run
    may break the property only from another."""
    asked = 0
    for r in invalid:
        rep = replays.get(r.obligation.id)
        if rep is None or rep.classification == "not replayed" or r.obligation.goal is None:
            continue
        goal = r.obligation.goal
        modes = _failure_modes(goal)
        init = _initial_start(r.obligation)
        asks = []
        if init is not None:
            asks += [(init, ir.Not(goal))] + [(init, m) for m in modes if len(modes) > 1]
        asks += [(None, m) for m in modes if len(modes) > 1]
        for extra, mode in asks:
            if asked >= MAX_OTHER_MODELS or budget.spent_out:
                return
            asked += 1
            t0 = time.perf_counter()
            hyps = r.obligation.hypotheses + ((extra,) if extra is not None else ())
            res = z3backend.check_valid(hyps, ir.Not(mode), 1.0)
            budget.spend(time.perf_counter() - t0)
            if res.status != "invalid" or res.approximate or not res.model:
                continue
            other = replace(r, model=res.model)
            rep2 = _replay(other, constants, explain, budget)
            if rep2 is not None:
                yield other, rep2


SEARCH_SLICES = (150, 600)  # simulated runs per branch in each round (about 2 ms each)


def _searched(invalid, replays, constants, explain, seconds, budget: "ReplayBudget"):
    """Search near the models of obligations whose replay found no real
    counterexample (dynamics.search), one branch at a time in rounds of
    growing slices; each candidate is replayed and re-checked rigorously."""
    if seconds <= 0 or not invalid:
        return
    from .dynamics import search as sr        # numpy, scipy: only when there is a failure
    deadline = time.perf_counter() + seconds
    todo, seen = [], set()
    for r in invalid:
        rep = replays.get(r.obligation.id)
        rec = r.obligation.replay
        if rep is None or rep.classification == "not replayed" or rec is None:
            continue
        key = (id(rec.program), tuple(d[:2] for d in rec.decisions if d[0] == "choice"))
        if key not in seen:
            seen.add(key)
            todo.append(r)
    for k, slice_ in enumerate(SEARCH_SLICES):
        for r in todo:
            left = deadline - time.perf_counter()
            if left <= 0.05:
                return
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    cand = sr.falsify(r.obligation, r.model, constants, slice_,
                                      seed=sr.SEED + k, seconds=left)
            except Exception:        # the search is advice: a bug in it decides nothing
                cand = None
            if cand is not None:
                rep = _replay(replace(r, model=cand), constants, explain, budget)
                if rep is not None:
                    yield replace(r, model=cand), rep


REPLAY_SECONDS = opts.REPLAY_SECONDS    # the defaults (``Options`` carries a run's)
REPLAY_BUDGET = opts.REPLAY_BUDGET


class _ReplayTimeout(Exception):
    pass


class ReplayBudget:
    """The replay time of one entry: ``total`` seconds for all its replays
    (and the extra models asked for them), ``per_replay`` for each. One is
    made per entry, so entries never share what was spent."""

    def __init__(self, total: float = REPLAY_BUDGET, per_replay: float = REPLAY_SECONDS):
        self.total, self.per_replay, self.spent = total, per_replay, 0.0

    @property
    def spent_out(self) -> bool:
        return self.spent >= self.total

    def spend(self, seconds: float) -> None:
        self.spent += seconds


@contextlib.contextmanager
def _time_limit(seconds: float):
    """SIGALRM-based limit (main thread only; elsewhere no limit)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "SIGALRM"):
        yield
        return

    def _alarm(signum, frame):
        raise _ReplayTimeout()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _replay(r: ObligationResult, constants, explain: bool = False,
            budget: Optional[ReplayBudget] = None):
    """The replay of an invalid obligation, or None where it cannot run.
    A failure inside the simulator never changes a verdict: it only loses
    the replay."""
    from .dynamics import replay as rp
    if r.approximate or not r.model:
        return None
    budget = budget if budget is not None else ReplayBudget()
    if budget.spent_out:
        return rp.Replayed(rp.NONE, f"not replayed: this entry's replay budget "
                                    f"({budget.total:g} s) is spent")
    t0 = time.perf_counter()
    try:
        with _time_limit(budget.per_replay), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return rp.replay(r.obligation, r.model, constants, numeric=explain)
    except _ReplayTimeout:
        return rp.Replayed(rp.NONE, f"replay stopped after {budget.per_replay:g} s")
    except Exception as e:     # a simulator bug must not turn into a verdict
        return rp.Replayed(rp.NONE, f"replay failed: {type(e).__name__}: {e}")
    finally:
        budget.spend(time.perf_counter() - t0)


def _value(q: Fraction) -> Value:
    return Value.of(q)


def _initial(model, source_names) -> tuple:
    # symbols named in the source are the initial state; the others are
    # values the run chose (x := *, durations) or later versions of variables
    return tuple(n for n, _ in model if n in source_names)


def _invalid(results: List[ObligationResult]) -> List[ObligationResult]:
    """The used results that are invalid, in the order ``_decide`` tries
    them. An AnyOf that failed keeps every option's results as "used": the
    verdict then looks at all of them. The barrier rule's models come last:
    a state on an atom's boundary where its derivative condition fails is
    seldom a run's start, and MAX_REPLAYS (and the search after them) would
    spend itself on them."""
    return sorted((r for r in results if r.used and r.status == "invalid"),
                  key=lambda r: r.obligation.rule == "barrier")


def _confirm_once(r: ObligationResult, confirmed: Dict[int, Tuple[bool, str]]):
    """``confirm(r)``, remembered in ``confirmed`` (by the result's id; the
    caller keeps the results alive): the check before bounded model
    checking and ``_decide`` ask it of the same results."""
    if id(r) not in confirmed:
        confirmed[id(r)] = confirm(r)
    return confirmed[id(r)]


def _confirmed_refutation(results: List[ObligationResult],
                          confirmed: Dict[int, Tuple[bool, str]]) -> bool:
    """Does ``_decide`` refute on these results by its first test, an
    invalid obligation whose model the exact re-check confirms?"""
    return any(_confirm_once(r, confirmed)[0] for r in _invalid(results))


def confirm(r: ObligationResult) -> Tuple[bool, str]:
    """Is this invalid obligation's model a real run violating the Problem?"""
    ob = r.obligation
    if r.reason:
        return False, r.reason
    if r.approximate:
        return False, "the model uses uninterpreted stand-ins or a division by zero"
    if not ob.exact:
        return False, "the path uses an invariant, cut or weakening: the model may be no real run"
    if ob.goal is None:
        return False, "no goal"
    env: Dict[str, Fraction] = {}
    for name, v in r.model:
        if v.rational is None:
            return False, f"the value of {name} is irrational; not confirmed exactly"
        env[name] = v.rational
    from .dynamics.rigorous import sentence     # quantifiers: Z3 on the closed sentence
    try:
        if not all(evaluate.formula(h, env, sentence) for h in ob.hypotheses):
            return False, "exact re-check: a hypothesis fails under the model"
        if evaluate.formula(ob.goal, env, sentence):
            return False, "exact re-check: the goal holds under the model"
    except evaluate.NotExact as e:
        return False, f"not exactly checkable: {e}"
    for fc in ob.flow_checks:
        if fc.duration not in env:
            return False, "flow duration missing from the model"
        fixed = {k: ir.Number(v) for k, v in env.items() if k != fc.time}
        dom = substitute(fc.domain_at, fixed)
        r_ = ir.Var(fc.time)
        bounds = (ir.Cmp(">=", r_, ir.Number(Fraction(0))),
                  ir.Cmp("<=", r_, ir.Number(env[fc.duration])))
        res = z3backend.check_valid(bounds, dom, 10.0)
        if res.status != "valid":
            return False, "the ODE leaves its domain before the end of the run"
    return True, ("initial state and run checked exactly: rational arithmetic for the states, "
                  "and Z3 for the domain over the whole flow")
