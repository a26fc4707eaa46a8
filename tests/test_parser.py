"""Front end: every construct of the .kyx archive syntax, error positions,
and the parse -> print -> parse round trip on the whole peer corpus."""

from __future__ import annotations

from fractions import Fraction

import pytest

from drillsmt.errors import DrillsmtError, KyxSemanticError, KyxSyntaxError
from drillsmt.frontend import ir, printer
from drillsmt.frontend.elaborate import elaborate
from drillsmt.frontend.parser import parse_archive, parse_formula, parse_program, parse_term


def V(n):
    return ir.Var(n)


def N(k):
    return ir.Number(Fraction(k))


# ------------------------------------------------------------------ terms
def test_term_precedence_and_associativity():
    assert parse_term("a - b - c") == ir.BinOp("-", ir.BinOp("-", V("a"), V("b")), V("c"))
    assert parse_term("a / b * c") == ir.BinOp("*", ir.BinOp("/", V("a"), V("b")), V("c"))
    assert parse_term("a ^ b ^ c") == ir.BinOp("^", V("a"), ir.BinOp("^", V("b"), V("c")))
    assert parse_term("a + b * c ^ 2") == ir.BinOp(
        "+", V("a"), ir.BinOp("*", V("b"), ir.BinOp("^", V("c"), N(2))))


def test_unary_minus_binds_like_subtraction():
    assert parse_term("-x*y") == ir.Neg(ir.BinOp("*", V("x"), V("y")))
    assert parse_term("-x^2") == ir.Neg(ir.BinOp("^", V("x"), N(2)))
    assert parse_term("-x + y") == ir.BinOp("+", ir.Neg(V("x")), V("y"))


def test_numbers_are_exact_decimals():
    assert parse_term("1.622") == ir.Number(Fraction(1622, 1000))
    assert parse_term("0.1") == ir.Number(Fraction(1, 10))


def test_functions_constants_old_and_primes():
    assert parse_term("f(x, 2)") == ir.FuncApp("f", (V("x"), N(2)))
    assert parse_term("b()") == ir.FuncApp("b", ())
    assert parse_term("old(x)") == ir.Old(V("x"))
    assert parse_term("x'") == ir.Differential(V("x"))


# --------------------------------------------------------------- formulas
def test_formula_precedence():
    f = parse_formula("a>0 & b>0 | c>0 -> d>0 <-> e>0")
    assert isinstance(f, ir.Equiv)
    assert isinstance(f.left, ir.Imply)
    assert isinstance(f.left.left, ir.Or)
    assert isinstance(f.left.left.left, ir.And)


def test_implication_is_right_associative():
    f = parse_formula("a>0 -> b>0 -> c>0")
    assert isinstance(f.right, ir.Imply)


def test_parenthesised_term_versus_formula():
    assert isinstance(parse_formula("(x+1)*2 >= y"), ir.Cmp)
    assert isinstance(parse_formula("(x >= 1 & y >= 2)"), ir.And)
    assert isinstance(parse_formula("((x)) >= ((y))"), ir.Cmp)


def test_quantifiers_modalities_bind_tightest():
    f = parse_formula("\\forall x x>=0 & [x:=1;]x>0")
    assert isinstance(f, ir.And)
    assert isinstance(f.left, ir.Forall) and isinstance(f.right, ir.Box)
    d = parse_formula("<x:=1;>x>0")
    assert isinstance(d, ir.Diamond)


def test_unicode_operators():
    assert parse_formula("x ≥ 0 ∧ y ≤ 1") == parse_formula("x >= 0 & y <= 1")
    assert parse_formula("∀x x≠0 → x>0") == parse_formula("\\forall x x!=0 -> x>0")


def test_deep_parentheses_parse_fast():
    # backtracking between term and formula must not be exponential
    depth = 60
    text = "(" * depth + "x" + ")" * depth + " >= 0"
    assert isinstance(parse_formula(text), ir.Cmp)


# --------------------------------------------------------------- programs
def test_sequence_binds_tighter_than_choice():
    p = parse_program("a := 1; ++ b := 2; c := 3;")
    assert isinstance(p, ir.Choice)
    assert isinstance(p.right, ir.Seq)


def test_choice_is_right_associative():
    p = parse_program("a := 1; ++ a := 2; ++ a := 3;")
    assert isinstance(p.right, ir.Choice)


def test_loop_ode_annotations_and_tests():
    p = parse_program("{ x := *; ?x > 0; {x' = -x, y' = 1 & x >= 0}@invariant(x >= 0, y >= old(y)) }*"
                      "@invariant(x >= 0)")
    assert isinstance(p, ir.Loop) and len(p.invariants) == 1
    ode = p.body.second.second
    assert isinstance(ode, ir.ODE)
    assert [x for x, _ in ode.eqs] == ["x", "y"]
    assert ode.domain == parse_formula("x >= 0")
    assert ode.invariants[1] == ir.Cmp(">=", V("y"), ir.Old(V("y")))


def test_if_else_sugar():
    p = parse_program("if (x > 0) { y := 1; } else { y := 2; }")
    want = parse_program("{?x > 0; y := 1;} ++ {?!(x > 0); y := 2;}")
    assert p == want
    q = parse_program("if (x > 0) { y := 1; }")
    assert q == parse_program("{?x > 0; y := 1;} ++ ?!(x > 0);")


def test_dual_is_parsed_for_naming():
    assert isinstance(parse_program("{x := 1;}^@"), ir.Dual)


# ---------------------------------------------------------------- archives
ARCHIVE = '''\ufeff/* leading BOM and a comment */
Definitions
  Real g;
End.

ArchiveEntry "first"
  Description "with metadata".
  Title "T".
  Definitions
    import kyx.math.abs;
    Real b;
    Real A();
    Real v0 = 2.5;
    Real sq(Real x) = x^2;
    Bool pos(Real x) <-> x > 0;
    Bool q(Real x);
    Real f(Real x);
    HP ctrl ::= { a := -b; ++ a := A(); };
  End.
  ProgramVariables
    Real x, v;
    Real a;
  End.
  Problem
    pos(b) & A() > 0 & v = v0 -> [ctrl; {x' = v, v' = a}]sq(v) >= 0
  End.
  Tactic "proof"
    implyR(1); loop("x>=0", 1); <( "Init": QE, "Step": auto ) /* End. inside a comment */
    ; print("End.")
  End.
  Citation "after the tactic".
End.

Theorem lab : "second"
  ProgramVariables Real y; End.
  Problem y = 1 -> [y := y + 1;]y = 2 End.
End.

Lemma "third" Problem true End. End.
Exercise "fourth" Problem true End. End.
'''


def test_archive_entries_and_blocks():
    a = parse_archive(ARCHIVE, "a.kyx")
    assert [e.kind for e in a.entries] == ["ArchiveEntry", "Theorem", "Lemma", "Exercise"]
    e = a.entries[0]
    assert e.description == "with metadata"
    assert ("Citation", "after the tactic") in e.metadata
    assert e.tactics[0].name == "proof" and 'print("End.")' in e.tactics[0].text
    assert a.entries[1].label == "lab"
    assert len(a.shared_definitions) == 1
    kinds = [type(d).__name__ for d in e.definitions]
    assert kinds.count("FuncDecl") == 5 and kinds.count("PredDecl") == 2
    assert "ProgramDecl" in kinds and "Import" in kinds


def test_elaboration_expands_definitions():
    a = parse_archive(ARCHIVE, "a.kyx")
    m = elaborate(a.entries[0], "a.kyx", ARCHIVE, a.shared_definitions)
    text = printer.formula(m.problem)
    assert "sq(" not in text and "ctrl" not in text and "pos(" not in text
    assert "v^2 >= 0" in text and "v = 2.5" in text
    assert "A > 0" in text          # A() and A are the same constant
    assert m.constants == frozenset({"b", "A"})
    assert m.state_vars == frozenset({"x", "v", "a"})


def test_printer_round_trip_on_this_archive():
    a = parse_archive(ARCHIVE, "a.kyx")
    b = parse_archive(printer.archive(a), "printed.kyx")
    assert a.entries == b.entries


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize("text,line,col,expected", [
    ('ArchiveEntry "e"\nProgramVariables Real x; End.\nProblem x >= 0 -> [x := x + ;]x>=0 End.\nEnd.',
     3, 29, "a term"),
    ('ArchiveEntry "e"\nProblem\n  x > 0 ->\nEnd.\nEnd.', 4, 1, "a formula"),
    ('ArchiveEntry "e"\nProblem true End.\n', 3, 1, "'Tactic' or 'End.'"),
    ('ArchiveEntry "e"\nProblem [{x := 1;]true End.\nEnd.', 2, 18, "'}'"),
    ('ArchiveEntry e\nProblem true End. End.', 1, 14, "a quoted entry name"),
    ('ArchiveEntry "e" /* open comment', 1, 18, "'*/'"),
    ('', 1, 1, "'ArchiveEntry'"),
])
def test_syntax_error_positions(text, line, col, expected):
    with pytest.raises(KyxSyntaxError) as ei:
        parse_archive(text, "bad.kyx")
    e = ei.value
    assert (e.file, e.line, e.col) == ("bad.kyx", line, col)
    assert expected in e.expected
    msg = str(e)
    assert msg.startswith(f"bad.kyx:{line}:{col}: expected ")
    assert ", found " in msg.splitlines()[0]
    if text:
        assert msg.splitlines()[-1].strip() == "^"


@pytest.mark.parametrize("body,found", [
    ("ProgramVariables Real x; End. Problem y > 0 End.", "'y'"),
    ("Definitions Real b; End. ProgramVariables Real x; End. Problem [b := 1;]x>0 End.",
     "constant"),
    ("Definitions Real x; End. ProgramVariables Real x; End. Problem x>0 End.", "twice"),
    ("Definitions Real f(Real y) = y; End. ProgramVariables Real x; End. Problem f(x, x)>0 End.",
     "2"),
    # x' in an ODE domain is read with KeYmaera X's meaning (tests/test_modal.py)
    ("ProgramVariables Real x; End. Problem [y := 1;]x>0 End.", "'y'"),
])
def test_semantic_errors_point_at_the_place(body, found):
    text = f'ArchiveEntry "e"\n{body}\nEnd.\n'
    a = parse_archive(text, "s.kyx")
    with pytest.raises(KyxSemanticError) as ei:
        elaborate(a.entries[0], "s.kyx", text)
    assert ei.value.line == 2 and ei.value.col > 1
    assert found in ei.value.found


# ------------------------------------------------------------------ corpus
def _corpus_files(corpus_dir):
    return sorted(corpus_dir.glob("*.kyx"))


def test_every_corpus_entry_parses_and_round_trips(corpus_dir):
    files = _corpus_files(corpus_dir)
    assert len(files) >= 12
    entries = 0
    for f in files:
        text = f.read_text(encoding="utf-8")
        a = parse_archive(text, str(f))
        b = parse_archive(printer.archive(a), "printed")
        assert a.entries == b.entries, f
        assert a.shared_definitions == b.shared_definitions
        entries += len(a.entries)
    # 314 entries in the corpus snapshot described by SOURCES.md
    assert entries == 314


def test_every_entry_of_the_second_corpus_parses_and_round_trips(corpus_more_dir):
    # SharedDefinitions and the 4.x syntax: every entry reads, and the
    # printer's current syntax reads back to the same IR
    files = _corpus_files(corpus_more_dir)
    assert len(files) >= 5
    counts = {}
    for f in files:
        text = f.read_text(encoding="utf-8")
        a = parse_archive(text, str(f))
        b = parse_archive(printer.archive(a), "printed", strict=True)
        assert a.entries == b.entries and a.shared_definitions == b.shared_definitions, f
        counts[f.name] = len(a.entries)
    assert counts["projects-etcs-etcs.kyx"] == 8
    assert sum(counts.values()) == 12
    etcs = parse_archive((corpus_more_dir / "projects-etcs-etcs.kyx").read_text(), "etcs.kyx")
    names = {d.name for d in etcs.shared_definitions}
    assert {"ep", "b", "A", "stopDist", "initial", "spd", "atp", "drive", "rbc"} <= names
    bare = parse_archive((corpus_more_dir / "release-sttt-example1a.kyx").read_text(),
                         "release-sttt-example1a.kyx")
    assert [e.name for e in bare.entries] == ["release-sttt-example1a"]


def test_second_corpus_elaborates_without_errors(corpus_more_dir):
    for f in _corpus_files(corpus_more_dir):
        text = f.read_text(encoding="utf-8")
        a = parse_archive(text, str(f))
        for e in a.entries:
            elaborate(e, str(f), text, a.shared_definitions)


def test_corpus_elaboration_failures_are_the_known_ones(corpus_dir):
    bad = []
    for f in _corpus_files(corpus_dir):
        text = f.read_text(encoding="utf-8")
        a = parse_archive(text, str(f))
        for e in a.entries:
            try:
                elaborate(e, str(f), text, a.shared_definitions)
            except DrillsmtError as ex:
                bad.append((f.name, e.name, ex.found))
    # None: the two entries of counterexample.kyx with primes in an ODE
    # domain are read now (x' has KeYmaera X's meaning, logic/modal.py)
    assert sorted(n for _, n, _ in bad) == []


# ------------------------------------------------- known gaps, now closed
def _err(text):
    with pytest.raises(KyxSyntaxError) as ei:
        a = parse_archive(text, "g.kyx")
        for e in a.entries:
            elaborate(e, "g.kyx", text, a.shared_definitions)
    return ei.value


def _entry(problem, defs=""):
    d = f"Definitions {defs} End.\n" if defs else ""
    return f'ArchiveEntry "g"\n{d}ProgramVariables Real x; End.\nProblem {problem} End.\nEnd.\n'


def test_reverse_arrow_before_a_number_gets_a_hint():
    # KeYmaera X lexes x<-1 as x <- 1 (reverse implication); so does drillsmt,
    # and the failure says so
    e = _err(_entry("x<-1 -> x < 0"))
    assert (e.line, e.col) == (3, 14)
    assert "'<-' at 3:10 is the reverse implication" in e.hint and "'< -1'" in e.hint
    assert str(e).splitlines()[-1].strip().startswith("hint: ")
    # the spaced form is the comparison, and is read as such
    from conftest import verdict_of
    assert verdict_of(_entry("x < -1 -> x < 0")) == "proved"
    # a genuine reverse implication gets no hint
    assert parse_archive(_entry("x < 0 <- x < -1"), "g.kyx")


def test_number_followed_by_letters():
    e = _err(_entry("x >= 1e5 -> x >= 0"))
    assert (e.line, e.col) == (3, 15) and "no exponent notation" in e.hint
    e = _err(_entry("2x > 0"))
    assert (e.line, e.col) == (3, 10) and "write 2*x" in e.hint


def test_bool_parameters_are_named_as_unsupported():
    e = _err(_entry("p(true)", "Bool p(Bool b) <-> b;"))
    assert (e.line, e.col) == (4, 11) and "Bool-typed parameter 'b'" in e.hint


def test_real_symbol_used_as_a_formula():
    e = _err(_entry("x -> x > 0"))
    assert "a real-valued symbol" in e.found and (e.line, e.col) == (3, 9)


def test_right_nested_powers():
    from conftest import verdict_of
    t = parse_archive(_entry("x = 2^3^2"), "g.kyx").entries[0].problem.right
    assert isinstance(t, ir.BinOp) and t.op == "^" and isinstance(t.right, ir.BinOp)
    # 2^(3^2) = 512, not (2^3)^2 = 64: the exponent is folded exactly
    assert verdict_of(_entry("true -> 2^3^2 = 512")) == "proved"
    assert verdict_of(_entry("true -> 2^3^2 != 64")) == "proved"
    assert verdict_of(_entry("true -> 2^3^2 = 64")) == "refuted"
    assert verdict_of(_entry("x = 2 -> x^(1+1) = 4")) == "proved"
    # a root, not a power (tests/test_powers.py): 2^(1/2) is not 4
    assert verdict_of(_entry("x = 2 -> x^(1/2) = 4")) in {"unproved", "refuted"}
