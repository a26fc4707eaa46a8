"""Obligations as standalone SMT-LIB 2 files, for any SMT solver.

``python -m drillsmt export PATH... --smt2 DIR`` writes, per entry, one file
per obligation, ``DIR/<entry>/<id>.smt2``. Each file says which rule and
branch it comes from and declares what it needs. It ends with one
``(check-sat)``: ``unsat`` means the obligation is valid. Obligations whose
rule did not apply (dI on a formula of the wrong shape) have no formula and
are listed in ``DIR/<entry>/README.txt`` instead.

This module only writes files; it decides nothing.
"""

from __future__ import annotations

import os
import re
from typing import List, Tuple

from .backends import smtlib
from .checker import read_text
from .errors import DrillsmtError, Unsupported
from .frontend.elaborate import elaborate
from .frontend.parser import parse_archive
from .logic.obligations import flatten
from .logic.rules import generate


def _slug(name: str) -> str:
    s = re.sub(r"[^A-Za-z0-9]+", "-", name).strip("-")
    return s[:80] or "entry"


def obligation_query(writer: smtlib.Writer, ob) -> Tuple[str, str]:
    """The SMT-LIB assertions (declarations included, no ``check-sat``) whose
    unsatisfiability means that obligation ``ob`` is valid, and the smallest
    standard logic they need: the very query the back end decides
    (``smtlib.validity_query``). Raises ``smtlib.NotFirstOrder``."""
    hs = smtlib.conjunct_texts(writer, ob.hypotheses)
    g = writer.formula(ob.goal)
    query, _ = smtlib.validity_query(hs, g)
    texts = hs + [g]
    if any(t.quantified for t in texts):
        logic = "ALL"
    elif any(t.uninterpreted for t in texts):
        logic = "QF_UFNRA"
    else:
        logic = "QF_NRA"
    return query, logic


def export_file(path: str, out_dir: str) -> List[str]:
    """Write the obligations of every entry of ``path``; return the lines of
    a summary (one per entry)."""
    text = read_text(path)
    archive = parse_archive(text, path)
    lines = []
    for entry in archive.entries:
        target = os.path.join(out_dir, _slug(entry.name))
        try:
            model = elaborate(entry, path, text, archive.shared_definitions)
            goals = generate(model)
        except Unsupported as e:
            lines.append(f"{entry.name}: unsupported ({e.construct}), nothing written")
            continue
        os.makedirs(target, exist_ok=True)
        writer = smtlib.Writer()
        written, skipped = 0, []
        for ob in flatten(goals):
            if ob.goal is None:
                skipped.append(f"{ob.id} {ob.rule} on {ob.branch}: {ob.failure}")
                continue
            try:
                query, logic = obligation_query(writer, ob)
            except smtlib.NotFirstOrder as e:
                skipped.append(f"{ob.id} {ob.rule} on {ob.branch}: not first-order ({e})")
                continue
            body = [
                f"; drillsmt obligation {ob.id} of \"{entry.name}\" ({path})",
                f"; rule: {ob.rule}",
                f"; branch: {ob.branch}",
                "; expected: unsat means the obligation is valid",
                f"(set-logic {logic})",
                query,
                "(check-sat)",
                "",
            ]
            with open(os.path.join(target, f"{ob.id}.smt2"), "w", encoding="utf-8") as fh:
                fh.write("\n".join(body))
            written += 1
        if skipped:
            with open(os.path.join(target, "README.txt"), "w", encoding="utf-8") as fh:
                fh.write("Obligations without an SMT-LIB formula:\n" + "\n".join(skipped) + "\n")
        lines.append(f"{entry.name}: {written} obligations written to {target}"
                     + (f", {len(skipped)} without formula (README.txt)" if skipped else ""))
    return lines


def export(paths: List[str], out_dir: str) -> int:
    code = 0
    for path in paths:
        try:
            for line in export_file(path, out_dir):
                print(line)
        except DrillsmtError as e:
            print(str(e))
            code = 2
    return code
