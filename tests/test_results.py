"""The vocabulary of results: enums that are their strings, result types
outside the Z3 back end, no ``_private`` imports across modules."""

from __future__ import annotations

import ast
import json
from fractions import Fraction

import pytest

from conftest import ROOT
from drillsmt import results
from drillsmt.results import BmcStatus, Classification, SanityStatus, SolverResult, Status, Value

PKG = ROOT / "drillsmt"


@pytest.mark.parametrize("word", list(Status) + list(Classification) + list(BmcStatus)
                         + list(SanityStatus))
def test_a_word_is_its_string_in_text_and_json(word):
    assert word == word.value and str(word) == word.value and f"{word}" == word.value
    assert f"{word:<30}" == f"{word.value:<30}"
    assert json.dumps({"s": word, word: 1}) == json.dumps({"s": word.value, word.value: 1})
    assert hash(word) == hash(word.value)


def test_results_read_plain_strings_as_statuses():
    r = SolverResult("valid", 0.1)
    assert r.status is Status.VALID
    with pytest.raises(ValueError):
        SolverResult("proved", 0.1)            # not a status: a bug, said loudly
    from drillsmt.verdict import ObligationResult
    o = ObligationResult(obligation=None, status="failed", seconds=0.0)
    assert o.status is Status.FAILED


def test_values_of_rationals():
    v = Value.of(Fraction(1, 3))
    assert (v.exact, v.decimal, v.rational) == ("1/3", "0.333333333333", Fraction(1, 3))
    assert results.decimal(Fraction(4)) == "4"


def test_the_engines_use_the_vocabulary():
    from drillsmt.backends import z3backend
    from drillsmt.dynamics import bmc, replay
    from drillsmt import explain, sanity, verdict
    assert z3backend.SolverResult is SolverResult and z3backend.Value is Value
    assert replay.GENUINE is Classification.GENUINE and explain.GENUINE is Classification.GENUINE
    assert bmc.FOUND is BmcStatus.FOUND and sanity.VACUOUS is SanityStatus.VACUOUS
    assert verdict.Verdict is results.Verdict


def _from_imports(path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            yield node


TYPES = {"Value", "SolverResult", "Query"}


def test_no_module_takes_the_result_types_from_the_z3_back_end():
    bad = []
    for path in PKG.rglob("*.py"):
        if path.name == "z3backend.py":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").endswith("z3backend") \
                    and {a.name for a in node.names} & TYPES:
                bad.append(f"{path.relative_to(ROOT)}: from {node.module} import ...")
            if isinstance(node, ast.Attribute) and node.attr in TYPES \
                    and isinstance(node.value, ast.Name) and node.value.id == "z3backend":
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: z3backend.{node.attr}")
    assert not bad, bad
    # the other back ends do not import the Z3 one at all
    for name in ("cvc5backend", "yicesbackend", "script"):
        text = (PKG / "backends" / f"{name}.py").read_text()
        assert "z3backend" not in text, name


def test_no_private_name_is_imported_across_modules_outside_dynamics():
    bad = []
    for path in PKG.rglob("*.py"):
        if path.relative_to(PKG).parts[0] == "dynamics":
            continue          # inside the dynamics layer: its own business
        for node in _from_imports(path):
            bad += [f"{path.relative_to(ROOT)}: {a.name} from {node.module}"
                    for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    assert not bad, bad


def test_obligation_and_entry_results_are_built_by_keyword():
    """As Counterexample: positional construction (a dozen fields of
    similar types, easy to swap) is refused."""
    from drillsmt.verdict import EntryResult, ObligationResult, Verdict
    with pytest.raises(TypeError):
        ObligationResult(None, "failed", 0.0)
    with pytest.raises(TypeError):
        EntryResult("f.kyx", "e", Verdict.PROVED, 0.0, "proved")
    e = EntryResult(file="f.kyx", entry="e", verdict=Verdict.PROVED, seconds=0.0, message="m")
    assert e.obligations == () and e.counterexample is None
