"""The command line as a user meets it: exit codes, JSON, error messages."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import ROOT


def run(*args, cwd=ROOT):
    p = subprocess.run([sys.executable, "-m", "drillsmt", *args], cwd=cwd,
                       capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def test_check_all_proves_the_models_and_meets_stated_verdicts():
    # model 5's third entry (a converse, false by design) states "Expected:
    # refuted." and is refuted: `all` judges it by that (exit 0)
    code, out, err = run("check", "all", "-v")
    assert code == 0, out + err
    assert out.count("verdict: PROVED") >= 6 and out.count("verdict: REFUTED") == 1
    assert "1 refuted" in out
    for col in ("id", "rule", "branch", "status", "seconds"):
        assert col in out


def test_json_document_shape():
    code, out, _ = run("check", "all", "--json")
    assert code == 0                  # model 5's converse is refuted, as its Description states
    doc = json.loads(out)
    from drillsmt.frontend.parser import count_entries
    assert len(doc["results"]) == sum(count_entries(f.read_text())[1]
                                      for f in (ROOT / "encodings").glob("*.kyx"))
    for r in doc["results"]:
        assert set(r) >= {"file", "entry", "verdict", "seconds", "message", "obligations",
                          "counterexample"}
        if "converse" in r["entry"]:
            assert r["verdict"] == "refuted" and r["counterexample"] is not None
            continue
        assert r["verdict"] == "proved" and r["counterexample"] is None
        for o in r["obligations"]:
            assert set(o) >= {"id", "rule", "status", "seconds"}


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_refuted_exit_code_and_exact_counterexample(tmp_path):
    f = write(tmp_path, "r.kyx", 'ArchiveEntry "r"\nProgramVariables Real x; End.\n'
              'Problem x >= 0 -> [x := x - 1/3;]x >= 0 End.\nEnd.\n')
    code, out, _ = run("check", f, "--json")
    assert code == 1
    [r] = json.loads(out)["results"]
    assert r["verdict"] == "refuted"
    state = r["counterexample"]["state"]
    from fractions import Fraction
    x = Fraction(state["x"])
    assert 0 <= x < Fraction(1, 3)


def test_unproved_exit_code(tmp_path):
    # safe (x only grows) but the invariant does not follow from x >= 1: unproved.
    # (x := x - 1 was used here before; that model is unsafe after two
    # iterations, and bounded model checking now refutes it). Synthesis
    # proves it (x >= 1 is an invariant): without it, the annotation decides
    f = write(tmp_path, "u.kyx", 'ArchiveEntry "u"\nProgramVariables Real x; End.\n'
              'Problem x >= 1 -> [{x := x + 1;}*@invariant(x >= 2)]x >= 0 End.\nEnd.\n')
    code, out, _ = run("check", f, "--no-synthesis")
    assert code == 1 and "UNPROVED" in out


def test_unsupported_exit_code(tmp_path):
    f = write(tmp_path, "d.kyx", 'ArchiveEntry "d"\nProgramVariables Real x; End.\n'
              'Problem x = 0 -> [{x := x + 1;}*]<{x := x + 1;}*>x >= 3 End.\nEnd.\n')
    code, out, _ = run("check", f)
    assert code == 3 and "UNSUPPORTED" in out and "diamond" in out


def test_parse_error_message_and_exit_code(tmp_path):
    f = write(tmp_path, "bad.kyx", 'ArchiveEntry "b"\nProgramVariables Real x; End.\n'
              'Problem x >= 0 -> [x := ;]x >= 0 End.\nEnd.\n')
    code, out, err = run("check", f)
    assert code == 2
    assert f"{f}:3:25: expected a term, found ';'" in out
    assert "Traceback" not in out + err


@pytest.mark.parametrize("make", [
    lambda t: str(t / "missing.kyx"),
    lambda t: str(t),
    lambda t: write(t, "empty.kyx", ""),
])
def test_unreadable_inputs_fail_cleanly(tmp_path, make):
    code, out, err = run("check", make(tmp_path))
    assert code == 2
    assert "Traceback" not in out + err and "ERROR" in out


def test_non_utf8_input(tmp_path):
    p = tmp_path / "latin1.kyx"
    p.write_bytes(b'ArchiveEntry "caf\xe9"\nProblem true End.\nEnd.\n')
    code, out, err = run("check", str(p))
    assert code == 2 and ":1:18: expected UTF-8 text" in out
    assert "Traceback" not in out + err


def test_other_files_are_still_checked_after_a_bad_one(tmp_path):
    bad = write(tmp_path, "bad.kyx", "ArchiveEntry")
    code, out, _ = run("check", bad, str(ROOT / "encodings" / "1-basic-motion.kyx"))
    assert code == 2
    assert "\nPROVED " in out


def test_usage_errors_exit_2():
    assert run()[0] == 2
    assert run("check")[0] == 2
    assert run("check", "all", "--timeout", "0")[0] == 2
    assert run("frobnicate")[0] == 2


def test_a_closed_pipe_after_the_entries_is_quiet():
    # the summary line is printed after the entries: a reader that is gone
    # by then must not see a traceback (racy without the fix: three tries)
    for _ in range(3):
        p = subprocess.run(f"{sys.executable} -m drillsmt check encodings/1-basic-motion.kyx "
                           "-q | true", shell=True, cwd=ROOT,
                           capture_output=True, text=True, timeout=300)
        assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr, p.stderr


TWO = ('ArchiveEntry "safe one"\nProgramVariables Real x; End.\n'
       'Problem x >= 0 -> [x := x + 1;]x >= 0 End.\nEnd.\n'
       'ArchiveEntry "unsafe one"\nProgramVariables Real x; End.\n'
       'Problem x >= 0 -> [x := x - 1;]x >= 0 End.\nEnd.\n')


def test_entry_selects_entries_by_name_or_pattern(tmp_path):
    f = write(tmp_path, "two.kyx", TWO)
    code, out, _ = run("check", f, "--entry", "safe one", "--json")
    assert code == 0           # the unsafe entry is not checked
    assert [r["entry"] for r in json.loads(out)["results"]] == ["safe one"]
    code, out, _ = run("check", f, "--entry", "*one", "--json")
    assert code == 1
    assert [r["verdict"] for r in json.loads(out)["results"]] == ["proved", "refuted"]
    code, out, _ = run("check", f, "--entry", "unsafe ?ne", "-q")
    assert code == 1 and out.startswith("total: 1 entry: 1 refuted")


def test_entry_that_names_nothing_is_an_error_listing_the_names(tmp_path):
    f = write(tmp_path, "two.kyx", TWO)
    code, out, err = run("check", f, "--entry", "safe")     # exact, not a prefix
    assert code == 2 and out == ""
    assert "--entry 'safe'" in err and "'safe one'" in err and "'unsafe one'" in err
    assert "Traceback" not in err
