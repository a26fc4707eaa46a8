"""KeYmaera X's interpreted symbols (kyx.math): declared, defined, used.

The rules (issue 12; KeYmaera X's InterpretedSymbols, kyx/math.kyx and its
archive-parser tests):
- abs, min, max, exp, sin, cos, tan, sqrt, div, e, pi, tanh, arcsin, arctan
  are usable without a declaration or an import;
- a function of them declared without a body and with its signature
  (``R abs(R).``, ``Real abs(Real x);``) is the builtin, never an
  uninterpreted function (which could give a wrong refutation);
- declared with another signature, as a predicate, or abs/min/max/exp/sin/cos
  redefined with a body: an error, as in KeYmaera X;
- the later names (tan, tanh, arcsin, arctan, sqrt, div, e, pi) may be
  defined by the archive, and its definition shadows the library's.
Each case where a wrong reading would prove a false formula, or refute a
true one, is marked."""

from __future__ import annotations

from fractions import Fraction

import pytest
import sympy

from drillsmt.checker import check_text


def verdict(problem: str, defs: str = "", pvars: str = "Real x;", syntax: str = "current"):
    if syntax == "4x":
        text = (f"Functions. {defs} End.\n" if defs else "") + \
            f"ProgramVariables. {pvars} End.\nProblem. {problem} End.\n"
    else:
        text = (f"ArchiveEntry \"b\"\n" + (f"Definitions {defs} End.\n" if defs else "")
                + f"ProgramVariables {pvars} End.\nProblem {problem} End.\nEnd.\n")
    [r] = check_text(text, "b.kyx", 10.0, search=0, sanity=False, bmc=False)
    return str(r.verdict), r.message


# ------------------------------------------------------------------ A
@pytest.mark.parametrize("syntax,decl", [
    ("4x", "R abs(R). R max(R,R). R min(R,R)."),
    ("current", "Real abs(Real x); Real max(Real x, Real y); Real min(Real x, Real y);"),
])
def test_a_declared_builtin_is_the_builtin(syntax, decl):
    # read as uninterpreted, abs(x) >= 0 would be refuted (abs = -1)
    assert verdict("abs(x) >= 0 & max(x, 1) >= min(x, 1)", decl, "R x." if syntax == "4x"
                   else "Real x;", syntax)[0] == "proved"
    # and a false formula about the builtin is refuted exactly
    assert verdict("abs(x) > 0", decl, "R x." if syntax == "4x" else "Real x;",
                   syntax)[0] == "refuted"


@pytest.mark.parametrize("name,arity", [("exp", 1), ("sin", 1), ("cos", 1), ("tan", 1),
                                         ("sqrt", 1), ("div", 2), ("tanh", 1),
                                         ("arcsin", 1), ("arctan", 1)])
def test_a_every_builtin_function_may_be_declared(name, arity):
    args = ", ".join(["2"] * arity)
    decl = f"Real {name}({', '.join(['Real a'] * arity if arity == 1 else ['Real a', 'Real b'])});"
    v, msg = verdict(f"{name}({args}) = {name}({args})", decl)
    assert v == "proved", msg


def test_a_declared_exp_keeps_its_meaning():
    # exp(x) > 0 is true of exp, false of an uninterpreted function
    assert verdict("exp(x) > 0", "R exp(R).", "R x.", "4x")[0] == "proved"
    assert verdict("exp(x) > 0")[0] == "proved"


@pytest.mark.parametrize("defs,phrase", [
    ("Real abs(Real x, Real y);", "'abs' declared with 2 argument(s)"),
    ("Real max(Real x);", "'max' declared with 1 argument(s)"),
    ("Real sin;", "'sin' declared with 0 argument(s)"),
    ("Bool abs(Real x);", "'abs' declared as a predicate"),
    ("Real abs(Real x) = x^2;", "'abs' (built into kyx.math)"),
    ("Real exp(Real x) = 1 + x;", "'exp' (built into kyx.math)"),
    ("implicit Real exp(Real t) = {{exp:=1;}; {exp'=exp}};", "'exp' (built into kyx.math)"),
])
def test_a_wrong_declarations_are_errors(defs, phrase):
    v, msg = verdict("abs(x) >= 0", defs)
    assert v == "error" and phrase in msg, msg


# ------------------------------------------------------------------ B
def test_b_pi_bounds_are_true():
    from drillsmt.backends.smtlib import _One
    lo, hi = _One.PI_BOUNDS
    assert sympy.Rational(lo.numerator, lo.denominator) < sympy.pi
    assert sympy.pi < sympy.Rational(hi.numerator, hi.denominator)
    lo, hi = _One.E_BOUNDS
    assert sympy.Rational(lo.numerator, lo.denominator) < sympy.E
    assert sympy.E < sympy.Rational(hi.numerator, hi.denominator)


def test_b_pi_is_read_and_bounded():
    assert verdict("pi() > 3.14 & pi() < 3.15 & 2*pi() > 6")[0] == "proved"
    # a wrong fact would prove these false formulas
    for false in ("pi() > 4", "pi() < 3.1415", "pi() = 3.14159"):
        v, msg = verdict(false)
        assert v not in ("proved", "refuted"), (false, v, msg)


def test_b_e_is_exp_of_1():
    assert verdict("e() > 2.7 & e() < 2.8 & e() = exp(1)")[0] == "proved"
    for false in ("e() > 3", "e() < 2.7182"):
        assert verdict(false)[0] not in ("proved", "refuted"), false


def test_b_sqrt_and_div_are_exact():
    assert verdict("sqrt(4) = 2 & div(6, 3) = 2 & sqrt(2) > 1.41")[0] == "proved"
    assert verdict("div(x, 2) * 2 = x & div(x, 2) = x/2")[0] == "proved"
    # sqrt is the non-negative root: sqrt(4) = -2 is false
    assert verdict("sqrt(4) = -2")[0] != "proved"
    assert verdict("sqrt(2) > 1.42")[0] != "proved"
    # div(x, 0) has no value: never proved
    assert verdict("div(x, 0) = 0")[0] != "proved"


@pytest.mark.parametrize("name", ["tanh", "arcsin", "arctan", "tan", "sin"])
def test_b_transcendental_functions_are_read_never_refuted(name):
    assert verdict(f"{name}(x) = {name}(x)")[0] == "proved"
    # true of every function: proved; an uninterpreted stand-in's model is
    # no counterexample, so a formula true of the real function is never refuted
    v, msg = verdict(f"{name}(0) < 2")
    assert v != "refuted" and v != "error", msg


def test_b_exp_fact_under_a_quantifier_is_left_out():
    # the fact would mention the bound variable outside its quantifier
    v, msg = verdict("\\forall y (y > x -> exp(y) > 0)")
    assert v != "error" and v != "refuted", msg


def test_b_bare_pi_is_not_declared():
    v, msg = verdict("pi > 3")
    assert v == "error" and "pi()" in msg, msg


# ------------------------------------------------------------------ C
@pytest.mark.parametrize("syntax", ["current", "4x"])
def test_c_user_definition_shadows_the_library(syntax):
    # kyx.math's tan(1) is 1.557...: read as the library's, this is not valid
    defs = ("Real tan(Real x) = x + 1;" if syntax == "current" else "R tan(R x) = (x + 1).")
    pv = "Real x;" if syntax == "current" else "R x."
    assert verdict("tan(1) = 2", defs, pv, syntax)[0] == "proved"
    assert verdict("tan(1) = 2")[0] != "proved"


def test_c_the_shipped_arctan_example_reads():
    # KeYmaera X's examples/implicitdefinitions.kyx (IJCAR22 Arctan Identity)
    defs = ("implicit Real arctan(Real t) = {{arctan:=0;t:=0;}; {arctan'=1/(1+t^2),t'=1}};"
            "Real tan(Real x) = sin(x)/cos(x);")
    v, msg = verdict("arctan(tan(x)) = x", defs)
    assert v == "unsupported" and "arctan" in msg, msg


def test_c_a_declared_constant_e_is_the_archives_own():
    # KeYmaera X's own archives declare ``R e().`` (a period, e() = 1) and
    # ``Real e; /* some constant */``: read as Euler's number, e() = 1 would
    # be false and everything after it vacuously proved
    assert verdict("e() = 1 -> x^2 + e() > 0", "R e().", "R x.", "4x")[0] == "proved"
    assert verdict("e() = 1 -> x > 0", "R e().", "R x.", "4x")[0] == "refuted"
    assert verdict("e() > 2.7", "Real e;")[0] == "refuted"
    assert verdict("pi() > 3", "Real pi();")[0] == "refuted"


# ------------------------------------------------------------------ D
def test_d_quantified_modalities_are_never_refuted():
    # both are valid (loop until x >= y; d = max(x, 1) bounds x*e^-t): since
    # the modal decomposition they are decided or left undecided, never refuted
    v, msg = verdict("\\forall y \\exists m <{x := x + 1;}*> x >= y", pvars="Real x; Real y;")
    assert v in ("proved", "unproved", "unsupported"), msg
    v, msg = verdict("\\exists d (d > 0 & [{x' = -x}] x <= d)")
    assert v in ("proved", "unproved", "unsupported"), msg
