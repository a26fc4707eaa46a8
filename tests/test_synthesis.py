"""The synthesis layer (drillsmt/synthesis): untrusted proposers of cuts and
invariants, every proposal re-proved by the rules.

The paper's models are proved with their annotations removed (all of
them, or some); the unsafe flawed variants are never proved, with or
without annotations; proposers forced to return wrong candidates never
make a false formula proved; two runs give the same report.
"""

from __future__ import annotations

import json
import re

import pytest

from conftest import ENCODINGS, problem
from drillsmt import cli, synthesis
from drillsmt.checker import check_file, check_text
from drillsmt.synthesis import loops, odecuts
from drillsmt.verdict import Verdict

MODELS = sorted(ENCODINGS.glob("*.kyx"))
FLAWED = sorted((ENCODINGS / "flawed").glob("*.kyx"))
UNSAFE = [p for p in FLAWED if re.search(r"Expected:\s*refuted\.", p.read_text())]
FAST = dict(search=0, synthesis=True)   # the search only refutes: not needed here


def _one(text, name="<test>", **kw):
    [r] = check_text(text, name, 5.0, bmc=False, **{**FAST, **kw})
    return r


# ------------------------------------------------------ the paper's models
_UNANNOTATED: dict = {}


def _unannotated(path):
    """The check of ``path`` with its annotations ignored, once per test
    process (model 4's is read by two tests and takes seconds)."""
    if path not in _UNANNOTATED:
        _UNANNOTATED[path] = check_file(str(path), ignore_annotations=True, **FAST)[0]
    return _UNANNOTATED[path]      # model 5: the model


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow)
                                  if p.name.startswith(("3", "4", "5")) else p for p in MODELS],
                         ids=lambda p: p.stem)
def test_models_without_any_annotation_are_proved(path):
    r = _unannotated(path)
    assert r.verdict == Verdict.PROVED, r.message


@pytest.mark.slow
def test_without_synthesis_model_4_without_annotations_is_not_proved():
    [r] = check_file(str(ENCODINGS / "4-time-triggered.kyx"), ignore_annotations=True,
                     **{**FAST, "synthesis": False})
    assert r.verdict != Verdict.PROVED


@pytest.mark.slow
def test_model_4_proof_names_the_synthesised_cut_in_kyx_syntax():
    r = _unannotated(ENCODINGS / "4-time-triggered.kyx")
    assert r.verdict == Verdict.PROVED
    used = [n for n in r.notes if n.startswith("synthesised @invariant(")]
    assert used, r.notes
    # the annotation parses back as an ODE annotation of the model
    inner = used[0][len("synthesised "):].split(" (proved")[0].split(" with the clock")[0]
    text = (ENCODINGS / "4-time-triggered.kyx").read_text()
    pasted = re.sub(r"@invariant\(\s*w <= old.*?\n    \)", inner, text, flags=re.S)
    assert pasted != text
    [r2] = check_text(pasted, "pasted", 10.0, **{**FAST, "synthesis": False})
    assert r2.verdict == Verdict.PROVED, r2.message
    # every obligation of the proof under it says so
    marked = [o for o in r.obligations if o.used and o.obligation.note.startswith("synthesised")]
    assert marked


M2 = (ENCODINGS / "2-angular-motion.kyx").read_text()
M4 = (ENCODINGS / "4-time-triggered.kyx").read_text()


@pytest.mark.slow
def test_model_2_without_its_ode_cut_is_proved():
    text = M2.replace("\n         @invariant(a2*Jr*w/c = d - pos)", "")
    assert text != M2
    assert _one(text, synthesis=False).verdict != Verdict.PROVED
    r = _one(text)
    assert r.verdict == Verdict.PROVED, r.message
    assert any("synthesised" in n for n in r.notes)


# Model 4 with one cut or its loop invariant removed: among the 31 subsets
# of test_synthesis_subsets (drop1 ... drop4, drop0).


# --------------------------------------------------- never a wrong proved
@pytest.mark.slow
@pytest.mark.parametrize("ignore", [False, True], ids=["as-written", "no-annotations"])
@pytest.mark.parametrize("path", UNSAFE, ids=lambda p: p.stem)
def test_unsafe_variants_stay_not_proved(path, ignore):
    [r] = check_file(str(path), timeout=5.0, ignore_annotations=ignore, **FAST)
    assert r.verdict != Verdict.PROVED, r.notes


@pytest.mark.slow
def test_invalid_corpus_entries_are_never_proved_with_synthesis(corpus_dir):
    for name in ["projects-benchmarks-counterexample.kyx", "release-bouncing-ball-cex.kyx"]:
        for ignore in (False, True):
            rs = check_file(str(corpus_dir / name), timeout=2, ignore_annotations=ignore,
                            **FAST)
            assert rs and not [r.entry for r in rs if r.verdict == Verdict.PROVED], name


def test_the_api_synthesises_only_when_asked():
    # (`check` on the command line does by default: test_cli_flags)
    from drillsmt import options
    assert options.DEFAULT.synthesis is False


def test_a_real_counterexample_is_found_before_synthesis_is_tried(monkeypatch):
    # Bounded model checking runs before synthesis: on an unsafe model it
    # finds the run at once, where synthesis would spend its whole budget.
    from drillsmt import checker
    asked = []
    monkeypatch.setattr(checker, "_synthesise", lambda *a, **k: asked.append(1))
    [r] = check_file(str(ENCODINGS / "flawed" / "1-brake-half-B.kyx"), search=0,
                     synthesis=True)
    assert r.verdict == Verdict.REFUTED and r.counterexample.genuine, r.message
    assert asked == []
    # without BMC, synthesis is tried (and finds nothing to prove an unsafe model)
    [r] = check_text((ENCODINGS / "flawed" / "1-brake-half-B.kyx").read_text(), "<t>",
                     search=0, synthesis=True, bmc=False)
    assert asked == [1] and r.verdict != Verdict.PROVED


def test_there_are_seven_unsafe_variants():
    assert len(UNSAFE) == 7


PROOF_ONLY = [p for p in FLAWED if p not in UNSAFE]


@pytest.mark.slow
@pytest.mark.parametrize("path", PROOF_ONLY, ids=lambda p: p.stem)
def test_proof_only_variants_are_proved_with_synthesis(path, monkeypatch):
    # safe models whose hand proof is too weak: synthesis finds what they lack
    # (the safety cap in seconds raised: the counted budget decides)
    from drillsmt import options
    # (without synthesis they are not proved: test_flawed)
    [r] = check_file(str(path), **FAST, options=options.DEFAULT.but(synthesis_seconds=600.0))
    assert r.verdict == Verdict.PROVED, r.message


def test_polynomial_first_integral():
    # x <= 1 is no differential invariant; x^2 + y^2 = old(x)^2 + old(y)^2 is
    f = problem("Real x; Real y;", "x^2 + y^2 <= 1 -> [{x' = -y, y' = x}]x <= 1")
    assert _one(f, synthesis=False).verdict != Verdict.PROVED
    r = _one(f)
    assert r.verdict == Verdict.PROVED, r.message
    assert any("x^2 + y^2 = old(x)^2 + old(y)^2" in n for n in r.notes), r.notes


def test_linear_first_integral_of_nine_variables():
    # x1 + x2 is conserved in a system of nine variables (the corpus'
    # ZYLZCL Example C10 has nine); !(x1 >= 1.8 & x2 >= 1.8) is no dI
    ode = ("x1' = x3*x4 - x2*x6, x2' = x2*x6 - x3*x4, x3' = x5, x4' = x6, x5' = x7, "
           "x6' = x8, x7' = x9, x8' = -x1, x9' = -x2")
    pre = "0.99 <= x1 & x1 <= 1.01 & 0.99 <= x2 & x2 <= 1.01"
    decl = "Real x1, x2, x3, x4, x5, x6, x7, x8, x9;"
    r = _one(problem(decl, f"{pre} -> [{{{ode}}}]!(x1 >= 1.8 & x2 >= 1.8)"))
    assert r.verdict == Verdict.PROVED, r.message
    assert any("x1 + x2 = old(x1) + old(x2)" in n for n in r.notes), r.notes
    # x1 + x2 can reach 3.6 from 1.8 + 1.8: the same shape false
    r = _one(problem(decl, f"x1 = 1.8 & x2 = 1.8 -> [{{{ode}}}]!(x1 >= 1.8 & x2 >= 1.8)"))
    assert r.verdict != Verdict.PROVED


FALSE_FORMULAS = [
    # x grows: no cut can keep it at 0
    ("Real x;", "x = 0 -> [{x' = 1}]x <= 0"),
    # a coupled flow leaving its start
    ("Real x; Real y;", "x = 1 & y = 0 -> [{x' = -y, y' = x}]x >= 1"),
    # a loop that leaves the safe set
    ("Real x;", "x = 0 -> [{x := x + 1;}*]x <= 3"),
]


@pytest.mark.parametrize("pvars,formula", FALSE_FORMULAS)
def test_false_cuts_and_invariants_from_a_proposer_are_rejected(pvars, formula, monkeypatch):
    def bad_cuts(ode, clock, ctx):
        xs = [x for x, _ in ode.eqs]
        from drillsmt.frontend.parser import parse_formula
        fs = [parse_formula(s) for s in
              [f"{xs[0]} <= 0", f"{xs[0]} = old({xs[0]})", f"{xs[0]} >= 1", "false",
               f"{xs[0]} <= old({xs[0]}) - 1"]]
        return [fs, [], [], []]

    def bad_invariants(loop, post, assumptions, hints):
        from drillsmt.frontend.parser import parse_formula
        return [parse_formula("x <= 3"), parse_formula("false"), parse_formula("x = 0")]
    monkeypatch.setattr(odecuts, "propose", bad_cuts)
    monkeypatch.setattr(loops, "propose", bad_invariants)
    r = _one(problem(pvars, formula))
    assert r.verdict != Verdict.PROVED, r.notes


def test_a_clock_ghost_named_like_a_model_symbol_is_refused(monkeypatch):
    # y is a model constant: if it were made a clock (y' = 1), x - y would be
    # conserved and x <= y "proved" although x grows away from y = 0
    monkeypatch.setattr(synthesis, "CLOCK", "y")

    def cuts(ode, clock, ctx):
        from drillsmt.frontend.parser import parse_formula
        return [[parse_formula("x - y = old(x) - old(y)")], [], [], []]
    monkeypatch.setattr(odecuts, "propose", cuts)
    r = _one(problem("Real x; Real y;", "x = 0 & y = 0 -> [{x' = 1}]x <= y"))
    assert r.verdict != Verdict.PROVED


def test_a_clock_ghost_with_a_fresh_name_is_used(monkeypatch):
    # the same shape, true: x - g is conserved for the ghost g' = 1
    def cuts(ode, clock, ctx):
        from drillsmt.frontend.parser import parse_formula
        return [[parse_formula(f"x - {clock} = old(x) - old({clock})"),
                 parse_formula(f"{clock} >= old({clock})")], [], [], []]
    monkeypatch.setattr(odecuts, "propose", cuts)
    r = _one(problem("Real x;", "x = 0 -> [{x' = 1 & true}]x >= 0"), synthesis=True)
    assert r.verdict == Verdict.PROVED


def test_a_crashing_proposer_loses_only_its_proposals(monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("proposer bug")
    monkeypatch.setattr(odecuts, "propose", boom)
    monkeypatch.setattr(loops, "propose", boom)
    r = _one(M4.replace("@invariant(", "@invariant(true, ", 1), "m4")
    assert r.verdict == Verdict.PROVED       # the written proof still stands
    r = _one(problem("Real x;", "x = 0 -> [{x' = 1}]x <= 0"))
    assert r.verdict != Verdict.PROVED


# ------------------------------------------------------------ proposers
def test_bound_cuts_along_the_drill_ode():
    from drillsmt.frontend.parser import parse_program
    from drillsmt.frontend import printer
    ode = parse_program("{pos' = a1*wob + a2*w, w' = (1/Jr)*(-c*w + u - friction), t' = 1"
                        " & w >= 0 & t <= T & t >= 0}")
    ctx = odecuts.Context(signs={"a1": "+", "a2": "+", "c": "+", "Jr": "+"})
    tiers = odecuts.propose(ode, "t", ctx)
    text = [printer.formula(c) for c in tiers[0] + tiers[1]]
    # the w bound linear in time, the sign split of its rate, the position
    # bounds integrated through the chain, the linear first integral
    assert any(s.startswith("w <= old(w) + ") for s in text), text
    assert any(s.endswith("-> w <= old(w)") and "< 0" in s for s in text), text
    assert any("pos <= old(pos)" in s and "^2" in s for s in text), text
    assert any(s.startswith("pos + Jr*a2*w/c = old(pos)") for s in text), text


def test_constant_derivative_gives_an_equation_in_time():
    from drillsmt.frontend.parser import parse_program
    from drillsmt.frontend import printer
    ode = parse_program("{h' = k, v' = -g}")
    tiers = odecuts.propose(ode, "t__syn", odecuts.Context())
    text = [printer.formula(c) for c in tiers[0]]
    assert "h = old(h) + k*(t__syn - old(t__syn))" in text or \
        any(s.startswith("h = old(h)") for s in text), text


def test_event_surface_candidates_from_the_domain():
    from drillsmt.frontend.parser import parse_program
    from drillsmt.frontend import printer
    ode = parse_program("{x' = v & x >= d}")
    tiers = odecuts.propose(ode, "t__syn", odecuts.Context())
    text = [printer.formula(c) for t in tiers for c in t]
    assert "x = d" in text and "x <= d" in text


def test_tactic_hints_are_candidates():
    # without its loop invariant the precondition and postcondition are too
    # weak; the Tactic names it
    text = ('ArchiveEntry "t"\nProgramVariables\nReal x; Real v;\nEnd.\n'
            'Problem\nx = 0 & v = 1 -> [{x := x + v; v := v;}*]x >= 0\nEnd.\n'
            'Tactic "p"\nimplyR(1); loop("x >= 0 & v >= 0", 1); auto\nEnd.\nEnd.\n')
    assert _one(text, synthesis=False).verdict != Verdict.PROVED
    r = _one(text)
    assert r.verdict == Verdict.PROVED, r.message
    assert any("x >= 0 & v >= 0" in n for n in r.notes), r.notes
    # the Tactic is ignored with --ignore-annotations
    assert _one(text, ignore_annotations=True).verdict != Verdict.PROVED


# ------------------------------------------------------------------ runs
def test_two_runs_give_the_same_report():
    # small problems whose obligations take milliseconds (a solver timeout
    # under load is the one thing that could tell two runs apart)
    text = problem("Real x; Real y;", "x^2 + y^2 <= 1 -> [{x' = -y, y' = x}]x <= 1")
    text2 = problem("Real x; Real v;", "x = 0 & v = 1 -> [{x := x + v;}*](x >= 0 & v >= 0)")

    def key(r):
        return (r.verdict, r.message, r.notes,
                [(o.obligation.id, o.obligation.rule, o.obligation.branch, o.status, o.used,
                  o.obligation.note) for o in r.obligations])
    for t in (text, text2):
        first = key(_one(t))
        assert first[0] == Verdict.PROVED
        assert first == key(_one(t))


@pytest.mark.slow
def test_cli_flags(capsys, tmp_path):
    path = str(ENCODINGS / "2-angular-motion.kyx")
    text = M2.replace("\n         @invariant(a2*Jr*w/c = d - pos)", "")
    f = tmp_path / "m2.kyx"
    f.write_text(text)
    assert cli.main(["check", str(f), "--no-synthesis", "--search", "0", "--bmc", "0"]) == 1
    capsys.readouterr()
    assert cli.main(["check", str(f), "--json", "--search", "0"]) == 0
    doc = json.loads(capsys.readouterr().out)
    [e] = doc["results"]
    assert e["verdict"] == "proved"
    assert any(o.get("synthesised", "").startswith("synthesised @invariant(")
               for o in e["obligations"] if o["taken"])
    assert cli.main(["check", path, "--ignore-annotations", "--search", "0"]) == 0
    out = capsys.readouterr().out
    assert "proved" in out
