"""Malformed input as a user meets it on the command line.

Every archive in tests/bad_input/ says in its first comment what is wrong
and what the message must contain (``EXPECT: line:col phrase``). Each must
give exit code 2, ``FILE:line:col: expected ...`` with that phrase, and no
traceback; a run over several files checks the good ones all the same and
its exit code is the worst result. In-process checks keep this fast; one
subprocess run covers the CLI end to end."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ENCODINGS, ROOT
from drillsmt import cli

BAD = Path(__file__).resolve().parent / "bad_input"
FILES = sorted(BAD.glob("*.kyx"))
# files that cannot carry their own comment
SPECIAL = {"empty.kyx": ("1:1", "expected 'ArchiveEntry', 'Theorem', 'Lemma' or 'Exercise', "
                                "found end of file")}


def expectation(path: Path):
    if path.name in SPECIAL:
        return SPECIAL[path.name]
    head = path.read_bytes().split(b"*/", 1)[0].decode("ascii")
    m = re.search(r"EXPECT: (\d+:\d+) (.*?)\s*$", head)
    assert m, f"{path.name}: no EXPECT in its first comment"
    return m.group(1), m.group(2)


def run_cli(capsys, *args):
    code = cli.main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_corpus_is_there():
    assert len(FILES) >= 30
    assert (BAD / "empty.kyx").stat().st_size == 0


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_bad_archive_gives_position_message_and_exit_2(path, capsys):
    pos, phrase = expectation(path)
    shown = str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)
    code, out, err = run_cli(capsys, "check", "--search", "0", str(path))
    assert code == 2, out + err
    assert "Traceback" not in out + err and "internal error" not in out
    [line] = [ln.strip() for ln in out.splitlines() if re.search(r":\d+:\d+: expected ", ln)]
    assert line.startswith(f"{path}:{pos}: expected "), (line, shown)
    assert phrase in out, out


@pytest.mark.parametrize("make,phrase", [
    (lambda t: t / "missing.kyx", "cannot read: No such file or directory"),
    (lambda t: (t / "folder.kyx").mkdir() or t / "folder.kyx", "is a directory"),
])
def test_missing_file_and_directory(tmp_path, capsys, make, phrase):
    target = make(tmp_path)
    code, out, err = run_cli(capsys, "check", str(target))
    assert code == 2 and "Traceback" not in out + err
    assert f"{target}: {phrase}" in out


def test_one_run_over_good_and_bad_files(tmp_path):
    """The whole bad corpus plus a proved model and a refuted one in one
    CLI run: every file is reported, the good ones still get their
    verdicts, and the exit code is the worst (2 beats 1 beats 0)."""
    refuted = tmp_path / "refuted.kyx"
    refuted.write_text('ArchiveEntry "r"\nProgramVariables Real x; End.\n'
                       'Problem x >= 0 -> [x := x - 1;]x >= 0 End.\nEnd.\n')
    good = ENCODINGS / "1-basic-motion.kyx"
    p = subprocess.run([sys.executable, "-m", "drillsmt", "check", "--json", "--search", "0",
                        str(BAD), str(good), str(refuted), str(tmp_path / "missing.kyx")],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "Traceback" not in p.stdout + p.stderr
    results = json.loads(p.stdout)["results"]
    by_file = {}
    for r in results:
        by_file.setdefault(Path(r["file"]).name, []).append(r["verdict"])
    assert set(by_file) >= {f.name for f in FILES} | {good.name, refuted.name, "missing.kyx"}
    assert by_file[good.name] == ["proved"] and by_file[refuted.name] == ["refuted"]
    # the first entry of an archive whose second entry is broken is still checked
    assert by_file["second-entry-bad.kyx"] == ["proved", "error"]
    for f in FILES:
        if f.name != "second-entry-bad.kyx":
            assert by_file[f.name] == ["error"], f.name
    # without the bad files the worst is the refutation: exit 1
    p = subprocess.run([sys.executable, "-m", "drillsmt", "check", "--search", "0",
                        str(good), str(refuted)], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 1 and "\nPROVED " in "\n" + p.stdout and "REFUTED" in p.stdout


# ------------------------------------------------------------- deep input
def _deep(n_conj: int, n_seq: int, post: int) -> str:
    pre = " & ".join(f"x >= {-k}" for k in range(n_conj))
    prog = " ".join("x := x + 1;" for _ in range(n_seq))
    return (f'ArchiveEntry "deep"\nProgramVariables Real x; End.\n'
            f"Problem {pre} -> [{prog}]x >= {post} End.\nEnd.\n")


def test_long_chains_are_checked_not_rejected():
    # 2000 conjuncts and 2000 statements nest 2000 levels deep: more than
    # Python's default recursion limit, well within drillsmt's
    from drillsmt.checker import check_text
    [r] = check_text(_deep(2000, 2000, 2000), "deep.kyx", search=0)
    assert str(r.verdict) == "proved", r.message
    [r] = check_text(_deep(2000, 2000, 2001), "deep.kyx", search=0)
    assert str(r.verdict) == "refuted", r.message


def test_nesting_beyond_the_limit_is_an_error_not_a_crash(tmp_path, capsys):
    f = tmp_path / "parens.kyx"
    f.write_text('ArchiveEntry "p"\nProgramVariables Real x; End.\nProblem '
                 + "(" * 30000 + "x" + ")" * 30000 + " >= 0 End.\nEnd.\n")
    code, out, err = run_cli(capsys, "check", str(f), str(ENCODINGS / "1-basic-motion.kyx"))
    assert code == 2 and "Traceback" not in out + err
    assert f"{f}: the archive is nested too deeply for drillsmt" in out
    assert "\nPROVED " in out                  # the next file is still checked
