"""``check --expect`` (implied by ``all``): an entry is judged by the verdict
its Description states. The verdicts themselves never change; only the exit
code reads the statement, and a stated verdict that is not met fails."""

import pathlib
import subprocess
import sys

from drillsmt.commands.check import _judged, _stated
from drillsmt.results import Verdict

ROOT = pathlib.Path(__file__).resolve().parents[1]
FLAWED = ROOT / "encodings" / "flawed" / "2-torque-without-stopping-condition.kyx"


class R:
    def __init__(self, entry, verdict):
        self.entry, self.verdict = entry, verdict


def test_a_met_statement_counts_as_passing_and_only_that():
    stated = {"a": Verdict.REFUTED, "b": Verdict.UNPROVED}
    assert _judged(R("a", Verdict.REFUTED), stated) == Verdict.PROVED
    assert _judged(R("b", Verdict.UNPROVED), stated) == Verdict.PROVED
    # believed unsafe, but proved or merely unproved: news, a failure
    assert _judged(R("a", Verdict.PROVED), stated) == Verdict.UNPROVED
    assert _judged(R("a", Verdict.UNPROVED), stated) == Verdict.UNPROVED
    # undecided and errors stay what they are; unstated entries too
    assert _judged(R("a", Verdict.UNKNOWN), stated) == Verdict.UNKNOWN
    assert _judged(R("a", Verdict.ERROR), stated) == Verdict.ERROR
    assert _judged(R("c", Verdict.REFUTED), stated) == Verdict.REFUTED
    assert _judged(R("c", Verdict.PROVED), stated) == Verdict.PROVED


def test_statements_are_read_from_descriptions(tmp_path):
    assert list(_stated(str(FLAWED)).values()) == [Verdict.REFUTED]
    f = tmp_path / "x.kyx"
    f.write_text('ArchiveEntry "one"\nDescription "Expected: unproved.".\n'
                 'ProgramVariables Real x; End.\nProblem x>=0 -> [x:=x+1;]x>=0 End.\nEnd.\n'
                 'ArchiveEntry "two"\nProblem 1>0 End.\nEnd.\n')
    assert _stated(str(f)) == {"one": Verdict.UNPROVED}
    assert _stated(str(tmp_path / "missing.kyx")) == {}


def test_a_statement_written_with_escapes_is_read(tmp_path):
    # the file's text is screened before its second parse: the word spelled
    # with escapes (decoded by the parser) must still be found
    f = tmp_path / "x.kyx"
    f.write_text('ArchiveEntry "one"\nDescription "\\x45xpected: \\u0072efuted.".\n'
                 'ProgramVariables Real x; End.\nProblem x>=0 -> [x:=x+1;]x>=0 End.\nEnd.\n')
    assert _stated(str(f)) == {"one": Verdict.REFUTED}
    g = tmp_path / "y.kyx"
    g.write_text('ArchiveEntry "one"\nDescription "nothing stated".\n'
                 'Problem \\forall x (x>=0 -> x+1>0) End.\nEnd.\n')
    assert _stated(str(g)) == {}


def test_exit_code_with_and_without_expect():
    def run(*a):
        return subprocess.run([sys.executable, "-m", "drillsmt", "check", str(FLAWED),
                               "--no-synthesis", "--bmc", "0", *a], cwd=ROOT,
                              capture_output=True, text=True, timeout=300)
    plain, judged = run(), run("--expect")
    assert plain.returncode == 1, plain.stdout + plain.stderr
    assert judged.returncode == 0, judged.stdout + judged.stderr
    assert "REFUTED" in judged.stdout and "as its Description states" in judged.stdout


def test_junit_follows_expect(tmp_path):
    import xml.etree.ElementTree as ET
    for flag, failures in (("--expect", 0), (None, 1)):
        xml = tmp_path / f"j{failures}.xml"
        args = [sys.executable, "-m", "drillsmt", "check", str(FLAWED), "--no-synthesis",
                "--bmc", "0", "--junit", str(xml)] + ([flag] if flag else [])
        subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300)
        root = ET.parse(xml).getroot()
        assert int(root.get("failures")) == failures and int(root.get("errors")) == 0
        [case] = root.iter("testcase")
        if failures:
            assert case.find("failure").get("type") == "refuted"
        else:
            assert case.find("failure") is None
            assert "as its Description states" in case.find("system-out").text
