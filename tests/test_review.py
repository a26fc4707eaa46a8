"""Soundness review probes (tests/review/*.kyx): small adversarial archives,
each with a hand-justified verdict class in its header.

``Expected: not proved.`` marks a false formula (a wrong implementation of a
rule would prove it); ``Expected: not refuted.`` marks a valid formula (a wrong
one would refute it). Only the sound direction is asserted: a false formula is
never ``proved``, a valid one never ``refuted``. Whatever else the checker says
(unproved, unsupported, the correct definite verdict) passes, so these tests
catch wrong verdicts, not missing power."""

from __future__ import annotations

import re

import pytest

from conftest import ROOT
from drillsmt import checker
from drillsmt.options import Options

FAST = Options(timeout=3.0, search=2.0, bmc_seconds=3.0, sanity=False)

REVIEW = sorted((ROOT / "tests" / "review").glob("*.kyx"))


def _expected(path) -> str:
    m = re.search(r"Expected:\s*(not proved|not refuted)", path.read_text(encoding="utf-8"))
    assert m, f"{path.name}: no 'Expected: not proved/not refuted' line in its header"
    return m.group(1)


def test_review_probes_exist_with_both_classes():
    kinds = {_expected(p) for p in REVIEW}
    assert kinds == {"not proved", "not refuted"}, kinds


@pytest.mark.slow
@pytest.mark.parametrize("path", REVIEW, ids=[p.stem for p in REVIEW])
def test_review_probe_is_never_wrong(path):
    want = _expected(path)
    forbidden = "proved" if want == "not proved" else "refuted"
    # short budgets: the probes test the direction of a verdict, and a
    # budget spent only ever leaves an entry undecided (never proved/refuted)
    results = checker.check_file(str(path), options=FAST)
    assert results
    got = [(r.entry, str(r.verdict), r.message) for r in results]
    assert all(str(r.verdict) != forbidden for r in results), got
