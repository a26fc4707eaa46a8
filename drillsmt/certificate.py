"""Proof certificates: the obligations of proved entries as one SMT-LIB script.

``check ... --certificate FILE`` writes FILE, an SMT-LIB 2.6 script that any
solver can run to re-check every proof of the run without drillsmt. It holds,
for each entry whose verdict is ``proved``, one block per obligation the
proof used::

    ; obligation O3 of "entry" (file.kyx): rule dI, branch ...
    ; solved by z3 5.4.1 in 0.0012 s
    (reset)
    (set-logic QF_NRA)
    (declare-const ...) (assert ...)
    (set-info :status unsat)
    (check-sat)

Each block is the very query the back end decided (``export.obligation_query``):
hypotheses, the negated goal and the non-zero side conditions of every
divisor; ``unsat`` means the obligation is valid. An obligation that the
checker settled by showing its branch infeasible gets that query instead:
its path condition alone (the goal ``false``), which must be contradictory.
A re-check is correct when every ``(check-sat)`` answers ``unsat`` (``z3
FILE``, ``cvc5 FILE``; ``yices-smt2 FILE`` where every block is QF_NRA). Z3
itself reports an error when an answer contradicts the ``:status``
annotation. Entries that are not proved get a comment line only: there is
no proof to certify.

Only the obligations of the proof are certified, not the step from them to
the Problem (that is drillsmt's rules, ../shared/notes/dl-rules.md). The file
is written to a temporary name and renamed into place, so that it is either
absent or whole. This module decides nothing.
"""

from __future__ import annotations

import os
from typing import List, Tuple

from dataclasses import replace

from . import __version__
from .backends import smtlib
from .export import obligation_query
from .frontend import ir
from .verdict import EntryResult, Verdict


INFEASIBLE = "infeasible branch"   # the reason the checker gives such obligations


class CertificateError(Exception):
    """The certificate file cannot be written (the CLI exits 2)."""


def prepare(path: str) -> None:
    """Fail early, before any solving, if ``path`` cannot be written."""
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise CertificateError(f"{path}: is a directory, expected a file name for the certificate")
    if not os.path.isdir(folder):
        raise CertificateError(f"{path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise CertificateError(f"{path}: folder {folder} is not writable")


def _comment(text: str) -> str:
    # a comment runs to the end of the line: keep names on one line
    return " ".join(str(text).split())


def certificate_text(results: List[EntryResult]) -> Tuple[str, int]:
    """The script and the number of obligations in it."""
    proved = [r for r in results if r.verdict == Verdict.PROVED]
    blocks: List[str] = []
    count = 0
    for r in results:
        if r.verdict != Verdict.PROVED:
            blocks.append(f"; entry \"{_comment(r.entry or r.file)}\" ({_comment(r.file)}): "
                          f"{r.verdict}, nothing to certify")
            continue
        blocks.append(f"; ===== entry \"{_comment(r.entry)}\" ({_comment(r.file)}): proved, "
                      f"timeout {r.timeout} s per obligation, seed {r.seed}")
        writer = smtlib.Writer()
        for o in r.obligations:
            if not o.used:
                continue        # an alternative that was tried and not taken
            ob = o.obligation
            if o.status != "valid":
                # a proved entry's used obligations are all valid; anything
                # else is a bug upstream, and a certificate must not hide it
                raise CertificateError(f"internal error (please report): {ob.id} of "
                                       f"\"{r.entry}\" is {o.status} in a proved entry")
            if o.reason.startswith(INFEASIBLE) and ob.path is not None:
                # proved by showing its branch infeasible (checker
                # ._infeasible_branches): certify that, the path condition
                # (the first ob.path hypotheses) being contradictory. The
                # whole obligation need not be unsat: its goal may divide by
                # something only the infeasible branch would make non-zero.
                query, logic = obligation_query(
                    writer, replace(ob, hypotheses=ob.hypotheses[:ob.path], goal=ir.FalseF()))
                how = (f"; solved by {o.solver or 'unknown solver'}: an infeasible branch; "
                       f"this block holds its path condition only (the first {ob.path} "
                       f"hypotheses), which must be contradictory")
            else:
                query, logic = obligation_query(writer, ob)
                how = f"; solved by {o.solver or 'unknown solver'} in {o.seconds:.4f} s"
            count += 1
            blocks += [
                f"; obligation {ob.id} of \"{_comment(r.entry)}\" ({_comment(r.file)}): "
                f"rule {_comment(ob.rule)}, branch {_comment(ob.branch)}",
                how,
                # (reset) rather than push/pop: each block gets its own
                # logic (solvers pick their procedure by it: Z3 runs nlsat
                # for QF_NRA, not its general solver), and solvers without
                # incremental mode read the file as it is
                "(reset)",
                f"(set-logic {logic})",
                query,
                "(set-info :status unsat)",
                "(check-sat)",
            ]
    head = [
        f"; drillsmt {__version__} proof certificate: {count} obligations of "
        f"{len(proved)} proved entr{'y' if len(proved) == 1 else 'ies'}",
        "; every check-sat below must answer unsat (its obligation is valid)",
        "; re-check: z3 FILE | cvc5 FILE | yices-smt2 FILE (QF_NRA blocks only)",
    ]
    return "\n".join(head + blocks + ["(exit)", ""]), count


def write_certificate(results: List[EntryResult], path: str) -> int:
    """Write the certificate atomically; return the number of obligations."""
    text, count = certificate_text(results)
    from .report import atomic_write
    try:
        atomic_write(path, text.encode("utf-8"))
    except OSError as e:
        raise CertificateError(f"{path}: cannot write: {e.strerror or e}") from None
    return count
