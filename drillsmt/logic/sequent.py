"""Propositional decomposition of a dL formula into sequents, and the
composition of their verdicts (trusted core).

What it is for. A Problem such as ``x=0 -> [a]x<=1 | y=0`` or
``[a]P <-> \\forall t [b]Q`` has modalities under connectives. It is split,
sequent style, by the invertible rules of the propositional calculus
(and ``\\forall`` on the right, ``\\exists`` on the left, as fresh symbols)
into sequents ``antecedent |- succedent`` whose members are *atoms*:
first-order formulas, modalities, and quantifiers the rules cannot open
(``\\exists`` on the right, ``\\forall`` on the left). The Problem is valid
exactly when every sequent is valid, since every rule used is invertible.
Hence:

- the Problem is **proved** when every sequent is proved;
- it is **refuted** when one sequent is false in one state (every
  antecedent atom true there, every succedent atom false there): by
  invertibility the Problem is then false in that state (with the fresh
  symbols read as the quantified variables' values).

How a sequent is proved (``Sequent.ways``): with ``C`` the first-order
antecedents and the negated first-order succedents, it holds if ``C`` is
contradictory, or if ``C -> M`` is valid for one modal succedent ``M``,
or ``C -> !M`` for one modal antecedent ``M``. Every other modal atom is
dropped, which is sound for a proof (weakening) and never used for a
refutation: a refutation decides every atom of the sequent in the state
it names (``refutes``).

What it must never do: call a solver, or call a sequent false when one of
its atoms is undecided.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

from ..frontend import ir
from ..frontend.walk import conj, fresh_name, free_symbols, has_modality, substitute

MAX_SEQUENTS = 256          # an <-> chain doubles them; beyond this: unsupported


class TooMany(Exception):
    pass


@dataclass(frozen=True)
class Sequent:
    antecedent: Tuple[ir.Formula, ...]
    succedent: Tuple[ir.Formula, ...]
    # fresh symbol -> the quantified variable it stands for (for reports)
    fresh: Tuple[Tuple[str, str], ...] = ()

    @property
    def context(self) -> ir.Formula:
        """The first-order part: antecedents and negated succedents."""
        fo = [a for a in self.antecedent if not has_modality(a)]
        fo += [ir.Not(s) for s in self.succedent if not has_modality(s)]
        return conj(fo)

    @property
    def modal_antecedent(self) -> Tuple[ir.Formula, ...]:
        return tuple(a for a in self.antecedent if has_modality(a))

    @property
    def modal_succedent(self) -> Tuple[ir.Formula, ...]:
        return tuple(s for s in self.succedent if has_modality(s))

    def ways(self) -> List[Tuple[str, ir.Formula, bool]]:
        """The ways to prove it: (kind, modal atom, positive). ``positive``:
        prove ``context -> atom``; else ``context -> !atom``."""
        return [("succedent", m, True) for m in self.modal_succedent] + \
            [("antecedent", m, False) for m in self.modal_antecedent]


def sequents(problem: ir.Formula, taken=()) -> List[Sequent]:
    """The sequents whose conjunction is equivalent to ``|- problem``."""
    names = set(taken) | free_symbols(problem)
    out: List[Sequent] = []
    todo = [((), (problem,), ())]
    while todo:
        ante, succ, fresh = todo.pop()
        k = next((i for i, f in enumerate(succ) if _opens(f, True)), None)
        if k is not None:
            f, rest = succ[k], succ[:k] + succ[k + 1:]
            for a2, s2, fr in _right(f, names):
                todo.append((ante + a2, rest + s2, fresh + fr))
            continue
        k = next((i for i, f in enumerate(ante) if _opens(f, False)), None)
        if k is not None:
            f, rest = ante[k], ante[:k] + ante[k + 1:]
            for a2, s2, fr in _left(f, names):
                todo.append((rest + a2, succ + s2, fresh + fr))
            continue
        if any(isinstance(f, ir.TrueF) for f in succ) or any(isinstance(f, ir.FalseF)
                                                              for f in ante):
            continue              # closed: nothing to show
        out.append(Sequent(tuple(f for f in ante if not isinstance(f, ir.TrueF)),
                           tuple(f for f in succ if not isinstance(f, ir.FalseF)), fresh))
        if len(out) > MAX_SEQUENTS:
            raise TooMany(f"more than {MAX_SEQUENTS} sequents")
    out.reverse()
    return out


def _opens(f: ir.Formula, right: bool) -> bool:
    """Is ``f`` opened by a rule (rather than an atom)? First-order
    formulas are atoms: the solver decides them whole."""
    if not has_modality(f):
        return False
    if isinstance(f, (ir.And, ir.Or, ir.Imply, ir.Not, ir.Equiv)):
        return True
    return isinstance(f, ir.Forall) if right else isinstance(f, ir.Exists)


def _rename(f, names) -> Tuple[ir.Formula, Tuple[Tuple[str, str], ...]]:
    """The body of a quantifier with its variables as fresh symbols. A
    modality binds by assignment, not by name, so the body is renamed by
    an assignment in front: ``[x := x_1]`` reads x as x_1 everywhere in it
    (``[x:=x1]body`` is equivalent to body with x free replaced by x1)."""
    body, fr = f.body, []
    for x in reversed(f.vars):
        y = fresh_name(x, names)
        names.add(y)
        fr.append((y, x))
        body = assigned(x, ir.Var(y), body)
    return body, tuple(reversed(fr))


def assigned(x: str, v: ir.Term, body: ir.Formula) -> ir.Formula:
    """``body`` with the free x read as ``v`` (a fresh symbol): substituted
    in first-order parts, an assignment ``[x := v]`` in front of each
    modality (which may bind x itself)."""
    if not has_modality(body):
        return substitute(body, {x: v})
    if isinstance(body, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
        return type(body)(assigned(x, v, body.left), assigned(x, v, body.right))
    if isinstance(body, ir.Not):
        return ir.Not(assigned(x, v, body.arg))
    if isinstance(body, (ir.Forall, ir.Exists)) and x in body.vars:
        return body                 # x is bound again here: nothing free to rename
    return ir.Box(ir.Assign(x, v), body)


def _right(f, names):
    """Premises of ``|- f`` as (antecedent, succedent, fresh) additions;
    their conjunction is equivalent to ``f``."""
    if isinstance(f, ir.And):
        return [((), (f.left,), ()), ((), (f.right,), ())]
    if isinstance(f, ir.Or):
        return [((), (f.left, f.right), ())]
    if isinstance(f, ir.Imply):
        return [((f.left,), (f.right,), ())]
    if isinstance(f, ir.Not):
        return [((f.arg,), (), ())]
    if isinstance(f, ir.Equiv):
        return [((f.left,), (f.right,), ()), ((f.right,), (f.left,), ())]
    if isinstance(f, ir.Forall):
        body, fr = _rename(f, names)
        return [((), (body,), fr)]
    raise ValueError(f)


def _left(f, names):
    if isinstance(f, ir.And):
        return [((f.left, f.right), (), ())]
    if isinstance(f, ir.Or):
        return [((f.left,), (), ()), ((f.right,), (), ())]
    if isinstance(f, ir.Imply):
        return [((), (f.left,), ()), ((f.right,), (), ())]
    if isinstance(f, ir.Not):
        return [((), (f.arg,), ())]
    if isinstance(f, ir.Equiv):
        return [((f.left, f.right), (), ()), ((), (f.left, f.right), ())]
    if isinstance(f, ir.Exists):
        body, fr = _rename(f, names)
        return [((body,), (), fr)]
    raise ValueError(f)


# ------------------------------------------------------------ verdicts
def refutes(sequent: Sequent, value: Dict[int, Optional[bool]]) -> bool:
    """Is the sequent false in a state where ``value[i]`` is the truth of
    atom i (antecedent atoms first, then succedent atoms; None:
    undecided)? Only when every atom is decided the wrong way."""
    n = len(sequent.antecedent)
    atoms = len(sequent.antecedent) + len(sequent.succedent)
    if any(value.get(i) is None for i in range(atoms)):
        return False
    return all(value[i] is True for i in range(n)) and \
        all(value[i] is False for i in range(n, atoms))


def proved(all_sequents: List[Sequent], done: Dict[int, bool]) -> bool:
    """The Problem is proved when every sequent is (``done[i]`` True)."""
    return bool(all_sequents) is not None and all(done.get(i) is True
                                                  for i in range(len(all_sequents)))
