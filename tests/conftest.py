"""Shared helpers for the test suite.

The peer corpus lives outside the project (../shared/corpus/keymaerax, and
../shared/corpus/keymaerax-more for the SharedDefinitions and 4.x syntax);
tests read it in place and never copy it.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ENCODINGS = ROOT / "encodings"


def _find_shared() -> Path | None:
    env = os.environ.get("DRILLSMT_SHARED")
    cands = [Path(env)] if env else []
    cands += [ROOT.parent / "shared", ROOT.parent.parent / "shared"]
    for c in cands:
        if (c / "corpus" / "keymaerax").is_dir():
            return c
    return None


SHARED = _find_shared()
CORPUS = SHARED / "corpus" / "keymaerax" if SHARED else None
# every corpus folder; each has a SOURCES.md saying which entries are valid
CORPORA = [d for d in (SHARED / "corpus" / "keymaerax", SHARED / "corpus" / "keymaerax-more")
           if d.is_dir()] if SHARED else []


def corpus_files() -> list:
    """Every .kyx archive of every corpus folder."""
    return [f for d in CORPORA for f in sorted(d.glob("*.kyx"))]


@pytest.fixture(scope="session")
def corpus_dir() -> Path:
    if CORPUS is None:
        pytest.fail("the shared corpus (../shared/corpus/keymaerax) is missing; "
                    "set DRILLSMT_SHARED to the folder holding corpus/")
    return CORPUS


@pytest.fixture(scope="session")
def corpus_more_dir() -> Path:
    d = SHARED / "corpus" / "keymaerax-more" if SHARED else None
    if d is None or not d.is_dir():
        pytest.fail("the shared corpus ../shared/corpus/keymaerax-more is missing; "
                    "set DRILLSMT_SHARED to the folder holding corpus/")
    return d


def verdict_of(text: str, timeout: float = 5.0, synthesis: bool = False) -> str:
    from drillsmt.checker import check_text
    rs = check_text(text, "<test>", timeout, synthesis=synthesis)
    assert len(rs) == 1, rs
    return str(rs[0].verdict)


def problem(pvars: str, formula: str, defs: str = "") -> str:
    """A one-entry archive around a Problem formula."""
    d = f"Definitions\n{defs}\nEnd.\n" if defs else ""
    return (f'ArchiveEntry "t"\n{d}ProgramVariables\n{pvars}\nEnd.\n'
            f"Problem\n{formula}\nEnd.\nEnd.\n")


# ------------------------------------------------------------ slow tests
SLOW_LIST = Path(__file__).with_name("slow.txt")


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark the tests of tests/slow.txt slow (measured there), before
    ``-m "not slow"`` deselects."""
    names = {line.split("#")[0].strip() for line in SLOW_LIST.read_text().splitlines()} - {""}
    for item in items:
        if item.nodeid in names or item.nodeid.split("[")[0] in names:
            item.add_marker(pytest.mark.slow)
