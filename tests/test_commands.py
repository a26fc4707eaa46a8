"""The command layer and the run's state: parsers built without engines,
``check`` without Hypothesis or the plotting stack, options that travel in
one frozen object and leave nothing behind between runs."""

from __future__ import annotations

import dataclasses
import multiprocessing
import subprocess
import sys

import pytest

from conftest import ENCODINGS, ROOT, problem
from drillsmt import checker, cli, options
from drillsmt.backends.pool import SolverPool
from drillsmt.commands import NAMES

HEAVY = ("hypothesis", "matplotlib", "numpy", "scipy")


def _modules_after(code: str) -> set:
    p = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint(' '.join(sys.modules))"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return set(p.stdout.split())


def test_the_parsers_are_built_without_an_engine():
    mods = _modules_after("from drillsmt import cli\ncli.parser()")
    loaded = {m for m in mods if m.split(".")[0] in HEAVY + ("z3", "sympy", "cvc5")}
    assert not loaded, sorted(loaded)
    engines = {m for m in mods if m.startswith("drillsmt.")
               and not m.startswith(("drillsmt.commands", "drillsmt.cli"))}
    # progress: the --max-seconds argument and the (lazily imported) bar
    assert engines <= {"drillsmt.options", "drillsmt.results", "drillsmt.errors",
                       "drillsmt.progress"}, engines


def test_check_imports_neither_hypothesis_nor_the_plotting_stack():
    model = str(ENCODINGS / "1-basic-motion.kyx")
    mods = _modules_after(f"from drillsmt import cli\nimport contextlib, io\n"
                          f"with contextlib.redirect_stdout(io.StringIO()):\n"
                          f"    assert cli.main(['check', {model!r}]) == 0")
    assert not {m for m in mods if m.split(".")[0] in HEAVY}, \
        sorted(m for m in mods if m.split(".")[0] in HEAVY)


@pytest.mark.parametrize("name", NAMES)
def test_every_command_has_a_parser_and_a_run(name):
    mod = cli.command(name)
    assert callable(mod.add_parser) and callable(mod.run)
    assert "Exit codes" in mod.__doc__ and "must never" in mod.__doc__


def test_defaults_agree_with_the_engines():
    from drillsmt.backends import solvers
    from drillsmt.dynamics import fuzz
    assert solvers.NAMES == options.SOLVERS and solvers.CHOICES == options.SOLVER_CHOICES
    assert (fuzz.DEFAULT_EXAMPLES, fuzz.DEFAULT_LANES, fuzz.DEFAULT_DEPTH, fuzz.DEFAULT_SEED) == \
        (options.FUZZ_EXAMPLES, options.FUZZ_LANES, options.FUZZ_DEPTH, options.FUZZ_SEED)


def test_options_are_frozen_and_checked():
    o = options.Options(timeout=3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.timeout = 5
    assert o.but(timeout=None, search=0) == options.Options(timeout=3, search=0)
    for bad in ({"timeout": 0}, {"jobs": 0}, {"bmc_depth": -1}, {"solver": "z4"}):
        with pytest.raises(ValueError):
            options.Options(**bad)


# true, but the loop invariant does not follow from the assumptions: unproved
# without synthesis, so BMC runs on it unless the options say otherwise
UNPROVED = problem("Real x;", "x >= 0 -> [{x := x + 1;}*@invariant(x >= 1)] x >= 0")


def _bmc_ran(r) -> bool:
    return any(n.startswith("bmc:") for n in r.notes)


def test_two_checks_with_different_options_do_not_leak(tmp_path, capsys):
    f = tmp_path / "u.kyx"
    f.write_text(UNPROVED)
    # the command line with BMC off, a short timeout, two jobs ...
    assert cli.main(["check", str(f), "--bmc", "0", "--search", "0", "--timeout", "3",
                     "-j", "2", "--no-synthesis"]) == 1
    capsys.readouterr()
    # ... leaves the defaults as they were for the next check in this process
    [r] = checker.check_file(str(f), synthesis=False)
    assert r.verdict == checker.Verdict.UNPROVED and r.timeout == options.DEFAULT_TIMEOUT
    assert _bmc_ran(r), r.notes
    [r0] = checker.check_text(UNPROVED, str(f), options=options.Options(timeout=3, bmc_depth=0,
                                                                       synthesis=False))
    assert r0.timeout == 3 and not _bmc_ran(r0), r0.notes
    [r1] = checker.check_text(UNPROVED, str(f), synthesis=False)
    assert r1.timeout == options.DEFAULT_TIMEOUT and _bmc_ran(r1)
    # the plain arguments still override the options' fields
    [r2] = checker.check_text(UNPROVED, str(f), 4, bmc=False, options=options.Options(timeout=3, synthesis=False))
    assert r2.timeout == 4 and not _bmc_ran(r2)
    # synthesis proves it: the settings of the calls before are gone
    [r3] = checker.check_text(UNPROVED, str(f), synthesis=True)
    assert r3.verdict == checker.Verdict.PROVED, r3.message


def test_the_solver_pool_leaves_no_worker_behind():
    from drillsmt.backends import z3backend
    from drillsmt.frontend.parser import parse_formula
    q = z3backend.Session().query([parse_formula("x >= 1")], parse_formula("x^2 >= 1"))
    before = set(multiprocessing.active_children())
    with SolverPool(jobs=2) as pool:
        assert [r.status for r in pool.solve([q, q], 5)] == ["valid", "valid"]
        assert set(multiprocessing.active_children()) - before
    assert not set(multiprocessing.active_children()) - before
    with pytest.raises(RuntimeError):
        pool.solve([q], 5)


def test_each_entry_has_its_own_replay_budget():
    a, b = checker.ReplayBudget(1.0), checker.ReplayBudget(1.0)
    a.spend(2.0)
    assert a.spent_out and not b.spent_out
    assert not hasattr(checker, "_Budget") and not hasattr(checker, "_Pool")


def test_no_command_writes_a_global_of_another_module():
    import ast
    bad = []
    for path in (ROOT / "drillsmt").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            targets = node.targets if isinstance(node, ast.Assign) else \
                [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else []
            for t in targets:
                # module.NAME = ...: a module's global written from outside
                if isinstance(t, ast.Attribute) and isinstance(t.value, ast.Name) \
                        and t.attr.isupper() and t.value.id not in ("self", "cls"):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not bad, bad


def test_one_reset_empties_every_memo_table():
    from drillsmt import caches
    from drillsmt.backends import z3backend
    from drillsmt.dynamics import bmc, closedform, flows
    from drillsmt.logic import rules
    model = str(ENCODINGS / "1-basic-motion.kyx")
    [before] = checker.check_file(model, options=options.Options(bmc_depth=0, search=0))
    assert any(caches.sizes().values()), caches.sizes()
    # every module-level memo is one of the registered tables
    registered = {id(t) for t in caches._TABLES.values()}
    for mod, name in ((z3backend, "_ASTS"), (rules, "_PLAIN_OK"), (bmc, "_SOLVED"),
                      (flows, "_PARAMETRIC"), (closedform, "_CACHE")):
        assert id(getattr(mod, name)) in registered, (mod.__name__, name)
    caches.reset()
    assert not any(caches.sizes().values())
    [after] = checker.check_file(model, options=options.Options(bmc_depth=0, search=0))
    assert (after.verdict, after.message) == (before.verdict, before.message)
    assert [o.status for o in after.obligations] == [o.status for o in before.obligations]


def test_check_solves_in_two_workers_by_default_on_every_machine(monkeypatch):
    """The default does not follow the machine's processors: the workers'
    histories decide which countermodel Z3 finds, and the same command must
    give the same report everywhere."""
    from drillsmt.commands import check as check_cmd

    def jobs(argv, cpus=8):
        monkeypatch.setattr(check_cmd.os, "cpu_count", lambda: cpus)
        return check_cmd.jobs_of(cli.parser().parse_args(["check", "all", *argv]))

    assert jobs([], 1) == jobs([], 2) == jobs([], 64) == 2
    # the portfolio and the cross-check start workers of their own per solver
    assert jobs(["--solver", "portfolio"]) == 1 and jobs(["--cross-check"]) == 1
    # as given; 0: one per processor
    assert jobs(["-j", "1"]) == 1 and jobs(["-j", "3"], 1) == 3 and jobs(["-j", "0"], 5) == 5
