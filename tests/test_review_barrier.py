"""Adversarial review of the barrier rule (``logic.lie.barrier_condition``
and its use in ``rules.ObligationGenerator.di`` / the ODE postcondition).

Each archive in tests/review_barrier/ states a FALSE claim, with the hand
reason in its Description and ``Expected: refuted.`` or ``Expected:
unproved.``: a strict atom touching 0, higher-order conditions, strict and
closed atoms together, open domains and domains with divisions, guards,
constant conjuncts, old() and clocks, false cuts before, rational
functions and fields with divisors, rational powers and exp, loops around
the ODEs, Lie derivatives through coupled fields and loop-assigned
constants, Definitions. Only the sound direction is asserted: none of them
is ever ``proved`` (a wrong "proved" is the worst defect); refuted and
unproved both pass. Budgets are small: a spent budget only ever leaves an
entry undecided.
"""

from __future__ import annotations

import re

import pytest

from conftest import ROOT
from drillsmt import checker
from drillsmt.options import Options

FAST = Options(timeout=3.0, search=0, bmc_depth=0, sanity=False)

PROBES = sorted((ROOT / "tests" / "review_barrier").glob("*.kyx"))

# archives whose check also runs with synthesis on and annotations ignored
# (synthesis proposes cuts that the barrier rule may then prove)
SYNTHESIS = [p for p in PROBES if p.stem.startswith("syn_")]


def _expected(path) -> str:
    m = re.search(r"Expected:\s*(refuted|unproved)\.", path.read_text(encoding="utf-8"))
    assert m, f"{path.name}: no 'Expected: refuted.' / 'Expected: unproved.' in its Description"
    return m.group(1)


def test_the_probes_exist_and_say_what_they_expect():
    assert len(PROBES) >= 30
    for p in PROBES:
        _expected(p)
        assert "Description" in p.read_text(encoding="utf-8"), p.name


@pytest.mark.slow
@pytest.mark.parametrize("path", PROBES, ids=[p.stem for p in PROBES])
def test_a_false_claim_is_never_proved(path):
    _expected(path)
    results = checker.check_file(str(path), options=FAST)
    assert results
    got = [(r.entry, str(r.verdict), r.message) for r in results]
    assert all(str(r.verdict) != "proved" for r in results), got


SYNTH = Options(timeout=3.0, search=0, bmc_depth=0, sanity=False, synthesis=True,
                ignore_annotations=True)


@pytest.mark.slow
@pytest.mark.parametrize("path", PROBES, ids=[p.stem for p in PROBES])
def test_a_false_claim_is_never_proved_through_synthesised_cuts(path):
    # annotations ignored: the synthesis layer proposes cut chains, which
    # the trusted rules (the barrier rule among them) then try to prove
    results = checker.check_file(str(path), options=SYNTH)
    assert results
    got = [(r.entry, str(r.verdict), r.message) for r in results]
    assert all(str(r.verdict) != "proved" for r in results), got


def _goals(path):
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    from drillsmt.logic.obligations import flatten
    from drillsmt.logic.rules import ObligationGenerator, Unsupported
    text = path.read_text(encoding="utf-8")
    archive = parse_archive(text, str(path))
    out = []
    for entry in archive.entries:
        try:
            model = elaborate(entry, str(path), text, archive.shared_definitions)
            out.append(flatten(ObligationGenerator(model).generate()))
        except Unsupported:
            pass
    return out


def test_the_probes_exercise_the_barrier_rule_and_its_ids_are_unique():
    # most probes must reach the rule (else they test nothing about it);
    # the rest check that it refuses (exp, uninterpreted functions, roots,
    # guards the flow changes). Its obligations are named after the one
    # before them (O7b): two obligations with one id would share a result
    # (checker._walk looks results up by id), so every id names one obligation.
    reaching = 0
    for p in PROBES:
        for obs in _goals(p):
            reaching += any(o.rule == "barrier" for o in obs)
            seen = {}
            for o in obs:
                assert seen.setdefault(o.id, o) == o, (p.name, o.id)
    assert reaching >= 35, reaching


# Near twins of some probes that are TRUE and need the rule (dI fails on
# them): the rule is not so weak that the probes above pass for nothing.
TRUE = {
    # closed atom by its second derivative (x'' = 1 + x^2 > 0 where x' = y = 0)
    "closed_second_order": ("Real x, y;",
        "x = 0 & y = 0 -> [{x' = y, y' = 1 + x^2}@invariant(x >= 0 & y >= 0)]x >= 0"),
    # a constant guard and a fixed conjunct on the boundary
    "guard_and_fixed": ("Real x, y, c;",
        "x = 0 & y = 0 & c > 0 -> [{x' = c*y, y' = c + x^2}@invariant(c > 0 -> x >= 0 & y >= 0)]"
        "(c > 0 -> x >= 0)"),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TRUE))
def test_true_twins_are_proved_by_the_barrier_rule(name):
    from conftest import problem
    pvars, formula = TRUE[name]
    [r] = checker.check_text(problem(pvars, formula), f"<{name}>", 10.0, search=0, bmc=False,
                             synthesis=False)
    assert str(r.verdict) == "proved", r.message
    used = {o.obligation.rule for o in r.obligations if o.used and o.status == "valid"}
    assert "barrier" in used, used


# ------------------------------------------------ differential check
def _independent_barrier(atoms, fixed_ok, fx, fy, pt, X, Y):
    """The barrier condition's truth value at the point ``pt``, computed
    apart from drillsmt: sympy's derivatives, the rule as the docstring of
    ``logic.lie.barrier_condition`` states it. ``atoms``: (p, strict,
    guard holds) with the atom normalised to p > 0 / p >= 0."""
    import sympy as sp
    if not fixed_ok:
        return True                 # a false constant conjunct: nothing to show
    live = [(p, strict) for p, strict, on in atoms if on]
    for i, (p, strict) in enumerate(live):
        if p.subs(pt) != 0:
            continue
        if not all(q.subs(pt) >= 0 for j, (q, _) in enumerate(live) if j != i):
            continue
        d, first = p, None
        for _ in range(1 if strict else 3):
            d = sp.expand(sp.diff(d, X) * fx + sp.diff(d, Y) * fy)
            v = d.subs(pt)
            if v != 0:
                first = v
                break
        if first is None or first < 0:
            return False
    return True


@pytest.mark.slow
def test_the_barrier_condition_agrees_with_an_independent_computation():
    # Random conjunctions of (guarded) atoms, each written in one of six
    # ways (>, >=, <, <=, !(<=), !(<)), most through a chosen rational
    # point, random polynomial fields; at the point, the condition
    # barrier_condition builds (decided by Z3 on the ground formula) must
    # have the truth value of the rule computed with sympy. A
    # derivative chain capped by BARRIER_TERMS could only make the built
    # condition false where the independent one is true (stronger, sound):
    # that never happens at these sizes either.
    import random
    from fractions import Fraction
    import sympy as sp
    from drillsmt.backends import z3backend
    from drillsmt.frontend import ir
    from drillsmt.frontend.parser import parse_formula, parse_term
    from drillsmt.frontend.walk import substitute
    from drillsmt.logic.lie import NotDifferentiable, barrier_condition

    seed = 20261217
    print(f"random seed {seed}")
    rnd = random.Random(seed)
    X, Y, C = sp.symbols("x y c", real=True)
    mons = [sp.Integer(1), X, Y, X**2, X * Y, Y**2, X**3]

    def poly(k):
        return sum(rnd.randint(-2, 2) * m for m in rnd.sample(mons, k))

    def text(e):
        return str(sp.expand(e)).replace("**", "^")

    compared = active = 0
    for _ in range(160):
        pt = {X: sp.Rational(rnd.randint(-2, 2), rnd.randint(1, 2)),
              Y: sp.Rational(rnd.randint(-2, 2), rnd.randint(1, 2)),
              C: rnd.choice([sp.Integer(-1), sp.Rational(1, 2), sp.Integer(2)])}
        fx, fy = poly(rnd.randint(1, 3)), poly(rnd.randint(1, 3))
        parts, atoms = [], []
        for _ in range(rnd.randint(1, 3)):
            q = poly(rnd.randint(1, 3))
            if rnd.random() < 0.7:
                q = q - q.subs(pt)
            if not q.free_symbols:
                continue
            op = rnd.choice([">", ">=", "<", "<=", "!<=", "!<"])
            t = f"!({text(q)} {op[1:]} 0)" if op[0] == "!" else f"{text(q)} {op} 0"
            p, strict = {">": (q, True), ">=": (q, False), "<": (-q, True), "<=": (-q, False),
                         "!<=": (q, True), "!<": (q, False)}[op]
            guarded = rnd.random() < 0.3
            parts.append(f"(c > 0 -> {t})" if guarded else t)
            atoms.append((p, strict, (not guarded) or pt[C] > 0))
        if not atoms:
            continue
        fixed = rnd.random() < 0.3
        if fixed:
            parts.append("c < 1")
        formula = " & ".join(parts)
        try:
            cond = barrier_condition(parse_formula(formula),
                                     {"x": parse_term(text(fx)), "y": parse_term(text(fy))},
                                     frozenset({"x", "y"}))
        except NotDifferentiable:
            continue
        want = _independent_barrier(atoms, (not fixed) or pt[C] < 1, fx, fy, pt, X, Y)
        ground = substitute(cond, {n: ir.Number(Fraction(str(pt[s])))
                                   for n, s in (("x", X), ("y", Y), ("c", C))})
        got = z3backend.check_valid([], ground, 5.0).status
        assert got in ("valid", "invalid"), (formula, got)
        assert (got == "valid") == want, (formula, "field", fx, fy, "at", pt, got)
        compared += 1
        active += any(p.subs(pt) == 0 for p, _, on in atoms if on)
    assert compared >= 120 and active >= 80, (compared, active)


# TRUE claims where the barrier condition fails at a state no run reaches:
# the invalid barrier obligation's model replayed (as a start, or along the
# flow) must never make a true claim "refuted" (the second-worst defect).
TRUE_PROBES = sorted((ROOT / "tests" / "review_barrier" / "true").glob("*.kyx"))


@pytest.mark.slow
@pytest.mark.parametrize("path", TRUE_PROBES, ids=[p.stem for p in TRUE_PROBES])
def test_a_true_claim_is_never_refuted(path):
    assert "Expected: not refuted." in path.read_text(encoding="utf-8")
    results = checker.check_file(str(path), options=Options(timeout=3.0, search=2.0,
                                                            bmc_seconds=3.0, sanity=False))
    assert results
    got = [(r.entry, str(r.verdict), r.message) for r in results]
    assert all(str(r.verdict) != "refuted" for r in results), got


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["cvc5", "yices"])
def test_no_probe_is_proved_with_the_other_solvers(solver):
    # the barrier obligations go through the same SMT-LIB writer to every
    # back end: none of them may accept one of these false claims
    options = Options(timeout=3.0, search=0, bmc_depth=0, sanity=False, solver=solver)
    proved = [(p.name, r.entry) for p in PROBES for r in checker.check_file(str(p), options=options)
              if str(r.verdict) == "proved"]
    assert not proved, proved
