"""JUnit XML of a ``check`` run (``check --junit FILE``), so that CI systems
(GitHub Actions, GitLab, Jenkins) show drillsmt's verdicts as test results.

The mapping: one ``testsuite`` per archive, one ``testcase`` per entry
(``classname`` the file, ``name`` the entry, ``time`` its seconds);
``refuted`` and ``unproved`` are a ``failure`` (message: the verdict's
message; text: the counterexample's initial state), ``error``, ``unknown``
and ``unsupported`` an ``error``; ``proved`` passes. The element names and
attributes are those of the common JUnit schema (the Ant/Jenkins one, which
GitLab and the GitHub reporters read).

What it must never do: decide or change a verdict. It renders the results
the checker returned, through ``xml.etree`` (which escapes every text), and
writes the file atomically (``report.atomic_write``).
"""

from __future__ import annotations

import os
import re
import socket
import time
import xml.etree.ElementTree as ET
from typing import Dict, List, Optional, Sequence

from .verdict import EntryResult, Verdict

FAILURE = (Verdict.REFUTED, Verdict.UNPROVED)
ERROR = (Verdict.ERROR, Verdict.UNKNOWN, Verdict.UNSUPPORTED)

# characters XML 1.0 does not allow, even escaped (a control byte in a file
# name or a message must not make the whole document unreadable)
_NOT_XML = re.compile("[^\u0009\u000a\u000d\u0020-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


class JUnitError(Exception):
    """The JUnit file cannot be written (the command exits 2)."""


def _clean(s: str) -> str:
    return _NOT_XML.sub("\ufffd", s)


def _state_text(r: EntryResult) -> str:
    """The counterexample's initial state, one ``name = value`` a line."""
    c = r.counterexample
    if c is None:
        return ""
    lines = [f"{'real counterexample' if c.genuine else 'solver model (not a confirmed run)'}"
             f" for {c.obligation} on {c.branch}", "initial state:"]
    shown = [(k, v) for k, v in c.state if k in c.initial] or list(c.state)
    for k, v in shown:
        dec = f"  (= {v.decimal})" if v.decimal != v.exact else ""
        lines.append(f"  {k} = {v.exact}{dec}")
    if c.violated:
        lines.append(f"violated: {c.violated}")
    return "\n".join(lines)


def _case(r: EntryResult, judged: Verdict) -> ET.Element:
    case = ET.Element("testcase", {"classname": _clean(r.file), "name": _clean(r.entry or r.file),
                                   "time": f"{r.seconds:.3f}"})
    verdict = str(r.verdict)
    if judged != r.verdict:          # check --expect: the Description states a verdict
        if judged == Verdict.PROVED:     # ... and it was met: a passing case that says so
            out = ET.SubElement(case, "system-out")
            out.text = _clean(f"{verdict}, as its Description states\n{r.message}")
        else:                            # ... and it was not
            el = ET.SubElement(case, "failure", {
                "message": _clean(f"{verdict}, not the verdict its Description states"),
                "type": verdict})
            el.text = _clean(r.message)
    elif r.verdict in FAILURE:
        el = ET.SubElement(case, "failure", {"message": _clean(r.message), "type": verdict})
        el.text = _clean("\n".join(x for x in (r.message, _state_text(r)) if x))
    elif r.verdict in ERROR:
        el = ET.SubElement(case, "error", {"message": _clean(r.message.splitlines()[0]
                                                             if r.message else verdict),
                                           "type": verdict})
        el.text = _clean(r.message)
    return case


def junit_xml(results: Sequence[EntryResult], seconds: float, name: str = "drillsmt",
              judged: Optional[Sequence[Verdict]] = None) -> str:
    """The JUnit XML document of ``results`` (a run of ``seconds``).
    ``judged`` (``check --expect``): per result the verdict that counts, so
    that an entry refuted as its Description states is a passing case."""
    judged = list(judged) if judged is not None else [r.verdict for r in results]
    by_file: Dict[str, List[EntryResult]] = {}
    counted: Dict[int, Verdict] = {}
    for r, j in zip(results, judged):
        by_file.setdefault(r.file, []).append(r)
        counted[id(r)] = j
    stamp = time.strftime("%Y-%m-%dT%H:%M:%S")
    host = socket.gethostname() or "localhost"

    def counts(rs):
        return {"tests": str(len(rs)),
                "failures": str(sum(counted[id(r)] in FAILURE for r in rs)),
                "errors": str(sum(counted[id(r)] in ERROR for r in rs)),
                "skipped": "0"}
    root = ET.Element("testsuites", {"name": name, **counts(results), "time": f"{seconds:.3f}"})
    for i, (file, rs) in enumerate(by_file.items()):
        suite = ET.SubElement(root, "testsuite", {
            "name": _clean(file), "id": str(i), **counts(rs),
            "time": f"{sum(r.seconds for r in rs):.3f}", "timestamp": stamp,
            "hostname": _clean(host)})
        for r in rs:
            suite.append(_case(r, counted[id(r)]))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") \
        + "\n"


def prepare(path: str) -> None:
    """Fail early (``JUnitError``) when ``path`` cannot be written: before
    the check, not after minutes of work."""
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise JUnitError(f"--junit {path}: is a directory")
    if not os.path.isdir(folder):
        raise JUnitError(f"--junit {path}: no folder {folder}")
    if not os.access(folder, os.W_OK):
        raise JUnitError(f"--junit {path}: the folder {folder} is not writable")


def write_junit(results: Sequence[EntryResult], seconds: float, path: str,
                judged: Optional[Sequence[Verdict]] = None) -> None:
    from .report import ReportError, atomic_write
    try:
        atomic_write(path, junit_xml(results, seconds, judged=judged).encode("utf-8"))
    except (OSError, ReportError) as e:
        raise JUnitError(f"cannot write {path}: {getattr(e, 'strerror', None) or e}") from None
