"""Barrier certificates fitted on their own zero set (untrusted: each
candidate ``B < 0`` is a cut that the rules prove by dI, dbx or the
barrier rule, or drop; see ``drillsmt.synthesis``).

``barrier`` asks ``B' <= 0`` on every sampled state of a box, which a
polynomial field of higher degree than B breaks far from the states that
matter (``x' = -x^3 + ...`` and a quadratic B: B' grows like x^4 with
either sign). The barrier rule needs far less: ``B' < 0`` where ``B = 0``
(in the domain). This proposer fits B by linear programming (scipy's
HiGHS ``linprog``) on sampled states, in rounds (counterexample-guided,
on samples only):

- ``B <= -1`` on sampled initial states and on the states of simulated
  runs from them (every run stays inside any invariant), ``B >= 1`` on
  sampled unsafe states (where the postcondition fails, in the domain);
- ``B' <= lam*B`` on sampled states of the region around them (an
  exponential-type condition for a few fixed constants ``lam``: linear in
  B's coefficients once lam is fixed; lam > 0 lets B grow outside);
- then the zero set of the fitted B is sampled (Newton steps onto
  ``B = 0`` from the region's states), and where ``B' >= 0`` there the
  state is added with ``B' - lam*B <= -1``; the LP is solved again.

The coefficients are scaled and rounded to rationals with small
denominators; a rounded B is proposed only if the samples still agree
(initial and run states inside, unsafe outside, ``B' < 0`` on its sampled
zero set in the domain). Everything is exact from there on: Z3 proves the
cut's init, its barrier condition on ``B = 0`` and the postcondition by
dW, or the cut is dropped. Floats only choose candidates.

Deterministic: a fixed seed, samples and rounds in a fixed order.
"""

from __future__ import annotations

from fractions import Fraction
from typing import List, Optional

import sympy

from ..frontend import ir
from ..frontend.walk import free_symbols

SEED = 3
SAMPLES = 300           # states per set (initial, unsafe, condition)
MAX_VARS = 4
MAX_PARAMS = 4          # constants sampled in the intervals the precondition gives
DEGREES = (1, 2, 3, 4)
MAX_MONOMIALS = 35
LAMBDAS = (0.0, 1.0, -1.0)
SOFT = 100.0           # weight of the condition's mean violation
ROUNDS = 6              # zero-set rounds per LP
DENOMINATORS = (20, 100, 1000)
MAX_CERTIFICATES = 2
FACE_POINTS = 60        # Newton starts per face of the domain's box
STEPS = 120             # simulated steps per run (fixed-step RK4)


def _param_bounds(pre, params, to_sympy) -> dict:
    """name -> (lower, upper) for the constants the precondition bounds by
    numbers on both sides."""
    lo, hi = {}, {}
    for c in pre:
        if not isinstance(c, ir.Cmp) or c.op not in ("<", "<=", ">", ">="):
            continue
        for a, b, op in ((c.left, c.right, c.op),
                         (c.right, c.left, {"<": ">", "<=": ">=", ">": "<", ">=": "<="}[c.op])):
            if isinstance(a, ir.Var) and a.name in params and not free_symbols(b):
                try:
                    v = float(to_sympy(b))
                except Exception:
                    continue
                if op in ("<", "<="):
                    hi[a.name] = min(v, hi.get(a.name, v))
                else:
                    lo[a.name] = max(v, lo.get(a.name, v))
    return {p: (lo[p], hi[p]) for p in params if p in lo and p in hi and lo[p] <= hi[p]}


def _darboux_signs(field_, clock, formulas, to_sympy, coords, init, dom_p):
    """``dom_p`` and the sign that every sampled initial state gives each
    Darboux polynomial of the field (``darboux``: ``p > 0`` is kept by the
    flow, and the proposer's other cuts come before this one in the chain,
    so B' < 0 is asked only where they hold)."""
    import numpy as np
    from .darboux import darboux, polynomials_of
    try:
        ps = darboux(dict(field_, **{clock: sympy.Integer(1)}), clock,
                     polynomials_of(formulas, to_sympy))
    except Exception:
        return dom_p
    signs = []
    for p in ps[:6]:
        try:
            fn = sympy.lambdify(coords, p, "numpy")
            with np.errstate(all="ignore"):
                v = np.broadcast_to(np.asarray(fn(*_cols(init)), float), (len(init),))
        except Exception:
            continue
        if np.all(v > 0):
            signs.append((fn, 1.0))
        elif np.all(v < 0):
            signs.append((fn, -1.0))
    if not signs:
        return dom_p

    def pred(cols):
        ok = np.asarray(dom_p(cols), bool)
        for fn, s in signs:
            ok = ok & (s * np.broadcast_to(np.asarray(fn(*cols), float), ok.shape) > 0)
        return ok
    return pred


def _cols(pts):
    return [pts[:, i] for i in range(pts.shape[1])]


def _pins(pre, names, to_sympy, constants=False) -> dict:
    """Variables (or, ``constants``: any symbols) the precondition sets to a
    number (``x = 1``)."""
    out = {}
    for c in pre:
        if isinstance(c, ir.Cmp) and c.op == "=":
            for a, b in ((c.left, c.right), (c.right, c.left)):
                if isinstance(a, ir.Var) and (constants or a.name in names) and \
                        not free_symbols(b):
                    try:
                        out[a.name] = float(to_sympy(b))
                    except Exception:
                        pass
    return out


def _sample(pred, lo, hi, n, rng, pins=None, names=(), slack=None):
    """Up to n states of ``pred`` by rejection in the box [lo, hi], the box
    shrunk to the accepted states' hull (with a margin) while too few are
    found; where none is found, to the hull of the states closest to it
    by ``slack`` (a small set: a ball of radius 0.01); ``pins``:
    coordinates fixed to a number."""
    import numpy as np
    lo, hi = np.array(lo, float), np.array(hi, float)
    got = np.zeros((0, len(lo)))
    for _ in range(10):
        pts = rng.uniform(lo, hi, size=(20 * n, len(lo)))
        for i, x in enumerate(names):
            if pins and x in pins:
                pts[:, i] = pins[x]
        with np.errstate(all="ignore"):
            try:
                ok = np.asarray(pred(_cols(pts)), bool)
            except Exception:
                return got
        acc = pts[ok]
        got = np.vstack([got, acc])[:n]
        if len(got) >= n:
            break
        if len(acc) == 0:
            if slack is None or len(got):
                break
            with np.errstate(all="ignore"):
                try:
                    sl = np.asarray(slack(_cols(pts)), float)
                except Exception:
                    break
            sl = np.where(np.isfinite(sl), sl, -np.inf)
            acc = pts[np.argsort(-sl)[:max(5, len(pts) // 50)]]
        a, b = acc.min(axis=0), acc.max(axis=0)
        w = (b - a) * 0.25 + 1e-3 * (hi - lo)
        lo, hi = np.maximum(lo, a - w), np.minimum(hi, b + w)
    return got


def _runs(starts, rhs, dom, h, steps):
    """States of fixed-step RK4 runs from ``starts`` while in the domain."""
    import numpy as np

    def f(y):
        return np.column_stack([np.broadcast_to(np.asarray(v, float), (len(y),))
                                for v in rhs(*_cols(y))])
    out = []
    y = starts.copy()
    alive = np.ones(len(y), bool)
    with np.errstate(all="ignore"):
        for k in range(steps):
            k1 = f(y)
            k2 = f(y + h / 2 * k1)
            k3 = f(y + h / 2 * k2)
            k4 = f(y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            ok = np.all(np.isfinite(y), axis=1) & np.all(np.abs(y) < 1e4, axis=1)
            try:
                ok &= np.asarray(dom(_cols(y)), bool)
            except Exception:
                return np.zeros((0, starts.shape[1]))
            alive &= ok
            if not alive.any():
                break
            if k % 4 == 3:
                out.append(y[alive])
    return np.vstack(out) if out else np.zeros((0, starts.shape[1]))


def certificates(field_, clock: str, pre: List[ir.Formula], post: Optional[ir.Formula],
                 domain: Optional[ir.Formula], to_sympy) -> List[object]:
    """Candidate polynomials B (sympy, rational coefficients) for the cut
    ``B < 0``, lowest degree first; [] when the problem does not fit
    (symbolic constants, too many variables, no samples, no LP solution)."""
    try:
        import numpy as np
        from scipy.optimize import linprog
    except ImportError:         # the proposer is optional
        return []
    from .barrier import compile_formula, conj_all, value_scale
    names = sorted(x for x in field_ if x != clock)
    gens = [sympy.Symbol(x, real=True) for x in names]
    if not gens or len(gens) > MAX_VARS or post is None:
        return []
    # constants the precondition sets to a number are that number here
    # (the rules still read them from the precondition)
    consts = {sympy.Symbol(k, real=True): sympy.nsimplify(v, rational=True)
              for k, v in _pins(pre, set(), to_sympy, constants=True).items() if k not in field_}
    raw = to_sympy

    def to_sympy(t):
        return raw(t).subs(consts) if consts else raw(t)
    fs = [sympy.expand(field_[x].subs(consts)) for x in names]
    # constants the precondition bounds by numbers on both sides (``0.9 <= u1
    # & u1 <= 1``) are sampled in their intervals: one B for all of them
    others = sorted(set().union(*(f.free_symbols for f in fs)) - set(gens), key=str)
    bounds = _param_bounds(pre, [str(p) for p in others], to_sympy)
    if len(others) > MAX_PARAMS or len(bounds) < len(others):
        return []
    params = [str(p) for p in others]
    coords = gens + list(others)
    every = names + params
    if any(not f.is_polynomial(*gens) for f in fs):
        return []
    fs_all = fs + [sympy.Integer(0)] * len(params)
    ev = set(names)
    cn = {str(k) for k in consts}
    ps = set(params)
    about_params = [c for c in pre if free_symbols(c) and free_symbols(c) <= ps]
    pre = [c for c in pre if free_symbols(c) <= ev | cn | ps and free_symbols(c) & ev]
    if not pre or not free_symbols(post) <= ev | cn | ps:
        return []
    try:
        init_p = compile_formula(conj_all(pre + about_params), coords, to_sympy)
        bad_p = compile_formula(ir.Not(post), coords, to_sympy)
        dom_p = compile_formula(conj_all([domain if domain is not None else ir.TrueF()] +
                                         about_params), coords, to_sympy)
        rhs = sympy.lambdify(coords, fs_all, "numpy")
    except Exception:
        return []
    rng = np.random.default_rng(SEED)
    scale = value_scale(pre + [post], to_sympy)
    lo = [-scale] * len(gens) + [bounds[p][0] for p in params]
    hi = [scale] * len(gens) + [bounds[p][1] for p in params]
    pins = _pins(pre, names, to_sympy)
    from .sampling import slack

    def slack_of(f):
        def fn(cols):
            return slack(f, dict(zip(every, cols)), to_sympy, {})
        return fn
    init = _sample(init_p, lo, hi, SAMPLES, rng, pins, every,
                   slack_of(conj_all(pre + about_params)))
    if len(init) == 0:
        return []
    dom_p = _darboux_signs(dict(zip(names, fs)), clock, pre + [post] +
                           ([domain] if domain is not None else []), to_sympy, coords,
                           init, dom_p)
    bad = _sample(lambda c: bad_p(c) & dom_p(c), lo, hi, SAMPLES, rng,
                  slack=slack_of(conj_all([ir.Not(post)] + ([domain] if domain is not None
                                                             else []) + about_params)))
    if len(init) == 0 or len(bad) == 0:
        return []
    reach = _runs(init[:40], rhs, dom_p, 0.02, STEPS)
    with np.errstate(all="ignore"):
        try:
            reach = reach[~np.asarray(bad_p(_cols(reach)), bool)] if len(reach) else reach
        except Exception:
            return []
    if len(reach) > SAMPLES:
        reach = reach[rng.choice(len(reach), SAMPLES, replace=False)]
    inside = np.vstack([init, reach])
    allpts = np.vstack([inside, bad])
    a, b = allpts.min(axis=0), allpts.max(axis=0)
    w = (b - a) * 0.5 + 0.1
    rlo, rhi = np.maximum(a - w, lo), np.minimum(b + w, hi)
    cond = _sample(dom_p, rlo, rhi, SAMPLES, rng)
    faces = _box_faces(domain, names, to_sympy)
    # the zero set is probed beyond the region too: the rule asks B' < 0
    # on all of it, not only near the samples
    k = len(gens)
    wlo = np.concatenate([np.array(lo[:k], float) * 4, lo[k:]])
    whi = np.concatenate([np.array(hi[:k], float) * 4, hi[k:]])
    if len(cond) == 0:
        return []
    out: list = []
    # with constants sampled in intervals, the barrier condition of a B of
    # degree 2 kept the solver past 2 s on every corpus case tried (C1,
    # C2, C3 of Yang, Wu, Lin 2020): only hyperplanes there
    for deg in DEGREES if not params else DEGREES[:1]:
        monos = sorted(sympy.itermonomials(gens, deg), key=sympy.default_sort_key)
        if len(monos) > MAX_MONOMIALS:
            break
        lies = [sympy.expand(sum(sympy.diff(m, g) * f for g, f in zip(gens, fs)))
                for m in monos]
        # evaluated on every coordinate (the parameters' columns too; B
        # reads only the evolving variables)
        mf = sympy.lambdify(coords, monos, "numpy")
        lf = sympy.lambdify(coords, lies, "numpy")
        grads = [sympy.lambdify(coords, [sympy.diff(m, g) for m in monos], "numpy")
                 for g in coords]

        def rows(fn, pts):
            vals = fn(*_cols(pts))
            return np.column_stack([np.broadcast_to(np.asarray(v, float), (len(pts),))
                                    for v in vals])
        with np.errstate(all="ignore"):
            m_in, m_bad, m_cond = rows(mf, inside), rows(mf, bad), rows(mf, cond)
            l_cond = rows(lf, cond)
        if not all(np.all(np.isfinite(m)) for m in (m_in, m_bad, m_cond, l_cond)):
            continue
        for lam in LAMBDAS:
            c = _fit(m_in, m_bad, m_cond, l_cond, lam, mf, lf, grads, rows, cond, dom_p,
                     rlo, rhi, wlo, whi, rng, linprog, faces)
            if c is None:
                continue
            for q in _rounded(c, monos):
                if q in out or not q.free_symbols:
                    continue
                if _agrees(q, coords, fs_all, inside, bad, cond, dom_p, rlo, rhi, wlo, whi,
                           rng, faces):
                    out.append(q)
                    break
            if len(out) >= MAX_CERTIFICATES:
                return out
        if out:
            return out      # the lowest degree that works
    return out


def _solve(hard, hard_rhs, soft, n, linprog):
    """min sum |c| + SOFT * mean(slack) subject to hard . c <= hard_rhs and
    soft . c <= slack (slack >= 0), |c| <= 1e3."""
    import numpy as np
    m = len(soft)
    a = np.vstack([np.hstack([hard, np.zeros((len(hard), n + m))]),
                   np.hstack([soft, np.zeros((m, n)), -np.eye(m)]),
                   np.hstack([np.eye(n), -np.eye(n), np.zeros((n, m))]),
                   np.hstack([-np.eye(n), -np.eye(n), np.zeros((n, m))])])
    b = np.concatenate([hard_rhs, np.zeros(m + 2 * n)])
    cost = np.concatenate([np.zeros(n), np.ones(n), np.full(m, SOFT / max(1, m))])
    try:
        res = linprog(cost, A_ub=a, b_ub=b,
                      bounds=[(-1e3, 1e3)] * n + [(0, 1e3)] * n + [(0, None)] * m,
                      method="highs")
    except Exception:
        return None
    return res.x[:n] if res.status == 0 else None


def _project(value, grad, y, mask, iters):
    """Newton steps from ``y`` toward ``value = 0`` along the gradient's
    components where ``mask`` is 1 (a face's pinned coordinate stays)."""
    import numpy as np
    with np.errstate(all="ignore"):
        for _ in range(iters):
            bv = value(y)
            g = grad(y) * mask
            nn = np.sum(g * g, axis=1)
            y = y - (np.where(nn > 1e-12, bv / np.where(nn > 1e-12, nn, 1.0), 0.0))[:, None] * g
    return y


def _face_starts(pts, faces):
    """(starts, masks): ``pts`` free, and copies of them on each face of the
    domain's box (``faces``: (coordinate, value)), that coordinate pinned:
    the zero set meets the domain's boundary there, where B' is often
    largest."""
    import numpy as np
    starts, masks = [pts], [np.ones_like(pts)]
    for i, v in faces:
        p = pts[::max(1, len(pts) // FACE_POINTS)].copy()
        p[:, i] = v
        m = np.ones_like(p)
        m[:, i] = 0.0
        starts.append(p)
        masks.append(m)
    return np.vstack(starts), np.vstack(masks)


def _box_faces(domain, names, to_sympy) -> list:
    """(coordinate, number) of the domain's atoms ``x <= c``, ``x >= c``."""
    out = []
    if domain is None:
        return out
    from ..frontend.walk import conjuncts
    for a in conjuncts(domain):
        if not isinstance(a, ir.Cmp) or a.op not in ("<", "<=", ">", ">="):
            continue
        for l, r in ((a.left, a.right), (a.right, a.left)):
            if isinstance(l, ir.Var) and l.name in names and not free_symbols(r):
                try:
                    out.append((names.index(l.name), float(to_sympy(r))))
                except Exception:
                    pass
    return out[:8]


def _zeros(c, mf, grads, rows, pts, dom_p, rlo, rhi, faces=()):
    """States of the region near ``B = 0`` (Newton steps from ``pts``, and
    from their copies on the domain's faces), in the domain."""
    import numpy as np
    starts, masks = _face_starts(pts, faces)
    with np.errstate(all="ignore"):
        y = _project(lambda p: rows(mf, p) @ c,
                     lambda p: np.column_stack([rows(gf, p) @ c for gf in grads]),
                     starts, masks, 6)
        bv = rows(mf, y) @ c
        ok = np.all(np.isfinite(y), axis=1) & (np.abs(bv) < 1e-6) & \
            np.all(y >= rlo, axis=1) & np.all(y <= rhi, axis=1)
        try:
            ok &= np.asarray(dom_p(_cols(y)), bool)
        except Exception:
            return y[:0]
    return y[ok]


def _fit(m_in, m_bad, m_cond, l_cond, lam, mf, lf, grads, rows, cond, dom_p, rlo, rhi,
         wlo, whi, rng, linprog, faces=()):
    """Coefficients of B from the LP and its zero-set rounds, or None."""
    import numpy as np
    n = m_in.shape[1]
    base_rows = [m_in, -m_bad]
    base_rhs = [-np.ones(len(m_in)), -np.ones(len(m_bad))]
    soft = l_cond - lam * m_cond
    extra_rows, extra_rhs = [], []
    probe = np.vstack([cond, rng.uniform(rlo, rhi, size=(len(cond), len(rlo))),
                       rng.uniform(wlo, whi, size=(len(cond), len(rlo)))])
    c = None
    for _ in range(ROUNDS):
        c = _solve(np.vstack(base_rows + extra_rows), np.concatenate(base_rhs + extra_rhs),
                   soft, n, linprog)
        if c is None:
            return None
        z = _zeros(c, mf, grads, rows, probe, dom_p, wlo, whi, faces)
        if len(z) == 0:
            return c
        with np.errstate(all="ignore"):
            lz, mz = rows(lf, z), rows(mf, z)
        viol = (lz @ c) > -1e-3
        if not viol.any():
            return c
        zr = (lz - lam * mz)[viol][:60]
        extra_rows.append(zr)
        extra_rhs.append(-np.ones(len(zr)))
    return None


def _rounded(c, monos):
    big = max(abs(v) for v in c) or 1.0
    out = []
    for den in DENOMINATORS:
        q = [Fraction(float(v / big)).limit_denominator(den) for v in c]
        b = sympy.expand(sum(sympy.Rational(f.numerator, f.denominator) * m
                             for f, m in zip(q, monos)))
        if b not in out:
            out.append(b)
    return out


def _agrees(b, gens, fs, inside, bad, cond, dom_p, rlo, rhi, wlo, whi, rng,
            faces=()) -> bool:
    """The samples agree with the rounded ``B < 0``: inside and run states
    below 0, unsafe states above, ``B' < 0`` on its sampled zero set (also
    where it meets the domain's faces)."""
    import numpy as np
    bf = sympy.lambdify(gens, b, "numpy")
    lie = sympy.expand(sum(sympy.diff(b, g) * f for g, f in zip(gens, fs)))
    lf = sympy.lambdify(gens, lie, "numpy")
    with np.errstate(all="ignore"):
        def val(fn, pts):
            return np.broadcast_to(np.asarray(fn(*_cols(pts)), float), (len(pts),))
        if not (np.all(val(bf, inside) < 0) and np.all(val(bf, bad) > 0)):
            return False
        gl = [sympy.lambdify(gens, sympy.diff(b, g), "numpy") for g in gens]
        y = np.vstack([cond, rng.uniform(rlo, rhi, size=(2 * len(cond), len(rlo))),
                       rng.uniform(wlo, whi, size=(2 * len(cond), len(rlo)))])
        starts, masks = _face_starts(y, faces)
        y = _project(lambda p: val(bf, p), lambda p: np.column_stack([val(f, p) for f in gl]),
                     starts, masks, 8)
        ok = np.all(np.isfinite(y), axis=1) & (np.abs(val(bf, y)) < 1e-8)
        try:
            ok &= np.asarray(dom_p(_cols(y)), bool)
        except Exception:
            return False
        z = y[ok]
        return bool(len(z) == 0 or np.all(val(lf, z) < 0))
