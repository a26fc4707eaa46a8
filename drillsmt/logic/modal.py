"""dL's equivalence axioms for modalities of loop-free programs (trusted core).

What it is for. A Problem with modalities under ``| ! <->``, diamonds or
differential symbols ``x'`` is outside what the box rules (``logic.rules``)
execute. Many such modalities are of loop-free programs whose flows have
polynomial solutions; for those dL has *equivalences* that remove the
modality (KeYmaera X's axioms ``[:=]``, ``[?]``, ``[;]``, ``[++]``,
``[:*]``, ``[']`` and their diamond duals):

    [x := e]P  <->  P(e)              <x := e>P  <->  P(e)
    [x := *]P  <->  \\forall x P        <x := *>P  <->  \\exists x P
    [?Q]P      <->  Q -> P             <?Q>P      <->  Q & P
    [a;b]P     <->  [a][b]P            <a;b>P     <->  <a><b>P
    [a++b]P    <->  [a]P & [b]P        <a++b>P    <->  <a>P | <b>P
    [x'=f&Q]P  <->  \\forall t>=0 ((\\forall 0<=s<=t Q(y(s))) -> P(y(t)))
    <x'=f&Q>P  <->  \\exists t>=0 ((\\forall 0<=s<=t Q(y(s))) & P(y(t)))

with ``y`` the flow's polynomial solution (``rules.solve_polynomial``).
Being equivalences, they serve both the proof and the refutation of a
formula: what is left is first order and goes to the solver.

Differential symbols get KeYmaera X's semantics: ``x'`` is a variable of
its own (named ``x'``, which no .kyx identifier can be); a flow
``{x'=f}`` sets it to ``f`` at every instant it runs (duration 0 too), so
in the flow's domain and after it ``x'`` reads ``f``; an assignment
``x := e`` leaves ``x'`` alone; before any flow ``x'`` is unconstrained.
A differential ``(e)'`` of a polynomial term is its total differential
``sum d e/d x * x'`` (the derivation axioms).

What it must never do: apply a rule that is only an implication (loops,
flows without a polynomial solution stay modalities, untouched), call a
solver, or decide a verdict.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Dict, Optional

from ..errors import Unsupported
from ..frontend import ir
from ..frontend.walk import (fresh_name, free_symbols, has_modality, map_formula_terms, map_term,
                             nodes, substitute, term_symbols)
from .lie import lie_derivative
from .poly import Rat
from .rules import TIME, solve_polynomial, substitute_rat, to_ir

PRIME = "'"


def prime(x: str) -> str:
    """The symbol that holds ``x'``."""
    return x + PRIME


def is_prime(name: str) -> bool:
    return name.endswith(PRIME)


def _differential(t: ir.Term) -> ir.Term:
    if isinstance(t, ir.Var):
        return ir.Var(prime(t.name))
    if any(isinstance(n, ir.BinOp) and n.op == "/" for n in nodes(t)) or \
            any(isinstance(n, (ir.FuncApp, ir.Old, ir.Differential)) for n in nodes(t)):
        raise Unsupported("a differential (e)' of a term with a division, function or "
                          "nested differential")
    xs = sorted(term_symbols(t))
    return lie_derivative(t, {x: ir.Var(prime(x)) for x in xs})


def with_prime_symbols(f):
    """``f`` with every ``x'`` a symbol ``x'`` and every ``(e)'`` its total
    differential (in formulas, tests, assignments and domains)."""
    def term(t):
        return map_term(t, lambda n: _differential(n.arg) if isinstance(n, ir.Differential)
                        else None)

    def form(g):
        if isinstance(g, (ir.Box, ir.Diamond)):
            return type(g)(program(g.program), form(g.body), g.pos)
        if isinstance(g, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
            return type(g)(form(g.left), form(g.right), g.pos)
        if isinstance(g, ir.Not):
            return ir.Not(form(g.arg), g.pos)
        if isinstance(g, (ir.Forall, ir.Exists)):
            return type(g)(g.vars, form(g.body), g.pos)
        return map_formula_terms(g, term)

    def program(a):
        if isinstance(a, ir.Assign):
            return _replace(a, term=term(a.term))
        if isinstance(a, ir.Test):
            return _replace(a, cond=form(a.cond))
        if isinstance(a, (ir.Seq,)):
            return _replace(a, first=program(a.first), second=program(a.second))
        if isinstance(a, ir.Choice):
            return _replace(a, left=program(a.left), right=program(a.right))
        # annotations keep their x' as written: the rules give an ODE cut's
        # x' its meaning themselves and refuse it in a loop invariant
        if isinstance(a, ir.Loop):
            return _replace(a, body=program(a.body))
        if isinstance(a, ir.ODE):
            return _replace(a, eqs=tuple((x, term(r)) for x, r in a.eqs),
                            domain=None if a.domain is None else form(a.domain))
        return a
    return form(f)


def _replace(node, **kw):
    from dataclasses import replace
    return replace(node, **kw)


def outside_annotations(node):
    """Every node of ``node`` except those inside ``@invariant`` annotations."""
    todo = [node]
    while todo:
        n = todo.pop()
        yield n
        if isinstance(n, ir.Loop):
            todo.append(n.body)
        elif isinstance(n, ir.ODE):
            todo += [r for _, r in n.eqs] + ([n.domain] if n.domain is not None else [])
        else:
            from ..frontend.walk import children
            todo += list(children(n))


def prime_symbols(node) -> set:
    """The x' a formula or program reads outside its annotations (as
    symbols ``x'`` or still as differentials)."""
    out = set()
    for n in outside_annotations(node):
        if isinstance(n, ir.Var) and is_prime(n.name):
            out.add(n.name)
        elif isinstance(n, ir.Differential):
            out.add(prime(n.arg.name) if isinstance(n.arg, ir.Var) else "(e)'")
    return out


class Reducer:
    """Removes the modalities that the equivalences above remove; leaves
    the others (a loop, a flow without polynomial solution) as they are.
    ``taken``: names in use, so that the durations it binds are fresh."""

    def __init__(self, taken):
        self.taken = set(taken)

    def fresh(self, base: str) -> str:
        n = fresh_name(base, self.taken)
        self.taken.add(n)
        return n

    def formula(self, f: ir.Formula) -> ir.Formula:
        if not has_modality(f):
            return f
        if isinstance(f, (ir.And, ir.Or, ir.Imply, ir.Equiv)):
            return type(f)(self.formula(f.left), self.formula(f.right))
        if isinstance(f, ir.Not):
            return ir.Not(self.formula(f.arg))
        if isinstance(f, (ir.Forall, ir.Exists)):
            return type(f)(f.vars, self.formula(f.body))
        if isinstance(f, (ir.Box, ir.Diamond)):
            body = self.formula(f.body)
            out = self.modality(isinstance(f, ir.Box), f.program, body)
            return out if out is not None else type(f)(f.program, body)
        return f

    def modality(self, box: bool, a: ir.Program, post: ir.Formula) -> Optional[ir.Formula]:
        """``[a]post`` (``box``) or ``<a>post`` as a formula without that
        modality, or None where no equivalence applies."""
        if has_modality(post):
            return None            # substitution into a modality is not defined here
        if isinstance(a, ir.Assign):
            if is_prime(a.var):
                return None
            return substitute(post, {a.var: a.term})
        if isinstance(a, ir.AssignAny):
            return (ir.Forall if box else ir.Exists)((a.var,), post)
        if isinstance(a, ir.Test):
            if has_modality(a.cond):
                return None
            return ir.Imply(a.cond, post) if box else ir.And(a.cond, post)
        if isinstance(a, ir.Seq):
            inner = self.modality(box, a.second, post)
            return None if inner is None else self.modality(box, a.first, inner)
        if isinstance(a, ir.Choice):
            left = self.modality(box, a.left, post)
            right = None if left is None else self.modality(box, a.right, post)
            if right is None:
                return None
            return ir.And(left, right) if box else ir.Or(left, right)
        if isinstance(a, ir.ODE):
            return self.flow(box, a, post)
        return None                 # loops, program constants, games: no equivalence

    def flow(self, box: bool, a: ir.ODE, post: ir.Formula) -> Optional[ir.Formula]:
        if any(isinstance(n, (ir.FuncApp, ir.Old))
               or (isinstance(n, ir.BinOp) and n.op in ("/", "^") and not _integer_power(n))
               for _, rhs in a.eqs for n in nodes(rhs)):
            return None             # the solution's definedness would need side conditions
        field = {x: rhs for x, rhs in a.eqs}
        if any(is_prime(x) for x in field) or any(prime_symbols(r) for r in field.values()):
            return None
        sol = solve_polynomial(field, {x: ir.Var(x) for x in field}, {x: x for x in field})
        if sol is None:
            return None
        t, s = self.fresh("t"), self.fresh("s")

        def at(time: str) -> Dict[str, ir.Term]:
            vals = {x: to_ir(substitute_rat(e, {TIME: Rat.var(time)})) for x, e in sol.items()}
            # x' along the flow is the right-hand side at the current state
            vals.update({prime(x): substitute(rhs, vals) for x, rhs in field.items()})
            return vals
        zero = ir.Number(Fraction(0))
        dom = a.domain if a.domain is not None else ir.TrueF()
        if has_modality(dom):
            return None
        along = ir.Forall((s,), ir.Imply(ir.And(ir.Cmp("<=", zero, ir.Var(s)),
                                                ir.Cmp("<=", ir.Var(s), ir.Var(t))),
                                         substitute(dom, at(s))))
        end = substitute(post, at(t))
        nonneg = ir.Cmp(">=", ir.Var(t), zero)
        if box:
            return ir.Forall((t,), ir.Imply(ir.And(nonneg, along), end))
        return ir.Exists((t,), ir.And(nonneg, ir.And(along, end)))


def _integer_power(n) -> bool:
    from ..frontend.walk import constant_value
    if not (isinstance(n, ir.BinOp) and n.op == "^"):
        return False
    e = constant_value(n.right)
    return e is not None and e.denominator == 1 and e >= 0


def reduce(f: ir.Formula, taken=()) -> ir.Formula:
    """``f`` with every modality the equivalences remove removed (an
    equivalent formula); ``f`` must already have its primes as symbols
    (``with_prime_symbols``)."""
    return Reducer(set(taken) | free_symbols(f)).formula(f)
