"""SMT-LIB export: standalone files that any solver reads, with the answers
of the back end."""

from __future__ import annotations

import subprocess
import sys

import z3

from conftest import ENCODINGS, ROOT
from drillsmt.checker import check_file


def test_exported_obligations_get_the_back_ends_answers(tmp_path):
    model = ENCODINGS / "2-angular-motion.kyx"
    p = subprocess.run([sys.executable, "-m", "drillsmt", "export", str(model),
                        "--smt2", str(tmp_path)], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    [folder] = list(tmp_path.iterdir())
    [r] = check_file(str(model))
    compared = 0
    for o in r.obligations:
        if o.reason.startswith("infeasible"):
            continue            # settled per branch, not by its own query
        f = folder / f"{o.obligation.id}.smt2"
        text = f.read_text()
        assert text.count("(check-sat)") == 1 and "(set-logic QF_NRA)" in text
        s = z3.Solver()
        s.from_string(text.replace("(check-sat)", ""))
        answer = s.check()
        assert (answer == z3.unsat) == (o.status == "valid"), o.obligation.id
        compared += 1
    assert compared >= 30


def test_export_of_a_bad_file_exits_2(tmp_path):
    bad = tmp_path / "bad.kyx"
    bad.write_text("ArchiveEntry")
    p = subprocess.run([sys.executable, "-m", "drillsmt", "export", str(bad), "--smt2",
                        str(tmp_path / "out")], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 2 and "expected" in p.stdout and "Traceback" not in p.stderr
