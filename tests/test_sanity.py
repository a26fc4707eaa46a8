"""Sanity of proved entries (drillsmt.sanity): deliberately vacuous models
are flagged with the right item named, the four models are not, an
undecided query is reported as unknown, and the diagnostics never touch a
verdict. Small Problems through check_text, so the whole file takes a few
seconds."""

from __future__ import annotations

import json

import pytest

from conftest import ENCODINGS, problem
from drillsmt import cli, report, sanity
from drillsmt.backends import z3backend
from drillsmt.checker import check_file, check_text

X = "Real x;"


def checked(formula: str, pvars: str = X):
    [r] = check_text(problem(pvars, formula), "<test>", 5.0)
    return r


def items(r, check=None, status=None):
    return [i for i in r.sanity.items
            if (check is None or i.check == check) and (status is None or i.status == status)]


def test_unsatisfiable_assumptions_are_flagged():
    r = checked("x > 0 & x < 0 -> [{x := x + 1;}*@invariant(x > 0)] x > 0")
    assert str(r.verdict) == "proved"           # vacuously: sanity says so, the verdict stays
    assert r.sanity.vacuous
    [a] = items(r, "assumptions")
    assert a.status == "vacuous" and a.what == "x > 0 & x < 0"
    # with the assumptions unsatisfiable the invariant is too: both are named
    assert [i.status for i in items(r, "invariant")] == ["vacuous"]


def test_tests_behind_a_vacuous_item_are_counted_unreached_not_flagged():
    r = checked("x > 0 & x < 0 -> [{ {?x > 5; x := x + 1; ++ x := 2;} }*@invariant(x > 0)] x > 0")
    assert [i.check for i in items(r, status="vacuous")] == ["assumptions", "invariant"]
    assert (r.sanity.tests, r.sanity.tests_ok, r.sanity.tests_unreached) == (1, 0, 1)
    assert "1 unreached" in report.sanity_summary(r.sanity)


def test_invariant_false_with_the_assumptions_is_flagged():
    # In a proved entry the invariant can only be false with the facts
    # before the loop if those already are (init carries it from them):
    # here the assumptions are fine and the test before the loop is not.
    r = checked("x > 0 & y > 0 -> [?y < 0; {x := x + 1;}*@invariant(x > 0 & y < 0)] x > 0",
                "Real x; Real y;")
    assert str(r.verdict) == "proved"
    [a] = items(r, "assumptions")
    assert a.status == "ok"
    [inv] = items(r, "invariant")
    assert inv.status == "vacuous" and inv.what == "x > 0 & y < 0" and inv.where == "loop"
    [t] = items(r, "test")
    assert t.status == "vacuous" and t.what == "?y < 0"


def test_a_branch_whose_test_never_passes_from_the_invariant_is_named():
    # without the impossible test, x := -1 would break the invariant
    r = checked("x >= 0 -> [{ {?x < 0; x := -1; ++ x := x + 1;} }*@invariant(x >= 0)] x >= 0")
    assert str(r.verdict) == "proved"
    assert r.sanity.vacuous
    [t] = items(r, "test")
    assert t.status == "vacuous" and t.what == "?x < 0"
    assert t.where.startswith("loop / step / choice 1")
    # the branch name is the one of the obligation table
    assert any(o.obligation.branch.startswith(t.where) for o in r.obligations)
    assert all(i.status == "ok" for i in r.sanity.items if i.check != "test")
    assert (r.sanity.tests, r.sanity.tests_ok) == (1, 0)


def test_a_test_passing_only_on_some_paths_is_not_flagged():
    # after u := 0 the test u > 0 fails, after u := 1 it passes: a case
    # split decided by an earlier choice, not an unreachable branch
    r = checked("x >= 0 -> [{ {u := 0; ++ u := 1;} {?u > 0; x := x + u; ++ ?u <= 0;} }*"
                "@invariant(x >= 0)] x >= 0", "Real x; Real u;")
    assert str(r.verdict) == "proved"
    assert not r.sanity.vacuous and r.sanity.tests_ok == r.sanity.tests == 2


def test_a_test_passing_at_a_single_point_is_passable():
    r = checked("x >= 0 -> [{ {?x = 0; x := 1; ++ x := x + 1;} }*@invariant(x >= 0)] x >= 0")
    assert not r.sanity.vacuous and r.sanity.tests_ok == 1


def test_an_ode_whose_domain_is_false_at_every_start_is_flagged():
    r = checked("x >= 0 -> [{ {x' = 1 & x < 0} }*@invariant(x >= 0)] x >= 0")
    assert str(r.verdict) == "proved"
    [o] = items(r, "ode")
    assert o.status == "vacuous" and "x' = 1" in o.what and "false at every start" in o.explanation


def test_an_ode_that_can_only_run_for_duration_zero_is_flagged():
    # starts at x = 0 with x' = -1 inside x >= 0: it leaves the domain at once
    r = checked("x >= 0 -> [{ x := 0; {x' = -1 & x >= 0} }*@invariant(x >= 0)] x >= 0")
    assert str(r.verdict) == "proved"
    [o] = items(r, "ode")
    assert o.status == "vacuous" and "duration 0" in o.explanation


def test_an_ode_on_the_boundary_moving_inwards_runs():
    # x = 0 on the boundary of x >= 0, but x' = 1 moves inside: shown by p'
    r = checked("x >= 0 -> [{ x := 0; {x' = 1 & x >= 0} }*@invariant(x >= 0)] x >= 0")
    [o] = items(r, "ode")
    assert o.status == "ok"


def test_an_equilibrium_start_runs():
    # y = x^2 holds along x' = x^2 only where x stays put: from x = 0 the
    # derivatives of y - x^2 all vanish, none identically; the start is an
    # equilibrium, so the constant solution runs for ever
    r = checked("y = 0 -> [x := 0; {x' = x^2 & y = x^2}] y = 0", "Real x; Real y;")
    assert str(r.verdict) == "proved", r.message
    [o] = items(r, "ode")
    assert o.status == "ok" and "equilibrium" in o.explanation


def test_an_ode_beyond_the_sufficient_check_is_not_shown_not_vacuous():
    # x^5 >= 0 from x = 0 with x' = 1: the first non-zero derivative is the
    # fifth, beyond the depth checked; the necessary condition holds, so
    # nothing justifies "cannot run" either
    assert sanity.DEPTH < 5
    r = checked("x >= 0 -> [{ x := 0; {x' = 1 & x^5 >= 0} }*@invariant(x >= 0)] x >= 0")
    [o] = items(r, "ode")
    assert o.status == "not shown" and not r.sanity.vacuous
    assert "no claim that it cannot run" in o.explanation


def test_a_derivative_vanishing_once_fixed_values_are_substituted():
    # x' = k*(x - 1) with k := 0 from x = 0 on the boundary of x >= 0: every
    # derivative k^n*(x-1) vanishes at the start, none identically, unless
    # the fixed k = 0 is substituted before differentiating
    r = checked("x >= 0 -> [k := 0; x := 0; {x' = k*(x - 1) & x >= 0}] x >= 0", "Real x; Real k;")
    assert str(r.verdict) == "proved", r.message
    [o] = items(r, "ode")
    assert o.status == "ok", o


def test_braking_along_the_boundary_runs():
    # vel^2/(2B) = d - pos is kept exactly while braking at -B: at the start
    # p = 0, p' = 0, and p'' = acc*(acc + B)/B is constant along the flow
    r = checked("B > 0 & vel > 0 & vel^2/(2*B) = d - pos -> "
                "[acc := -B; {pos' = vel, vel' = acc & vel^2/(2*B) >= d - pos & vel >= 0}] "
                "vel >= 0",
                "Real pos; Real vel; Real acc; Real B; Real d;")
    assert str(r.verdict) == "proved", r.message
    [o] = items(r, "ode")
    assert o.status == "ok", o


# model 6 is a diamond proved by a witness from its assumptions (not
# vacuous by construction; the box sanity checks do not apply)
@pytest.mark.parametrize("path", [p for p in sorted(ENCODINGS.glob("*.kyx"))
                                  if p.name != "6-reach-near-d.kyx"], ids=lambda p: p.name)
def test_the_four_models_pass_sanity(path):
    r = check_file(str(path))[0]     # model 5: its first entry is the model
    assert str(r.verdict) == "proved"
    assert not r.sanity.vacuous
    assert r.sanity.tests == r.sanity.tests_ok > 0
    assert {i.check for i in r.sanity.items} == {"assumptions", "invariant", "ode"}
    assert all(i.status == "ok" for i in r.sanity.items), r.sanity.items


def test_undecided_queries_are_unknown_not_vacuous_nor_fine(monkeypatch):
    def undecided(hyps, timeout, session=None):
        return "unknown"
    monkeypatch.setattr(sanity.z3backend, "satisfiable", undecided)
    # the checker asks in its solver processes: solve in this one, where
    # the patch applies
    from drillsmt.options import Options
    monkeypatch.setattr(sanity.z3backend, "satisfiable_query", lambda q, t: "unknown")
    [r] = check_text(problem(X, "x > 0 & x < 0 -> [{ {?x < 0; x := -1; ++ {x' = 1 & x < 0}} }*"
                                "@invariant(x > 0)] x > 0"), "<test>",
                     options=Options(timeout=5.0, hard=False))
    assert str(r.verdict) == "proved"
    assert not r.sanity.vacuous
    statuses = {i.check: i.status for i in r.sanity.items}
    assert statuses == {"assumptions": "unknown", "invariant": "unknown", "test": "unknown",
                        "ode": "unknown"}


def test_satisfiable_answers_three_ways():
    from drillsmt.frontend.parser import parse_formula
    f = lambda t: parse_formula(t)
    assert z3backend.satisfiable((f("x > 0"), f("x < 1")), 2.0) == "sat"
    assert z3backend.satisfiable((f("x > 0"), f("x^2 < 0")), 2.0) == "unsat"
    # a witness that needs 1/0 is no witness; nor one through a stand-in
    assert z3backend.satisfiable((f("y = 0"), f("1/y = 3")), 2.0) == "unknown"
    assert z3backend.satisfiable((f("x > 0"), f("exp(x) < 1")), 2.0) == "unknown"
    assert z3backend.satisfiable((f("exp(x) = 0"),), 2.0) == "unsat"   # exp's sign is a fact


def test_a_spent_budget_gives_unknown(monkeypatch):
    monkeypatch.setattr(sanity, "BUDGET", 0.0)
    r = checked("x > 0 & x < 0 -> [{x := x + 1;}*@invariant(x > 0)] x > 0")
    assert r.sanity.queries == 0 and not r.sanity.vacuous
    assert {i.status for i in r.sanity.items} == {"unknown"}


def test_sanity_is_computed_for_proved_entries_only():
    r = checked("x >= 0 -> [{x := x - 1;}*@invariant(x >= 0)] x >= 0")
    assert str(r.verdict) != "proved" and r.sanity is None
    assert report.entry_json(r)["sanity"] is None


def test_a_bug_in_sanity_never_changes_the_verdict(monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("boom")
    monkeypatch.setattr(sanity, "check", boom)
    r = checked("x > 0 & x < 0 -> [{x := x + 1;}*@invariant(x > 0)] x > 0")
    assert str(r.verdict) == "proved"
    assert not r.sanity.vacuous and r.sanity.items[0].status == "unknown"
    assert "internal error" in r.sanity.items[0].explanation


def test_flag_in_verdict_line_json_and_report(tmp_path, capsys):
    f = tmp_path / "vacuous.kyx"
    f.write_text(problem(X, "x >= 0 -> [{ {?x < 0; x := -1; ++ x := x + 1;} }*"
                            "@invariant(x >= 0)] x >= 0"))
    code = cli.main(["check", str(f), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0                             # still proved: sanity decides nothing
    sa = doc["results"][0]["sanity"]
    assert sa["vacuous"] is True and len(sa["flags"]) == 1 and "?x < 0" in sa["flags"][0]
    assert {i["check"]: i["status"] for i in sa["items"]}["test"] == "vacuous"
    cli.main(["check", str(f), "--report", str(tmp_path / "out"), "-v"])
    out = capsys.readouterr().out
    [line] = [ln for ln in out.splitlines() if "verdict:" in ln]
    assert "PROVED" in line and "VACUOUS" in line
    index = (tmp_path / "out" / "index.md").read_text()
    assert "VACUOUS" in index and "?x < 0" in index


def test_two_corpus_models_with_dead_parts(corpus_dir):
    # Checked by hand. STTT Example 9b: after xm := x2, xr := (xm + S)/2,
    # with a = (S - x2)/2 the test reads 5/4*a^2 - a*v/2 + v^2/4 < a^2, that
    # is (a - v)^2/4 < 0: the trajectory generator's branch never passes.
    rs = {r.entry: r for r in check_file(str(corpus_dir / "projects-benchmarks-basic.kyx"),
                                         timeout=2, search=0)}
    r = rs["Benchmarks/Basic/STTT Tutorial: Example 9b"]
    assert str(r.verdict) == "proved"
    [t] = items(r, status="vacuous")
    assert t.check == "test" and t.what.startswith("?5/4*(x2 - xr)^2")
    assert t.where == "loop / step / choice 1 (xm := x2)"
    # Ping pong (event-triggered): the ODE with domain x >= 5 starts, within
    # the invariant x <= 5 & (x = 5 -> v <= 0), at x = 5 with v <= 0 and
    # x'' = -g < 0: it leaves its domain at once, for every start.
    rs = {r.entry: r for r in check_file(str(corpus_dir / "release-basictutorial.kyx"),
                                         timeout=2, search=0)}
    r = rs["Beginner Safety Tutorial/08: Event-triggered Ping Pong Ball"]
    assert str(r.verdict) == "proved"
    [o] = items(r, status="vacuous")
    assert o.check == "ode" and o.what == "{x' = v, v' = -g & x >= 5}"
    assert "duration 0" in o.explanation
    assert [i.status for i in items(r, "ode")] == ["ok", "vacuous"]


def test_the_vacuous_mutant_of_model_4_is_flagged(tmp_path):
    # README (mutation): `t := -1` survives as "vacuously safe"; the domain
    # 0 <= t <= T is false at the start of every flow, and sanity says so
    text = (ENCODINGS / "4-time-triggered.kyx").read_text()
    assert text.count("t := 0;") == 1
    f = tmp_path / "m4.kyx"
    f.write_text(text.replace("t := 0;", "t := -1;"))
    [r] = check_file(str(f))
    assert str(r.verdict) == "proved" and r.sanity.vacuous
    [o] = items(r, status="vacuous")
    assert o.check == "ode" and "t' = 1" in o.what and "false at every start" in o.explanation


@pytest.mark.parametrize("name", ["1-basic-motion.kyx", "2-angular-motion.kyx",
                                  "3-friction.kyx"])
def test_batched_first_questions_give_the_items_and_counts_of_one_by_one(name, monkeypatch):
    """The first question of every ODE goes to the solver processes in one
    batch (``_Asker.prefetch``), and then the first questions the ODEs'
    answers leave open (assumptions, invariants, tests) in another: the
    items, counts and queries are those of asking one by one, with fewer
    round trips."""
    from dataclasses import replace
    from drillsmt.backends import worker
    calls = []
    real = worker.Pool.run

    def run(self, items, width=None):
        if items and items[0][0] == "satisfiable":
            calls.append(len(items))
        return real(self, items, width)
    monkeypatch.setattr(worker.Pool, "run", run)
    [batched] = check_file(str(ENCODINGS / name))
    trips = list(calls)
    calls.clear()
    monkeypatch.setattr(sanity._Asker, "prefetch", lambda self, questions, later=False: None)
    [alone] = check_file(str(ENCODINGS / name))
    assert replace(batched.sanity, seconds=0) == replace(alone.sanity, seconds=0)
    assert max(trips) >= 2 and len(trips) < len(calls), (trips, calls)
    # every question asked ahead is one that asking one by one asks
    assert sum(trips) == sum(calls) == alone.sanity.queries, (trips, calls)
