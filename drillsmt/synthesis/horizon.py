"""Interval boxes over a bounded time horizon: an untrusted proposer of one
differential cut for a flow whose domain bounds its clock (``t <= T``) and
whose precondition bounds every variable the flow reads (the reachability
benchmarks: an initial box, a short horizon, an unsafe set far away; the
lunar lander's one controller period).

How. The precondition's conjuncts give each symbol an interval (``x = e``,
``x <= e``, ``e <= x`` with e's interval known, implications whose
antecedent the intervals decide: exact rationals). Over the horizon H each
evolving variable x starts in [l, h]; a box E around those intervals is
grown until interval arithmetic bounds every right-hand side on E by
[s_lo, s_hi] with l + min(s_lo, 0)*H and h + max(s_hi, 0)*H inside E (a
Picard-style enclosure). The cut proposed is the conjunction, over the
bounded variables, of

    x < h' + S_hi*(t - old(t))  &  x > l' + S_lo*(t - old(t))

with h' just above h, l' just below l, S_hi > s_hi and S_lo < s_lo
rounded outwards to short decimals (strict atoms: the barrier rule's
condition of a strict atom is first order, small enough for the solver
with many atoms; the start is inside, so the init holds): on
the face where an atom is tight, the others hold and so the state is in E,
where x' < S_hi (> S_lo) — the barrier rule's condition for a conjunction
(``logic.lie.barrier_condition``), which the rules check like any other.

Nothing here is believed: the cut goes to the rules (dI, dbx, the barrier
rule; its init from the precondition), and a box that interval arithmetic
got wrong only fails there. This module must never call a solver or decide
a verdict; floats are used only to choose numbers.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Dict, List, Optional, Tuple

from ..frontend import ir
from ..frontend.walk import conjuncts, constant_value, free_symbols

GROWTH_ROUNDS = 40          # widenings of the box before giving up
MAX_WIDTH = 1e6             # a box wider than this: the flow is not bounded over H
DIGITS = 4                  # significant digits of the proposed slopes


# ------------------------------------------------------------ intervals
def _mul(a, b):
    ps = [x * y for x in a for y in b]
    ps = [p - p if p != p else p for p in ps]        # 0 * inf (a NaN): 0
    return min(ps), max(ps)


def _pow(a, n: int):
    lo, hi = a
    if n == 0:
        return lo ** 0, lo ** 0
    if n % 2 == 1 or lo >= 0:
        return lo ** n, hi ** n
    if hi <= 0:
        return hi ** n, lo ** n
    return lo - lo, max(lo ** n, hi ** n)


MAX_POWER = 16      # a larger integer power: no enclosure (exact bounds would swell)


def interval(t: ir.Term, env: Dict[str, tuple], exact: bool = False) -> Optional[tuple]:
    """An enclosure of ``t`` over the box ``env``, or None where a symbol is
    unbounded or a construct is outside + - * / integer powers, abs, min
    and max. In floats (widened by the caller's margins), or with
    ``exact`` in the rationals of ``env`` (the precondition's bounds: the
    cut's init obligation asks them exactly)."""
    def rec(u):
        return interval(u, env, exact)
    if isinstance(t, ir.Number):
        v = t.value if exact else float(t.value)
        return v, v
    if isinstance(t, ir.Var):
        return env.get(t.name)
    if isinstance(t, ir.FuncApp):
        if not t.args:
            return env.get(t.name)
        args = [rec(a) for a in t.args]
        if any(a is None for a in args):
            return None
        if t.name == "abs" and len(args) == 1:
            lo, hi = args[0]
            return (lo - lo if lo <= 0 <= hi else min(abs(lo), abs(hi))), max(abs(lo), abs(hi))
        if t.name in ("min", "max") and len(args) == 2:
            (a, b), (c, d) = args
            return (min(a, c), min(b, d)) if t.name == "min" else (max(a, c), max(b, d))
        return None
    if isinstance(t, ir.Neg):
        a = rec(t.arg)
        return None if a is None else (-a[1], -a[0])
    if isinstance(t, ir.BinOp):
        a = rec(t.left)
        if t.op == "^":
            n = constant_value(t.right)
            if a is None or n is None or n.denominator != 1 or not 0 <= n <= MAX_POWER:
                return None
            return _pow(a, int(n))
        b = rec(t.right)
        if a is None or b is None:
            return None
        if t.op == "+":
            return a[0] + b[0], a[1] + b[1]
        if t.op == "-":
            return a[0] - b[1], a[1] - b[0]
        if t.op == "*":
            return _mul(a, b)
        if t.op == "/":
            if b[0] <= 0 <= b[1]:
                return None
            return _mul(a, (1 / b[1], 1 / b[0]))
    return None


def _decided(f: ir.Formula, env) -> Optional[bool]:
    """Is ``f`` true (False: false) on the whole box ``env``? None: not decided."""
    if isinstance(f, ir.And):
        a, b = _decided(f.left, env), _decided(f.right, env)
        return False if False in (a, b) else (True if a is True and b is True else None)
    if isinstance(f, ir.Cmp):
        a, b = interval(f.left, env, True), interval(f.right, env, True)
        if a is None or b is None:
            return None
        if f.op in ("<=", "<"):
            strict = f.op == "<"
            if (a[1] < b[0]) or (a[1] == b[0] and not strict):
                return True
            if (a[0] > b[1]) or (a[0] == b[1] and strict):
                return False
        if f.op in (">=", ">"):
            return _decided(ir.Cmp("<=" if f.op == ">=" else "<", f.right, f.left), env)
    return None


def precondition_box(pre: List[ir.Formula]) -> Dict[str, Tuple[Fraction, Fraction]]:
    """The exact interval each symbol gets from the precondition's
    conjuncts, where it gets both ends."""
    lo: Dict[str, Fraction] = {}
    hi: Dict[str, Fraction] = {}

    def env():
        return {x: (lo[x], hi[x]) for x in lo if x in hi}

    def name(t):
        if isinstance(t, ir.Var):
            return t.name
        if isinstance(t, ir.FuncApp) and not t.args:
            return t.name
        return None

    def bound(x, op, e):
        iv = interval(e, env(), True)
        if iv is None:
            return False
        changed = False
        if op in ("=", "<=", "<") and (x not in hi or iv[1] < hi[x]):
            hi[x] = iv[1]
            changed = True
        if op in ("=", ">=", ">") and (x not in lo or iv[0] > lo[x]):
            lo[x] = iv[0]
            changed = True
        return changed

    facts = []
    for c in pre:
        facts += conjuncts(c)
    flip = {"<=": ">=", "<": ">", ">=": "<=", ">": "<", "=": "="}
    for _ in range(8):
        changed = False
        for c in list(facts):
            if isinstance(c, ir.Imply) and _decided(c.left, env()) is True:
                facts += [g for g in conjuncts(c.right) if g not in facts]
                changed = True
                facts.remove(c)
                continue
            if not isinstance(c, ir.Cmp) or c.op not in flip:
                continue
            x, y = name(c.left), name(c.right)
            if x is not None and (y is None or y not in free_symbols(c.left)):
                changed |= bound(x, c.op, c.right)
            if y is not None and x != y:
                changed |= bound(y, flip[c.op], c.left)
        if not changed:
            break
    return env()


# ------------------------------------------------------------ the cut
def _round(v: float, up: bool) -> Fraction:
    """``v`` rounded outwards to DIGITS significant digits, as a rational."""
    if v == 0:
        return Fraction(0)
    e = math.floor(math.log10(abs(v))) - DIGITS + 1
    q = v / 10.0 ** e
    q = math.ceil(q) if up else math.floor(q)
    return Fraction(q) * Fraction(10) ** e


def _horizon(domain, clock: str) -> Optional[Fraction]:
    """T of a domain conjunct ``clock <= T`` (or < T), T a closed term."""
    best = None
    for c in conjuncts(domain) if domain is not None else []:
        if not isinstance(c, ir.Cmp):
            continue
        if c.op in ("<=", "<") and c.left == ir.Var(clock):
            v = constant_value(c.right)
        elif c.op in (">=", ">") and c.right == ir.Var(clock):
            v = constant_value(c.left)
        else:
            continue
        if v is not None and (best is None or v < best):
            best = v
    return best


def cuts(ode: ir.ODE, clock: str, pre: List[ir.Formula]) -> List[ir.Formula]:
    """The monotonicity cuts and the interval box cut for ``ode`` over its
    clock's horizon (module docstring), in chain order; none where there is
    no horizon, no bounded start or no enclosure."""
    field = {x: rhs for x, rhs in ode.eqs}
    if field.get(clock) != ir.Number(Fraction(1)):
        return None
    T = _horizon(ode.domain, clock)
    start = precondition_box(pre)
    if T is None or clock not in start:
        return []
    H = float(T - start[clock][0])
    if not H > 0:
        return []
    # the variables whose start is bounded and whose right-hand side reads
    # only bounded symbols (the others leave the box, the constants stay)
    xs = [x for x in field if x != clock and x in start]
    while True:
        known = set(xs) | {clock} | (set(start) - set(field))
        keep = [x for x in xs if free_symbols(field[x]) <= known]
        if keep == xs:
            break
        xs = keep
    if not xs:
        return []
    init = {x: (float(start[x][0]), float(start[x][1])) for x in xs}
    consts = {c: (float(v[0]), float(v[1])) for c, v in start.items() if c not in field}
    # how far below l and above h the box reaches: apart, so that a fast
    # fall does not widen the box upwards too (interval arithmetic then
    # overestimates every rate that reads x)
    def around(down, up):
        """The box: each x from l - down[x] to h + up[x], the constants at
        their intervals, the clock over the horizon."""
        box = dict(consts)
        box.update({x: (init[x][0] - down[x], init[x][1] + up[x]) for x in xs})
        box[clock] = (float(start[clock][0]), float(T))
        return box

    below = {x: 1e-6 + 1e-3 * (init[x][1] - init[x][0]) for x in xs}
    above = dict(below)
    slopes = None
    for _ in range(GROWTH_ROUNDS):
        box = around(below, above)
        rates = {x: interval(field[x], box) for x in xs}
        if any(r is None or not all(math.isfinite(v) for v in r) for r in rates.values()):
            return []
        grown = False
        for x in xs:
            lo, hi = rates[x]
            pad = 1e-3 * (abs(lo) + abs(hi)) + 1e-6
            down, up = max(0.0, pad - lo) * H, max(0.0, hi + pad) * H
            if down > below[x]:
                below[x], grown = 1.2 * down + 1e-6, True
            if up > above[x]:
                above[x], grown = 1.2 * up + 1e-6, True
        if any(w > MAX_WIDTH for w in list(below.values()) + list(above.values())):
            return []
        if not grown:
            slopes = {}
            for x in xs:
                lo, hi = rates[x]
                pad = 1e-3 * (abs(lo) + abs(hi)) + 1e-6
                slopes[x] = (_round(lo - pad, False), _round(hi + pad, True))
            # the rounded slopes must keep the box inside the one the rates hold on
            if all(max(0.0, float(slopes[x][1])) * H <= above[x] and
                   max(0.0, -float(slopes[x][0])) * H <= below[x] for x in xs):
                break
            for x in xs:
                below[x] *= 1.2
                above[x] *= 1.2
            slopes = None
    if slopes is None:
        return []
    # monotone variables, found in order: x' >= 0 on the box with the lower
    # ends of those found before tight (their cuts come first in the chain,
    # so dI proves x >= old(x) from them); exact bounds that a strict box
    # atom cannot give (v >= -5 for the post v^2 <= 25 from v = -5)
    up, down = [], []
    while True:
        box = around({x: 0.0 if x in up else below[x] for x in xs},
                     {x: 0.0 if x in down else above[x] for x in xs})
        found = False
        for x in xs:
            r = interval(field[x], box)
            if r is None:
                continue
            if x not in up and r[0] >= 0:
                up.append(x)
                found = True
            elif x not in down and r[1] <= 0:
                down.append(x)
                found = True
        if not found:
            break
    out = []
    for x in xs:
        if x in up:
            out.append(ir.Cmp(">=", ir.Var(x), ir.Old(ir.Var(x))))
        if x in down:
            out.append(ir.Cmp("<=", ir.Var(x), ir.Old(ir.Var(x))))
    # chain order: as found (a before v when v' reads a)
    out.sort(key=lambda c: (up + down).index(c.left.name) if c.left.name in up + down else 0)
    tau = ir.BinOp("-", ir.Var(clock), ir.Old(ir.Var(clock)))
    atoms = []
    for x in xs:
        s_lo, s_hi = slopes[x]
        # strict atoms just outside the start's interval: the barrier
        # rule's condition of a strict atom is first order (small enough
        # for the solver with many atoms), and the start is inside
        l, h = start[x]
        gap = Fraction(1, 10 ** 6) * (1 + abs(l) + abs(h) + (h - l))
        atoms.append(ir.Cmp("<", ir.Var(x), _affine(_above(h, gap), s_hi, tau)))
        atoms.append(ir.Cmp(">", ir.Var(x), _affine(-_above(-l, gap), s_lo, tau)))
    box_cut = atoms[0]
    for a in atoms[1:]:
        box_cut = ir.And(box_cut, a)
    return out + [box_cut]


def _above(v: Fraction, gap: Fraction) -> Fraction:
    """A short decimal in (v, v + gap]."""
    k = 0
    while True:
        q = Fraction(math.floor(v * 10 ** k) + 1, 10 ** k)
        if q - v <= gap:
            return q
        k += 1


def _affine(c: Fraction, s: Fraction, tau: ir.Term) -> ir.Term:
    """c + s*tau as IR, without a zero term."""
    if s == 0:
        return ir.Number(c)
    term = ir.BinOp("*", ir.Number(s), tau) if s > 0 else \
        ir.BinOp("*", ir.Number(-s), tau)
    if c == 0 and s > 0:
        return term
    return ir.BinOp("+" if s > 0 else "-", ir.Number(c), term)
