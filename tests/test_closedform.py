"""Closed-form flows (dynamics/closedform.py): the exact solver on
``logic.poly`` (no sympy), the sympy solver it falls back to, and the
verification both go through. Threats: a wrong integral (a wrong
integration constant, a wrong rate sign), a symbolic rate whose zero case
is lost, a solution that is used without verifying, a system the solvers
must refuse, and the two solvers disagreeing."""

from __future__ import annotations

import random
import subprocess
import sys
from fractions import Fraction as F

import pytest
import sympy

from drillsmt.dynamics import closedform
from drillsmt.dynamics.closedform import (TIME_NAME, integral_exp_poly, solve_cases,
                                          solve_triangular)
from drillsmt.dynamics.rigorous import to_sympy
from drillsmt.frontend import ir
from drillsmt.frontend.parser import parse_term
from drillsmt.frontend.walk import substitute

TIME = sympy.Symbol(TIME_NAME, real=True)
S = sympy.Symbol("s#", real=True)
c, k, Jr, x, y, z = sympy.symbols("c k Jr x y z", real=True)


def _field(**rhs):
    return {v: parse_term(t) for v, t in rhs.items()}


def _sp(sol):
    return {v: to_sympy(e) for v, e in sol.items()}


def _solves(field, sol) -> bool:
    """d/dt x(t) = f(x(t)) and x(0) = x0, decided by sympy (independent of
    the solver's own verification)."""
    sol = _sp(sol)
    at = {sympy.Symbol(v, real=True): e for v, e in sol.items()}
    for v, e in sol.items():
        f = to_sympy(field[v]).xreplace(at)
        if sympy.simplify(sympy.expand(sympy.diff(e, TIME) - f)) != 0:
            return False
        if sympy.simplify(e.subs(TIME, 0) - sympy.Symbol(v, real=True)) != 0:
            return False
    return True


def _exact(field, xs, symbolic=False):
    """The exact solver alone (no fallback)."""
    return closedform._solve_rat(field, list(xs), symbolic)


# ------------------------------------------------------ the exact solver
def test_exact_solutions_of_linear_and_polynomial_flows():
    sol = _exact(_field(x="-x + 1"), ["x"])
    assert sympy.expand(_sp(sol)["x"] - ((x - 1) * sympy.exp(-TIME) + 1)) == 0
    sol = _exact(_field(x="v", v="a"), ["x", "v"])       # a an input: polynomial
    assert sympy.expand(_sp(sol)["x"] - (x + sympy.Symbol("v", real=True) * TIME
                                         + sympy.Symbol("a", real=True) * TIME ** 2 / 2)) == 0
    # resonance: z' = -z, y' = -y + z gives y = e^(-t) (y0 + z0 t) (rate 0 inside)
    sol = _exact(_field(z="-z", y="-y + z"), ["z", "y"])
    assert sympy.expand(_sp(sol)["y"] - sympy.exp(-TIME) * (y + z * TIME)) == 0
    assert closedform.kind_of(sol) == "exponential"


def test_a_coupled_triangular_system_with_exponentials():
    # the drill's shape: pos' = a*w, w' = -c*w + u (c symbolic: the generic case)
    field = _field(pos="a*w", w="-c*w + u")
    sol = _exact(field, ["pos", "w"], True)
    assert sol is not None and _solves(field, sol)
    assert closedform.parameter_divisors(sol) == (ir.Var("c"),)
    # with rational inputs, as the executor asks for it
    field = _field(pos="2*w + 1/3", w="-5*w - 7", t="1")
    sol = _exact(field, ["pos", "w", "t"])
    assert _solves(field, sol)


def test_a_symbolic_rate_splits_at_its_zero():
    # x' = c*x + 1: (e^(ct)(c x0 + 1) - 1)/c for c != 0, and x0 + t at c = 0
    cases, open_ = solve_cases(_field(x="c*x + 1"), ["x"])
    assert open_ == () and len(cases) == 2
    general, zero = cases
    assert general.zero == () and general.nonzero == (ir.Var("c"),)
    want = ((c * x + 1) * sympy.exp(c * TIME) - 1) / c
    assert sympy.simplify(to_sympy(general.solution["x"]) - want) == 0
    assert zero.zero == (("c", ir.Number(F(0))),)
    assert sympy.expand(to_sympy(zero.solution["x"]) - (x + TIME)) == 0
    # a divisor that is a polynomial: its zero c = 2/3 (read 3*c - 2)
    cases, open_ = solve_cases(_field(x="y", y="(3*c - 2)*y + 1"), ["x", "y"])
    assert open_ == () and [to_sympy(cs.zero[0][1]) for cs in cases[1:]] == [sympy.Rational(2, 3)]
    assert [str(to_sympy(d)) for d in cases[0].nonzero] == ["3*c - 2"]
    for cs in cases:
        sub = {s: v for s, v in cs.zero}
        assert _solves({v: substitute(e, sub) for v, e in _field(x="y", y="(3*c - 2)*y + 1")
                        .items()}, cs.solution)
    # not affine in a symbol: left open (runs there are outside the cases)
    cases, open_ = solve_cases(_field(x="(c^2 - 2)*x + 1"), ["x"])
    assert len(cases) == 1 and [str(to_sympy(d)) for d in open_] == ["c**2 - 2"]
    # a divisor that divides the right-hand side too has no zero case (no run there)
    cases, open_ = solve_cases(_field(x="(1/J)*(-c*x + 1)"), ["x"])
    assert [cs.zero for cs in cases] == [(), (("c", ir.Number(F(0))),)] and open_ == ()
    assert cases[0].nonzero == (ir.Var("J"), ir.Var("c"))


def test_systems_the_solvers_refuse():
    for field, xs in ((_field(x="y", y="x"), ["x", "y"]),         # not triangular
                      (_field(x="x^2"), ["x"]),                     # nonlinear in x
                      (_field(x="x*y", y="1"), ["x", "y"]),         # coefficient of the state
                      (_field(x="1/x"), ["x"])):                    # x in a denominator
        assert _exact(field, xs) is None, field
        closedform.caches.reset()
        assert solve_triangular(field, xs, False) is None, field
    # a symbolic coefficient where the inputs must be numbers
    assert _exact(_field(x="c*x"), ["x"], False) is None


def test_what_the_exact_solver_cannot_do_goes_to_sympy():
    # a function of the constants (exp(c)), a denominator with an earlier variable
    for field, xs in ((_field(x="exp(c)*x"), ["x"]), (_field(x="1/(y + 1)", y="1"), ["x", "y"])):
        with pytest.raises(closedform._Fallback):
            _exact(field, xs, True)
    closedform.caches.reset()
    sol = solve_triangular(_field(x="exp(c)"), ["x"], True)
    assert sympy.expand(to_sympy(sol["x"]) - (x + sympy.exp(c) * TIME)) == 0


def test_a_wrong_integration_constant_does_not_verify(monkeypatch):
    real = closedform._integral

    def off(g, exps):               # the constant at the lower end lost
        r = real(g, exps)
        return exps.normal(r - closedform._Exps().normal(
            closedform.Rat.const(F(1, 10 ** 6))))

    monkeypatch.setattr(closedform, "_integral", off)
    for field, xs, symbolic in ((_field(x="-x + 1"), ["x"], False),
                                (_field(x="y", y="-c*y"), ["x", "y"], True),
                                (_field(x="t", t="1"), ["t", "x"], False)):
        with pytest.raises(closedform._Fallback):
            _exact(field, xs, symbolic)
    # through the front door the sympy solver answers, with a true solution
    closedform.caches.reset()
    sol = solve_triangular(_field(x="-x + 1"), ["x"], False)
    assert _solves(_field(x="-x + 1"), sol)
    closedform.caches.reset()


def test_a_wrong_rate_sign_does_not_verify(monkeypatch):
    """The verification reads each exponential's rate from its IR argument
    (lie's chain rule), not from the solver's table: an IR e^(-r t) under a
    table entry r is caught."""
    real = closedform._Exps.symbol

    def flipped(self, r):
        name = real(self, -r)          # the symbol of e^(-r t) ...
        if name is not None:
            self.rates[name] = r       # ... believed to be e^(r t)
        return name

    monkeypatch.setattr(closedform._Exps, "symbol", flipped)
    with pytest.raises(closedform._Fallback):
        _exact(_field(x="-2*x + 3"), ["x"])


def test_agrees_with_the_sympy_solver_on_random_linear_triangular_flows():
    """Compared as functions: both verified, and their difference
    simplifies to 0 (exact rationals, no floats)."""
    rng = random.Random(18)
    names = ["x", "y", "z"]
    for i in range(6):
        n = rng.randint(2, 3)
        xs = names[:n]
        rhs = {}
        for j, v in enumerate(xs):
            a = F(rng.randint(-3, 3), rng.randint(1, 2))
            terms = [f"({a})*{v}"] if a else []
            for w in xs[:j]:
                if rng.random() < 0.7:
                    terms.append(f"({F(rng.randint(-4, 4), rng.randint(1, 3))})*{w}")
            if rng.random() < 0.5:
                terms.append(f"{rng.randint(-5, 5)}")
            rhs[v] = parse_term(" + ".join(terms) or "0")
        mine = _exact(rhs, xs)
        theirs = closedform._solve_sympy(rhs, xs, False)
        assert mine is not None and theirs is not None, (i, rhs)
        for v in xs:
            d = sympy.simplify(sympy.expand(to_sympy(mine[v]) - to_sympy(theirs[v])))
            assert d == 0, (i, rhs, v, mine[v], theirs[v])


def test_memo_is_keyed_by_the_field_and_returns_copies():
    closedform.caches.reset()
    a = solve_triangular(_field(x="-3*x + 1"), ["x"], False)
    a["x"] = ir.Number(F(0))                        # the caller's copy only
    b = solve_triangular(_field(x="-3*x + 1"), ["x"], False)
    assert b["x"] != ir.Number(F(0)) and _solves(_field(x="-3*x + 1"), b)
    assert solve_triangular(_field(x="-3*x + 2"), ["x"], False)["x"] != b["x"]
    assert len(closedform._TRIANGULAR) == 2
    closedform.caches.reset()


def test_the_executor_solves_and_checks_an_exponential_flow_without_sympy_or_numpy():
    code = (
        "import sys\n"
        "from fractions import Fraction as F\n"
        "from drillsmt.dynamics import execute\n"
        "from drillsmt.frontend.parser import parse_formula, parse_program\n"
        "p = parse_program(\"{w' = (u - c*w)/J, pos' = a*w, t' = 1 & w >= 0 & t <= 1}\")\n"
        "c = execute.confirm(p, dict(w=F(3), pos=F(0), t=F(0), u=F(1), c=F(1, 2), J=F(2),"
        " a=F(1)), [('ode', F(1, 2))], reaches=parse_formula('pos > 1'))\n"
        "print(c.ok, 'sympy' in sys.modules, 'numpy' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert out.stdout.split() == ["True", "False", "False"], out.stderr[-2000:]


# ----------------------------------------- the sympy solver's integrator
def _term(rng: random.Random, symbolic: bool):
    """A random ``q * s^n * e^(b*s + d)``: b rational (or with symbols), n in 0..3."""
    q = sympy.Rational(rng.randint(-9, 9) or 1, rng.randint(1, 5))
    b = sympy.Rational(rng.randint(-4, 4), rng.randint(1, 3))
    if symbolic and rng.random() < 0.5:
        b = b * c / Jr if b != 0 else -c / Jr
    if symbolic and rng.random() < 0.3:
        q = q * k
    d = sympy.Rational(rng.randint(-2, 2)) * x if rng.random() < 0.3 else 0
    return q * S ** rng.randint(0, 3) * sympy.exp(b * S + d)


def _is_antiderivative(F_, g) -> bool:
    """F(0) = 0 and F' = g, exactly: what an integral from 0 must satisfy."""
    return sympy.simplify(sympy.expand(sympy.diff(F_, TIME) - g.subs(S, TIME))) == 0 \
        and sympy.simplify(F_.subs(TIME, 0)) == 0


@pytest.mark.parametrize("symbolic", [False, True])
def test_integral_of_exp_polynomials_is_sympys_integral(symbolic):
    seed = 18 + symbolic
    rng = random.Random(seed)
    for i in range(6):
        g = sympy.expand(sum(_term(rng, symbolic) for _ in range(rng.randint(1, 3))))
        mine = integral_exp_poly(g, S, TIME, symbolic)
        assert mine is not None, (seed, i, g)
        conds = {"conds": "none"} if symbolic else {}
        theirs = sympy.integrate(g, (S, 0, TIME), **conds)
        assert sympy.simplify(sympy.expand(mine - theirs)) == 0, (seed, i, g, mine, theirs)
        assert _is_antiderivative(mine, g), (seed, i, g, mine)
        assert not mine.atoms(sympy.Float), mine


def test_integral_cases_that_a_wrong_formula_gets_wrong():
    g = sympy.expand(S ** 2 * sympy.exp(S) * sympy.exp(-S))
    assert integral_exp_poly(g, S, TIME, False) == TIME ** 3 / 3
    got = integral_exp_poly(S * sympy.exp(2 * S), S, TIME, False)
    want = sympy.exp(2 * TIME) * (TIME / 2 - sympy.Rational(1, 4)) + sympy.Rational(1, 4)
    assert sympy.expand(got - want) == 0
    got = integral_exp_poly(S ** 3 * sympy.exp(-S), S, TIME, False)
    want = 6 - sympy.exp(-TIME) * (TIME ** 3 + 3 * TIME ** 2 + 6 * TIME + 6)
    assert sympy.expand(got - want) == 0
    got = integral_exp_poly(sympy.expand(sympy.exp(x + 3 * S)), S, TIME, False)
    assert sympy.expand(got - sympy.exp(x) * (sympy.exp(3 * TIME) - 1) / 3) == 0


def test_integrands_of_another_shape_are_left_to_sympy():
    for g in (1 / (S + 1), sympy.sin(S), sympy.exp(S ** 2), sympy.sqrt(S), S ** -1,
              sympy.exp(S) * sympy.cos(S)):
        assert integral_exp_poly(g, S, TIME, True) is None, g
    assert integral_exp_poly(sympy.exp(c * S), S, TIME, False) is None
    assert integral_exp_poly(sympy.exp(c * S), S, TIME, True) is not None


def test_the_sympy_solver_verifies_a_wrong_integral_away(monkeypatch):
    real = integral_exp_poly

    def off(g, s, upper, symbolic):
        r = real(g, s, upper, symbolic)
        return None if r is None else r + sympy.Rational(1, 10 ** 6) * upper

    monkeypatch.setattr(closedform, "integral_exp_poly", off)
    assert closedform._sympy_triangular({"x": -x + 1}, ["x"], False) is None
    assert closedform._sympy_triangular({"x": y, "y": -c * y}, ["x", "y"], True) is None


@pytest.mark.slow
def test_the_exact_solver_agrees_with_sympy_on_the_corpus():
    """Every flow of the shared corpus, with its inputs symbolic and with
    them fixed to rationals: where the exact solver answers, sympy's
    solver gives the same function; where it refuses, so does sympy."""
    from conftest import corpus_files
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    from drillsmt.frontend.walk import nodes, term_symbols
    fields = {}
    for f in corpus_files():
        text = f.read_text()
        try:
            archive = parse_archive(text, str(f), recover=True)
        except Exception:       # noqa: BLE001 - the parser's tests cover these
            continue
        for e in archive.entries:
            try:
                model = elaborate(e, str(f), text, archive.shared_definitions)
            except Exception:   # noqa: BLE001
                continue
            for n in nodes(model.problem):
                if isinstance(n, ir.ODE):
                    fields.setdefault(tuple(n.eqs), [v for v, _ in n.eqs])
    rng = random.Random(18)
    solved = 0
    for key, xs in sorted(fields.items(), key=lambda kv: str(kv[0])):
        field = dict(key)
        ins = sorted(set().union(*[term_symbols(e) for e in field.values()]) - set(xs))
        fixed = {v: substitute(e, {i: ir.Number(F(rng.randint(1, 9), rng.randint(1, 4)))
                                   for i in ins}) for v, e in field.items()}
        for fl, symbolic in ((field, True), (fixed, False)):
            try:
                mine = _exact(fl, xs, symbolic)
            except closedform._Fallback:
                continue
            theirs = closedform._solve_sympy(fl, xs, symbolic)
            assert (mine is None) == (theirs is None), (fl, symbolic, mine, theirs)
            if mine is None:
                continue
            solved += 1
            for v in xs:
                d = sympy.simplify(sympy.expand(to_sympy(mine[v]) - to_sympy(theirs[v])))
                assert d == 0, (fl, symbolic, v)
    assert solved >= 20, solved       # the corpus has that many linear flows at least
