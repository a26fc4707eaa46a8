"""Lie derivatives of terms along an ODE, and the dI, dbx and barrier conditions.

Terms become exact rational functions (``logic.poly``: Fractions, no
floats), are differentiated there, and come back as IR. This module is part
of the trusted core: a wrong derivative is a wrong proof. It refuses
(``NotDifferentiable``) rather than guess: uninterpreted functions of
evolving variables, non-integer powers, built-ins other than exp, sin and
cos (differentiated by the chain rule, ``_CHAIN``) and divisions by zero
are refused.

Cancelling a common factor (x*c/c to x) is an identity only where the
factor is non-zero: the callers keep the divisors of the formula as side
conditions, and the ODE's own divisors are proved non-zero throughout the
domain by the "ode defined" obligation.

sympy is not needed here; ``to_sympy``/``from_sympy`` remain for the
simulator (``dynamics``), and import it only when called.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Dict, Optional

from ..frontend import ir
from ..frontend.walk import conj, constant_value, nodes
from .poly import Poly, Rat, divide


class NotDifferentiable(Exception):
    """dI does not apply; the message says why."""


def to_rat(t: ir.Term, evolving: frozenset = frozenset()) -> Rat:
    """``t`` as an exact rational function of its symbols; a function
    application of constants is a constant, named "app#k" ('#' is in no
    .kyx identifier)."""
    if isinstance(t, ir.Number):
        return Rat.const(t.value)
    if isinstance(t, ir.Var):
        return Rat.var(t.name)
    if isinstance(t, ir.Neg):
        return -to_rat(t.arg, evolving)
    if isinstance(t, ir.BinOp):
        if t.op == "^":
            n = constant_value(t.right)
            if n is not None and n.denominator != 1 and not _reads(t.left, evolving):
                # a root of constants (2^(1/2)) is a constant, like f(b) below
                return Rat.var("app#" + _key(t))
            if n is None or n.denominator != 1:
                raise NotDifferentiable("a power with a non-integer exponent")
            a = to_rat(t.left, evolving)
            try:
                return a ** int(n)
            except ZeroDivisionError:
                raise NotDifferentiable(f"a division by zero ({_show(t)})") from None
        a, b = to_rat(t.left, evolving), to_rat(t.right, evolving)
        if t.op == "+":
            return a + b
        if t.op == "-":
            return a - b
        if t.op == "*":
            return a * b
        if t.op == "/":
            try:
                return a / b
            except ZeroDivisionError:
                raise NotDifferentiable(f"a division by zero ({_show(t)})") from None
    if isinstance(t, ir.FuncApp):
        from ..frontend.walk import term_symbols
        if any(term_symbols(a) & evolving for a in t.args):
            if t.name in _CHAIN and len(t.args) == 1:
                # kyx.math's exp, sin, cos of an evolving term: a symbol
                # whose derivative the chain rule gives (``_lie``)
                return Rat.var("fn#" + _key(t))
            raise NotDifferentiable(f"function '{t.name}' of an evolving variable")
        return Rat.var("app#" + _key(t))
    raise NotDifferentiable(f"cannot differentiate {type(t).__name__}")


# kyx.math's functions with a known derivative, (f(u))' = D(u) * u': the
# elaborator refuses an archive that redefines them (``elaborate.
# _FIXED_BUILTINS``), so these names are the real functions. Their symbols
# stay uninterpreted in the solver (with true facts such as exp(u) > 0):
# what the solver shows for every function it shows for the real one.
_CHAIN = {
    "exp": lambda u: ir.FuncApp("exp", (u,)),
    "sin": lambda u: ir.FuncApp("cos", (u,)),
    "cos": lambda u: ir.Neg(ir.FuncApp("sin", (u,))),
}


def _show(t) -> str:
    from ..frontend import printer
    return printer.term(t)


_APPS: Dict[str, ir.Term] = {}       # "k" of "app#k" -> the application it stands for
_KEYS: Dict[ir.Term, str] = {}


def _key(t: ir.FuncApp) -> str:
    k = _KEYS.get(t)
    if k is None:
        k = _KEYS[t] = str(len(_KEYS) + 1)
        _APPS[k] = t
    return k


def _symbol_ir(name: str) -> ir.Term:
    if name.startswith("app#"):
        return _APPS[name[len("app#"):]]
    if name.startswith("fn#"):
        return _APPS[name[len("fn#"):]]
    return ir.Var(name)


def _mono_ir(m) -> ir.Term:
    out = None
    for v, e in m:
        f = _symbol_ir(v)
        if e != 1:
            f = ir.BinOp("^", f, ir.Number(Fraction(e)))
        out = f if out is None else ir.BinOp("*", out, f)
    return out


def _poly_ir(p: Poly) -> ir.Term:
    if p.is_zero():
        return ir.Number(Fraction(0))
    # a fixed order: higher total degree first, then by the monomials
    items = sorted(p.terms.items(), key=lambda mc: (-sum(e for _, e in mc[0]), mc[0]))
    out = None
    for m, c in items:
        mono = _mono_ir(m)
        mag = abs(c)
        body = ir.Number(mag) if mono is None else \
            mono if mag == 1 else ir.BinOp("*", ir.Number(mag), mono)
        if out is None:
            out = body if c > 0 else (ir.Neg(body) if mono is not None and mag == 1
                                      else ir.Number(c) if mono is None
                                      else ir.BinOp("*", ir.Number(c), mono))
        else:
            out = ir.BinOp("+" if c > 0 else "-", out, body)
    return out


def to_ir(r: Rat) -> ir.Term:
    """The IR term of a rational function: numerator / product of factors."""
    num = _poly_ir(r.num)
    if not r.den:
        return num
    den = None
    for f, e in r.den:
        t = _poly_ir(f)
        if e != 1:
            t = ir.BinOp("^", t, ir.Number(Fraction(e)))
        den = t if den is None else ir.BinOp("*", den, t)
    return ir.BinOp("/", num, den)


class _Field:
    """An ODE's right-hand sides as rational functions, each converted when
    first needed: a right-hand side that cannot be (tan of an evolving
    variable) matters only to terms that depend on its variable."""

    def __init__(self, field: Dict[str, ir.Term]):
        self.field, self.ev, self.rats = field, frozenset(field), {}

    def __getitem__(self, x: str) -> Rat:
        r = self.rats.get(x)
        if r is None:
            r = self.rats[x] = to_rat(self.field[x], self.ev)
        return r


def _lie(e: Rat, field: _Field) -> Rat:
    total = Rat.const(0)
    for x in field.field:
        dx = e.diff(x)
        if not dx.is_zero():
            total = total + dx * field[x]
    # f(u) of an evolving u (exp, sin, cos): d/dt f(u) = f'(u) * u'
    for s in sorted(n for n in e.symbols() if n.startswith("fn#")):
        ds = e.diff(s)
        if not ds.is_zero():
            app = _APPS[s[len("fn#"):]]
            u = app.args[0]
            total = total + ds * to_rat(_CHAIN[app.name](u), field.ev) * \
                _lie(to_rat(u, field.ev), field)
    return total


def function_symbol(app: ir.FuncApp) -> str:
    """The symbol ("fn#k") ``to_rat`` gives ``app``, a function (exp, sin,
    cos) of an evolving term: ``to_ir`` turns it back into ``app``."""
    return "fn#" + _key(app)


def rat_derivative(r: Rat, field: Dict[str, ir.Term]) -> Rat:
    """The Lie derivative of a rational function along ``field`` (its
    "fn#k" symbols by the chain rule): ``lie_derivative`` without the IR."""
    return _lie(r, _Field(field))


def lie_derivative(t: ir.Term, field: Dict[str, ir.Term]) -> ir.Term:
    """Sum over x of d t/d x * f_x, with ``field`` mapping each evolving symbol
    to its right-hand side (already in terms of the evolving symbols)."""
    fl = _Field(field)
    return to_ir(_lie(to_rat(t, fl.ev), fl))


# ------------------------------------------------ sympy, for the simulator
def to_sympy(t: ir.Term, evolving: frozenset = frozenset()):
    import sympy
    if isinstance(t, ir.Number):
        return sympy.Rational(t.value.numerator, t.value.denominator)
    if isinstance(t, ir.Var):
        return sympy.Symbol(t.name, real=True)
    if isinstance(t, ir.Neg):
        return -to_sympy(t.arg, evolving)
    if isinstance(t, ir.BinOp):
        a, b = to_sympy(t.left, evolving), to_sympy(t.right, evolving)
        if t.op in ir.RING:
            return ir.RING[t.op](a, b)
        if t.op == "/":
            return a / b
        if t.op == "^":
            n = constant_value(t.right)
            if n is not None and n.denominator != 1 and not _reads(t.left, evolving):
                # a root of constants (2^(1/2)) is a constant, like f(b) below
                return sympy.Symbol("app#" + _key(t), real=True)
            if n is None or n.denominator != 1:
                raise NotDifferentiable("a power with a non-integer exponent")
            return a ** int(n)
    if isinstance(t, ir.FuncApp):
        from ..frontend.walk import term_symbols
        if any(term_symbols(a) & evolving for a in t.args):
            raise NotDifferentiable(f"function '{t.name}' of an evolving variable")
        return sympy.Symbol("app#" + _key(t), real=True)
    raise NotDifferentiable(f"cannot differentiate {type(t).__name__}")


def _reads(t: ir.Term, evolving: frozenset) -> bool:
    from ..frontend.walk import term_symbols
    return bool(term_symbols(t) & evolving)


def from_sympy(e, exp: bool = False) -> ir.Term:
    """The IR of a sympy expression of rationals, symbols, + * and integer
    powers; ``exp``: also ``exp(...)`` and ``E`` (the closed forms of
    flows, ``dynamics.closedform``), which elsewhere are refused."""
    import sympy
    if not e.is_finite and e.is_number:      # zoo, oo, nan: a division by zero
        raise NotDifferentiable(f"the expression is undefined ({e})")
    if e.is_Rational:
        return ir.Number(Fraction(int(e.p), int(e.q)))
    if e.is_Symbol:
        name = e.name
        if name.startswith("app#"):
            return _APPS[name[len("app#"):]]
        return ir.Var(name)
    if exp and e is sympy.E:
        return ir.FuncApp("exp", (ir.Number(Fraction(1)),))
    if exp and isinstance(e, sympy.exp):
        return ir.FuncApp("exp", (from_sympy(e.args[0], exp),))
    if e.is_Add:
        terms = [from_sympy(a, exp) for a in sympy.Add.make_args(e)]
        out = terms[0]
        for t in terms[1:]:
            out = ir.BinOp("+", out, t)
        return out
    if e.is_Mul:
        num, den = [], []
        for f in sympy.Mul.make_args(e):
            if f.is_Pow and f.exp.is_Integer and f.exp < 0:
                den.append(from_sympy(f.base ** (-f.exp), exp))
            elif f.is_Rational and f.q != 1:
                if f.p != 1:
                    num.append(ir.Number(Fraction(int(f.p))))
                den.append(ir.Number(Fraction(int(f.q))))
            else:
                num.append(from_sympy(f, exp))
        out = num[0] if num else ir.Number(Fraction(1))
        for t in num[1:]:
            out = ir.BinOp("*", out, t)
        for t in den:
            out = ir.BinOp("/", out, t)
        return out
    if e.is_Pow and e.exp.is_Integer:
        if e.exp < 0:
            return ir.BinOp("/", ir.Number(Fraction(1)), from_sympy(e.base ** (-e.exp), exp))
        return ir.BinOp("^", from_sympy(e.base, exp), ir.Number(Fraction(int(e.exp))))
    raise NotDifferentiable(f"cannot translate {e} back")


def dbx_condition(f: ir.Formula, field: Dict[str, ir.Term], evolving: frozenset,
                  rewrite: Optional[Dict[str, ir.Term]] = None) -> ir.Formula:
    """The Darboux (dbx) condition: for ``p >= 0`` (or > 0), ``p' >= g*p``
    throughout the domain keeps p >= 0, for any cofactor g continuous along
    the flow (then (p*exp(-int g))' >= 0); for ``p = 0`` (or != 0),
    ``p' = g*p``. p must be a polynomial in the evolving variables; p' may
    be a rational function N/D of them, and then g = q/D with q the
    quotient of dividing N by p (``poly.divide``, the algorithm of
    sympy.div, as polynomials in the evolving variables sorted by name):
    every divisor of g is required non-zero in the condition, which makes g
    continuous wherever the condition holds. The cofactor's choice affects
    only completeness, the condition is checked by the solver like any
    other. ``rewrite`` (x -> e, from domain equations ``x = e``): where N
    divided by p leaves a remainder, N with x replaced by e is divided
    too, and its quotient taken when that leaves none (the fractional
    Darboux equality ``x' = (A*y + B*x)/z^2, z' = (A*x + B)/z & y = x^2``).
    The condition itself always reads the true p'. With g = 0 this is dI.
    Raises NotDifferentiable where no atom gets a non-zero cofactor, so
    that dbx is only tried where it adds something."""
    from ..frontend.walk import free_symbols
    useful = []
    syms = sorted(evolving)
    rats = _Field(field)

    def cond(g: ir.Formula) -> ir.Formula:
        if isinstance(g, ir.Not) and isinstance(g.arg, ir.Cmp):
            return cond(ir.Cmp(_FLIP[g.arg.op], g.arg.left, g.arg.right))
        if isinstance(g, ir.Cmp):
            if g.op in (">=", ">"):
                p, rel = ir.BinOp("-", g.left, g.right), ">="
            elif g.op in ("<=", "<"):
                p, rel = ir.BinOp("-", g.right, g.left), ">="
            else:
                p, rel = ir.BinOp("-", g.left, g.right), "="
            sp = to_rat(p, evolving)
            dp = _lie(sp, rats)
            if not syms or not sp.is_polynomial_in(syms):
                raise NotDifferentiable("dbx needs a polynomial in the evolving variables")
            cofactor = _cofactor(dp, sp, syms, evolving, rewrite) if not sp.is_zero() \
                else Rat.const(0)
            if not cofactor.is_zero():
                useful.append(g)
            rest = to_ir(dp - cofactor * sp)
            # the argument needs g continuous along the flow: besides the
            # formula's own divisors, the cofactor's (the division may divide
            # by a leading coefficient) must be non-zero; expanding g*p could
            # cancel them out of ``rest``
            needed = divisors(g) + [d for d in divisors(to_ir(cofactor))
                                    if d not in divisors(g)]
            return conj([ir.Cmp(rel, rest, ir.Number(Fraction(0)))] +
                        [ir.Cmp("!=", d, ir.Number(Fraction(0))) for d in needed])
        if isinstance(g, (ir.And, ir.Or)):
            return ir.And(cond(g.left), cond(g.right))
        if isinstance(g, ir.Imply) and not (free_symbols(g.left) & evolving):
            return ir.Imply(g.left, cond(g.right))
        raise NotDifferentiable(f"dbx does not apply to a {type(g).__name__} formula")

    out = cond(f)
    if not useful:
        raise NotDifferentiable("no Darboux cofactor: dbx is dI here")
    return out


def _cofactor(dp: Rat, sp: Rat, syms: list, evolving: frozenset,
              rewrite: Optional[Dict[str, ir.Term]]) -> Rat:
    """The cofactor dbx tries for p (``sp``) with Lie derivative ``dp``
    (``dbx_condition``): the quotient of dp's numerator by p, over dp's
    denominator."""
    if dp.is_polynomial_in(syms):
        num, den = dp, Rat.const(1)
    else:   # the factors of the denominator with an evolving variable: D
        xs = set(syms)
        num = Rat(dp.num, tuple(fe for fe in dp.den if not fe[0].symbols() & xs))
        den = Rat(Poly.const(1), tuple(fe for fe in dp.den if fe[0].symbols() & xs))
    q, r = divide(num, sp, syms)
    if not r.is_zero() and rewrite:
        from ..frontend.walk import substitute
        try:
            alt = to_rat(substitute(to_ir(num), rewrite), evolving)
        except NotDifferentiable:
            alt = None
        if alt is not None and alt.is_polynomial_in(syms):
            q2, r2 = divide(alt, sp, syms)
            if r2.is_zero():
                q = q2
    return q * den


_DIVISORS: Dict[int, tuple] = {}     # id -> (node, its divisors): node kept, so the id stays valid


def divisors(node) -> list:
    """The divisors of the divisions (and negative powers) in a term or
    first-order formula, in order, without repeats or non-zero literals.
    The same IR objects come back on every path through a model (an ODE's
    right-hand sides, its annotations): remembered by identity."""
    hit = _DIVISORS.get(id(node))
    if hit is not None and hit[0] is node:
        return list(hit[1])
    out = _divisors(node)
    if len(_DIVISORS) > 100_000:
        _DIVISORS.clear()
    _DIVISORS[id(node)] = (node, tuple(out))
    return out


def _divisors(node) -> list:
    out: list = []
    for n in nodes(node):
        if isinstance(n, ir.BinOp):
            d = None
            if n.op == "/":
                d = n.right
            elif n.op == "^":
                # a negative exponent divides, also a computed one (x^(1-2))
                e = constant_value(n.right)
                if isinstance(n.right, ir.Neg) or (e is not None and e < 0):
                    d = n.left
            if d is not None and not (isinstance(d, ir.Number) and d.value != 0) \
                    and d not in out:
                out.append(d)
    return out


_FLIP = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "=": "!=", "!=": "="}


def di_condition(f: ir.Formula, field: Dict[str, ir.Term], evolving: frozenset) -> ir.Formula:
    """The formula that, if it holds throughout the domain, makes ``f`` an
    invariant of the ODE (given ``f`` holds at the start).

    p=q: p'=q'; p>=q, p>q: p'>=q'; p<=q, p<q: p'<=q'; p!=q: p'=q';
    A&B and A|B: both conditions; A->B with A free of evolving symbols:
    A -> B's condition. Everything else raises NotDifferentiable.
    """
    from ..frontend.walk import free_symbols
    if isinstance(f, ir.TrueF):
        return ir.TrueF()
    if isinstance(f, ir.Not) and isinstance(f.arg, ir.Cmp):
        return di_condition(ir.Cmp(_FLIP[f.arg.op], f.arg.left, f.arg.right), field, evolving)
    if isinstance(f, ir.Cmp):
        lhs = lie_derivative(f.left, field)
        rhs = lie_derivative(f.right, field)
        op = {"=": "=", "!=": "=", ">=": ">=", ">": ">=", "<=": "<=", "<": "<="}[f.op]
        # x/x cancels to 1: keep the formula's divisors as conditions,
        # so that nothing is proved through a division by zero
        return conj([ir.Cmp(op, lhs, rhs)] + [ir.Cmp("!=", d, ir.Number(Fraction(0)))
                                               for d in divisors(f)])
    if isinstance(f, (ir.And, ir.Or)):
        return ir.And(di_condition(f.left, field, evolving), di_condition(f.right, field, evolving))
    if isinstance(f, ir.Imply):
        if free_symbols(f.left) & evolving:
            raise NotDifferentiable("an implication whose antecedent the ODE changes")
        return ir.Imply(f.left, di_condition(f.right, field, evolving))
    if isinstance(f, ir.FalseF):
        return ir.TrueF()       # never holds initially, so dI fails at its init obligation
    raise NotDifferentiable(f"dI does not apply to a {type(f).__name__} formula")


BARRIER_ORDER = 3       # the highest Lie derivative a closed atom's condition looks at
# a higher derivative with more terms than this is left out (the condition
# then ends one order earlier: stronger, so still sound); their size grows
# fast with the order, and the solver gains little from such disjuncts
BARRIER_TERMS = 60


def barrier_condition(f: ir.Formula, field: Dict[str, ir.Term], evolving: frozenset) -> ir.Formula:
    """The barrier condition (KeYmaera X's ``barrier``, dgBarrier) of a
    conjunction of inequalities: if it holds throughout the domain (with
    the cuts before), ``f`` is an invariant of the ODE, given it holds at
    the start. Unlike dI it constrains the derivative only on the
    boundary ``p = 0`` of each atom, so that an invariant whose Lie
    derivative changes sign inside the set (most nonlinear benchmarks)
    can still be proved.

    Each atom is written ``p > 0`` or ``p >= 0`` (``l > r``: p = l - r;
    ``l < r``: p = r - l; ``!(l <= r)`` as ``l > r``). The condition of
    atom i assumes ``p_i = 0`` and the closures (``q >= 0`` for ``q > 0``)
    of the other atoms:

    - strict atom ``p > 0``: ``p' > 0`` (first order only);
    - closed atom ``p >= 0``: the first non-vanishing Lie derivative is
      positive, ``p' > 0 | (p' = 0 & (p'' > 0 | (p'' = 0 & p''' > 0)))``,
      up to ``BARRIER_ORDER`` (a derivative of more than ``BARRIER_TERMS``
      terms ends the chain before it: a shorter chain is a stronger
      condition).

    Why it is sound. Let x(t), t in [0, T], be a run in the domain (the
    cuts before hold along it, they were proved invariant; the field's
    divisors are non-zero in the domain, the "ode defined" obligation, so
    the Lie derivatives are the time derivatives along it), F the
    conjunction, F at time 0, and suppose F fails at T. Let s be the sup of
    the times t such that F holds on all of [0, t]. By continuity (p is a
    rational function whose divisors are non-zero along the run: they
    are conditions here) every atom's closure holds at s.
    (1) F holds at s. Then s < T and F fails at times arbitrarily close
    after s; with finitely many atoms, one atom, i, fails at times
    t_k -> s from above. An atom that is positive at s stays so nearby,
    so p_i(s) = 0, and atom i is closed (a strict one would fail at s).
    Its condition applies at x(s): the first derivative of p_i(x(t)) that
    does not vanish at s is positive, so by Taylor p_i > 0 on (s, s + e):
    no t_k there, a contradiction.
    (2) F fails at s. Then s > 0 and F holds on [0, s); a closed atom
    that fails at s would contradict its closure, so a strict atom
    p_i > 0 has p_i(s) = 0 and p_i > 0 on [0, s). Its condition gives
    d/dt p_i(x(s)) > 0, so p_i < 0 just before s: a contradiction.
    A strict atom needs case (2), which only a first derivative settles:
    p = (t - 1)^2 along x' = 1 (x = t) satisfies p = 0 -> p' = 0 & p'' > 0,
    yet ``p > 0`` fails at t = 1, where p touches 0 and comes back. And
    ``p' >= 0`` would not do for any atom: p = -x^2 >= 0 from x = 0 along
    x' = 1 has p' = -2x = 0 at p = 0 and is negative after.

    Conjuncts free of the evolving variables never change: they are
    assumed as they are, with no condition of their own, like the antecedent of an
    implication ``A -> G`` with A free of them (the condition is then
    ``A -> condition of G``). Anything else (equalities, disjunctions,
    != ) raises NotDifferentiable, as do atoms that are not rational
    functions of the evolving variables, or a formula with nothing for
    the rule to do (no atom that the flow changes). The formula's divisors
    must be non-zero throughout the domain (conditions beside the
    implications): p is continuous along the run only then."""
    from ..frontend.walk import free_symbols
    atoms, fixed = [], []     # (guards, l, r, strict, p) ; facts the flow does not change

    def collect(g: ir.Formula, guards: tuple):
        if isinstance(g, ir.TrueF):
            return
        if isinstance(g, ir.And):
            collect(g.left, guards)
            collect(g.right, guards)
            return
        if isinstance(g, ir.Imply) and not (free_symbols(g.left) & evolving):
            collect(g.right, guards + (g.left,))
            return
        if not (free_symbols(g) & evolving):
            fixed.append(_guarded(guards, g))
            return
        if isinstance(g, ir.Not) and isinstance(g.arg, ir.Cmp) and g.arg.op in _FLIP:
            g = ir.Cmp(_FLIP[g.arg.op], g.arg.left, g.arg.right)
        if not (isinstance(g, ir.Cmp) and g.op in (">", ">=", "<", "<=")):
            raise NotDifferentiable(f"barrier does not apply to a {type(g).__name__} formula"
                                    if not isinstance(g, ir.Cmp) else
                                    f"barrier does not apply to an '{g.op}' atom")
        hi, lo = (g.left, g.right) if g.op in (">", ">=") else (g.right, g.left)
        atoms.append((guards, g, g.op in (">", "<"), ir.BinOp("-", hi, lo)))

    collect(f, ())
    if not atoms:
        raise NotDifferentiable("no atom that the flow changes: barrier is dI here")
    rats = _Field(field)
    zero = ir.Number(Fraction(0))
    parts = []
    for i, (guards, g, strict, p) in enumerate(atoms):
        sp = to_rat(p, evolving)
        if not (sp.symbols() & evolving):
            raise NotDifferentiable("an atom whose difference cancels to a constant")
        derivs = [_lie(sp, rats)]
        while not strict and len(derivs) < BARRIER_ORDER:
            d = _lie(derivs[-1], rats)
            if len(d.num.terms) > BARRIER_TERMS:
                break
            derivs.append(d)
        closures = [_guarded(gs, ir.Cmp(_CLOSE[h.op], h.left, h.right))
                    for j, (gs, h, _, _) in enumerate(atoms) if j != i]
        boundary = conj(list(fixed) + closures + [ir.Cmp("=", g.left, g.right)])
        parts.append(_guarded(guards, ir.Imply(boundary, _first_positive(derivs))))
    needed = divisors(f)
    return conj(parts + [ir.Cmp("!=", d, zero) for d in needed])


_CLOSE = {">": ">=", ">=": ">=", "<": "<=", "<=": "<="}


def _guarded(guards: tuple, g: ir.Formula) -> ir.Formula:
    return ir.Imply(conj(list(guards)), g) if guards else g


def _first_positive(derivs: list) -> ir.Formula:
    """``d1 > 0 | (d1 = 0 & (d2 > 0 | (d2 = 0 & ...)))``: the first of the
    derivatives that is not zero is positive. A derivative that is the zero
    polynomial is passed over (its ``= 0`` is true), a non-zero constant
    ends the chain."""
    zero = ir.Number(Fraction(0))
    d, rest = derivs[0], derivs[1:]
    c = d.num.constant() if not d.den else None
    if c is not None:
        if c == 0:
            return _first_positive(rest) if rest else ir.FalseF()
        return ir.TrueF() if c > 0 else ir.FalseF()
    t = to_ir(d)
    pos = ir.Cmp(">", t, zero)
    if not rest:
        return pos
    return ir.Or(pos, ir.And(ir.Cmp("=", t, zero), _first_positive(rest)))
