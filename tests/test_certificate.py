"""Proof certificates (``check --certificate FILE``) and the proof record in
the JSON: every proved verdict can be re-checked by a solver without
drillsmt, and a weakened obligation does not pass that re-check.

The re-check here splits the script into its (reset) blocks itself and
gives each to Z3's SMT-LIB parser (``Solver.from_string``): it shares no
code with drillsmt's back end."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import z3

from conftest import ENCODINGS, ROOT

SMALL = '''ArchiveEntry "inc"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x + 1;]x >= 1 End.
End.
ArchiveEntry "quantified and uninterpreted"
Definitions Real f(Real y); Real c; End.
ProgramVariables Real x; End.
Problem (\\forall y f(y) > 0) & c > 0 -> [{x := f(x); ++ x := c;}]x > 0 End.
End.
ArchiveEntry "division"
ProgramVariables Real x; Real y; End.
Problem x > 0 -> [y := 1/x;]y*x = 1 End.
End.
ArchiveEntry "infeasible branch, a goal dividing by y"
ProgramVariables Real x; Real y; Real z; End.
Problem x > 0 & z = 0 -> [?1/x < 0; {z' = 1}@invariant(z >= 0)]z/y >= 0 End.
End.
ArchiveEntry "not proved"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x - 1;]x >= 0 End.
End.
'''


def run(*args):
    p = subprocess.run([sys.executable, "-m", "drillsmt", *args], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


def blocks(text: str):
    """(comment lines, body) per (reset) block of a certificate."""
    out, comments = [], []
    for m in re.finditer(r"((?:^;[^\n]*\n)*)\(reset\)\n(.*?\(check-sat\))", text, re.S | re.M):
        comments = [ln for ln in m.group(1).splitlines() if ln.startswith("; obligation")
                    or ln.startswith("; solved")]
        out.append((comments, m.group(2)))
    return out


def recheck(body: str):
    assert body.rstrip().endswith("(set-info :status unsat)\n(check-sat)".rstrip())
    s = z3.Solver()
    s.from_string(body.replace("(check-sat)", ""))
    return s.check()


def test_certificate_rechecks_every_proof_and_json_records_it(tmp_path):
    src = tmp_path / "small.kyx"
    src.write_text(SMALL)
    cert = tmp_path / "proof.smt2"
    code, out, err = run("check", str(src), str(ENCODINGS / "1-basic-motion.kyx"),
                         "--json", "--timeout", "7", "--certificate", str(cert))
    assert code == 1, out + err                  # "not proved" is refuted
    doc = json.loads(out)
    proved = [r for r in doc["results"] if r["verdict"] == "proved"]
    assert len(proved) == 5
    used = []
    for r in proved:
        assert r["timeout"] == 7 and r["seed"] == 0
        for o in r["obligations"]:
            if o["taken"]:
                assert o["status"] == "valid"
                assert re.fullmatch(r"z3 \d+\.\d+\.\d+.*", o["solver"]), o
                used.append((r["entry"], o["id"], o["rule"], o["branch"]))
    text = cert.read_text()
    assert text.startswith("; drillsmt") and "(set-logic ALL)" in text   # a quantifier
    assert "(set-logic QF_NRA)" in text          # and per block: the plain ones
    bs = blocks(text)
    assert len(bs) == len(used) == text.count("(check-sat)")
    for (entry, oid, rule, branch), (comments, body) in zip(used, bs):
        assert comments[0] == f'; obligation {oid} of "{entry}" ' \
                              f'({comments[0].split("(", 1)[1].split(")")[0]}): ' \
                              f'rule {rule}, branch {" ".join(branch.split())}'
        assert comments[1].startswith("; solved by z3 ")
        assert recheck(body) == z3.unsat, (entry, oid)
    assert '"not proved"' in text and "refuted, nothing to certify" in text
    # an obligation proved by an infeasible branch is certified by that
    # branch's path condition: the whole obligation is not unsat (z/y with
    # y = 0), and the certificate must not claim it is
    inf = [(c, b) for c, b in bs if '"infeasible branch, a goal dividing by y"' in c[0]]
    assert len(inf) == 3 and all("an infeasible branch" in c[1] for c, _ in inf)
    assert all("$y" not in b for _, b in inf)
    # the division's side condition is part of its query
    div = [b for c, b in bs if '"division"' in c[0]]
    assert div and "(= $x 0.0)" in div[0]


def test_a_weakened_obligation_fails_the_recheck(tmp_path):
    src = tmp_path / "inc.kyx"
    src.write_text(SMALL.split("ArchiveEntry", 2)[1].join(["ArchiveEntry", ""]))
    cert = tmp_path / "proof.smt2"
    code, out, err = run("check", str(src), "--certificate", str(cert))
    assert code == 0, out + err
    [(_, body)] = blocks(cert.read_text())
    assert recheck(body) == z3.unsat
    # drop the hypothesis x >= 0: the obligation becomes x + 1 >= 1, invalid
    hyp = "(assert (>= $x 0.0))"
    assert hyp in body
    assert recheck(body.replace(hyp, "")) == z3.sat
    # or tamper with the goal so that it claims more (x + 1 >= 2): caught
    goal = "(>= (+ $x 1.0) 1.0)"
    assert goal in body
    assert recheck(body.replace(goal, "(>= (+ $x 1.0) 2.0)")) == z3.sat


def test_unwritable_certificate_exits_2_before_solving(tmp_path):
    for target in (tmp_path, tmp_path / "no-such-dir" / "c.smt2"):
        code, out, err = run("check", str(ENCODINGS / "1-basic-motion.kyx"),
                             "--certificate", str(target))
        assert code == 2 and "Traceback" not in out + err
        assert "drillsmt: error:" in err and "PROVED" not in out
    assert list(tmp_path.iterdir()) == []        # nothing half-written


def test_text_and_report_index_record_how_it_was_proved(tmp_path, capsys):
    from drillsmt import cli
    src = tmp_path / "inc.kyx"
    src.write_text(SMALL)
    code = cli.main(["check", str(src), "--timeout", "4", "--search", "0", "-v",
                     "--report", str(tmp_path / "rep")])
    out = capsys.readouterr().out
    assert code == 1
    version = z3.get_version_string()
    assert out.count(f"proved: 1 obligations by z3 {version}, seed 0, timeout 4 s per "
                     f"obligation") == 2          # "inc" and "division"
    index = (tmp_path / "rep" / "index.md").read_text()
    assert f"by z3 {version}, seed 0, timeout 4 s" in index
