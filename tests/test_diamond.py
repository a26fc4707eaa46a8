"""Diamonds (issue 15): proved only by a witness run the rigorous executor
confirms from a start the context fixes; refuted by proving the box of the
negation; otherwise unproved. Expected verdicts are justified by hand."""

from __future__ import annotations

from fractions import Fraction

import pytest

from conftest import ENCODINGS
from drillsmt.checker import check_file, check_text
from drillsmt.dynamics import witness
from drillsmt.frontend import ir
from drillsmt.options import Options
from drillsmt.verdict import Verdict

OPTS = Options(timeout=5, search=0, synthesis=False)


def result(problem: str, variables=("x", "y")):
    decl = " ".join(f"Real {v};" for v in variables)
    text = f'ArchiveEntry "t"\nProgramVariables {decl} End.\nProblem {problem} End.\nEnd.\n'
    [r] = check_text(text, options=OPTS)
    return r


def test_loop_diamond_proved_by_a_witness_from_a_fixed_start():
    # from x = 0 three iterations reach x = 3
    r = result("x = 0 -> <{x := x + 1;}*>x >= 3")
    assert r.verdict == Verdict.PROVED
    assert any("witness run confirmed" in n for n in r.notes)


def test_a_witness_from_one_start_never_proves_all_starts():
    # false for x = 1/2 (x + n never equals 3): a checker taking one
    # start's witness for every start proves it
    assert result("x >= 0 -> <{x := x + 1;}*>x = 3").verdict != Verdict.PROVED


def test_loop_diamond_refuted_by_the_box_of_the_negation():
    # from x = 0 the loop only decreases x: [loop]x < 3 holds (invariant x < 3)
    assert result("x = 0 -> <{x := x - 1;}*>x >= 3").verdict == Verdict.REFUTED


def test_exponential_flow_diamond_refuted_by_darboux():
    # Counterexample 3.26: from x = 1, x = e^-t stays positive
    assert result("<{x' = -x}>x <= 0").verdict == Verdict.REFUTED


def test_exponential_flow_diamond_proved_by_a_confirmed_witness():
    # x = e^-t reaches 1/2 at t = ln 2: the witness is checked with intervals
    assert result("x = 1 -> <{x' = -x}>x <= 1/2").verdict == Verdict.PROVED


def test_a_diamond_that_needs_an_undecided_start_is_not_refuted():
    # valid (any x >= 1 decays below 1/2 eventually), the start is not fixed
    assert result("x >= 1 -> <{x' = -x}>x <= 1/2").verdict != Verdict.REFUTED


def test_box_of_a_diamond_reduced_when_the_inner_is_loop_free():
    # [x := x + 1]<x := *>x = 5: trivially true
    assert result("[{x := x + 1;}*]<x := *;>x = 5").verdict == Verdict.PROVED


def test_box_of_an_undecided_diamond_is_unsupported_and_names_it():
    r = result("[x := 1;]<{x := x + 1;}*>x >= 3 | y = 0")
    assert r.verdict in (Verdict.UNSUPPORTED, Verdict.PROVED)
    if r.verdict == Verdict.UNSUPPORTED:
        assert "diamond" in r.message


def test_pinned_reads_only_a_conjunction_of_equations():
    assert witness.pinned(ir.And(ir.Cmp("=", ir.Var("x"), ir.Number(Fraction(2))),
                                 ir.Cmp("=", ir.Var("y"), ir.Number(Fraction(1, 3))))) == \
        {"x": Fraction(2), "y": Fraction(1, 3)}
    assert witness.pinned(ir.Cmp(">=", ir.Var("x"), ir.Number(Fraction(2)))) is None


@pytest.mark.slow
def test_the_drill_can_reach_near_d():
    # encodings/6-reach-near-d.kyx: model 4 with the parameters fixed
    [r] = check_file(str(ENCODINGS / "6-reach-near-d.kyx"), options=Options(timeout=10))
    assert r.verdict == Verdict.PROVED
    assert any("witness run confirmed" in n for n in r.notes)


def test_box_of_a_loop_diamond_at_a_fixed_start():
    # x = 0: [x := x + 1]<loop>x >= 3 holds (from x = 1, two iterations)
    assert result("x = 0 -> [x := x + 1;]<{x := x + 1;}*>x >= 3").verdict == Verdict.PROVED
    # and its negation is refuted only with the inner diamond decided
    r = result("x = 0 -> ![x := x + 1;]<{x := x + 1;}*>x >= 3")
    assert r.verdict == Verdict.REFUTED


def test_box_of_a_loop_diamond_with_a_failed_test_is_vacuous():
    # ?x > 5 fails from x = 0: no run, the box holds whatever the diamond
    assert result("x = 0 -> [?x > 5;]<{x := x - 1;}*>x >= 100").verdict == Verdict.PROVED


def test_diamond_of_a_loop_box_at_a_fixed_start():
    # <x := 2>[loop x := x + 1]x >= 1 holds at x = 0 (x >= 2 is invariant);
    # <x := -2>[...]x >= 1 does not
    assert result("x = 0 -> <x := 2;>[{x := x + 1;}*]x >= 1").verdict == Verdict.PROVED
    assert result("x = 0 -> <x := -2;>[{x := x + 1;}*]x >= 1").verdict == Verdict.REFUTED


def test_a_fixed_start_is_needed_for_the_state_argument():
    # true from x = 0 (x becomes 1), false from x = 1 (2, 4, ... never 1):
    # the state argument from one start must not prove it for all
    assert result("[x := x + 1;]<{x := x + 2;}*>x = 1").verdict != Verdict.PROVED


def test_a_proved_diamond_gets_a_report_page_with_its_witness_plot(tmp_path):
    # issue 15: the witness shown like a counterexample, plot in --report
    import subprocess
    import sys
    f = tmp_path / "reach.kyx"
    f.write_text('ArchiveEntry "reach"\nProgramVariables Real x; Real v; End.\n'
                 'Problem x = 0 & v = 1 -> <{{x := x + 1; ++ v := 2;} {x\' = v}}*> x >= 3 End.\n'
                 'End.\n')     # a loop: no axiom removes it, a witness run proves it
    rep = tmp_path / "rep"
    p = subprocess.run([sys.executable, "-m", "drillsmt", "check", str(f), "--report", str(rep)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and "PROVED" in p.stdout, p.stdout + p.stderr
    [page] = [m for m in rep.glob("*.md") if m.name != "index.md"]
    text = page.read_text()
    assert "Witness 1" in text and "witness run confirmed" in text
    [png] = rep.glob("*--witness1.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"]({png.name})" in text



def test_a_witness_keeps_the_float_run_of_its_proposer(monkeypatch):
    # the run bmc found is simulated once, by bmc, and that trace is the
    # witness's (the report's plot): not simulated a second time
    from drillsmt.dynamics import bmc
    made = []
    real = bmc.float_trace

    def counted(program, start, decisions):
        made.append(real(program, start, decisions))
        return made[-1]

    monkeypatch.setattr(bmc, "float_trace", counted)
    r = result("x = 0 & v = 1 -> <{{x := x + 1; ++ v := 2;} {x' = v}}*> x >= 3", ("x", "v"))
    assert r.verdict == Verdict.PROVED and any("witness run confirmed" in n for n in r.notes)
    [w] = r.witnesses
    assert len(made) == 1 and w.trace is made[0] and w.trace.points
    assert dict(w.trace.points[-1].state)["x"] >= 3


def test_the_forward_simulation_gives_up_on_a_goal_it_never_nears(monkeypatch):
    # x' = 1 from 0 passes x*x = 2 between two loop iterations and never
    # comes back: the proposer stops after STALL iterations that do not get
    # closer, not after MAX_ITERATIONS (it used to run 20000 bodies here)
    from drillsmt.dynamics import execute
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.frontend.parser import parse_archive
    text = ('ArchiveEntry "t"\nProgramVariables Real x; End.\n'
            'Problem x = 0 -> <{{x\' = 1}}*> x * x = 2 End.\nEnd.\n')
    archive = parse_archive(text)
    model = elaborate(archive.entries[0], "t", text, archive.shared_definitions)
    d = model.problem.right
    runs = []
    real = execute.run
    monkeypatch.setattr(execute, "run", lambda *a: runs.append(1) or real(*a))
    assert witness.propose(model, d.program, model.problem.left, d.body) is None
    assert witness.STALL <= len(runs) <= witness.STALL + 10
    # a goal the run keeps nearing is still reached, however many iterations
    # it takes (the drill's diamond, test_the_drill_can_reach_near_d, and):
    text2 = text.replace("x * x = 2", "x >= 3000")
    archive = parse_archive(text2)
    model = elaborate(archive.entries[0], "t", text2, archive.shared_definitions)
    d = model.problem.right
    assert witness.propose(model, d.program, model.problem.left, d.body) is not None
