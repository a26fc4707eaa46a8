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
CORPUS_TIMEOUT = 3.0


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


def corpus_obligations() -> dict:
    from drillsmt.checker import check_text, read_text
    out = {}
    corpus = _corpus_dir()
    for path in sorted(corpus.glob("*.kyx")):
        text = read_text(str(path))
        try:        # synthesis (where the code has it) is a search with budgets too
            rs = check_text(text, path.name, CORPUS_TIMEOUT, search=0, bmc=False,
                            synthesis=False)
        except TypeError:
            rs = check_text(text, path.name, CORPUS_TIMEOUT, search=0, bmc=False)
        for r in rs:
            out[f"{path.name} :: {r.entry}"] = {
                "verdict": str(r.verdict),
                "obligations": [[o.obligation.id, o.obligation.rule, o.status, o.used]
                                for o in r.obligations],
            }
    return out


def test_check_all_json_is_unchanged():
    before = json.loads(CHECK_ALL.read_text())
    now = check_all_json()
    # models added after the snapshot (model 5) are not in it
    files = {r["file"] for r in before["results"]}
    now["results"] = [r for r in now["results"] if r["file"] in files]
    assert now == before


def _undecided(verdict: str) -> bool:
    return verdict in ("unknown",)


@pytest.mark.slow
def test_corpus_verdicts_and_obligations_are_unchanged():
    before = json.loads(CORPUS.read_text())
    now = corpus_obligations()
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
