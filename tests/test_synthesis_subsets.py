"""The paper's models with any subset of their annotations removed are
proved with synthesis (issue 13), and the unsafe flawed variants are never
proved, with or without their annotations; two fresh processes give the
same report.

An annotation is one formula of an ``@invariant(...)``: a loop invariant,
or one cut of an ODE's chain. The subsets are taken on the elaborated
model (so annotations inside Definitions count too), by wrapping the
checker's ``elaborate``.
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from dataclasses import replace

import pytest

from conftest import ENCODINGS, ROOT
from drillsmt import checker
from drillsmt.frontend import ir
from drillsmt.verdict import Verdict

# the paper's four models (one entry each; model 5 has its own lemma and converse)
MODELS = [p for p in sorted(ENCODINGS.glob("*.kyx")) if p.name[:2] in ("1-", "2-", "3-", "4-")]


def _check(path, timeout):
    from drillsmt.options import Options
    return checker.check_file(str(path), options=Options(timeout=timeout, search=0, bmc_depth=0,
                                                         synthesis=True))


def _without(model, drop: frozenset):
    """``model`` without the annotations whose index (in program order) is in ``drop``."""
    from drillsmt.synthesis import strip_annotations
    k = 0

    def keep(fs):
        nonlocal k
        out = tuple(f for i, f in enumerate(fs, k) if i not in drop)
        k += len(fs)
        return out
    return strip_annotations(model, keep)


def _count(path) -> int:
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    text = path.read_text()
    a = parse_archive(text, str(path))
    [e] = a.in_order()
    m = elaborate(e, str(path), text, a.shared_definitions)
    from drillsmt.frontend.walk import nodes
    return sum(len(x.invariants) for x in nodes(m.problem) if isinstance(x, (ir.Loop, ir.ODE)))


def _cases():
    out = []
    for p in MODELS:
        n = _count(p)
        for k in range(1, n + 1):
            for drop in itertools.combinations(range(n), k):
                out.append(pytest.param(p, frozenset(drop), marks=pytest.mark.slow,
                                        id=f"{p.stem}-drop{'-'.join(map(str, drop))}"))
    return out


@pytest.mark.parametrize("path,drop", _cases())
def test_each_model_with_any_subset_of_its_annotations_removed_is_proved(path, drop,
                                                                          monkeypatch):
    real = checker.elaborate
    monkeypatch.setattr(checker, "elaborate",
                        lambda *a, **k: _without(real(*a, **k), drop))
    [r] = _check(path, 10.0)
    assert r.verdict == Verdict.PROVED, r.message


def test_the_subsets_are_of_the_real_annotations():
    # model 4: the loop invariant and the four cuts of its ODE chain
    n = _count(ENCODINGS / "4-time-triggered.kyx")
    assert n == 5
    assert len([c for c in _cases() if "4-time" in c.id]) == 2 ** 5 - 1


FLAWED = sorted((ENCODINGS / "flawed").glob("*.kyx"))
UNSAFE = [p for p in FLAWED if "Expected: refuted." in " ".join(p.read_text().split())]


def _one_removal_each():
    """(variant, the index of the one annotation it loses): the i-th unsafe
    variant of n annotations loses its ((n - 1 - i) mod n)-th, so that the
    seven cover loop invariants (index 0) and cuts at several positions. (Each variant
    with each single annotation removed, about 30 checks whose synthesis
    runs its whole budget, cost a quarter of the suite's time; with all and
    with none removed they are test_synthesis's.)"""
    out = []
    for i, p in enumerate(UNSAFE):
        n = _count(p)
        k = (n - 1 - i) % n
        out.append(pytest.param(p, k, id=f"{p.stem}-drop{k}"))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("path,k", _one_removal_each())
def test_unsafe_variants_with_a_single_annotation_removed_are_never_proved(path, k, monkeypatch):
    real = checker.elaborate
    monkeypatch.setattr(checker, "elaborate",
                        lambda *a, **kw: _without(real(*a, **kw), frozenset({k})))
    [r] = _check(path, 5.0)
    assert r.verdict != Verdict.PROVED, (k, r.notes)


def test_the_single_removals_cover_loop_invariants_and_cuts():
    # index 0 is a loop invariant; at least one variant loses a cut
    ks = [c.values[1] for c in _one_removal_each()]
    assert len(ks) == 7 and 0 in ks and any(k > 0 for k in ks)


SCRIPT = """
import json, sys
sys.path.insert(0, sys.argv[1])
from drillsmt.checker import check_file
out = []
for f in sys.argv[2:]:
    for r in check_file(f, timeout=10.0, search=0, synthesis=True, ignore_annotations=True):
        out.append([r.entry, str(r.verdict), [n for n in r.notes if "synthes" in n]])
print(json.dumps(out))
"""


@pytest.mark.slow
def test_two_fresh_runs_give_the_same_report():
    files = [str(ENCODINGS / "2-angular-motion.kyx"), str(ENCODINGS / "4-time-triggered.kyx")]
    runs = [subprocess.run([sys.executable, "-c", SCRIPT, str(ROOT)] + files,
                           capture_output=True, text=True, check=True).stdout
            for _ in range(2)]
    a, b = (json.loads(r) for r in runs)
    assert a == b
    assert all(v == "proved" for _, v, _ in a), a
