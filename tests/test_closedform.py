"""The exact integration and verification of closed-form flows
(dynamics/closedform.py): threats are a wrong integral of an
exponential-polynomial term (a wrong closed form on the refuting path), a
fast path that differs from sympy.integrate's answer, and a closed form that
is used without verifying."""

from __future__ import annotations

import random

import pytest
import sympy

from drillsmt.dynamics import closedform
from drillsmt.dynamics.closedform import TIME, integral_exp_poly, solve_triangular

S = sympy.Symbol("s#", real=True)
c, k, Jr, x, y, z = sympy.symbols("c k Jr x y z", real=True)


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


def _is_antiderivative(F, g) -> bool:
    """F(0) = 0 and F' = g, exactly: what an integral from 0 must satisfy."""
    return sympy.simplify(sympy.expand(sympy.diff(F, TIME) - g.subs(S, TIME))) == 0 \
        and sympy.simplify(F.subs(TIME, 0)) == 0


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
        # exactly the same function (no floats anywhere: rationals compared exactly)
        assert sympy.simplify(sympy.expand(mine - theirs)) == 0, (seed, i, g, mine, theirs)
        assert _is_antiderivative(mine, g), (seed, i, g, mine)
        assert not mine.atoms(sympy.Float), mine


def test_integral_cases_that_a_wrong_formula_gets_wrong():
    # b = 0 after cancelling (resonance): s^2 e^(s) e^(-s) is s^2, integral T^3/3
    g = sympy.expand(S ** 2 * sympy.exp(S) * sympy.exp(-S))
    assert integral_exp_poly(g, S, TIME, False) == TIME ** 3 / 3
    # s e^(2s): e^(2T)(T/2 - 1/4) + 1/4 (the constant at 0 is easy to lose)
    got = integral_exp_poly(S * sympy.exp(2 * S), S, TIME, False)
    want = sympy.exp(2 * TIME) * (TIME / 2 - sympy.Rational(1, 4)) + sympy.Rational(1, 4)
    assert sympy.expand(got - want) == 0
    # s^3 e^(-s): the alternating signs of the by-parts sum
    got = integral_exp_poly(S ** 3 * sympy.exp(-S), S, TIME, False)
    want = 6 - sympy.exp(-TIME) * (TIME ** 3 + 3 * TIME ** 2 + 6 * TIME + 6)
    assert sympy.expand(got - want) == 0
    # a rate with symbols in the exponent's constant part: e^(x + 3s)
    got = integral_exp_poly(sympy.expand(sympy.exp(x + 3 * S)), S, TIME, False)
    assert sympy.expand(got - sympy.exp(x) * (sympy.exp(3 * TIME) - 1) / 3) == 0


def test_integrands_of_another_shape_are_left_to_sympy():
    for g in (1 / (S + 1), sympy.sin(S), sympy.exp(S ** 2), sympy.sqrt(S), S ** -1,
              sympy.exp(S) * sympy.cos(S)):
        assert integral_exp_poly(g, S, TIME, True) is None, g
    # a symbolic rate is generic only when asked for: else sympy's Piecewise
    assert integral_exp_poly(sympy.exp(c * S), S, TIME, False) is None
    assert integral_exp_poly(sympy.exp(c * S), S, TIME, True) is not None


def _without_fast_path(monkeypatch, field, xs, symbolic):
    closedform.caches.reset()
    with monkeypatch.context() as m:
        m.setattr(closedform, "integral_exp_poly", lambda *a: None)
        return solve_triangular(field, xs, symbolic)


@pytest.mark.slow
def test_fast_path_gives_sympys_closed_forms(monkeypatch):
    """The same expressions, not just equal functions: the BMC queries and
    so the runs reported are built from them."""
    pos, w, t, a1, a2, wob, fr, u = sympy.symbols("pos w t a1 a2 wob friction u", real=True)
    fields = [
        ({"pos": a1 * wob + a2 * w, "w": (u - fr - c * w) / Jr, "t": sympy.Integer(1)},
         ["pos", "w", "t"], True),
        ({"pos": w / 250000 + sympy.Rational(9593, 4000), "w": -5 * w - 21800,
          "t": sympy.Integer(1)}, ["pos", "w", "t"], False),
        ({"x": y, "y": (c - 2) * y + 1}, ["x", "y"], True),
        ({"z": -c * z - 4, "y": c * y + 5, "x": z - 2 * x / 3 + 3}, ["z", "y", "x"], True),
        ({"x": y, "y": t - 2 * y, "t": sympy.Integer(1), "z": 3 * x - z}, ["t", "y", "x", "z"],
         False),
    ]
    for field, xs, symbolic in fields:
        closedform.caches.reset()
        fast = solve_triangular(field, xs, symbolic)
        slow = _without_fast_path(monkeypatch, field, xs, symbolic)
        assert fast is not None and fast == slow, (field, fast, slow)


def test_resonant_flow_is_solved_exactly():
    # z' = -z, y' = -y + z: y = e^(-t) (y0 + z0 t), the b = 0 case inside an exponential flow
    sol = solve_triangular({"z": -z, "y": -y + z}, ["z", "y"], False)
    assert sol is not None
    assert sympy.expand(sol["y"] - sympy.exp(-TIME) * (y + z * TIME)) == 0
    assert sympy.expand(sol["z"] - z * sympy.exp(-TIME)) == 0


def test_a_wrong_integral_does_not_verify(monkeypatch):
    """The closed form is checked by differentiating back, whatever the
    integrator said: an integral off by an exact 1/10^6 gives no closed form."""
    real = integral_exp_poly

    def off(g, s, upper, symbolic):
        r = real(g, s, upper, symbolic)
        return None if r is None else r + sympy.Rational(1, 10 ** 6) * upper

    closedform.caches.reset()
    monkeypatch.setattr(closedform, "integral_exp_poly", off)
    assert solve_triangular({"x": -x + 1}, ["x"], False) is None
    assert solve_triangular({"x": y, "y": -c * y}, ["x", "y"], True) is None
    closedform.caches.reset()


def test_memo_is_keyed_by_the_field_and_returns_copies():
    closedform.caches.reset()
    field = {"x": -3 * x + 1}
    a = solve_triangular(field, ["x"], False)
    a["x"] = sympy.Integer(0)                       # the caller's copy only
    b = solve_triangular({"x": -3 * x + 1}, ["x"], False)
    assert b["x"] != 0 and sympy.expand(sympy.diff(b["x"], TIME) - (-3 * b["x"] + 1)) == 0
    # a different field (or the symbolic reading) is its own entry
    assert solve_triangular({"x": -3 * x + 2}, ["x"], False)["x"] != b["x"]
    assert len(closedform._TRIANGULAR) == 2
    closedform.caches.reset()


@pytest.mark.slow
def test_fast_path_gives_sympys_closed_forms_on_the_corpus(monkeypatch):
    """Every flow of the shared corpus, with its inputs symbolic and with
    them fixed to rationals: the same closed form (or none) either way."""
    from conftest import corpus_files
    from drillsmt.dynamics import arith
    from drillsmt.frontend import ir
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    from drillsmt.frontend.walk import nodes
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
                    try:
                        field = {x: sympy.sympify(arith.to_sympy(r)) for x, r in n.eqs}
                    except Exception:   # noqa: BLE001 - not simulable: no closed form asked
                        continue
                    fields.setdefault(tuple(field.items()), [x for x, _ in n.eqs])
    rng = random.Random(18)
    solved = 0
    for key, xs in sorted(fields.items(), key=lambda kv: str(kv[0])):
        field = dict(key)
        states = {sympy.Symbol(x, real=True) for x in xs}
        ins = sorted(set().union(*[e.free_symbols for e in field.values()]) - states, key=str)
        fixed = {x: e.subs({i: sympy.Rational(rng.randint(1, 9), rng.randint(1, 4))
                            for i in ins}) for x, e in field.items()}
        for fl, symbolic in ((field, True), (fixed, False)):
            closedform.caches.reset()
            fast = solve_triangular(fl, xs, symbolic)
            slow = _without_fast_path(monkeypatch, fl, xs, symbolic)
            assert fast == slow, (fl, symbolic, fast, slow)
            solved += fast is not None
    closedform.caches.reset()
    assert solved >= 20, solved       # the corpus has that many linear flows at least
