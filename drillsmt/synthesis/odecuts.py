"""Candidate differential cuts for one ODE (untrusted: each is proved or
dropped by the rules' dI/dbx, see ``drillsmt.synthesis``).

Proposers, in the order the cuts go into the chain (a cut is proved with
the cuts before it, so simpler facts come first):

- time: ``g >= old(g)`` for the ODE's clock ``g' = 1`` (a clock ghost when
  the ODE has none);
- linear first integrals: every combination ``L = sum l_i*x_i`` of the
  evolving variables whose Lie derivative ``D`` is free of them (sympy's
  nullspace over the constants) gives ``L = old(L) + D*(g - old(g))``,
  ``L = old(L)`` when D = 0 (``h' = k`` is the one-variable case);
- bound cuts along the ODE (the drill proofs' shape): a derivative bounded
  by dropping or bounding its terms with known signs (``w' = (-c*w + u -
  f)/Jr`` and ``w >= 0``, ``c, Jr > 0``: ``w' <= (u - f)/Jr``) gives a bound
  polynomial in ``tau = g - old(g)``; bounds then integrate through
  triangular chains (``pos' = a1*wob + a2*w``); a rate whose sign the facts
  leave open is split into the implications ``k >= 0 -> ...`` and ``k < 0 ->
  ...`` (the weaker, monotone bound), whose antecedent the ODE does not
  change;
- event surfaces: a domain atom ``p >= q`` also gives ``p = q`` and ``p <= q``;
- targets: the conjuncts the program must keep after the ODE (loop
  invariants, postcondition, precondition), also guarded ``A -> J`` by the
  tests' cases ``A`` that the ODE does not change (the coasting cut).

Everything here only builds formulas; nothing here is believed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Dict, List, Optional, Tuple

import sympy

from ..frontend import ir, printer
from ..frontend.walk import conjuncts, free_symbols, map_formula_terms, map_term, substitute
from ..logic.lie import NotDifferentiable, from_sympy, to_sympy
from . import horizon

OLD = "old#"        # the rules' placeholder prefix for old(x) (never a .kyx name)
TAU = sympy.Symbol("tau#", real=True)
ZERO = ir.Number(Fraction(0))

POS, NONNEG, NEG, NONPOS = "+", "0+", "-", "0-"
TIERS = 4           # candidate tiers (see ``propose``)


@dataclass
class Context:
    """What the proposers know about one ODE, read off the model statically."""
    signs: Dict[str, str] = field(default_factory=dict)   # constant symbol -> sign
    targets: List[ir.Formula] = field(default_factory=list)
    guards: List[ir.Formula] = field(default_factory=list)
    hints: List[ir.Formula] = field(default_factory=list)  # from the Tactic text
    # the precondition and postcondition when the Problem is ``pre -> [ode] post``
    # (for barrier certificates), else None
    barrier: Optional[tuple] = None
    # filled by ``propose``: candidate (as .kyx text) -> the technique that proposed it
    tags: Dict[str, str] = field(default_factory=dict)
    # the precondition's equations between constants (b -> 2*s): the field
    # is read with them put in (``Synthesizer``'s ``_Facts``)
    equal: Dict[str, ir.Term] = field(default_factory=dict)
    # filled by ``propose``: more candidates by tier, computed when first called
    # (``Synthesizer.escalate`` calls it when the rounds reach tier 1)
    deferred: Optional[object] = None


# ------------------------------------------------------------------ signs
def sign_of(e, signs: Dict[str, str]) -> Optional[str]:
    """A sound, cheap sign of a sympy expression from the signs of its
    symbols: POS (> 0), NONNEG, NEG, NONPOS, or None (unknown)."""
    if e.is_Number:
        return POS if e > 0 else NEG if e < 0 else NONNEG
    if e.is_Symbol:
        return signs.get(e.name)
    if e.is_Mul:
        neg, strict, out = False, True, None
        for f in e.args:
            s = sign_of(f, signs)
            if s is None:
                return None
            if s in (NEG, NONPOS):
                neg = not neg
            if s in (NONNEG, NONPOS):
                strict = False
        if strict:
            return NEG if neg else POS
        return NONPOS if neg else NONNEG
    if e.is_Pow and e.exp.is_Integer:
        s = sign_of(e.base, signs)
        if int(e.exp) % 2 == 0:
            return POS if s in (POS, NEG) else NONNEG
        if s is None:
            return None
        if int(e.exp) < 0 and s not in (POS, NEG):
            return None
        return s
    if e.is_Add:
        ss = [sign_of(a, signs) for a in e.args]
        if all(s in (POS, NONNEG) for s in ss):
            return POS if POS in ss else NONNEG
        if all(s in (NEG, NONPOS) for s in ss):
            return NEG if NEG in ss else NONPOS
    return None


def signs_from(facts, symbols: frozenset) -> Dict[str, str]:
    """Signs of symbols stated by atoms ``x > 0``, ``x >= 0``, ``0 < x``, ...
    among ``facts`` (conjunctions are opened), for the symbols given."""
    out: Dict[str, str] = {}
    for f in facts:
        for a in conjuncts(f):
            if not isinstance(a, ir.Cmp):
                continue
            op, l, r = a.op, a.left, a.right
            if _is_zero(l) and isinstance(r, ir.Var):
                op, l, r = {">": "<", ">=": "<=", "<": ">", "<=": ">="}.get(op, op), r, l
            if not (isinstance(l, ir.Var) and _is_zero(r) and l.name in symbols):
                continue
            s = {">": POS, ">=": NONNEG, "<": NEG, "<=": NONPOS}.get(op)
            if s is not None and (l.name not in out or s in (POS, NEG)):
                out[l.name] = s
    return out


def _is_zero(t) -> bool:
    return isinstance(t, ir.Number) and t.value == 0


# ------------------------------------------------------- IR <-> sympy
def _old(x: str) -> sympy.Symbol:
    return sympy.Symbol(OLD + x, real=True)


_ONE = ir.Number(Fraction(1))


def _negated(t):
    """t without its leading factor -1 (``(-1)*a*b`` -> ``a*b``), or None."""
    if isinstance(t, ir.Number) and t.value == -1:
        return _ONE
    if isinstance(t, ir.BinOp) and t.op in ("*", "/"):
        n = _negated(t.left)
        if n is None:
            return None
        if t.op == "*" and n is _ONE:
            return t.right
        return ir.BinOp(t.op, n, t.right)
    return None


def _tidy(t: ir.Term) -> ir.Term:
    """``a + (-1)*b`` as ``a - b``, ``(-1)*b`` as ``-b``: for people reading
    the proposal (the meaning is the same)."""
    if isinstance(t, ir.BinOp):
        left, right = _tidy(t.left), _tidy(t.right)
        if t.op == "+":
            n = _negated(right)
            if n is not None:
                return ir.BinOp("-", left, n)
        return ir.BinOp(t.op, left, right)
    if isinstance(t, ir.Neg):
        return ir.Neg(_tidy(t.arg))
    return t


def to_ir(e, clock: str) -> ir.Term:
    """A sympy expression back to IR: old#x to old(x), tau to g - old(g)."""
    tau = ir.BinOp("-", ir.Var(clock), ir.Old(ir.Var(clock)))
    t = from_sympy(sympy.expand(e) if e.is_polynomial() else e)

    def leaf(n):
        if isinstance(n, ir.Var):
            if n.name == TAU.name:
                return tau
            if n.name.startswith(OLD):
                return ir.Old(ir.Var(n.name[len(OLD):]))
        return None
    return _tidy(map_term(t, leaf))


# --------------------------------------------------------------- proposers
def propose(ode: ir.ODE, clock: str, ctx: Context) -> List[List[ir.Formula]]:
    """The candidate cuts for ``ode`` in chain order, in tiers tried one
    after the other, each adding to the ones before (``clock``: the name of
    its clock, existing or ghost): time and first integrals; bounds; event
    surfaces and targets; guarded targets."""
    xs = [x for x, _ in ode.eqs]
    ev = frozenset(xs) | {clock}
    try:
        field_ = {x: sympy.expand(to_sympy(substitute(rhs, ctx.equal) if ctx.equal else rhs, ev))
                  for x, rhs in ode.eqs}
    except NotDifferentiable:
        return [[] for _ in range(TIERS)]
    field_.setdefault(clock, sympy.Integer(1))
    signs = dict(ctx.signs)
    dom = conjuncts(ode.domain) if ode.domain is not None else []
    # domain atoms about evolving variables give static bounds
    static_lo, static_hi = _static_bounds(dom, ev)
    # the start is in the domain: its static bounds hold for the old values
    for x, v in static_lo.items():
        if v == 0:
            signs.setdefault(OLD + x, NONNEG)
    for x, v in static_hi.items():
        if v == 0:
            signs.setdefault(OLD + x, NONPOS)
    g = ir.Var(clock)

    def tag(fs, how):
        for f in fs:
            ctx.tags.setdefault(printer.formula(f), how)
        return fs
    tiers: List[List[ir.Formula]] = [[ir.Cmp(">=", g, ir.Old(g))], [], [], []]
    tiers[0] += [f for f in ctx.hints if free_symbols(f) & ev]
    tiers[0] += _first_integrals(field_, clock, ev)
    tiers[0] += _polynomial_integrals(field_, clock, ev)
    tag(tiers[0], "first integrals or hinted cuts")
    tiers[0] += tag(_darboux_cuts(field_, clock, ev, dom + list(ctx.targets) + list(ctx.hints),
                                  _subterm_polys(ode, ev)),
                    "Darboux polynomials")
    tiers[0] += tag(_line_cuts(field_, clock, ev), "invariant lines")
    tiers[1] += tag(_bounds(field_, clock, ev, signs, static_lo, static_hi),
                    "bound cuts in time")
    if ctx.barrier is not None and clock in xs:
        # the clock's horizon and the precondition's intervals: one box cut
        tiers[1] += tag(horizon.cuts(ode, clock, ctx.barrier[0]),
                        "interval boxes over the time horizon")
    if ctx.barrier is not None:
        # a product of independent systems (no equation reads another
        # block's variables): each block with the precondition's and
        # postcondition's conjuncts about it alone, then the whole
        parts = _blocks(field_, clock, ctx.barrier, ode.domain)
        jobs = []
        for k, (sub_field, sub_problem, sub_domain) in enumerate(parts):
            # the levels of first integrals with the first tier (dI proves them
            # at once, and they spare the hard dW of ``E = old(E)``), the others later
            levels = _level_cuts(sub_field, clock, ev, sub_problem, sub_domain)
            tiers[0] += tag([c for c, integral in levels if integral],
                            "level sets of first integrals")
            tiers[1] += tag([c for c, integral in levels if not integral],
                            "level sets of Lyapunov-like shapes")
            # the fitted certificates cost a second or two of numerics: only
            # computed when the Houdini rounds reach their tier (``deferred``)
            jobs.append((sub_field, sub_problem, sub_domain, k > 0 or len(parts) == 1))
    tiers[2] += _surfaces(dom, ev)
    tiers[2] += [j for j in ctx.targets if free_symbols(j) & ev]
    for a in ctx.guards:
        for j in ctx.targets:
            if free_symbols(j) & ev:
                tiers[3].append(ir.Imply(a, j))
    def sampled(t, head=0):
        if ctx.barrier is None:
            return t
        # drop what a simulated run from the precondition breaks (never the clock's cut)
        from .sampling import keep
        ghost = clock not in xs
        rest = t[head:]
        try:
            ok = keep(rest, field_, clock, ghost, ctx.barrier[0], ode.domain,
                      lambda e: to_sympy(e, ev | {OLD + x for x in ev}))
        except Exception:       # the filter is optional
            ok = [True] * len(rest)
        return t[:head] + [f for f, o in zip(rest, ok) if o]
    tiers = [sampled(t, 1 if k == 0 else 0) for k, t in enumerate(tiers)]
    out, seen = [], set()

    def fresh(t):
        t = [f for f in _dedup(t) if printer.formula(f) not in seen]
        seen.update(printer.formula(f) for f in t)
        return t
    for t in tiers:
        out.append(fresh(t))
    if ctx.barrier is not None and jobs:
        def deferred() -> Dict[int, List[ir.Formula]]:
            """The fitted barrier certificates by tier: those fitted on their
            zero set in tier 1; those fitted on a box after them (in tier 2
            where there are zero-set ones: of higher degree, they often time
            out in the solver)."""
            more: Dict[int, List[ir.Formula]] = {1: [], 2: []}
            for sub_field, sub_problem, sub_domain, on_zeros in jobs:
                zs = _zeroset_cuts(sub_field, clock, ev, sub_problem, sub_domain) \
                    if on_zeros else []
                more[1] += tag(zs, "barrier certificates on their zero set (LP)")
                more[2 if zs else 1] += tag(_barriers(sub_field, clock, ev, sub_problem,
                                                      sub_domain),
                                            "barrier certificates (LP)")
            return {k: fresh(sampled(t)) for k, t in more.items()}
        ctx.deferred = deferred
    return out


def _dedup(fs):
    seen, out = set(), []
    for f in fs:
        k = repr(_strip_pos(f))
        if k not in seen:
            seen.add(k)
            out.append(f)
    return out


def _strip_pos(f):
    return printer.formula(f)


def _static_bounds(dom, ev):
    lo, hi = {}, {}
    for a in dom:
        if not isinstance(a, ir.Cmp) or a.op not in (">=", ">", "<=", "<"):
            continue
        for l, r, op in ((a.left, a.right, a.op),
                         (a.right, a.left, {">=": "<=", ">": "<", "<=": ">=", "<": ">"}[a.op])):
            if isinstance(l, ir.Var) and l.name in ev and not (free_symbols(r) & ev):
                try:
                    v = to_sympy(r)
                except NotDifferentiable:
                    continue
                (lo if op in (">=", ">") else hi).setdefault(l.name, v)
    return lo, hi


MAX_LINEAR = 16         # evolving variables of a linear first integral's template


def _first_integrals(field_, clock, ev) -> List[ir.Formula]:
    """Linear combinations of the evolving variables (the clock aside)
    whose derivative is free of them."""
    xs = sorted(x for x in field_ if x != clock)
    if not xs or len(xs) > MAX_LINEAR:
        return []
    syms = [sympy.Symbol(x, real=True) for x in xs]
    evs = [sympy.Symbol(x, real=True) for x in sorted(ev)]
    lam = sympy.symbols(f"lam#0:{len(xs)}")
    total = sum(l * field_[x] for l, x in zip(lam, xs))
    poly = sympy.Poly(sympy.expand(total), *evs) if total != 0 else None
    if poly is None:
        return []
    eqs = [c for m, c in poly.terms() if any(m)]
    if not eqs:
        rows = sympy.zeros(0, len(xs))
    else:
        rows = sympy.Matrix([[sympy.diff(e, l) for l in lam] for e in eqs])
    basis = nullspace(rows) if rows.rows else \
        [sympy.Matrix([1 if i == k else 0 for i in range(len(xs))]) for k in range(len(xs))]
    out = []
    for v in basis[:6]:
        piv = next((c for c in v if c != 0), None)
        if piv is None:
            continue
        v = [sympy.cancel(c / piv) for c in v]
        comb = sum(c * s for c, s in zip(v, syms))
        old = sum(c * _old(x) for c, x in zip(v, xs))
        d = sympy.cancel(sum(c * field_[x] for c, x in zip(v, xs)))
        if d.free_symbols & set(evs):
            continue
        rhs = old if d == 0 else old + d * TAU
        try:
            out.append(ir.Cmp("=", to_ir(comb, clock), to_ir(rhs, clock)))
        except NotDifferentiable:
            continue
    return out


MAX_PARAMETERS = 4      # symbolic constants in a linear system solved exactly
MAX_SYMBOLIC = 48       # unknowns x constants of a system solved over a function field


def nullspace(rows: "sympy.Matrix") -> list:
    """A basis of the nullspace of ``rows`` (sympy's DomainMatrix over the
    rationals or a rational function field of the constants: exact, and
    without the expression swell of ``Matrix.nullspace``); [] when the
    system has too many symbolic constants or cannot be solved exactly."""
    from sympy.polys.matrices import DomainMatrix
    params = sorted(set().union(*(e.free_symbols for e in rows)) if rows else set(),
                    key=str)
    if len(params) > MAX_PARAMETERS:
        return []
    try:
        if params:
            # the rank at a point of the constants is at most the generic
            # rank: no nullspace there, none at all (exact, over QQ, fast)
            at = {p: sympy.Rational(7 + 3 * i, 5 + 2 * i) for i, p in enumerate(params)}
            probe = DomainMatrix.from_Matrix(rows.subs(at)).to_field()
            if probe.nullspace().shape[0] == 0:
                return []
            if rows.cols * len(params) > MAX_SYMBOLIC:
                return []       # exact elimination over a function field swells
        ns = DomainMatrix.from_Matrix(rows).to_field().nullspace().to_Matrix()
    except Exception:       # a coefficient outside a polynomial domain
        return []
    return [ns.row(i).T for i in range(ns.rows)]


MAX_DEGREE = 3          # polynomial first integrals: template degree
MAX_MONOMIALS = 35      # ... and template size (degree 3 in 4 variables)


def _polynomial_integrals(field_, clock, ev) -> List[ir.Formula]:
    """Polynomial first integrals of degree 2..MAX_DEGREE: a template
    ``sum c_m*m`` over the monomials of the evolving variables (the clock
    aside) whose Lie derivative vanishes identically is a linear system in
    the c_m (coefficients: the constants); its nullspace (sympy) gives the
    integrals p, proposed as ``p = old(p)``. Only for polynomial fields."""
    xs = sorted(x for x in field_ if x != clock)
    syms = [sympy.Symbol(x, real=True) for x in xs]
    if not xs or any(not field_[x].is_polynomial(*syms) for x in xs):
        return []
    if any(sympy.Symbol(clock, real=True) in field_[x].free_symbols for x in xs):
        return []
    out, seen = [], set()
    for deg in range(2, MAX_DEGREE + 1):
        monos = sorted(sympy.itermonomials(syms, deg), key=sympy.default_sort_key)
        monos = [m for m in monos if m != 1]
        if len(monos) > MAX_MONOMIALS:
            break
        cs = sympy.symbols(f"c#0:{len(monos)}")
        p = sum(c * m for c, m in zip(cs, monos))
        lie = sympy.expand(sum(sympy.diff(p, s) * field_[x] for s, x in zip(syms, xs)))
        if lie == 0:
            continue
        eqs = sympy.Poly(lie, *syms).coeffs()
        rows = sympy.Matrix([[sympy.diff(e, c) for c in cs] for e in eqs])
        basis = nullspace(rows)
        for v in basis[:4]:
            piv = next((c for c in reversed(list(v)) if c != 0), None)
            if piv is None:
                continue
            q = sympy.expand(sum(sympy.cancel(c / piv) * m for c, m in zip(v, monos)))
            if sympy.Poly(q, *syms).total_degree() < 2 or q in seen:
                continue
            seen.add(q)
            old = q.subs({s: _old(x) for s, x in zip(syms, xs)}, simultaneous=True)
            try:
                out.append(ir.Cmp("=", to_ir(q, clock), to_ir(old, clock)))
            except NotDifferentiable:
                continue
    return out


MAX_BARRIERS = 4


def _fitted(certificates, op: str, limit: int, field_, clock, ev, problem, domain):
    """``B op 0`` for at most ``limit`` of the polynomials ``certificates``
    fits (``barrier``'s or ``zeroset``'s)."""
    pre, post = problem
    out = []
    for b in certificates(field_, clock, pre, post, domain, lambda t: to_sympy(t, ev)):
        try:
            out.append(ir.Cmp(op, to_ir(b, clock), ZERO))
        except NotDifferentiable:
            continue
        if len(out) >= limit:
            break
    return out


def _barriers(field_, clock, ev, problem, domain) -> List[ir.Formula]:
    """``B <= 0`` for the barrier certificates fitted by ``barrier``."""
    from .barrier import certificates
    return _fitted(certificates, "<=", MAX_BARRIERS, field_, clock, ev, problem, domain)


MAX_ZEROSET = 2


def _zeroset_cuts(field_, clock, ev, problem, domain) -> List[ir.Formula]:
    """``B < 0`` for the certificates fitted on their zero set (``zeroset``):
    strict, so that the barrier rule asks only ``B' < 0`` where ``B = 0``."""
    from .zeroset import certificates
    return _fitted(certificates, "<", MAX_ZEROSET, field_, clock, ev, problem, domain)


MAX_BLOCKS = 4


def _blocks(field_, clock, problem, domain) -> list:
    """[(field, (pre, post), domain)]: the whole problem first, then, where
    the field is a product of independent blocks (the equations of one
    block read no variable of another; the clock aside), each block with
    the conjuncts of the precondition, postcondition and domain about it
    alone (a conjunct about several blocks is left out: the block's
    problem is only a source of candidates, each proved on the whole ODE)."""
    from ..frontend.walk import conj
    whole = [(field_, problem, domain)]
    names = sorted(x for x in field_ if x != clock)
    if len(names) < 3:
        return whole
    parent = {x: x for x in names}

    def find(x):
        while parent[x] != x:
            x = parent[x]
        return x
    for x in names:
        for s in field_[x].free_symbols:
            y = str(s)
            if y in parent and find(y) != find(x):
                parent[find(y)] = find(x)
    groups: Dict[str, list] = {}
    for x in names:
        groups.setdefault(find(x), []).append(x)
    if len(groups) < 2 or len(groups) > MAX_BLOCKS:
        return whole
    pre, post = problem
    out = list(whole)
    for block in sorted(groups.values()):
        bs = set(block)
        others = set(names) - bs

        def about(f):
            fv = free_symbols(f)
            return bool(fv & bs) and not (fv & others)
        sub_pre = [c for c in pre if about(c)]
        sub_post = [c for c in conjuncts(post) if about(c)]
        sub_dom = [c for c in (conjuncts(domain) if domain is not None else []) if about(c)]
        if not sub_pre or not sub_post:
            continue
        sub_field = {x: field_[x] for x in block}
        sub_field[clock] = field_.get(clock, sympy.Integer(1))
        out.append((sub_field, (sub_pre, conj(sub_post)),
                    conj(sub_dom) if sub_dom else None))
    return out


MAX_DARBOUX = 6         # Darboux polynomials per ODE (five sign cuts each)


def _subterm_polys(ode: ir.ODE, ev) -> list:
    """The factors of the products written in the right-hand sides
    (``x^7*(x^4 + 2*y^2 - 10)``: the second is a Darboux candidate that
    expanding the field hides)."""
    from ..frontend.walk import nodes
    out = []
    for _, rhs in ode.eqs:
        for n in nodes(rhs):
            if isinstance(n, ir.BinOp) and n.op == "*":
                for t in (n.left, n.right):
                    if isinstance(t, ir.BinOp) and t.op in ("+", "-") and free_symbols(t) & ev:
                        try:
                            out.append(sympy.expand(to_sympy(t, ev)))
                        except NotDifferentiable:
                            continue
    # and the squared distance from the origin (x^2 + y^2 is Darboux
    # wherever the field is a radial multiple plus a rotation)
    xs = [sympy.Symbol(x, real=True) for x, _ in ode.eqs]
    if 1 < len(xs) <= 4:
        out.append(sum(x ** 2 for x in xs))
    return out[:9]


def _sign_cuts(p, clock) -> List[ir.Formula]:
    try:
        t = to_ir(p, clock)
    except NotDifferentiable:
        return []
    return [ir.Cmp(op, t, ZERO) for op in ("=", ">", "<", ">=", "<=")]


def _line_cuts(field_, clock, ev) -> List[ir.Formula]:
    """The five sign cuts of each invariant line (``levelsets``)."""
    from .levelsets import invariant_lines
    out = []
    for p in invariant_lines(field_, clock):
        out += _sign_cuts(p, clock)
    return out


MAX_LEVELS = 10


def _level_cuts(field_, clock, ev, problem, domain) -> List[ir.Formula]:
    """(``F <= c``, ``F >= c`` or ``F = c``, F a first integral?) for the
    level sets of ``levelsets``."""
    from .levelsets import level_cuts
    pre, post = problem
    out = []
    for f, op, c, integral in level_cuts(field_, clock, pre, post, domain,
                                         lambda t: to_sympy(t, ev)):
        try:
            out.append((ir.Cmp(op, to_ir(f, clock), to_ir(sympy.sympify(c), clock)),
                        integral))
        except NotDifferentiable:
            continue
        if len(out) >= MAX_LEVELS:
            break
    return out


def _darboux_cuts(field_, clock, ev, formulas, extra=()) -> List[ir.Formula]:
    """``p = 0``, ``p > 0``, ``p < 0``, ``p >= 0``, ``p <= 0`` for the Darboux
    polynomials p of the field (``darboux``): whichever holds at the start
    is kept by the flow, the others fail their dI init and are dropped."""
    from .darboux import darboux, polynomials_of
    polys = polynomials_of(formulas, lambda t: to_sympy(t, ev)) + list(extra)
    out = []
    names = sorted(x for x in field_ if x != clock)
    gens = [sympy.Symbol(x, real=True) for x in names]
    for p in darboux(field_, clock, polys)[:MAX_DARBOUX]:
        try:
            t = to_ir(p, clock)
        except NotDifferentiable:
            continue
        for op in ("=", ">", "<", ">=", "<="):
            out.append(ir.Cmp(op, t, ZERO))
        # a constant cofactor lam: p moves monotonically towards 0 (lam < 0)
        # or away from it, so p <= old(p) or p >= old(p) holds on one side
        # of 0 (dbx proves it: the remainder is lam*old(p)); y^2 + z^2 of
        # the Lorenz system at r = 0 shrinks
        try:
            lie = sympy.expand(sum(sympy.diff(p, g) * field_[x] for g, x in zip(gens, names)))
            lam = sympy.cancel(lie / p)
        except Exception:
            continue
        if lam.is_number and lam != 0:
            old = p.subs({g: _old(x) for g, x in zip(gens, names)}, simultaneous=True)
            try:
                t_old = to_ir(old, clock)
            except NotDifferentiable:
                continue
            for op in (("<=", ">=") if lam < 0 else (">=", "<=")):
                out.append(ir.Cmp(op, t, t_old))
    return out


def _bounds(field_, clock, ev, signs, static_lo, static_hi) -> List[ir.Formula]:
    """Upper and lower bounds polynomial in tau, integrated through
    triangular chains; rates of open sign split into two implications."""
    out: List[ir.Formula] = []
    base = _derive(field_, clock, ev, signs, static_lo, static_hi, {})
    out += _bound_cuts(base, clock, None)
    # split on each open rate (tau's coefficient of a bound), in the order
    # the bounds were derived (a chain's first rate first)
    splits = 0
    for (x, side), b in list(base.items()):
        if splits >= 2:
            break
        k = sympy.expand(b).coeff(TAU, 1)
        if k == 0 or k.free_symbols & {sympy.Symbol(v, real=True) for v in ev} \
                or sign_of(k, signs) is not None:
            continue
        kt = _ir_plain(sympy.factor(k))
        ge, lt = ir.Cmp(">=", kt, ZERO), ir.Cmp("<", kt, ZERO)
        weak_up = sympy.expand(b - k * TAU)       # k < 0: the rate only lowers x
        other = _derive(field_, clock, ev, signs, static_lo, static_hi, {(x, side): weak_up})
        moved = [key for key in other if other[key] != base.get(key)]
        pos_case = _bound_cuts({key: base[key] for key in moved if key in base}, clock,
                               ge if side == "hi" else lt)
        neg_case = _bound_cuts({key: other[key] for key in moved}, clock,
                               lt if side == "hi" else ge)
        out += pos_case + neg_case
        splits += 1
    return out


def _ir_plain(e) -> ir.Term:
    t = from_sympy(e)

    def leaf(n):
        if isinstance(n, ir.Var) and n.name.startswith(OLD):
            return ir.Old(ir.Var(n.name[len(OLD):]))
        return None
    return _tidy(map_term(t, leaf))


def _bound_cuts(bounds, clock, guard) -> List[ir.Formula]:
    out = []
    for (x, side), b in bounds.items():
        if x == clock:
            continue
        try:
            c = ir.Cmp("<=" if side == "hi" else ">=", ir.Var(x), to_ir(b, clock))
        except NotDifferentiable:
            continue
        out.append(c if guard is None else ir.Imply(guard, c))
    return out


def _derive(field_, clock, ev, signs, static_lo, static_hi, fixed) -> dict:
    """(x, "hi"/"lo") -> bound of x as a polynomial in tau with x's old
    value at tau = 0. Each variable's rate is bounded term by term: a term
    of known sign is dropped or kept by the side, a term c*y with c of known
    sign uses y's bound of the right side (derived, else static)."""
    bounds = dict(fixed)
    evs = {sympy.Symbol(v, real=True): v for v in ev}
    for _ in range(len(field_) + 1):
        grew = False
        for x in sorted(field_):
            if x == clock:
                continue
            for side in ("hi", "lo"):
                if (x, side) in bounds:
                    continue
                r = _rate(field_[x], x, side, bounds, evs, signs, static_lo, static_hi)
                if r is None:
                    continue
                b = sympy.expand(_old(x) + sympy.Poly(r, TAU).integrate().as_expr())
                bounds[(x, side)] = b
                grew = True
        if not grew:
            break
    # a bound equal to the old value with no time term is kept only if the
    # rate really was bounded by 0 (that is still informative: monotone)
    return bounds


def _rate(rhs, x, side, bounds, evs, signs, static_lo, static_hi):
    poly = rhs.as_poly(*evs) if evs else None
    if poly is None:
        return None
    total = sympy.Integer(0)
    want_hi = side == "hi"
    for monom, coeff in poly.terms():
        vars_ = [(v, k) for v, k in zip(poly.gens, monom) if k]
        if not vars_:
            total += coeff
            continue
        s = sign_of(coeff, signs)
        if s is None:
            return None
        # the sign of the whole term from static bounds >= 0 / <= 0
        term_sign = _term_sign(s, vars_, evs, static_lo, static_hi)
        if term_sign is not None and ((want_hi and term_sign in (NEG, NONPOS))
                                      or (not want_hi and term_sign in (POS, NONNEG))):
            continue            # drop: it only pushes x the other way
        if len(vars_) != 1 or vars_[0][1] != 1:
            return None
        y = evs[vars_[0][0]]
        if y == x:
            return None
        up = (s in (POS, NONNEG)) == want_hi       # need y's upper bound
        b = bounds.get((y, "hi" if up else "lo"))
        if b is None:
            st = (static_hi if up else static_lo).get(y)
            if st is None or st.free_symbols & set(evs):
                return None
            b = st
        total += coeff * b
    return sympy.expand(total)


def _term_sign(coeff_sign, vars_, evs, static_lo, static_hi):
    s = coeff_sign
    for v, k in vars_:
        name = evs[v]
        if k % 2 == 0:
            vs = NONNEG
        elif name in static_lo and static_lo[name] == 0:
            vs = NONNEG
        elif name in static_hi and static_hi[name] == 0:
            vs = NONPOS
        else:
            return None
        neg = (s in (NEG, NONPOS)) != (vs == NONPOS)
        s = NONPOS if neg else NONNEG
    return s


def _surfaces(dom, ev) -> List[ir.Formula]:
    out = []
    for a in dom:
        if isinstance(a, ir.Cmp) and a.op in (">=", "<=", ">", "<") and free_symbols(a) & ev:
            out.append(ir.Cmp("=", a.left, a.right))
            flip = {">=": "<=", ">": "<=", "<=": ">=", "<": ">="}[a.op]
            out.append(ir.Cmp(flip, a.left, a.right))
    return out
