"""What ``check`` prints and writes for people and CI: one line per entry by
default, the tables with -v, the summary alone with -q, JUnit XML with
--junit, and the --max-seconds budget (what it leaves undecided is unknown,
never proved)."""

from __future__ import annotations

import json
import time
import xml.etree.ElementTree as ET
from fractions import Fraction

import pytest

from conftest import ENCODINGS
from drillsmt import checker, cli, options as opts
from drillsmt.verdict import Verdict

REFUTED = ('ArchiveEntry "r"\nProgramVariables Real x; End.\n'
           'Problem x >= 0 -> [x := x - 1/3;]x >= 0 End.\nEnd.\n')
PROVED = ('ArchiveEntry "p"\nProgramVariables Real x; End.\n'
          'Problem x >= 0 -> [x := x + 1;]x >= 0 End.\nEnd.\n')
UNSUPPORTED = ('ArchiveEntry "d"\nProgramVariables Real x; End.\n'
               'Problem [?([x := 1;]x = 1); x := 2;]x = 2 End.\nEnd.\n')   # a modality in a test


def check(capsys, *args):
    code = cli.main(["check", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    out = {}
    for name, text in (("p.kyx", PROVED), ("r.kyx", REFUTED), ("d.kyx", UNSUPPORTED),
                       ("bad.kyx", "ArchiveEntry")):
        (d / name).write_text(text)
        out[name] = d / name
    return out


# ------------------------------------------------------------ the lines
def test_default_is_one_line_per_entry_and_a_summary(capsys):
    from drillsmt.frontend.parser import parse_archive
    code, out, _ = check(capsys, "all", "--search", "0")
    lines = out.splitlines()
    entries = [(f.name, e.name) for f in sorted(ENCODINGS.glob("*.kyx"))
               for e in parse_archive(f.read_text(), str(f)).entries]
    assert code == 0 and len(lines) == len(entries) + 1, out
    for line, (f, e) in zip(lines, entries):
        # every entry proved, or given the verdict its Description states
        assert line.startswith("PROVED ") or line.endswith("as its Description states]"), line
        assert f in line and e in line and " obligations " in line and " s " in line
    assert lines[-1].startswith(f"total: {len(entries)} entries: ")


def test_quiet_prints_the_summary_only_and_verbose_the_tables(capsys):
    code, out, _ = check(capsys, ENCODINGS / "1-basic-motion.kyx", "-q")
    assert code == 0 and out.splitlines() == [out.strip()] and out.startswith("total: 1 entry:")
    code, out, _ = check(capsys, ENCODINGS / "1-basic-motion.kyx", "-v")
    assert code == 0 and "verdict: PROVED" in out and "loop init" in out and "sanity:" in out
    with pytest.raises(SystemExit) as e:
        check(capsys, "all", "-q", "-v")
    assert e.value.code == 2


def test_a_failure_line_names_the_obligation_and_where_to_look(capsys, files, tmp_path):
    code, out, _ = check(capsys, files["r.kyx"], files["p.kyx"])
    assert code == 1
    [line] = [ln for ln in out.splitlines() if ln.startswith("REFUTED")]
    assert "r.kyx: r" in line and "counterexample: -v" in line
    assert "a real run violates `x >= 0`" in line or "O" in line.split(" -- ")[1]
    code, out, _ = check(capsys, files["r.kyx"], "--report", tmp_path / "rep")
    [line] = [ln for ln in out.splitlines() if ln.startswith("REFUTED")]
    page = line.rsplit("report: ", 1)[1]
    assert (tmp_path / "rep").joinpath(page.rsplit("/", 1)[1]).is_file(), line


def test_json_carries_no_line_and_no_progress(capsys, files):
    code, out, err = check(capsys, files["p.kyx"], "--json")
    assert code == 0 and json.loads(out)["results"][0]["verdict"] == "proved"
    assert err == ""


def test_errors_keep_their_full_message(capsys, files):
    code, out, _ = check(capsys, files["bad.kyx"])
    assert code == 2 and out.startswith("ERROR ")
    assert f"{files['bad.kyx']}:1:" in out


# ------------------------------------------------------------- JUnit XML
# The structure CI readers expect (the Ant/Jenkins JUnit schema, which
# GitLab and the GitHub reporters read): element -> allowed attributes,
# required attributes, allowed children.
SCHEMA = {
    "testsuites": ({"name", "tests", "failures", "errors", "skipped", "time"},
                   {"tests", "failures", "errors"}, {"testsuite"}),
    "testsuite": ({"name", "id", "tests", "failures", "errors", "skipped", "time", "timestamp",
                   "hostname"}, {"name", "tests", "failures", "errors", "time"}, {"testcase"}),
    "testcase": ({"classname", "name", "time"}, {"classname", "name", "time"},
                 {"failure", "error", "skipped"}),
    "failure": ({"message", "type"}, {"message", "type"}, set()),
    "error": ({"message", "type"}, {"message", "type"}, set()),
}


def conforms(el):
    allowed, required, children = SCHEMA[el.tag]
    assert set(el.attrib) <= allowed, (el.tag, el.attrib)
    assert required <= set(el.attrib), (el.tag, el.attrib)
    for k in ("tests", "failures", "errors", "skipped"):
        if k in el.attrib:
            assert int(el.attrib[k]) >= 0
    if "time" in el.attrib:
        assert float(el.attrib["time"]) >= 0
    for c in el:
        assert c.tag in children, (el.tag, c.tag)
        conforms(c)
    if el.tag == "testcase":
        assert len(el) <= 1


def test_junit_one_testcase_per_entry(capsys, files, tmp_path):
    xml = tmp_path / "junit.xml"
    code, out, _ = check(capsys, files["p.kyx"], files["r.kyx"], files["d.kyx"],
                         files["bad.kyx"], "--junit", xml)
    assert code == 2 and f"junit: {xml}" in out
    root = ET.parse(xml).getroot()          # a well-formed document
    assert root.tag == "testsuites"
    conforms(root)
    suites = root.findall("testsuite")
    assert [s.get("name") for s in suites] == [str(files[n]) for n in
                                               ("p.kyx", "r.kyx", "d.kyx", "bad.kyx")]
    cases = {(c.get("classname"), c.get("name")): c for c in root.iter("testcase")}
    assert len(cases) == 4
    for s in suites:        # the counts add up
        cs = s.findall("testcase")
        assert int(s.get("tests")) == len(cs)
        assert int(s.get("failures")) == sum(c.find("failure") is not None for c in cs)
        assert int(s.get("errors")) == sum(c.find("error") is not None for c in cs)
    assert int(root.get("tests")) == 4 and int(root.get("failures")) == 1 \
        and int(root.get("errors")) == 2
    p = cases[(str(files["p.kyx"]), "p")]
    assert len(p) == 0                     # passed
    r = cases[(str(files["r.kyx"]), "r")]
    [f] = list(r)
    assert f.tag == "failure" and f.get("type") == "refuted" and "refuted" in f.get("message")
    # the counterexample's initial state: x in [0, 1/3)
    line = next(ln for ln in f.text.splitlines() if ln.strip().startswith("x = "))
    x = Fraction(line.split("=")[1].split()[0])
    assert 0 <= x < Fraction(1, 3)
    [e] = list(cases[(str(files["d.kyx"]), "d")])
    assert e.tag == "error" and e.get("type") == "unsupported" and "modality inside a test" in e.text
    [e] = list(cases[(str(files["bad.kyx"]), str(files["bad.kyx"]))])
    assert e.tag == "error" and e.get("type") == "error" and ":1:" in e.get("message")


def test_junit_escapes_what_xml_cannot_hold(tmp_path):
    from drillsmt import junit
    from drillsmt.verdict import EntryResult
    r = EntryResult(file='a<&>"\x01.kyx', entry="e]]>\x1b", verdict=Verdict.UNPROVED, seconds=0.5,
                    message="unproved: x < 0 & \x00")
    root = ET.fromstring(junit.junit_xml([r], 0.5).encode())
    [c] = root.iter("testcase")
    assert c.get("classname").startswith('a<&>"') and c.find("failure") is not None


def test_junit_file_that_cannot_be_written_fails_before_checking(capsys, files, tmp_path):
    code, out, err = check(capsys, files["p.kyx"], "--junit", tmp_path / "no" / "j.xml")
    assert code == 2 and "--junit" in err and out == ""


# ----------------------------------------------------------------- budget
def test_a_spent_budget_leaves_entries_unknown_never_proved():
    spent = opts.Options(deadline=time.monotonic() - 1)
    rs = checker.check_file(str(ENCODINGS / "1-basic-motion.kyx"), options=spent)
    assert [r.verdict for r in rs] == [Verdict.UNKNOWN]
    assert rs[0].message.endswith("budget (not checked)")


def test_obligations_past_the_deadline_are_unknown_not_valid():
    from drillsmt.backends import z3backend
    from drillsmt.frontend.parser import parse_archive
    from drillsmt.frontend.elaborate import elaborate
    from drillsmt.logic.rules import ObligationGenerator
    text = (ENCODINGS / "1-basic-motion.kyx").read_text()
    a = parse_archive(text, "m.kyx")
    model = elaborate(a.entries[0], "m.kyx", text, a.shared_definitions)
    goals = ObligationGenerator(model).generate()
    with checker.SolverPool(jobs=1) as pool:
        ok, results, _, _ = checker._solve_goals(goals, 5.0, z3backend.Session(), pool,
                                                 deadline=time.monotonic() - 1)
    assert ok is False
    assert results and all(r.status == "unknown" and r.reason == "budget" for r in results)


def test_max_seconds_on_check_exits_3_with_reason_budget(capsys):
    code, out, err = check(capsys, "all", "--max-seconds", "0.001", "--json")
    doc = json.loads(out)
    assert code == 3, out
    assert len(doc["results"]) >= 5 and {r["verdict"] for r in doc["results"]} == {"unknown"}
    assert "--max-seconds 0.001 spent" in err and "reason: budget" in err
    with pytest.raises(SystemExit) as e:
        check(capsys, "all", "--max-seconds", "-1")
    assert e.value.code == 2


@pytest.mark.slow
def test_a_budget_spent_inside_an_entry_leaves_it_unknown_not_unproved():
    # proved only by synthesis (about 13 s here): a budget of 2 s cuts it
    # short, and what the first phase said (an invalid obligation) must
    # not come out as "unproved", let alone "proved"
    f = str(ENCODINGS / "flawed" / "3-invariant-without-stopping-condition.kyx")
    o = opts.Options(synthesis=True, deadline=time.monotonic() + 2.0)
    t0 = time.monotonic()
    [r] = checker.check_file(f, options=o)
    assert r.verdict == Verdict.UNKNOWN, r.message
    assert r.message.startswith("unknown: budget"), r.message
    assert time.monotonic() - t0 < 2.0 + 20        # the entry stopped near the deadline
    from drillsmt import report
    assert "unknown: budget" in report.entry_line(r)
