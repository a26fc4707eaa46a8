"""Candidate loop invariants (untrusted: each gets init, step and use
obligations from the rules, see ``drillsmt.synthesis``).

A pool of conjuncts from the precondition, the postcondition, the
domains of the loop's ODEs and the Tactic's ``loop(...)`` hints; the
candidates are combinations of them, strongest first: the rules try them
in order and take the first whose obligations all hold.
"""

from __future__ import annotations

from typing import List, Optional

from ..frontend import ir
from ..frontend.walk import bound_vars, conj, conjuncts, free_symbols, nodes, substitute


def _atom_key(f):
    """``f`` up to the way a comparison is written (``0 <= x``, ``x >= 0``)."""
    from ..frontend import printer
    if isinstance(f, ir.Cmp) and f.op in ("<=", "<", ">=", ">", "="):
        try:
            import sympy
            from ..logic.lie import to_sympy
            d = sympy.expand(to_sympy(f.left) - to_sympy(f.right))
        except Exception:
            return printer.formula(f)
        if f.op in (">=", ">"):
            return ({">=": "<=", ">": "<"}[f.op], -d)
        if f.op == "=":
            return ("=", min(d, -d, key=sympy.default_sort_key))
        return (f.op, d)
    return printer.formula(f)


def _key(f):
    return frozenset(_atom_key(c) for c in conjuncts(f))


def _dedup(fs, skip=()):
    """``fs`` without repeats up to the order of conjuncts and the way
    their comparisons are written (and without those of ``skip``)."""
    seen, out = {_key(f) for f in skip}, []
    for f in fs:
        k = _atom_key(f) if not isinstance(f, ir.And) else _key(f)
        if k not in seen:
            seen.add(k)
            out.append(f)
    return out


def propose(loop: ir.Loop, post: Optional[ir.Formula], assumptions, hints,
            stage: int = 1) -> List[ir.Formula]:
    """The candidates, strongest first, by ``stage`` (each candidate costs
    the body's obligations in every Houdini round it is offered in, so the
    specific ones are offered in few rounds): 0, only the levels of
    conserved quantities; 1, the written, hinted, specific (conserved
    quantities, inward boundaries, the precondition without its initial
    values) and generic combinations; 2 and on, all but the specific ones."""
    changed = bound_vars(loop.body)
    pre = [c for a in assumptions for c in conjuncts(a)]
    posts = conjuncts(post) if post is not None else []
    doms = []
    for n in nodes(loop.body):
        if isinstance(n, ir.ODE) and n.domain is not None:
            for c in conjuncts(n.domain):
                # a domain fact about the state that every run keeps at its end
                if isinstance(c, ir.Cmp) and c.op in (">=", "<=", ">", "<") and \
                        free_symbols(c) & changed:
                    doms.append(c)
    out = []
    written = [c for j in loop.invariants for c in conjuncts(j)]
    if written:
        # strengthen what is written (the written invariant alone is tried first)
        out.append(conj(_dedup(written + posts + [c for c in pre if free_symbols(c) & changed])))
        out.append(conj(_dedup(written + posts + doms +
                               [c for c in pre if free_symbols(c) & changed])))
    for h in hints:
        out.append(h)
        out.append(conj(_dedup(conjuncts(h) + posts)))
    # state facts of the precondition (the constants' facts are kept by
    # the rules anyway: they are facts about symbols the loop never binds)
    state_pre = [c for c in pre if free_symbols(c) & changed]
    combos = [posts + state_pre, posts + doms, posts + state_pre + doms, pre + posts + doms,
              state_pre + doms]
    # the precondition's state facts without its equalities on the loop's
    # variables (an initial value, ``em = emOff``, that the body reassigns)
    loose = [c for c in state_pre
             if not (isinstance(c, ir.Cmp) and c.op == "=" and free_symbols(c) & changed)]
    loose_cands = []
    if loose and len(loose) < len(state_pre):
        loose_cands = [conj(_dedup(posts + loose)), conj(_dedup(loose))]
    # conserved quantities and inward boundaries before the generic
    # combinations: each candidate costs its obligations, and these are
    # the specific ones
    try:
        pinned, bounds, late = _conserved(loop, pre, posts, doms, changed)
    except Exception:       # a proposer bug loses these proposals, nothing else
        pinned, bounds, late = [], [], []
    specific = pinned + bounds + late + loose_cands
    # (only where no invariant is written: a written one is strengthened by
    # the generic combinations, and every candidate adds the body's
    # obligations to each round)
    if stage == 0:
        out, combos = ([] if written else pinned + late), []
    elif stage == 1 and not written:
        out += specific
    for c in combos:
        c = _dedup(conjuncts(c)) if isinstance(c, ir.Formula) else _dedup(c)
        if c:
            out.append(conj(c))
    # without a written invariant the rules try the postcondition and the
    # precondition themselves
    skip = [] if written else [f for f in (post, conj(pre) if pre else None) if f is not None]
    return [conj(_dedup(conjuncts(j))) for j in _dedup(out, skip=skip)]


MAX_INTEGRALS = 2


def _odes(loop: ir.Loop) -> list:
    return [n for n in nodes(loop.body) if isinstance(n, ir.ODE)]


def _start_values(pre, changed) -> dict:
    """x -> its value at the start, where the precondition pins a loop
    variable to a term free of the loop's variables (``x = H``, ``v = 0``)."""
    out = {}
    for c in pre:
        if not (isinstance(c, ir.Cmp) and c.op == "="):
            continue
        for a, b in ((c.left, c.right), (c.right, c.left)):
            if isinstance(a, ir.Var) and a.name in changed and a.name not in out \
                    and not (free_symbols(b) & changed):
                out[a.name] = b
                break
    return out


def _conserved(loop, pre, posts, doms, changed) -> tuple:
    """Invariants from the conserved quantities of the loop's ODEs: a
    polynomial first integral E of every ODE of the body (``2*g*x + v^2``
    for ``x' = v, v' = -g``), at most its value E0 at the start, where the
    precondition pins the state (the jumps may only lower it: the bouncing
    ball's ``v := -c*v``), or equal to it; with the postcondition and the
    domains. And the boundaries of the postcondition and domain atoms
    crossed inwards only (``x = 5 -> v <= 0`` for ``x <= 5``, ``x' = v``).
    Returns (the levels where the precondition pins the state, the inward
    boundaries, the levels at the precondition's bounds)."""
    import sympy
    from ..logic.lie import NotDifferentiable, from_sympy, to_sympy
    from . import odecuts
    odes = _odes(loop)
    if not odes:
        return [], [], []
    out: List[ir.Formula] = []
    fields = []
    for a in odes:
        ev = frozenset(x for x, _ in a.eqs)
        try:
            fields.append({x: sympy.expand(to_sympy(rhs, ev)) for x, rhs in a.eqs})
        except NotDifferentiable:
            return [], [], []
    clock = "t#loop"
    # the integrals of the field, then (where there are none) of the field
    # without one of its constants (the aerodynamic ball's drag r: then
    # 2*g*x + v^2 only decreases, and only ``E <= E0`` is proposed)
    found = [(c, True) for c in odecuts._polynomial_integrals(fields[0], clock,
                                                               frozenset(fields[0]))]
    if not found:
        consts = sorted({s.name for f in fields[0].values() for s in f.free_symbols}
                        - set(fields[0]))
        for k in consts[:3]:
            zeroed = {x: sympy.expand(f.subs(sympy.Symbol(k, real=True), 0))
                      for x, f in fields[0].items()}
            if all(f == 0 for f in zeroed.values()):
                continue
            found += [(c, False) for c in odecuts._polynomial_integrals(
                zeroed, clock, frozenset(fields[0]))]
    start = _start_values(pre, changed)
    levels = []
    for c, exact in found[:MAX_INTEGRALS]:
        if not isinstance(c, ir.Cmp):
            continue
        e = c.left          # E = old(E): E in the variables' own names
        try:
            se = sympy.expand(to_sympy(e, frozenset(fields[0])))
        except NotDifferentiable:
            continue
        # conserved by every ODE of the body (else only an upper bound)
        exact = exact and not any(
            sympy.expand(sum(sympy.diff(se, sympy.Symbol(x, real=True)) * f
                             for x, f in fld.items())) != 0 for fld in fields[1:])
        for at in _starts(free_symbols(e) & changed, start, pre, changed):
            e0 = substitute(e, at)
            try:        # tidied: 0^2/2/g + H is H
                e0 = from_sympy(sympy.simplify(to_sympy(e0, frozenset())))
            except NotDifferentiable:
                pass
            levels.append((e, e0, exact and all(x in start for x in at)))
    # the domain facts every ODE of the body keeps (a choice of ODEs: only
    # those they share)
    doms = [d for d in doms if all(a.domain is not None and d in conjuncts(a.domain)
                                   for a in odes)]
    bounds = _inward(fields[0], posts + doms, changed)
    # where the precondition pins the state, the integral's levels first;
    # then the inward boundaries; then the levels at the precondition's bounds
    late, inward = [], []
    for e, e0, pinned in levels:
        for op in ("<=", "=") if pinned else ("<=",):
            j = ir.Cmp(op, e, e0)
            (out if pinned else late).append(conj(_dedup([j] + posts + doms)))
            (out if pinned else late).append(conj(_dedup([j] + doms)))
    if bounds:
        inward.append(conj(_dedup(posts + doms + bounds)))
        inward.append(conj(_dedup(posts + bounds)))
        if 1 < len(bounds) <= 3:
            # Houdini without a solver: each boundary alone as well
            inward += [conj(_dedup(posts + [b])) for b in bounds]
    return out, inward, late


def _starts(xs, start, pre, changed) -> list:
    """Substitutions of start values for the variables ``xs``: the pinned
    ones, and for each of the others a bound the precondition gives it
    (``x <= H``: E at most its value at the highest start), at most four."""
    out = [{x: start[x] for x in xs if x in start}]
    for x in sorted(xs - set(start)):
        bounds = []
        for c in pre:
            if isinstance(c, ir.Cmp) and c.op in ("<=", ">=", "<", ">"):
                for a, b in ((c.left, c.right), (c.right, c.left)):
                    if isinstance(a, ir.Var) and a.name == x and not (free_symbols(b) & changed):
                        bounds.append(b)
        out = [dict(s, **{x: b}) for s in out for b in bounds][:4]
    return out


def _inward(field_, atoms, changed) -> List[ir.Formula]:
    """``p = q -> (p - q)' <= 0`` for an atom ``p <= q`` of evolving
    variables (the flow leaves its boundary inwards only), ``>= 0`` for
    ``p >= q``: the Lie derivative along ``field_``."""
    import sympy
    from ..logic.lie import NotDifferentiable, to_sympy, from_sympy
    out, seen = [], set()
    ev = frozenset(field_)
    for a in atoms:
        if not (isinstance(a, ir.Cmp) and a.op in ("<=", ">=", "<", ">")
                and free_symbols(a) & ev):
            continue
        try:
            d = sympy.expand(to_sympy(a.left, ev) - to_sympy(a.right, ev))
        except NotDifferentiable:
            continue
        lie = sympy.expand(sum(sympy.diff(d, sympy.Symbol(x, real=True)) * f
                               for x, f in field_.items()))
        if lie == 0 or lie.is_number:
            continue
        try:
            t = from_sympy(lie)
        except NotDifferentiable:
            continue
        op = "<=" if a.op in ("<=", "<") else ">="
        key = (d if op == "<=" else -d)     # 0 <= x and x >= 0: one boundary
        if key in seen:
            continue
        seen.add(key)
        out.append(ir.Imply(ir.Cmp("=", a.left, a.right), ir.Cmp(op, t, ZERO)))
    return out


ZERO = ir.Number(__import__("fractions").Fraction(0))
