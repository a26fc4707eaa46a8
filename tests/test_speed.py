"""The speed work of issue 18 (item 6) must not change an answer: batched
parsing gives the very ASTs one-by-one parsing gives, leaves clashing
declarations alone, and its time never counts against a query's hard bound;
the fast C-level builders make the same formulas as z3.py's."""

from __future__ import annotations

import time

import z3

from conftest import ENCODINGS
from drillsmt import caches
from drillsmt.backends import smtlib, worker, z3backend
from drillsmt.checker import read_text
from drillsmt.frontend.elaborate import elaborate
from drillsmt.frontend.parser import parse_archive, parse_formula
from drillsmt.logic.obligations import flatten
from drillsmt.logic.rules import generate
from drillsmt.results import Query


def _queries(name="3-friction.kyx"):
    path = str(ENCODINGS / name)
    text = read_text(path)
    a = parse_archive(text, path)
    e = a.entries[0]
    model = elaborate(e, path, text, a.shared_definitions)
    session = z3backend.Session()
    out = []
    for ob in flatten(generate(model)):
        if ob.failure:
            continue
        q = session.query(ob.hypotheses, ob.goal)
        if isinstance(q, Query):
            out.append(q)
    return out


def _one_by_one(t):
    return z3.parse_smt2_string(f"{smtlib.declarations([t])}\n(assert {t.smt})")[0]


def test_prepare_gives_the_asts_of_one_by_one_parsing():
    qs = _queries()
    caches.reset()
    n = z3backend.prepare(qs)
    texts = {(t.smt, t.funs): t for q in qs for t in list(q.hypotheses) + [q.goal]}
    assert n == len(texts) > 20
    for key, t in texts.items():
        assert z3backend._ASTS[key].eq(_one_by_one(t)), t.smt
    # and the answers are those of a cold cache
    answers = [z3backend.solve(q, 10).status for q in qs]
    caches.reset()
    assert answers == [z3backend.solve(q, 10).status for q in qs]


def _text(smt, consts=(), funs=()):
    return smtlib.Text(smt, frozenset(consts), frozenset(funs), (), frozenset(), False,
                       bool(funs))


def test_prepare_leaves_clashing_declarations_to_one_by_one():
    # `f` a constant in one query and a unary function in another: parsed
    # together, one declaration would have to give way
    caches.reset()
    const = Query((_text("(> $f 1.0)", {"f"}),), _text("(> $f 0.0)", {"f"}))
    fun = Query((_text("(> ($f 1.0) 1.0)", (), {("f", 1, "Real")}),),
                _text("(> ($f 1.0) 2.0)", (), {("f", 1, "Real")}))
    plain = Query((_text("(> $x 1.0)", {"x"}),), _text("(> $x 0.0)", {"x"}))
    assert z3backend.prepare([const, fun, plain]) == 2      # plain's two texts only
    assert z3backend.solve(const, 5).status == "valid"
    assert z3backend.solve(fun, 5).status == "invalid"
    assert z3backend.solve(plain, 5).status == "valid"


def test_c_level_builders_make_z3py_formulas():
    x, y = z3.Reals("x y")
    a, b, c = x > 1, y < 2, x + y == 0
    assert z3backend._and([a, b, c]).eq(z3.And(a, b, c))
    assert z3backend._and([a]).eq(z3.And(a))
    assert z3backend._or([a, b]).eq(z3.Or(a, b))
    assert z3backend._not(c).eq(z3.Not(c))


def test_model_values_are_exact():
    r = z3backend.check_valid([parse_formula("x = -3/4"), parse_formula("y = 5")],
                              parse_formula("x + y > 10"))
    assert r.status == "invalid"
    vals = dict(r.model)
    assert vals["x"].exact == "-3/4" and vals["y"].exact == "5"
    assert vals["x"].rational == z3backend.Fraction(-3, 4)


def _q(h, g):
    return z3backend.Session().query([parse_formula(x) for x in h], parse_formula(g))


def test_batch_parse_time_is_not_a_querys_time(monkeypatch):
    """The worker parses a batch before its first item and says so: a slow
    parse does not make the first query overrun its bound."""
    real = z3backend.prepare

    def slow(qs):
        time.sleep(0.8)
        return real(qs)
    monkeypatch.setattr(z3backend, "prepare", slow)
    pool = worker.Pool(1)            # forked now: with the slow parse
    try:
        q = _q(["x >= 1"], "x^2 >= 1")
        out = pool.run([("solve", "z3", q, 0.3), ("solve", "z3", q, 0.3)])
    finally:
        pool.close()
    assert [r.status for r in out] == ["valid", "valid"] and pool.stops == 0


def test_a_stuck_batch_parse_loses_one_query_not_the_batch(monkeypatch):
    """A parse that never ends is bounded like the first query (which is
    lost, "timeout"); the rest goes to a fresh worker without the batch
    parse and is answered."""
    def stuck(qs):
        time.sleep(1000)
    monkeypatch.setattr(z3backend, "prepare", stuck)
    pool = worker.Pool(1)
    try:
        q = _q(["x >= 1"], "x^2 >= 1")
        t0 = time.perf_counter()
        out = pool.run([("solve", "z3", q, 0.3)] * 4)
        wall = time.perf_counter() - t0
    finally:
        pool.close()
    assert out[0].status == "unknown" and out[0].reason == "timeout"
    assert [r.status for r in out[1:]] == ["valid"] * 3
    assert pool.stops == 1 and wall < 0.3 + worker.GRACE + 2, wall


def test_a_confirmed_countermodel_refutes_without_bmc_or_synthesis(monkeypatch):
    """An invalid obligation whose model the exact re-check confirms decides
    the entry (``_decide`` returns on it first): bounded model checking and
    synthesis, which cannot change that, are not run; the verdict and the
    message are those of a run that does run them."""
    from conftest import problem
    from drillsmt import checker, options
    text = problem("Real x; Real y;",
                   "x >= 0 -> [y := *; ?y > 0; x := x - y;] x >= 0")
    before = checker.check_text(text, "t.kyx", options=options.Options(timeout=10, synthesis=True))[0]
    calls = []
    monkeypatch.setattr(checker, "_bounded", lambda *a: calls.append("bmc") or (None, ""))
    monkeypatch.setattr(checker, "_synthesise", lambda *a: calls.append("synthesis"))
    after = checker.check_text(text, "t.kyx", options=options.Options(timeout=10, synthesis=True))[0]
    assert after.verdict == before.verdict == checker.Verdict.REFUTED
    assert after.message == before.message and after.counterexample.genuine
    assert calls == []
    # an entry that is not refuted so still gets both (here: not proved,
    # and its model is no run, as the invariant is too weak)
    weak = problem("Real x;", "x >= 1 -> [{x := x + 1;}*@invariant(x >= 0)] x >= 1")
    checker.check_text(weak, "t.kyx", options=options.Options(timeout=10, synthesis=True))
    assert "bmc" in calls and "synthesis" in calls
