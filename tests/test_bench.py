"""bench: the timing tables and plot, and the corpus scoreboard against
what SOURCES.md says about each file."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import ENCODINGS, ROOT
from drillsmt import bench
from drillsmt.backends import solvers


def test_expectations_come_from_sources_md(corpus_dir):
    e = bench.expectations(str(corpus_dir))
    assert len(e) == 12
    assert {f for f, v in e.items() if v == "invalid"} == {
        "projects-benchmarks-counterexample.kyx", "release-bouncing-ball-cex.kyx"}


def test_second_corpus_is_all_valid_by_its_sources_md(corpus_more_dir):
    e = bench.expectations(str(corpus_more_dir))
    assert len(e) == 5 and set(e.values()) == {"valid"}


def test_second_corpus_has_no_contradiction_and_every_entry_parses(corpus_more_dir):
    b = bench.scoreboard(str(corpus_more_dir), 2.0)
    assert not b["contradictions"], b["contradictions"]
    rows = {r["file"]: r for r in b["rows"]}
    assert rows["projects-etcs-etcs.kyx"]["entries"] == 8
    assert all(r["parsed"] == r["entries"] and r["error"] == 0 for r in rows.values()), rows
    assert sum(r["proved"] for r in rows.values()) >= 7


def test_fast_corpus_subset_has_no_contradiction(corpus_dir):
    fast = ["projects-benchmarks-counterexample.kyx", "release-bouncing-ball-cex.kyx",
            "projects-benchmarks-essential.kyx", "release-basictutorial.kyx",
            "projects-lics-bouncing-ball.kyx", "projects-lfcps-tutorial-CoastingCar.kyx"]
    b = bench.scoreboard(str(corpus_dir), 2.0, only=fast)
    assert not b["contradictions"], b["contradictions"]
    rows = {r["file"]: r for r in b["rows"]}
    assert set(rows) == set(fast)
    cex = rows["projects-benchmarks-counterexample.kyx"]
    assert cex["proved"] == 0 and cex["refuted"] >= 7 and cex["entries"] == 23
    assert rows["projects-benchmarks-essential.kyx"]["proved"] >= 40
    assert sum(r["refuted"] for f, r in rows.items() if "cex" not in f
               and "counterexample" not in f) == 0


def test_a_contradiction_is_flagged(tmp_path):
    (tmp_path / "SOURCES.md").write_text("- `valid.kyx`: every entry is valid.\n"
                                         "- `bad.kyx`: NOT valid.\n")
    (tmp_path / "bad.kyx").write_text('ArchiveEntry "t"\nProgramVariables Real x; End.\n'
                                      'Problem x >= 0 -> [x := x + 1;]x >= 0 End.\nEnd.\n')
    (tmp_path / "valid.kyx").write_text('ArchiveEntry "u"\nProgramVariables Real x; End.\n'
                                        'Problem x >= 0 -> [x := x - 1;]x >= 0 End.\nEnd.\n')
    b = bench.scoreboard(str(tmp_path), 2.0)
    assert len(b["contradictions"]) == 2, b


def test_bench_writes_tables_plot_versions_and_seeds(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "drillsmt", "bench", "--models",
                        str(ENCODINGS / "1-basic-motion.kyx"), "-n", "2", "--no-floor",
                        "--out", str(tmp_path)], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    doc = json.loads((tmp_path / "bench.json").read_text())
    names = solvers.available()
    assert set(doc["solvers"]) == set(names)
    assert all(doc["solvers"][n]["version"] and doc["solvers"][n]["seed"] == 0 for n in names)
    # the 8 taken by check and the alternatives bench times too (whole-flow solves)
    assert len(doc["obligations"]) >= 8 and not doc["disagreements"]
    for row in doc["obligations"]:
        for n in names:
            # every solver valid, or unknown where it lacks the fragment
            # (yices has no quantifiers: the whole-flow solves)
            assert len(row["times"][n]["answers"]) == 2
            assert row["times"][n]["answer"] in ("valid", "unknown")
        assert row["times"]["z3"]["answer"] == "valid"
    assert sum(all(row["times"][n]["answer"] == "valid" for n in names)
               for row in doc["obligations"]) >= 8
    assert (tmp_path / "bench.png").stat().st_size > 1000
    md = (tmp_path / "bench.md").read_text()
    assert "1-basic-motion.kyx" in md and "fastest" in md


def test_bench_bad_input_exits_2(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "drillsmt", "bench", "--corpus",
                        str(tmp_path / "nope"), "--out", str(tmp_path)], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "not a directory" in p.stderr and "Traceback" not in p.stderr
