"""Level sets and invariant lines of an ODE (untrusted: each candidate is a
cut that the rules prove by dI or dbx, or drop; see ``drillsmt.synthesis``).

Three proposers for a Problem ``pre -> [ode] post`` whose field is a
polynomial with numeric coefficients (the shapes of the written
invariants in the nonlinear benchmarks):

- **invariant lines**: a line ``x_i = k`` or ``x_j = m*x_i + k`` that the
  flow never crosses (its linear polynomial divides its own Lie
  derivative: it is a Darboux polynomial of degree 1), found exactly by
  substituting the line into the field and solving the coefficient
  equations for ``k`` (and ``m``) with sympy; only rational solutions;
- **polynomial first integrals** of degree up to ``MAX_DEGREE`` (sympy's
  exact nullspace of the template ``sum c_m*m`` with a vanishing Lie
  derivative), and **Lyapunov-like shapes** (the sum of squares, the
  polynomials of the precondition and postcondition atoms);
- their **level sets** ``F <= c`` / ``F >= c``: ``F`` is evaluated on
  sampled initial and unsafe states (where the postcondition fails), and
  where the two ranges separate, levels ``c`` with small denominators
  just beyond the initial range and just short of the unsafe one are
  proposed; where the precondition pins every variable to a number, the
  exact value at that point (``F <= F0``, ``F >= F0``, and ``F = F0`` for
  an integral).

Floats only choose candidates: a level fitted on too few samples fails
its dI init or its postcondition, in Z3, exactly. Deterministic: a fixed
seed, samples and candidates in a fixed order.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Dict, List, Optional, Tuple

import sympy

from ..frontend import ir
from ..frontend.walk import conjuncts, free_symbols

SEED = 2
SAMPLES = 10000         # states drawn from the sampling box
MAX_VARS = 4
MAX_DEGREE = 4          # first integrals in at most two variables (three: degree 3)
MAX_MONOMIALS = 35
MAX_FUNCTIONS = 8
MAX_LINES = 6


def _numeric_field(field_, clock):
    """(names, gens, right-hand sides) of a polynomial field with numeric
    coefficients, the clock aside; None otherwise."""
    names = sorted(x for x in field_ if x != clock)
    gens = [sympy.Symbol(x, real=True) for x in names]
    if not gens or len(gens) > MAX_VARS:
        return None
    fs = [sympy.expand(field_[x]) for x in names]
    if any(not f.is_polynomial(*gens) or f.free_symbols - set(gens) for f in fs):
        return None
    return names, gens, fs


def _lie(p, gens, fs):
    return sympy.expand(sum(sympy.diff(p, g) * f for g, f in zip(gens, fs)))


def _rational_roots(eqs, unknowns) -> list:
    """The rational common solutions of polynomial equations (few unknowns)."""
    eqs = [e for e in (sympy.expand(e) for e in eqs) if e != 0]
    if not eqs:
        return []
    if any(e.is_number for e in eqs):
        return []
    try:
        sols = sympy.solve(eqs, unknowns, dict=True)
    except Exception:       # sympy cannot solve it: no proposal, nothing else lost
        return []
    out = []
    for s in sols:
        vals = [s.get(u) for u in unknowns]
        if all(v is not None and v.is_rational for v in vals):
            out.append(vals)
    return out


def invariant_lines(field_, clock: str) -> List[object]:
    """Linear Darboux polynomials ``x_i - k`` and ``x_j - m*x_i - k`` of a
    polynomial field with numeric coefficients (sympy expressions)."""
    nf = _numeric_field(field_, clock)
    if nf is None:
        return []
    names, gens, fs = nf
    k, m = sympy.Symbol("k#", real=True), sympy.Symbol("m#", real=True)
    out = []

    def coeff_eqs(e, rest):
        e = sympy.expand(e)
        if not rest:
            return [e]
        return sympy.Poly(e, *rest).coeffs()

    for i, g in enumerate(gens):
        rest = [h for h in gens if h != g]
        # x_i = k is never crossed when f_i vanishes on it
        eqs = coeff_eqs(fs[i].subs(g, k), rest)
        for (kv,) in _rational_roots(eqs, [k]):
            out.append(g - kv)
    for i, gi in enumerate(gens):
        for j, gj in enumerate(gens):
            if j <= i:
                continue
            rest = [h for h in gens if h != gj]
            # x_j = m*x_i + k: (x_j - m*x_i - k)' = f_j - m*f_i vanishes on it
            e = (fs[j] - m * fs[i]).subs(gj, m * gi + k)
            for mv, kv in _rational_roots(coeff_eqs(e, rest), [m, k]):
                if mv != 0:
                    out.append(sympy.expand(gj - mv * gi - kv))
    seen, uniq = set(), []
    for p in out:
        if p not in seen:
            seen.add(p)
            uniq.append(p)
    return uniq[:MAX_LINES]


def first_integrals(field_, clock: str) -> List[object]:
    """Polynomial first integrals (numeric field), lowest degree first."""
    nf = _numeric_field(field_, clock)
    if nf is None:
        return []
    names, gens, fs = nf
    top = MAX_DEGREE if len(gens) <= 2 else 3
    out: list = []
    for deg in range(2, top + 1):
        monos = [mo for mo in sorted(sympy.itermonomials(gens, deg), key=sympy.default_sort_key)
                 if mo != 1]
        if len(monos) > MAX_MONOMIALS:
            break
        cs = sympy.symbols(f"c#0:{len(monos)}")
        lie = _lie(sum(c * mo for c, mo in zip(cs, monos)), gens, fs)
        if lie == 0:
            continue
        eqs = sympy.Poly(lie, *gens).coeffs()
        rows = sympy.Matrix([[sympy.diff(e, c) for c in cs] for e in eqs])
        from .odecuts import nullspace
        basis = nullspace(rows)
        for v in basis[:3]:
            piv = next((c for c in reversed(list(v)) if c != 0), None)
            if piv is None:
                continue
            q = sympy.expand(sum(sympy.nsimplify(c / piv) * mo for c, mo in zip(v, monos)))
            if q != 0 and q not in out and sympy.Poly(q, *gens).total_degree() >= 2:
                out.append(q)
        if out:
            break
    return out


def _polys(formulas, gens, to_sympy) -> list:
    """The polynomials of ``formulas``' comparisons (``darboux.polynomials_of``)
    in ``gens`` alone of degree 2 or more, scaled to a leading coefficient
    of 1 or -1, without repeats up to sign."""
    from .darboux import polynomials_of
    out = []
    for e in polynomials_of(formulas, to_sympy):
        if e.free_symbols and e.free_symbols <= set(gens) and \
                sympy.Poly(e, *gens).total_degree() >= 2:
            e = sympy.expand(e / abs(sympy.Poly(e, *gens).LC()))
            if e not in out and -e not in out:
                out.append(e)
    return out


def _nice(v: float, up: bool, room: float) -> Optional[sympy.Rational]:
    """A rational with a small denominator beyond ``v`` (above when ``up``)
    by at most ``room``."""
    for d in (1, 2, 4, 5, 10, 20, 100, 1000, 10000):
        r = (math.ceil(v * d) if up else math.floor(v * d)) / d
        if abs(r - v) <= room:
            return sympy.Rational(Fraction(r).limit_denominator(d).numerator,
                                  Fraction(r).limit_denominator(d).denominator)
    return None


CLIMB_STEPS = 80       # hill-climbing steps towards an extreme of F on a sampled set
CLIMBERS = 16


def _extreme(fn, inside, pts, biggest: bool, step: float, rng) -> float:
    """The extreme of ``fn`` over the set ``inside`` (a predicate of state
    columns), from its sampled points ``pts``: the best samples climb in
    random steps that stay inside, halving the step when stuck (only a
    guess at the extreme: the rules check whatever level it suggests)."""
    import numpy as np

    def val(p):
        return np.broadcast_to(np.asarray(fn(*[p[:, i] for i in range(p.shape[1])]), float),
                               (len(p),))
    sign = 1.0 if biggest else -1.0
    v = sign * val(pts)
    order = np.argsort(-v, kind="stable")[:CLIMBERS]
    cur, cv = pts[order].copy(), v[order].copy()
    for _ in range(CLIMB_STEPS):
        cand = cur + rng.normal(0.0, step, size=cur.shape)
        ok = inside([cand[:, i] for i in range(cand.shape[1])])
        nv = sign * val(cand)
        better = ok & np.isfinite(nv) & (nv > cv)
        if not better.any():
            step /= 2
            if step < 1e-9:
                break
            continue
        cur[better], cv[better] = cand[better], nv[better]
    return float(sign * cv.max())


def _point(pre, gens, to_sympy) -> Optional[Dict[object, object]]:
    """The initial state when the precondition pins every variable to a number."""
    at = {}
    for f in pre:
        for c in conjuncts(f):
            if isinstance(c, ir.Cmp) and c.op == "=":
                try:
                    e = sympy.expand(to_sympy(c.left) - to_sympy(c.right))
                except Exception:
                    continue
                for g in gens:
                    if e.free_symbols == {g} and sympy.Poly(e, g).degree() == 1:
                        at[g] = sympy.solve(e, g)[0]
    return at if set(at) == set(gens) else None


def level_cuts(field_, clock: str, pre: List[ir.Formula], post: Optional[ir.Formula],
               domain: Optional[ir.Formula], to_sympy) -> List[Tuple[object, str, object, bool]]:
    """Candidate level sets (F, op, c, integral) for cuts ``F op c`` (sympy
    F and c), those of the first integrals first (``integral`` says which:
    dI proves them at once, the others rarely)."""
    nf = _numeric_field(field_, clock)
    if nf is None or post is None:
        return []
    names, gens, fs = nf
    ev = set(names)
    pre = [c for c in pre if free_symbols(c) <= ev]
    if not pre:
        return []
    integrals = first_integrals(field_, clock)
    funcs = list(integrals)
    shapes = [sum(g ** 2 for g in gens)] + _polys(pre, gens, to_sympy)[:2] + \
        _polys([post], gens, to_sympy)[:2]
    # the squares of the variables the pre- and postcondition speak of (a
    # Lyapunov function of a subsystem: y^2 + z^2 of the Lorenz system at r = 0)
    named = {g for g in gens if str(g) in set().union(*map(free_symbols, pre + [post]))}
    if 1 < len(named) < len(gens):
        shapes.insert(1, sum(g ** 2 for g in gens if g in named))
    for s in shapes:
        s = sympy.expand(s)
        if s not in funcs and -s not in funcs:
            funcs.append(s)
    funcs = funcs[:MAX_FUNCTIONS]
    out: list = []
    point = _point(pre, gens, to_sympy)
    if point is not None:
        for f in funcs:
            f0 = sympy.expand(f.subs(point, simultaneous=True))
            if not f0.is_rational:
                continue
            ops = ("=", "<=", ">=") if f in integrals else ("<=", ">=")
            out += [(f, op, f0) for op in ops]
    import numpy as np
    from .barrier import compile_formula, conj_all, value_scale
    try:
        init_p = compile_formula(conj_all(pre), gens, to_sympy)
        bad_p = compile_formula(ir.Not(post), gens, to_sympy)
        dom_p = compile_formula(domain if domain is not None else ir.TrueF(), gens, to_sympy)
    except Exception:
        return _flagged(out, integrals)
    rng = np.random.default_rng(SEED)
    scale = value_scale(pre + [post], to_sympy)
    box = rng.uniform(-scale, scale, size=(SAMPLES, len(gens)))
    cols = [box[:, i] for i in range(len(gens))]
    with np.errstate(all="ignore"):
        try:
            init = box[init_p(cols) & dom_p(cols)]
            bad = box[bad_p(cols) & dom_p(cols)]
        except Exception:
            return _flagged(out, integrals)
        if point is None and len(init) < 3:
            return _flagged(out, integrals)
    with np.errstate(all="ignore"):
        for f in funcs:
            fn = sympy.lambdify(gens, f, "numpy")
            vi = np.asarray(fn(*[init[:, i] for i in range(len(gens))]), float) \
                if point is None else np.array([float(f.subs(point, simultaneous=True))])
            vu = np.asarray(fn(*[bad[:, i] for i in range(len(gens))]), float) \
                if len(bad) else np.zeros(0)
            vi = np.broadcast_to(vi, (max(1, len(init)) if point is None else 1,))
            if not np.all(np.isfinite(vi)):
                continue
            vu = vu[np.isfinite(vu)] if vu.ndim else vu
            init_in = lambda c: init_p(c) & dom_p(c)     # noqa: E731
            bad_in = lambda c: bad_p(c) & dom_p(c)       # noqa: E731
            if point is None:
                lo_i = _extreme(fn, init_in, init, False, scale / 20, rng)
                hi_i = _extreme(fn, init_in, init, True, scale / 20, rng)
            else:
                lo_i, hi_i = float(vi.min()), float(vi.max())
            if len(vu):
                vu = np.array([_extreme(fn, bad_in, bad, False, scale / 20, rng),
                               _extreme(fn, bad_in, bad, True, scale / 20, rng)])
            # F <= c: the unsafe values all above the initial ones
            for op, a, b in (("<=", hi_i, float(vu.min()) if len(vu) else math.inf),
                             (">=", lo_i, float(vu.max()) if len(vu) else -math.inf)):
                up = op == "<="
                gap = (b - a) if up else (a - b)
                if not gap > 0:
                    continue
                room = min(gap / 4, 1.0 + abs(a)) if math.isfinite(gap) else 1.0 + abs(a)
                near_init = _nice(a, up, room)
                cs = [near_init]
                if math.isfinite(b):
                    cs.append(_nice(b, not up, gap / 4))
                for c in cs:
                    if c is not None and (f, op, c) not in out:
                        out.append((f, op, c))
    return _flagged(out, integrals)


def _flagged(out, integrals) -> list:
    """(F, op, c) -> (F, op, c, F a first integral?), the integrals first
    (every return of ``level_cuts``: one that left out the flag lost the
    ODE's every proposal)."""
    return [c + (True,) for c in out if c[0] in integrals] + \
        [c + (False,) for c in out if c[0] not in integrals]
