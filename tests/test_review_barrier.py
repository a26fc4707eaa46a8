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
