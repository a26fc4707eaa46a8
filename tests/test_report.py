"""``check --report DIR``: Markdown reports with plots of the replayed run,
the JSON trace, the terminal's short version, and the mutate command's
wiring. Runs the CLI in-process (cli.main) to stay fast."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys

import pytest

from conftest import ENCODINGS, ROOT
from drillsmt import cli

CLASSES = ("genuine counterexample", "genuine step violation", "weak proof", "not replayed")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def check(capsys, *args):
    code = cli.main(["check", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def assert_png(path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, path
    assert len(data) > 10_000, (path, len(data))      # a drawn figure, not an empty canvas


@pytest.fixture(scope="module")
def flawed_reports(tmp_path_factory):
    """One run over a refuted and an unproved variant, with --json: the
    reports and the JSON document of the same run."""
    out_dir = tmp_path_factory.mktemp("reports")
    files = [ENCODINGS / "flawed" / "1-brake-half-B.kyx",
             ENCODINGS / "flawed" / "4-without-coasting-cut.kyx"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        # the hand proof's failure is the subject (synthesis would prove it);
        # both verdicts come from replaying the failed obligations, so the
        # falsification search and BMC (18 s on the safe variant) are off
        code = cli.main(["check", *map(str, files), "--json", "--report", str(out_dir),
                         "--no-synthesis", "--search", "0", "--bmc", "0"])
    doc = json.loads(buf.getvalue())
    return code, out_dir, {r["file"].split("/")[-1]: r for r in doc["results"]}


def _report(out_dir, stem):
    [md] = [p for p in out_dir.glob(f"{stem}--*.md")]
    return md, md.read_text()


@pytest.mark.parametrize("stem, verdict", [("1-brake-half-B", "refuted"),
                                           ("4-without-coasting-cut", "unproved")])
def test_entry_report_names_obligation_branch_and_class(flawed_reports, stem, verdict):
    code, out_dir, results = flawed_reports
    assert code == 1
    r = results[stem + ".kyx"]
    assert r["verdict"] == verdict
    cex = r["counterexample"]
    md_path, md = _report(out_dir, stem)
    assert cex["classification"] in CLASSES
    assert cex["classification"] in md
    assert f"## The failing obligation {cex['obligation']}" in md
    assert cex["branch"] in md                    # the full branch, not shortened
    assert f"`{verdict}`" in md
    assert "could not be drawn" not in md
    # exact and decimal values of the solver's model in one table
    assert "| name | exact | decimal | role |" in md
    # the run's start state, its decisions, and the plots, linked relatively
    assert "Start state of the run" in md and "Decisions taken" in md
    pngs = sorted(out_dir.glob(f"{stem}--*.png"))
    assert {p.name.rsplit("--", 1)[1] for p in pngs} == {"state.png", "slack.png", "inputs.png"}
    for p in pngs:
        assert_png(p)
        assert f"]({p.name})" in md
    # nothing half-written left behind
    assert not list(out_dir.glob(".tmp-*"))


def test_genuine_counterexample_report_shows_the_crossing(flawed_reports):
    _, out_dir, results = flawed_reports
    cex = results["1-brake-half-B.kyx"]["counterexample"]
    assert cex["classification"] == "genuine counterexample"
    _, md = _report(out_dir, "1-brake-half-B")
    assert "**First violation:**" in md
    assert cex["violated"] and f"`{cex['violated']}`" in md
    # the failing goal conjunct under the solver's exact values
    assert "| **no** |" in md


def test_index_lists_every_entry(flawed_reports):
    _, out_dir, results = flawed_reports
    index = (out_dir / "index.md").read_text()
    for name, r in results.items():
        assert r["entry"] in index and f"`{r['verdict']}`" in index
        md, _ = _report(out_dir, name[:-len(".kyx")])
        assert f"]({md.name})" in index


def test_json_trace_and_classification(flawed_reports):
    _, _, results = flawed_reports
    for r in results.values():
        cex = r["counterexample"]
        # the old keys stay
        assert set(cex) >= {"obligation", "branch", "genuine", "explanation", "state",
                            "decimal", "initial", "durations", "classification",
                            "replay_explanation", "violated", "trace"}
        assert cex["classification"] in CLASSES and cex["replay_explanation"]
        trace = cex["trace"]
        assert isinstance(trace, list) and trace
        times = [p["time"] for p in trace]
        assert all(a <= b for a, b in zip(times, times[1:]))
        for p in trace:
            assert set(p) == {"time", "state", "label"}
            assert all(isinstance(v, float) or v is None for v in p["state"].values())
        assert "pos" in trace[0]["state"]


def test_json_is_deterministic():
    """The same input gives the same report: two runs of the command, each
    in a process of its own as a user runs it, agree on everything but the
    seconds. (Two runs in one long-lived process need not: Z3's search on
    a hard quantified query follows the process's history, and one such
    query here was decided in one run and timed out in the next.)"""
    f = ENCODINGS / "flawed" / "1-brake-half-B.kyx"
    docs = []
    for _ in range(2):
        p = subprocess.run([sys.executable, "-m", "drillsmt", "check", str(f), "--json"],
                           cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert p.returncode == 1, p.stderr        # refuted
        doc = json.loads(p.stdout)
        for r in doc["results"]:
            r.pop("seconds")
            for o in r["obligations"]:
                o.pop("seconds")
        docs.append(json.dumps(doc))
    assert docs[0] == docs[1]


def test_proved_model_writes_only_the_index(capsys, tmp_path):
    out_dir = tmp_path / "new" / "reports"           # created as needed
    code, out, _ = check(capsys, ENCODINGS / "1-basic-motion.kyx", "--report", out_dir)
    assert code == 0
    assert sorted(p.name for p in out_dir.iterdir()) == ["index.md"]
    index = (out_dir / "index.md").read_text()
    assert "`proved`" in index and "proved: no report" in index
    assert "report: " in out and "(0 entry reports)" in out


@pytest.mark.parametrize("make", [
    lambda t: (t / "file.txt").write_text("x") and t / "file.txt" / "reports",
    lambda t: (t / "file.txt").write_text("x") and t / "file.txt",
])
def test_unwritable_report_dir_exits_2(capsys, tmp_path, make):
    target = make(tmp_path)
    code, out, err = check(capsys, ENCODINGS / "1-basic-motion.kyx", "--report", target)
    assert code == 2
    assert "cannot write the report" in err and str(target) in err
    assert "Traceback" not in out + err


def test_terminal_short_version(capsys):
    code, out, _ = check(capsys, ENCODINGS / "flawed" / "1-brake-half-B.kyx", "-v")
    assert code == 1
    assert "replay: genuine counterexample:" in out
    assert "violated along the run: `vel^2/(2*B) <= d - pos`" in out
    line = next(l for l in out.splitlines() if "run starts at:" in l)
    assert "pos = -1/2" in line and "vel = 1" in line


def test_plain_check_does_not_import_matplotlib():
    code = ("import sys; from drillsmt import cli; "
            "c = cli.main(['check', 'encodings/1-basic-motion.kyx']); "
            "print('matplotlib' in sys.modules, c)")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert p.stdout.strip().splitlines()[-1] == "False 0", p.stdout + p.stderr


def test_mutate_is_wired(capsys, tmp_path):
    f = tmp_path / "m.kyx"
    f.write_text('ArchiveEntry "m"\nProgramVariables Real x; End.\n'
                 'Problem x >= 0 -> [{?x >= 1; x := x - 1;}*@invariant(x >= 0)]x >= 0 End.\n'
                 'End.\n')
    code = cli.main(["mutate", str(f)])
    out, _ = capsys.readouterr()
    assert code == 0
    assert "original proved" in out and "mutants" in out
    assert cli.main(["mutate", str(tmp_path / "missing.kyx")]) == 2
