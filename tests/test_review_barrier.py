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
