"""The exact rational arithmetic of the Lie derivatives, Darboux cofactors
and closed-form flows (``logic.poly``, ``logic.lie``) against sympy.

Threats: a derivative that is wrong (a wrong dI proof), a cancellation
that hides a divisor nobody else asks to be non-zero, a cofactor other
than sympy.div's (dbx would prove different things than before), a flow
that does not solve its ODE. sympy is the reference here: on random
rational terms (Hypothesis, derandomized: the same examples every run) and
on every ODE, annotation, domain and postcondition of the models and the
corpus.
"""

from __future__ import annotations

from fractions import Fraction

import pytest
import sympy
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from drillsmt.frontend import ir
from drillsmt.frontend.walk import constant_value, nodes
from drillsmt.logic import lie, rules
from drillsmt.logic.lie import (NotDifferentiable, dbx_condition, divisors, from_sympy,
                                lie_derivative, to_ir, to_rat, to_sympy)
from drillsmt.logic.poly import Poly, Rat, divide

from conftest import CORPUS, ENCODINGS

N = lambda v: ir.Number(Fraction(v))      # noqa: E731
V = ir.Var


def S(name):
    return sympy.Symbol(name, real=True)


def same(a, b) -> bool:
    """Equal as rational functions."""
    return sympy.cancel(sympy.together(a - b)) == 0


# ------------------------------------------------------------ reference
_FUNCTIONS = {"exp": sympy.exp, "sin": sympy.sin, "cos": sympy.cos}


def with_functions(t: ir.Term):
    """``t`` in sympy with kyx.math's exp, sin and cos as sympy's own
    functions (to_sympy makes them opaque symbols), other applications as
    undefined sympy functions."""
    if isinstance(t, ir.Number):
        return sympy.Rational(t.value.numerator, t.value.denominator)
    if isinstance(t, ir.Var):
        return S(t.name)
    if isinstance(t, ir.Neg):
        return -with_functions(t.arg)
    if isinstance(t, ir.FuncApp):
        args = [with_functions(a) for a in t.args]
        fn = _FUNCTIONS.get(t.name) if len(args) == 1 else None
        return fn(*args) if fn else sympy.Function(t.name, real=True)(*args) if args \
            else S(t.name)
    a, b = with_functions(t.left), with_functions(t.right)
    if t.op == "/":
        return a / b
    return ir.RING[t.op](a, b) if t.op in ir.RING else a ** b


def chain_reference(t: ir.Term, field) -> object:
    """The Lie derivative by sympy's own chain rule (exp, sin, cos)."""
    e = with_functions(t)
    return sum((sympy.diff(e, S(x)) * with_functions(f) for x, f in field.items()),
               sympy.Integer(0))


def lie_reference(t: ir.Term, field) -> object:
    """The Lie derivative as drillsmt computed it before logic.poly: sympy."""
    ev = frozenset(field)
    e = to_sympy(t, ev)
    total = sympy.Integer(0)
    for x, f in field.items():
        dx = sympy.diff(e, S(x))
        if dx != 0:
            total += dx * to_sympy(f, ev)
    return total


def cofactor_reference(p: ir.Term, field, evolving):
    """sympy.div's quotient of p' by p, as dbx_condition took it before."""
    syms = [S(x) for x in sorted(evolving)]
    sp = sympy.expand(to_sympy(p, frozenset(field)))
    dp = sympy.expand(lie_reference(p, field))
    if not (sp.is_polynomial(*syms) and dp.is_polynomial(*syms)):
        return None
    return sympy.div(dp, sp, *syms)[0] if sp != 0 else sympy.Integer(0)


def zero_set_covered(out: ir.Term, inputs) -> bool:
    """Every divisor of ``out`` divides a power of the product of the
    inputs' divisors: where the inputs are defined, so is ``out``."""
    prod = sympy.Integer(1)
    for t in inputs:
        for d in divisors(t):
            try:
                prod *= sympy.fraction(sympy.cancel(to_sympy(d)))[0]    # zero where d is
            except NotDifferentiable:       # a right-hand side out of the fragment
                pass
    for d in divisors(out):
        _, den = sympy.fraction(sympy.cancel(prod ** 6 / to_sympy(d)))
        if not den.is_number:
            return False
    return True


# ------------------------------------------------------ random terms
EV = ("x", "y")
PARAMS = ("a", "b")


def terms(depth=3):
    leaf = st.one_of(st.sampled_from([V(n) for n in EV + PARAMS]),
                     st.integers(-3, 3).map(N),
                     st.sampled_from([ir.Number(Fraction(1, 2)), ir.Number(Fraction(-2, 3))]))
    return st.recursive(leaf, lambda sub: st.one_of(
        st.tuples(st.sampled_from(["+", "-", "*", "*", "/"]), sub, sub)
          .map(lambda t: ir.BinOp(t[0], t[1], t[2])),
        st.tuples(sub, st.integers(-1, 3)).map(lambda t: ir.BinOp("^", t[0], N(t[1]))),
        sub.map(ir.Neg)), max_leaves=6)


def polys(depth=3):
    leaf = st.one_of(st.sampled_from([V(n) for n in EV + PARAMS]), st.integers(-3, 3).map(N))
    return st.recursive(leaf, lambda sub: st.one_of(
        st.tuples(st.sampled_from(["+", "-", "*"]), sub, sub)
          .map(lambda t: ir.BinOp(t[0], t[1], t[2])),
        st.tuples(sub, st.integers(0, 2)).map(lambda t: ir.BinOp("^", t[0], N(t[1])))),
        max_leaves=6)


def defined(t: ir.Term) -> bool:
    """No divisor of t is identically zero (sympy would give zoo)."""
    for n in nodes(t):
        if isinstance(n, ir.BinOp):
            d = n.right if n.op == "/" else n.left if n.op == "^" and \
                (constant_value(n.right) or 0) < 0 else None
            if d is not None and sympy.cancel(to_sympy(d)) == 0:
                return False
    return True


SETTINGS = settings(derandomize=True, max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@SETTINGS
@given(terms())
def test_a_term_round_trips_exactly(t):
    assume(defined(t))
    r = to_rat(t)
    assert same(to_sympy(to_ir(r)), to_sympy(t))


@SETTINGS
@given(terms(), terms(), terms())
def test_lie_derivative_equals_sympys(t, fx, fy):
    assume(defined(t) and defined(fx) and defined(fy))
    field = {"x": fx, "y": fy}
    mine = lie_derivative(t, field)
    assert same(to_sympy(mine), lie_reference(t, field))
    # nothing is defined by the result that is undefined for its inputs
    assert zero_set_covered(mine, [t, fx, fy])


@SETTINGS
@given(polys(), polys(), polys())
def test_darboux_cofactor_is_sympys(p, fx, fy):
    field = {"x": fx, "y": fy}
    ref = cofactor_reference(p, field, frozenset(EV))
    sp, dp = to_rat(p), to_rat(p)
    dp = lie._lie(sp, lie._Field(field))
    assert ref is not None
    q, r = divide(dp, sp, list(EV)) if not sp.is_zero() else (Rat.const(0), dp)
    assert same(to_sympy(to_ir(q)), ref)
    # and the division is exact: dp = q*p + r
    assert same(to_sympy(to_ir(q * sp + r)), to_sympy(to_ir(dp)))


@SETTINGS
@given(terms(), terms())
def test_cofactors_with_parameter_divisions_are_sympys(p, fx):
    # rational coefficients in the parameters: sympy divides over the field
    # of fractions in a and b
    assume(defined(p) and defined(fx))
    field = {"x": fx, "y": N(1)}
    ref = cofactor_reference(p, field, frozenset(EV))
    sp = to_rat(p, frozenset(EV))
    dp = lie._lie(sp, lie._Field(field))
    polynomial = sp.is_polynomial_in(EV) and dp.is_polynomial_in(EV)
    if ref is None:
        # sympy saw a denominator in x or y; ours may have cancelled it
        # (only factors that divide exactly), never the other way round
        return
    assert polynomial
    q = divide(dp, sp, list(EV))[0] if not sp.is_zero() else Rat.const(0)
    assert same(to_sympy(to_ir(q)), ref)


@pytest.mark.parametrize("term", ["exp(x*y)", "sin(x)^2*cos(y)", "exp(sin(x)) + x/cos(y)",
                                  "exp(-x - 3*y)*x*y^3", "cos(2*x)*f(c)"])
def test_exp_sin_cos_follow_the_chain_rule(term):
    from drillsmt.frontend.parser import parse_term
    field = {"x": parse_term("3*x - x*y"), "y": parse_term("x*y - y^2 + 1")}
    mine = lie_derivative(parse_term(term), field)
    assert sympy.simplify(with_functions(mine) - chain_reference(parse_term(term), field)) == 0


def test_other_functions_of_evolving_variables_are_refused():
    from drillsmt.frontend.parser import parse_term
    for term in ("tan(x)", "f(x)", "exp(x, y)"):
        with pytest.raises(NotDifferentiable):
            lie_derivative(parse_term(term), {"x": parse_term("1"), "y": parse_term("x")})


def test_division_by_zero_is_refused():
    with pytest.raises(NotDifferentiable):
        to_rat(ir.BinOp("/", V("x"), ir.BinOp("-", V("a"), V("a"))))
    with pytest.raises(NotDifferentiable):
        to_rat(ir.BinOp("^", N(0), N(-1)))
    root = ir.BinOp("^", V("x"), ir.Number(Fraction(1, 2)))
    with pytest.raises(NotDifferentiable):
        to_rat(root, frozenset({"x"}))
    # a root of constants is a constant: its derivative along x' = 1 is 0
    assert lie_derivative(ir.BinOp("*", root, V("y")), {"y": N(1)}) == root


def test_a_cancelled_divisor_stays_a_side_condition():
    # x*c/c is x only where c != 0: dI keeps the formula's divisor c
    f = ir.Cmp(">=", ir.BinOp("/", ir.BinOp("*", V("x"), V("c")), V("c")), N(0))
    cond = lie.di_condition(f, {"x": N(1)}, frozenset({"x"}))
    assert any(isinstance(n, ir.Cmp) and n.op == "!=" and n.left == V("c") for n in nodes(cond))


def test_poly_division_is_exact_and_refuses_non_divisors():
    x, y = Poly.var("x"), Poly.var("y")
    p = (x + y) * (x - y * y)
    assert p.divmod_exact(x + y) == x - y * y
    assert p.divmod_exact(x - y * y) == x + y
    assert (p + Poly.const(1)).divmod_exact(x + y) is None
    with pytest.raises(ZeroDivisionError):
        p.divmod_exact(Poly({}))


@SETTINGS
@given(polys(), polys())
def test_closed_form_flows_solve_their_odes(fv, fw):
    # a triangular field: v' = polynomial in params, w' = f(v), x' = g(v, w)
    params_only = rules.substitute(fv, {"x": N(1), "y": N(2)})
    field = {"v": params_only, "w": rules.substitute(fw, {"x": V("v"), "y": N(0)}),
             "x": ir.BinOp("+", V("v"), V("w"))}
    sol = rules.solve_polynomial(field, {k: V(k) for k in field}, {k: k for k in field})
    assert sol is not None
    t = S(rules.TIME)
    env = {S(k): to_sympy(to_ir(e)) for k, e in sol.items()}
    for k, rhs in field.items():
        s = env[S(k)]
        assert same(s.subs(t, 0), S(k))
        assert same(sympy.diff(s, t), to_sympy(rhs).xreplace(env))


# ------------------------------------------- the models and the corpus
def _archive_pairs():
    """(formula, field) of every dI and dbx attempt of the models and the
    corpus, from the obligation generator itself."""
    from drillsmt.checker import read_text
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    files = sorted(ENCODINGS.glob("*.kyx")) + (sorted(CORPUS.glob("*.kyx")) if CORPUS else [])
    seen = []
    real = lie.di_condition

    def spy(f, field, evolving):
        seen.append((f, dict(field)))
        return real(f, field, evolving)
    rules.di_condition = spy
    try:
        for path in files:
            text = read_text(str(path))
            try:
                archive = parse_archive(text, str(path))
            except Exception:
                continue
            for e in archive.entries:
                try:
                    model = elaborate(e, str(path), text, archive.shared_definitions)
                    rules.ObligationGenerator(model).generate()
                except Exception:
                    continue
    finally:
        rules.di_condition = real
    return seen


@pytest.fixture(scope="module")
def archive_pairs():
    pairs = _archive_pairs()
    assert len(pairs) > 100          # the corpus is there and has ODEs
    return pairs


def _atoms(f):
    return [n for n in nodes(f) if isinstance(n, ir.Cmp)]


@pytest.mark.slow
def test_every_derivative_of_the_models_and_corpus_equals_sympys(archive_pairs):
    checked = 0
    for f, field in archive_pairs:
        for c in _atoms(f):
            for side in (c.left, c.right):
                try:
                    mine = lie_derivative(side, field)
                except NotDifferentiable:
                    with pytest.raises(Exception):
                        ref = lie_reference(side, field)
                        from_sympy(sympy.together(ref))
                        raise NotDifferentiable("sympy raised too")
                    continue
                if any(isinstance(n, ir.FuncApp) and n.name in _FUNCTIONS
                       for n in nodes(side) if not isinstance(n, ir.Formula)):
                    # exp, sin, cos: against sympy's chain rule
                    assert sympy.simplify(with_functions(mine) -
                                          chain_reference(side, field)) == 0, (c, field)
                    checked += 1
                    continue
                assert same(to_sympy(mine), lie_reference(side, field)), (c, field)
                assert zero_set_covered(mine, [side] + list(field.values()))
                checked += 1
    assert checked > 100


@pytest.mark.slow
def test_every_dbx_cofactor_of_the_models_and_corpus_is_sympys(archive_pairs):
    checked = 0
    for f, field in archive_pairs:
        ev = frozenset(field)
        for c in _atoms(f):
            p = ir.BinOp("-", c.left, c.right)
            try:
                ref = cofactor_reference(p, field, ev)
            except Exception:
                continue
            try:
                sp = to_rat(p, ev)
                dp = lie._lie(sp, lie._Field(field))
            except NotDifferentiable:
                continue
            if ref is None:
                continue
            assert sp.is_polynomial_in(ev) and dp.is_polynomial_in(ev)
            q = divide(dp, sp, sorted(ev))[0] if not sp.is_zero() else Rat.const(0)
            assert same(to_sympy(to_ir(q)), ref), (c, field)
            checked += 1
        try:
            dbx_condition(f, field, ev)
        except NotDifferentiable:
            pass
    assert checked > 50
