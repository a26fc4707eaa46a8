"""The near misses of issue 17 (tests/near/*.kyx): small archives, valid
and invalid, that drillsmt used to leave ``unproved``. Each file's header
gives the hand justification and its ``Expected:`` verdict; the checker
must give exactly that (a wrong ``proved`` or ``refuted`` fails as surely
as a missed one). ``benchmarks/near_misses.py`` prints them as a table for
any checkout, for before/after comparisons."""

from __future__ import annotations

import re
from fractions import Fraction

import pytest

from conftest import ROOT
from drillsmt import checker, options
from drillsmt.verdict import Verdict

NEAR = sorted((ROOT / "tests" / "near").glob("*.kyx"))


def _expected(path) -> str:
    m = re.search(r"Expected:\s*(\w+)", path.read_text(encoding="utf-8"))
    assert m, f"{path.name}: no 'Expected:' line in its header"
    return m.group(1)


@pytest.mark.parametrize("path", NEAR, ids=[p.name for p in NEAR])
def test_near_miss_archive_gets_its_hand_verdict(path):
    want = _expected(path)
    assert want in ("proved", "refuted")
    results = checker.check_file(str(path))
    assert results and all(str(r.verdict) == want for r in results), \
        [(r.entry, str(r.verdict), r.message) for r in results]
    for r in results:
        if r.verdict is Verdict.REFUTED:
            assert r.counterexample is not None and r.counterexample.genuine


# ---------------------------------------------------------- 1. deepening
COUNTER3 = """
ArchiveEntry "counter"
ProgramVariables Real x; End.
Problem x = 0 -> [{x := x + 1;}*] x <= 2 End.
End.
"""


def test_bmc_depth_is_a_cap():
    """--bmc K stays a cap: the violation needs three iterations."""
    [r] = checker.check_text(COUNTER3, options=options.Options(bmc_depth=2, search=0))
    assert r.verdict is Verdict.UNPROVED
    assert any("up to depth 2" in n for n in r.notes), r.notes
    [r] = checker.check_text(COUNTER3, options=options.Options(bmc_depth=3, search=0))
    assert r.verdict is Verdict.REFUTED


def test_bmc_query_budget_is_counted():
    """The deepening stops when its Z3 queries are spent, whatever the
    clock says: two queries settle depths 0 and 1 only."""
    from drillsmt.dynamics import bmc
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    a = parse_archive(COUNTER3, "<c>")
    model = elaborate(a.entries[0], "<c>", COUNTER3, a.shared_definitions)
    r = bmc.run(model, 10, timeout=5.0, queries=2)
    assert r.status == bmc.INCONCLUSIVE and [d["depth"] for d in r.per_depth] == [0, 1]
    assert "budget of 2 Z3 queries" in r.explanation
    r = bmc.run(model, 10, timeout=5.0, queries=10)
    assert r.status == bmc.FOUND and r.depth == 3


def test_deepening_never_refutes_a_safe_loop():
    """x stays at 0 or above; no invariant candidate proves x != -1, and
    deepening to the cap must find nothing."""
    safe = COUNTER3.replace("x <= 2", "x != -1")
    [r] = checker.check_text(safe, options=options.Options(bmc_depth=6, search=0))
    assert r.verdict is Verdict.UNPROVED, r.message
