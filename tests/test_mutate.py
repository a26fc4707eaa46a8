"""Mutation mode: mutants of the controller only, checked by the ordinary
checker; a mutant survives only when it is proved."""

from __future__ import annotations

import argparse
import io
import json

import pytest

from conftest import ENCODINGS, problem, verdict_of
from drillsmt import mutate
from drillsmt.commands import mutate as mutate_command
from drillsmt.frontend import ir
from drillsmt.frontend.parser import parse_archive
from drillsmt.frontend.walk import nodes

ANGULAR = str(ENCODINGS / "2-angular-motion.kyx")

# x must stay below d. The first conjunct of the guard is implied by the
# second (x + 1 <= d gives x <= d), so dropping it must survive; dropping the
# second must not.
REDUNDANT = problem(
    "Real x;",
    "x <= d -> [{ {?(x <= d & x + 1 <= d); x := x + 1; ++ x := x;} }*@invariant(x <= d)] x <= d",
    "Real d;")


def _by_description(ms, text):
    found = [m for m in ms if m.description == text]
    assert len(found) == 1, [m.description for m in ms]
    return found[0]


def test_dropping_the_stopping_distance_guard_is_not_proved():
    ms = mutate.mutants(ANGULAR)
    m = _by_description(ms, "drop conjunct `a2*Jr*w/c < d - pos` of the test in "
                                 "wobCtrl choice 1")
    assert m.operator == "drop"
    assert m.before == "?(wob > 0 & a2*Jr*w/c < d - pos);"
    assert m.after == "?wob > 0;"
    assert "HP wobCtrl ::= { wob := *; ?wob > 0; ++ wob := 0; };" in m.text
    assert verdict_of(m.text) in ("unproved", "refuted")
    assert len(ms) == 16


def test_a_redundant_conjunct_survives_and_the_needed_one_does_not():
    ms = mutate.mutants(text=REDUNDANT)
    redundant = _by_description(ms, "drop conjunct `x <= d` of the test in loop body choice 1")
    needed = _by_description(ms, "drop conjunct `x + 1 <= d` of the test in loop body choice 1")
    assert verdict_of(redundant.text) == "proved"
    assert verdict_of(needed.text) != "proved"


def test_run_reports_survivors_with_their_text(tmp_path):
    f = tmp_path / "r.kyx"
    f.write_text(REDUNDANT)
    out = io.StringIO()
    assert mutate_command.run_file(str(f), 5, out=out) == 0
    text = out.getvalue()
    assert "original proved" in text
    head, survivors = text.split("surviving mutants", 1)
    assert "drop conjunct `x <= d` of the test in loop body choice 1" in survivors
    assert "after:  ?x + 1 <= d;" in survivors
    assert "drop conjunct `x + 1 <= d`" not in survivors      # not proved: not a survivor
    # the table has a row per mutant, with its verdict last
    rows = [line for line in head.splitlines() if line.startswith("M")]
    assert len(rows) == len(mutate.mutants(text=REDUNDANT))
    assert all(line.split()[-1] in ("proved", "unproved", "refuted", "unknown") for line in rows)


def test_json_document(tmp_path):
    f = tmp_path / "r.kyx"
    f.write_text(REDUNDANT)
    out = io.StringIO()
    assert mutate_command.run_file(str(f), 5, out=out, as_json=True) == 0
    doc = json.loads(out.getvalue())
    assert doc["file"] == str(f) and doc["original"] == "proved"
    assert doc["mutants"] and all(set(m) == {"id", "operator", "description", "before", "after",
                                             "verdict"} for m in doc["mutants"])
    assert [m["id"] for m in doc["mutants"]] == [f"M{k}" for k in range(1, len(doc["mutants"]) + 1)]


def test_mutants_are_deterministic():
    a = mutate.mutants(str(ENCODINGS / "4-time-triggered.kyx"))
    b = mutate.mutants(str(ENCODINGS / "4-time-triggered.kyx"))
    assert a == b
    assert len({m.id for m in a}) == len(a) and len({m.text for m in a}) == len(a)
    assert [m.id for m in a[:3]] == ["M1", "M2", "M3"]
    assert a[0].description == "drop conjunct `wob > 0` of the test in wobCtrl choice 1"


def _frozen_parts(text):
    """What mutation must never touch: assumptions, postcondition, loop
    invariants, every ODE (equations, domain, @invariant)."""
    out = {}
    # by entry (model 5 has three; a mutant's text holds its own entry only)
    for e in parse_archive(text).entries:
        imp = e.problem
        box = imp.right
        loop = box.program
        odes = [n for d in e.definitions if isinstance(d, ir.ProgramDecl) and d.body
                for n in nodes(d.body) if isinstance(n, ir.ODE)]
        out[e.name] = (imp.left, box.body, getattr(loop, "invariants", ()), odes)
    return out


@pytest.mark.parametrize("model", sorted(p.name for p in ENCODINGS.glob("*.kyx")))
def test_only_the_controller_changes(model):
    path = ENCODINGS / model
    original = _frozen_parts(path.read_text())
    ms = mutate.mutants(str(path))
    assert ms
    for m in ms:
        mutated = _frozen_parts(m.text)
        assert mutated and all(original[k] == v for k, v in mutated.items()), m.description
        assert m.before != m.after
        assert m.operator in mutate.OPERATORS


def test_if_conditions_change_both_branches():
    ms = mutate.mutants(str(ENCODINGS / "4-time-triggered.kyx"))
    m = _by_description(ms, "change `(u - friction)/Jr >= 0` to `(u - friction)/Jr > 0` in "
                            "the if-condition in bounds")
    assert m.operator == "boundary"
    assert "?(u - friction)/Jr > 0;" in m.text and "?(!((u - friction)/Jr > 0));" in m.text


def test_operators_follow_polarity():
    text = problem("Real x;", "x >= 0 -> [{ {?!(x > 1); x := x + 1;} }*@invariant(x >= 0)] x >= 0")
    [m] = [m for m in mutate.mutants(text=text) if m.operator in ("weaken", "strengthen")]
    # x > 1 to x >= 1 under a negation makes the test stronger
    assert m.operator == "strengthen" and m.after == "?(!(x >= 1));"


def test_hp_used_outside_the_loop_is_not_mutated():
    text = problem("Real x;", "x >= 0 -> [inc; {inc;}*@invariant(x >= 0)] x >= 0",
                   "HP inc ::= { ?x >= 0; x := x + 1; };")
    assert mutate.mutants(text=text) == []
    assert any("'inc'" in n for n in mutate.notes(parse_archive(text)))


def test_original_not_proved_exits_1(tmp_path):
    f = tmp_path / "bad.kyx"
    f.write_text(problem("Real x;", "x >= 0 -> [{ {?x >= 0; x := x - 1;} }*@invariant(x >= 0)] "
                                    "x >= 0"))
    out = io.StringIO()
    assert mutate_command.run_file(str(f), 5, out=out) == 1
    assert "the original is not proved" in out.getvalue()


@pytest.mark.parametrize("content", [None, "", 'ArchiveEntry "b"\nProblem x >= End.\nEnd.\n',
                                     'ArchiveEntry "u"\nProblem y >= 0 End.\nEnd.\n'])
def test_bad_input_exits_2_without_traceback(tmp_path, capsys, content):
    f = tmp_path / "bad.kyx"
    if content is not None:
        f.write_text(content)
    out = io.StringIO()
    assert mutate_command.run_file(str(f), 5, out=out) == 2
    err = capsys.readouterr().err
    assert str(f) in err and "Traceback" not in err + out.getvalue()


def test_subcommand_registration(tmp_path, capsys):
    ap = argparse.ArgumentParser(prog="drillsmt")
    sub = ap.add_subparsers(dest="command")
    mutate_command.add_parser(sub)
    f = tmp_path / "r.kyx"
    f.write_text(REDUNDANT)
    args = ap.parse_args(["mutate", str(f), "--json", "--timeout", "5"])
    assert (args.command, args.file, args.json, args.timeout) == ("mutate", str(f), True, 5.0)
    assert ap.parse_args(["mutate", str(f)]).timeout == 10
    assert mutate_command.run(args) == 0
    assert json.loads(capsys.readouterr().out)["original"] == "proved"
    args.timeout = 0
    assert mutate_command.run(args) == 2
