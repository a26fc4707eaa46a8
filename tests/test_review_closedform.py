"""Adversarial review of the refuting side's closed forms and executor
(review 6): each test is a formula or a flow on which an earlier version
lied (a wrong "refuted", a closed form used where it is no solution)."""

from __future__ import annotations

from fractions import Fraction

from conftest import problem
from drillsmt.checker import check_text
from drillsmt.dynamics import closedform, execute
from drillsmt.frontend import ir
from drillsmt.frontend.parser import parse_formula, parse_program, parse_term
from drillsmt.options import Options
from drillsmt.verdict import Verdict


def _pow_flow():
    # {x' = 1, y' = x^c}: with c = -2 the field divides by x, which the
    # written term does not show (the exponent is a symbol)
    return ir.ODE((("x", ir.Number(Fraction(1))),
                   ("y", ir.BinOp("^", ir.Var("x"), ir.Var("c")))))


def test_a_symbolic_negative_exponent_is_a_division_by_the_state():
    # y(t) = y + 1/x - 1/(x + t) verifies as a rational function but has a
    # pole at t = -x inside a flow from x = -1: the closed form of a run
    # that does not exist
    assert closedform.exact_closed_form(_pow_flow(), {"c": Fraction(-2)}) is None
    form = closedform.exact_closed_form(_pow_flow(), {"c": Fraction(2)})
    assert form is not None and form.kind == "polynomial"


def test_no_refutation_through_a_pole_of_the_field():
    # true: y' = x^-2 > 0 wherever it is defined, and the solution from
    # x = -1 exists only until x reaches 0 (y -> oo); the old closed form
    # crossed the pole and gave y(2) = -2
    text = problem("Real x; Real y; Real c;",
                   "x = -1 & y = 0 & c = -2 -> [{x' = 1, y' = x^c}] y >= 0")
    [r] = check_text(text, options=Options(timeout=5, search=0))
    assert r.verdict != Verdict.REFUTED


def test_a_flow_from_a_state_without_its_variable_is_rejected_not_a_crash():
    # a proposer's start without x: the executor said KeyError (a traceback
    # out of ``confirm``, which promises never to raise for a bad run)
    for prog in ("{x' = 1}", "{x' = -x}"):
        c = execute.confirm(parse_program(prog), {}, [("ode", Fraction(1))],
                            reaches=parse_formula("x >= 0"))
        assert not c.ok and "no value for x" in c.why


def test_a_domain_that_dips_out_and_back_is_no_run_on_either_path():
    # x(t) = t - 2 + 2e^-t from x = 0, y = -2 (exponential): its minimum
    # ln 2 - 1 ~ -0.307 is below -1/10, and x(3) ~ 1.1; x = -t + t^2/2
    # (polynomial) dips to -1/2 below -1/4 and x(3) = 3/2
    for prog, start in (("{x' = y + 1, y' = -y & x >= -1/10}", {"x": 0, "y": -2}),
                        ("{x' = v, v' = 1 & x >= -1/4}", {"x": 0, "v": -1})):
        c = execute.confirm(parse_program(prog), {k: Fraction(v) for k, v in start.items()},
                            [("ode", Fraction(3))], reaches=parse_formula("x >= 1"))
        assert not c.ok and c.left_domain is not None


def test_a_crossing_stop_needs_a_sign_change_not_a_near_miss():
    # x(t) = t - 2 + 2e^-t never equals -1/2 (its minimum is ~ -0.307):
    # no stop in [0, 1] or [1/2, 1] shows x != -1/2 false; x != 0 fails at
    # the root in [1, 2] (x(1) ~ -0.26, x(2) ~ 0.27)
    ode = parse_program("{x' = y + 1, y' = -y}")
    start = {"x": Fraction(0), "y": Fraction(-2)}
    for lo, hi in ((Fraction(0), Fraction(1)), (Fraction(1, 2), Fraction(1))):
        c = execute.confirm(ode, dict(start), [("ode-root", lo, hi)],
                            violates=parse_formula("x != -1/2"))
        assert not c.ok
    assert execute.confirm(ode, dict(start), [("ode-root", Fraction(1), Fraction(2))],
                           violates=parse_formula("x != 0")).ok


def _integral_of_power(coeffs, k):
    """integral_0^1 p(s)^k ds exactly, p given by its coefficients."""
    out = [Fraction(1)]
    for _ in range(k):
        nxt = [Fraction(0)] * (len(out) + len(coeffs) - 1)
        for i, a in enumerate(out):
            for j, b in enumerate(coeffs):
                nxt[i + j] += a * b
        out = nxt
    return sum(c / (i + 1) for i, c in enumerate(out))


def test_a_closed_form_of_thousands_of_monomials_is_evaluated_not_a_crash():
    # z' = (x + y + 1)^12 with x = x0 + t, y = y0 + x0 t + t^2/2: z(t) has
    # over a thousand monomials in x0, y0, t, a chain deeper than Python's
    # recursion limit (rterm raised RecursionError out of ``confirm``)
    prog = parse_program("{x' = 1, y' = x, z' = (x + y + 1)^12}")
    start = {"x": Fraction(0), "y": Fraction(0), "z": Fraction(0)}
    c = execute.confirm(prog, dict(start), [("ode", Fraction(1))],
                        violates=parse_formula("z <= 1"))
    want = _integral_of_power([Fraction(1), Fraction(1), Fraction(1, 2)], 12)
    assert c.ok and dict(c.final)["z"] == str(want)
    # with a domain the exact check walks the closed form recursively: the
    # run is rejected (undecided), never a traceback
    prog = parse_program("{x' = 1, y' = x, z' = (x + y + 1)^12 & z >= 0}")
    c = execute.confirm(prog, dict(start), [("ode", Fraction(1))],
                        violates=parse_formula("z <= 1"))
    assert c.ok or "too deeply nested" in c.why


def test_a_symbolic_flow_too_large_to_solve_quickly_has_no_general_solution():
    # z's integrand has 248 monomials over the rates p - q, p*q and p + q:
    # the exact solver spent minutes in gcds (BMC's solve_cases, bounded by
    # no query's time limit: `check --timeout 5` took 150 s); with the
    # inputs fixed the flow is still solved
    field = {"x": parse_term("(p - q)*x - 2 + q"), "y": parse_term("p*q*y - 2*x"),
             "z": parse_term("(p + q)*z - 2*y*y + 1/2*y*x")}
    assert closedform.solve_cases(field, ["x", "y", "z"]) is None
    ode = ir.ODE(tuple(field.items()))
    form = closedform.exact_closed_form(ode, {"p": Fraction(1), "q": Fraction(1, 2)})
    assert form is not None and form.kind == "exponential"


def _random_triangular(rng):
    """A random triangular system of 1 to 3 variables: x_i' = a*x_i plus
    rational multiples of earlier variables and their products, rates
    repeated often (t*e^(rt) terms) and cancelling in products."""
    from drillsmt.frontend.parser import parse_term as term
    rates = ["0", "-1", "-1", "1/2", "-1/2", "2", "-3/2"]
    xs = ["x", "y", "z"][:rng.choice([1, 2, 3])]
    eqs = []
    for i, x in enumerate(xs):
        rhs = f"({rng.choice(rates)})*{x}"
        for _ in range(rng.randint(0, 2)):
            k = f"({rng.randint(-3, 3)}/{rng.randint(1, 3)})"
            other = "1"
            if i and rng.random() < 0.8:
                other = rng.choice(xs[:i])
                if rng.random() < 0.3:
                    other += "*" + rng.choice(xs[:i])
            rhs += f" + {k}*{other}"
        eqs.append((x, term(rhs)))
    return xs, tuple(eqs)


def test_random_closed_forms_agree_with_a_numerical_integration():
    # seed fixed; 30 systems, each closed form (exact, verified) evaluated
    # rigorously at one time against scipy's solve_ivp at 1e-10
    import random

    from scipy.integrate import solve_ivp

    from drillsmt.dynamics import arith, rigorous
    rng = random.Random(20261218)
    for _ in range(30):
        xs, eqs = _random_triangular(rng)
        form = closedform.exact_closed_form(ir.ODE(eqs), {})
        assert form is not None, eqs
        start = {x: Fraction(rng.randint(-4, 4), rng.randint(1, 3)) for x in xs}
        tau = rng.choice([Fraction(1, 3), Fraction(1), Fraction(2)])

        def field(t, s):
            env = dict(zip(xs, (float(v) for v in s)))
            return [arith.fterm(e, env) for _, e in eqs]
        ref = solve_ivp(field, (0, float(tau)), [float(start[x]) for x in xs],
                        rtol=1e-10, atol=1e-12).y[:, -1]
        at = dict(start)
        at[closedform.TIME_NAME] = tau
        for (x, e), want in zip(form.exprs, ref):
            got = float(rigorous.to_interval(rigorous.rterm(e, at)).mid)
            assert abs(got - want) <= 1e-6 * (1 + abs(want)), (eqs, start, tau, x)
