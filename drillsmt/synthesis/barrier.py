"""Barrier certificates by linear programming on sampled states
(untrusted: the candidate is a cut that the rules prove by dI, or drop).

For an ODE whose postcondition the flow must keep, a polynomial ``B`` of
the evolving variables with ``B <= 0`` on the initial states, ``B > 0`` on
the unsafe ones (where the postcondition fails) and ``B' <= 0`` in the
domain is a differential invariant ``B <= 0`` that separates the two. Its
coefficients (a template of all monomials up to degree 2, then 4) are
fitted by scipy's HiGHS ``linprog`` on sampled states: the conditions are
linear in the coefficients. The solution is rounded to rationals with
small denominators; the rules then prove (or refute) ``B <= 0`` exactly
in Z3: dI init from the precondition, ``B' <= 0`` everywhere in the
domain, and the postcondition by dW. Floats decide nothing here: a
candidate fitted on too few samples only fails its obligations.

Deterministic: a fixed seed, samples in a fixed order.
"""

from __future__ import annotations

from fractions import Fraction
from typing import List, Optional

import sympy

from ..frontend import ir
from ..frontend.walk import conjuncts, free_symbols

SEED = 0
SAMPLES = 400           # candidate states drawn per set
DEGREES = (2, 4)
MAX_VARS = 3
DENOMINATORS = (10, 100, 1000)


def compile_formula(f: ir.Formula, gens, to_sympy):
    """``f`` as a numpy predicate of the state columns, or None when it is
    not a Boolean combination of polynomial comparisons."""
    import numpy as np
    names = [str(g) for g in gens]

    def term(t):
        e = sympy.expand(to_sympy(t))
        if e.free_symbols - set(gens):
            raise ValueError("a constant")
        return sympy.lambdify(gens, e, "numpy")

    def build(g):
        if isinstance(g, ir.TrueF):
            return lambda cols: np.ones(cols[0].shape, bool)
        if isinstance(g, ir.FalseF):
            return lambda cols: np.zeros(cols[0].shape, bool)
        if isinstance(g, ir.Not):
            a = build(g.arg)
            return lambda cols: ~a(cols)
        if isinstance(g, (ir.And, ir.Or, ir.Imply)):
            a, b = build(g.left), build(g.right)
            if isinstance(g, ir.And):
                return lambda cols: a(cols) & b(cols)
            if isinstance(g, ir.Or):
                return lambda cols: a(cols) | b(cols)
            return lambda cols: ~a(cols) | b(cols)
        if isinstance(g, ir.Cmp):
            lf, rf = term(g.left), term(g.right)
            op = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal,
                  "=": np.isclose, "!=": lambda a, b: ~np.isclose(a, b)}[g.op]
            return lambda cols: op(np.broadcast_to(lf(*cols), cols[0].shape),
                                   np.broadcast_to(rf(*cols), cols[0].shape))
        raise ValueError("not polynomial")
    del names
    return build(f)


def certificates(field_, clock: str, pre: List[ir.Formula], post: Optional[ir.Formula],
                 domain: Optional[ir.Formula], to_sympy) -> List[object]:
    """Candidate barrier polynomials B (sympy, rational coefficients) for
    ``B <= 0``, best first; [] when the problem does not fit (symbolic
    constants, too many variables, no samples, no LP solution)."""
    try:
        import numpy as np
        from scipy.optimize import linprog
    except ImportError:         # the proposer is optional
        return []
    names = sorted(x for x in field_ if x != clock)
    gens = [sympy.Symbol(x, real=True) for x in names]
    if not gens or len(gens) > MAX_VARS or post is None:
        return []
    fs = [sympy.expand(field_[x]) for x in names]
    if any(not f.is_polynomial(*gens) or f.free_symbols - set(gens) for f in fs):
        return []
    ev = set(names)
    pre = [c for c in pre if free_symbols(c) <= ev]
    if not pre:
        return []
    try:
        init_p = compile_formula(ir.And(pre[0], pre[0]) if len(pre) == 1 else conj_all(pre), gens,
                          to_sympy)
        bad_p = compile_formula(ir.Not(post), gens, to_sympy)
        dom_p = compile_formula(domain if domain is not None else ir.TrueF(), gens, to_sympy)
    except Exception:
        return []
    rng = np.random.default_rng(SEED)
    scale = value_scale(pre + [post], to_sympy)
    box = rng.uniform(-scale, scale, size=(20 * SAMPLES, len(gens)))
    cols = [box[:, i] for i in range(len(gens))]
    with np.errstate(all="ignore"):
        try:
            init = box[init_p(cols)][:SAMPLES]
            bad = box[bad_p(cols) & dom_p(cols)][:SAMPLES]
            dom = box[dom_p(cols)][:SAMPLES]
        except Exception:
            return []
    if len(init) == 0:
        # a thin initial set (equalities): its points from a small box around the bounds
        return []
    out = []
    for deg in DEGREES:
        monos = sorted(sympy.itermonomials(gens, deg), key=sympy.default_sort_key)
        if len(monos) > 40:
            break
        lies = [sympy.expand(sum(sympy.diff(m, g) * f for g, f in zip(gens, fs)))
                for m in monos]
        mf = sympy.lambdify(gens, monos, "numpy")
        lf = sympy.lambdify(gens, lies, "numpy")

        def rows(fn, pts):
            if len(pts) == 0:
                return np.zeros((0, len(monos)))
            vals = fn(*[pts[:, i] for i in range(len(gens))])
            return np.column_stack([np.broadcast_to(np.asarray(v, float), (len(pts),))
                                    for v in vals])
        with np.errstate(all="ignore"):
            a_init, a_bad, a_lie = rows(mf, init), rows(mf, bad), rows(lf, dom)
        n = len(monos)
        # variables: c (n), u (n) with |c| <= u; minimise sum u
        a_ub, b_ub = [], []
        for r in a_init:
            a_ub.append(np.concatenate([r, np.zeros(n)]))
            b_ub.append(-1.0)
        for r in a_bad:
            a_ub.append(np.concatenate([-r, np.zeros(n)]))
            b_ub.append(-1.0)
        for r in a_lie:
            a_ub.append(np.concatenate([r, np.zeros(n)]))
            b_ub.append(0.0)
        eye = np.eye(n)
        for i in range(n):
            a_ub.append(np.concatenate([eye[i], -eye[i]]))
            b_ub.append(0.0)
            a_ub.append(np.concatenate([-eye[i], -eye[i]]))
            b_ub.append(0.0)
        a_ub = np.array(a_ub)
        if not np.all(np.isfinite(a_ub)):
            continue
        cost = np.concatenate([np.zeros(n), np.ones(n)])
        try:
            res = linprog(cost, A_ub=a_ub, b_ub=np.array(b_ub),
                          bounds=[(-1e4, 1e4)] * n + [(0, 1e4)] * n, method="highs")
        except Exception:
            continue
        if res.status != 0:
            continue
        c = res.x[:n]
        big = max(abs(v) for v in c) or 1.0
        for den in DENOMINATORS:
            q = [Fraction(float(v / big)).limit_denominator(den) for v in c]
            b = sympy.expand(sum(sympy.Rational(f.numerator, f.denominator) * m
                                 for f, m in zip(q, monos)))
            if b.free_symbols and b not in out:     # a constant separates nothing
                out.append(b)
    return out


def conj_all(fs):
    out = fs[0]
    for f in fs[1:]:
        out = ir.And(out, f)
    return out


def value_scale(formulas, to_sympy) -> float:
    """Half the side of the sampling box: beyond the numbers the model's
    formulas name."""
    mags = [1.0]
    for f in formulas:
        for c in conjuncts(f):
            for t in (getattr(c, "left", None), getattr(c, "right", None)):
                if t is None:
                    continue
                try:
                    e = to_sympy(t)
                except Exception:
                    continue
                for a in sympy.preorder_traversal(e):
                    if a.is_Number:
                        mags.append(abs(float(a)))
    return 2.0 * min(max(mags), 100.0) + 1.0
