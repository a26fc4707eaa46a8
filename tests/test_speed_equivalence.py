"""Regression guard for the speed work (issue 18, item 6): the same verdicts,
obligations and JSON as before it.

The snapshots in ``tests/data/`` were written by this file's ``--write``
mode from the code *before* the speed changes, when the Lie derivatives, dbx
conditions and closed-form flows were still computed with sympy (main at
7e4b522; ``check_all.json`` was the same at d4f17a8). They are not a specification: they record what that code said, with
every time stripped, so that a faster implementation that changes anything
a user can see (a verdict, an obligation's id, rule, branch or status, a
sanity item, a note, a message) fails here. If a later change alters the
results on purpose, regenerate them (``python tests/test_speed_equivalence.py
--write``) and say why in the commit.

Two snapshots:

- ``check_all.json``: ``python -m drillsmt check all --json`` with the
  ``seconds`` fields removed;
- ``corpus_obligations.json``: every entry of the shared corpus checked
  with a short timeout, no search, no BMC and no synthesis (those are
  searches with budgets in seconds, and this guard is about the proof
  side): per entry
  the verdict and per obligation its id, rule, status and whether it was
  taken. Obligations whose status depends on a time limit ("unknown" in the
  snapshot, or now) are compared only as "undecided either way", since on
  this shared machine a query near its limit can land on either side.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DATA = HERE / "data"
CHECK_ALL = DATA / "check_all.json"
CORPUS = DATA / "corpus_obligations.json"
CORPUS_TIMEOUT = 1.0


def _strip_times(x):
    if isinstance(x, dict):
        return {k: _strip_times(v) for k, v in x.items() if k != "seconds"}
    if isinstance(x, list):
        return [_strip_times(v) for v in x]
    return x


def check_all_json() -> dict:
    p = subprocess.run([sys.executable, "-m", "drillsmt", "check", "all", "--json"], cwd=ROOT,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True,
                       text=True, timeout=600)
    # 0: `all` implies --expect, and model 5's converse is refuted as it states
    assert p.returncode == 0, p.stderr[-2000:]
    return _strip_times(json.loads(p.stdout))


def _corpus_dir() -> Path:
    sys.path.insert(0, str(HERE))
    from conftest import CORPUS as corpus
    if corpus is None:
        pytest.fail("the shared corpus is missing; set DRILLSMT_SHARED")
    return corpus


def corpus_obligations(names=None, entries=None) -> dict:
    """The snapshot of the corpus files named ``names`` (default: all),
    of their entries named ``entries`` (default: all)."""
    from drillsmt.checker import check_text, read_text
    out = {}
    corpus = _corpus_dir()
    for path in sorted(corpus.glob("*.kyx")):
        if names is not None and path.name not in names:
            continue
        text = read_text(str(path))
        try:        # synthesis (where the code has it) is a search with budgets too
            rs = check_text(text, path.name, CORPUS_TIMEOUT, search=0, bmc=False,
                            synthesis=False,
                            only=None if entries is None else entries.__contains__)
        except TypeError:
            rs = check_text(text, path.name, CORPUS_TIMEOUT, search=0, bmc=False)
        for r in rs:
            out[f"{path.name} :: {r.entry}"] = {
                "verdict": str(r.verdict),
                "obligations": [[o.obligation.id, o.obligation.rule, o.status, o.used]
                                for o in r.obligations],
            }
    return out


def corpus_obligations_names(name: str) -> list:
    """The names of the entries of the corpus file ``name``."""
    from drillsmt.checker import read_text
    from drillsmt.frontend.parser import parse_archive
    path = _corpus_dir() / name
    return [e.name for e in parse_archive(read_text(str(path)), name, recover=True).in_order()]


def test_check_all_json_is_unchanged():
    before = json.loads(CHECK_ALL.read_text())
    now = check_all_json()
    # models added after the snapshot (model 5) are not in it
    files = {r["file"] for r in before["results"]}
    now["results"] = [r for r in now["results"] if r["file"] in files]
    assert now == before


def _undecided(verdict: str) -> bool:
    return verdict in ("unknown",)


CHUNK = 16      # entries per test: the test workers share the big files


def _corpus_chunks() -> list:
    """(file, first entry index) of the snapshot's entries, CHUNK at a time."""
    files: dict = {}
    for k in json.loads(CORPUS.read_text()):
        name = k.split(" :: ")[0]
        files[name] = files.get(name, 0) + 1
    return [(f, i) for f in sorted(files) for i in range(0, files[f], CHUNK)]


@pytest.mark.slow
@pytest.mark.parametrize("name,start", _corpus_chunks())
def test_corpus_verdicts_and_obligations_are_unchanged(name, start):
    snapshot = json.loads(CORPUS.read_text())
    keys = sorted(k for k in snapshot if k.split(" :: ")[0] == name)[start:start + CHUNK]
    before = {k: snapshot[k] for k in keys}
    now = corpus_obligations({name}, {k.split(" :: ", 1)[1] for k in keys})
    if start == 0:         # every entry of the file is still there, and no more
        assert sorted(k.split(" :: ", 1)[1] for k in snapshot if k.startswith(name + " :: ")) \
            == sorted(corpus_obligations_names(name))
    assert sorted(now) == sorted(before)
    diffs = []
    for key, b in before.items():
        n = now[key]
        timing = _undecided(b["verdict"]) or _undecided(n["verdict"])
        if n["verdict"] != b["verdict"] and not timing:
            diffs.append(f"{key}: verdict {b['verdict']} -> {n['verdict']}")
            continue
        ob = [o for o in b["obligations"]]
        on = [o for o in n["obligations"]]
        if timing or any("unknown" in (x[2], y[2]) for x, y in zip(ob, on)):
            # a time limit decided somewhere: the rest of the tree may be
            # walked differently; the verdict comparison above is what holds
            continue
        if on != ob:
            diffs.append(f"{key}: obligations {ob} -> {on}")
    assert not diffs, "\n".join(diffs[:20])


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        raise SystemExit("usage: python tests/test_speed_equivalence.py --write")
    sys.path.insert(0, str(ROOT))
    DATA.mkdir(exist_ok=True)
    CHECK_ALL.write_text(json.dumps(check_all_json(), indent=1, sort_keys=True) + "\n")
    CORPUS.write_text(json.dumps(corpus_obligations(), indent=1, sort_keys=True) + "\n")
