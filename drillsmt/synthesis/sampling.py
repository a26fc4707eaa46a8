"""A cheap numeric filter of candidate cuts, before any solver call
(untrusted, and it can only drop candidates, never accept one).

For a Problem ``pre -> [ode] post`` every run of the ODE starts in a state
of the precondition, so a cut that fails somewhere along a simulated run
from a sampled initial state is false on a real run and can never be
proved: it is dropped before the rules spend obligations on it. The runs
are fixed-step Runge-Kutta in floats from a fixed seed; a violation counts
only beyond a relative margin, and a run stops where it leaves the domain
or stops being finite. A candidate the filter cannot evaluate is kept.
The rules still prove every candidate that is kept.
"""

from __future__ import annotations

from typing import List

import sympy

from ..frontend import ir
from ..frontend.walk import free_symbols, map_formula_terms, map_term

SEED = 1
STARTS = 24             # sampled initial states
STEPS = 60              # Runge-Kutta steps per run
HORIZON = 1.0           # simulated time per run
MARGIN = 1e-6
ACCURACY = 1e-8     # step-doubling error at which a run stops


def _placeheld(f: ir.Formula) -> ir.Formula:
    def leaf(t):
        if isinstance(t, ir.Old) and isinstance(t.arg, ir.Var):
            return ir.Var("old#" + t.arg.name)
        return None
    return map_formula_terms(f, lambda t: map_term(t, leaf))


def slack(f, env, to_sympy, cache):
    """min over the points of how much ``f`` holds (>= 0: holds; < 0:
    fails), as a numpy array, or None if ``f`` cannot be evaluated."""
    import numpy as np
    if isinstance(f, ir.And):
        a, b = slack(f.left, env, to_sympy, cache), slack(f.right, env, to_sympy, cache)
        return None if a is None or b is None else np.minimum(a, b)
    if isinstance(f, ir.Or):
        a, b = slack(f.left, env, to_sympy, cache), slack(f.right, env, to_sympy, cache)
        return None if a is None or b is None else np.maximum(a, b)
    if isinstance(f, ir.Imply):
        return slack(ir.Or(ir.Not(f.left), f.right), env, to_sympy, cache)
    if isinstance(f, ir.Not) and isinstance(f.arg, ir.Cmp):
        flip = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "=": "!=", "!=": "="}
        return slack(ir.Cmp(flip[f.arg.op], f.arg.left, f.arg.right), env, to_sympy, cache)
    if isinstance(f, ir.Not) and isinstance(f.arg, (ir.And, ir.Or)):
        a, b = f.arg.left, f.arg.right
        g = ir.Or(ir.Not(a), ir.Not(b)) if isinstance(f.arg, ir.And) else \
            ir.And(ir.Not(a), ir.Not(b))
        return slack(g, env, to_sympy, cache)
    if isinstance(f, ir.TrueF):
        return np.full(next(iter(env.values())).shape, np.inf)
    if not isinstance(f, ir.Cmp):
        return None
    try:
        d = sympy.expand(to_sympy(f.left) - to_sympy(f.right))
    except Exception:
        return None
    names = sorted(str(s) for s in d.free_symbols)
    if any(n not in env for n in names):
        return None
    fn = sympy.lambdify([sympy.Symbol(n, real=True) for n in names], d, "numpy")
    with np.errstate(all="ignore"):
        v = np.broadcast_to(np.asarray(fn(*[env[n] for n in names]), float),
                            next(iter(env.values())).shape)
    tol = MARGIN * (1.0 + np.abs(v))
    if f.op in (">", ">="):
        return v + tol
    if f.op in ("<", "<="):
        return -v + tol
    if f.op == "=":
        return tol - np.abs(v)
    return np.abs(v) + tol if f.op == "!=" else None


def keep(cands: List[ir.Formula], field_, clock: str, ghost: bool, pre, domain,
         to_sympy) -> List[bool]:
    """For each candidate: False if a simulated run from a sampled state of
    ``pre`` breaks it (it is then false on a real run), else True. Only
    where every conjunct of ``pre`` and the field speak of the evolving
    variables alone (a constant left unsampled could make a true cut look
    false); ``ghost``: the clock is the rules' ghost (it starts anywhere)."""
    import numpy as np
    names = sorted(x for x in field_ if x != clock or not ghost)
    gens = [sympy.Symbol(x, real=True) for x in names]
    out = [True] * len(cands)
    fs = [sympy.expand(field_[x]) for x in names]
    if not gens or any(f.free_symbols - set(gens) for f in fs):
        return out
    ev = set(names)
    if not pre or any(not free_symbols(c) <= ev for c in pre):
        return out
    from .barrier import compile_formula, conj_all, value_scale
    try:
        init_p = compile_formula(conj_all(pre), gens, to_sympy)
        dom_p = compile_formula(domain if domain is not None else ir.TrueF(), gens, to_sympy)
        rhs = sympy.lambdify(gens, fs, "numpy")
    except Exception:
        return out
    rng = np.random.default_rng(SEED)
    scale = value_scale(pre, to_sympy)
    box = rng.uniform(-scale, scale, size=(4000, len(gens)))
    with np.errstate(all="ignore"):
        try:
            starts = box[init_p([box[:, i] for i in range(len(gens))])][:STARTS]
        except Exception:
            return out
    if len(starts) == 0:
        return out
    h = HORIZON / STEPS

    def f(y):
        return np.column_stack([np.broadcast_to(np.asarray(v, float), (len(y),))
                                for v in rhs(*[y[:, i] for i in range(len(gens))])])
    pts, times, origin = [starts], [np.zeros(len(starts))], [starts]
    y = starts.copy()
    alive = np.ones(len(y), bool)
    with np.errstate(all="ignore"):
        def rk4(y, h):
            k1 = f(y)
            k2 = f(y + h / 2 * k1)
            k3 = f(y + h / 2 * k2)
            k4 = f(y + h * k3)
            return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        for k in range(1, STEPS + 1):
            full = rk4(y, h)
            y = rk4(rk4(y, h / 2), h / 2)
            ok = np.all(np.isfinite(y), axis=1) & np.all(np.abs(y) < 1e6, axis=1)
            # a run whose step is not accurate (a fast or exploding flow)
            # stops there: its inaccurate states would drop true cuts
            ok &= np.all(np.abs(full - y) <= ACCURACY * (1.0 + np.abs(y)), axis=1)
            try:
                ok &= dom_p([y[:, i] for i in range(len(gens))])
            except Exception:
                return out
            alive &= ok            # a run stops for good where it leaves the domain
            if not alive.any():
                break
            pts.append(y[alive])
            times.append(np.full(int(alive.sum()), k * h))
            origin.append(starts[alive])
    p, t, o = np.vstack(pts), np.concatenate(times), np.vstack(origin)
    env = {x: p[:, i] for i, x in enumerate(names)}
    env.update({"old#" + x: o[:, i] for i, x in enumerate(names)})
    if ghost:
        env[clock] = t
        env["old#" + clock] = np.zeros(len(t))
    cache: dict = {}
    for i, c in enumerate(cands):
        try:
            s = slack(_placeheld(c), env, to_sympy, cache)
        except Exception:
            s = None
        if s is not None and np.any(np.isfinite(s) & (s < 0)):
            out[i] = False
    return out
