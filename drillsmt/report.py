"""Text and JSON renderings of results. Reads results; never changes them."""

from __future__ import annotations

import json
from typing import List

from .verdict import EntryResult, Verdict


def entry_json(r: EntryResult) -> dict:
    cex = None
    if r.counterexample is not None:
        c = r.counterexample
        cex = {
            "obligation": c.obligation,
            "branch": c.branch,
            "genuine": c.genuine,
            "explanation": c.explanation,
            "state": {k: v.exact for k, v in c.state},
            "initial": list(c.initial),
            "durations": list(c.durations),
            "decimal": {k: v.decimal for k, v in c.state},
        }
    return {
        "file": r.file,
        "entry": r.entry,
        "verdict": str(r.verdict),
        "seconds": round(r.seconds, 6),
        "message": r.message,
        "notes": list(r.notes),
        "obligations": [
            {
                "id": o.obligation.id,
                "rule": o.obligation.rule,
                "branch": o.obligation.branch,
                "status": o.status,
                "taken": o.used,          # False: an alternative tried and not used
                "seconds": round(o.seconds, 6),
                **({"reason": o.reason} if o.reason else {}),
                **({"solver": o.solver} if o.solver else {}),
            }
            for o in r.obligations
        ],
        "counterexample": cex,
    }


def results_json(results: List[EntryResult]) -> str:
    return json.dumps({"results": [entry_json(r) for r in results]}, indent=2)


def _compact(branch: str) -> str:
    """Table form of a branch path: 'ctrl choice 2 (u := 0)' -> 'ctrl#2 (u := 0)'."""
    b = branch[len("loop / "):] if branch.startswith("loop / ") else branch
    return b.replace(" choice ", "#").replace("choice ", "#")


def _trim(s: str, w: int) -> str:
    """Shorten from the middle: a branch's start and its end both matter."""
    if len(s) <= w:
        return s
    head = w // 3
    return s[:head] + "…" + s[len(s) - (w - head - 1):]


def entry_text(r: EntryResult, verbose: bool = False) -> str:
    head = f"{r.entry or r.file}  [{r.file}]" if r.entry else r.file
    lines = [f"== {head}", f"   verdict: {str(r.verdict).upper()}  ({r.seconds:.3f} s)  {r.message}"
             if r.verdict != Verdict.ERROR else f"   verdict: ERROR\n{_indent(r.message)}"]
    if r.obligations:
        rows = [("id", "rule", "branch", "status", "seconds")]
        for o in r.obligations:
            st = o.status if o.used else f"({o.status}, not taken)"
            rows.append((o.obligation.id, o.obligation.rule,
                         o.obligation.branch if verbose else _trim(_compact(o.obligation.branch), 100),
                         st,
                         f"{o.seconds:.4f}"))
        widths = [max(len(row[i]) for row in rows) for i in range(5)]
        for row in rows:
            lines.append("   " + "  ".join(c.ljust(widths[i]) if i < 4 else c.rjust(widths[i])
                                          for i, c in enumerate(row)))
        total = sum(o.seconds for o in r.obligations)
        lines.append(f"   {len(r.obligations)} obligations, solver time {total:.3f} s")
    for n in r.notes:
        lines.append(f"   note: {n}")
    if r.counterexample is not None:
        c = r.counterexample
        kind = "real counterexample" if c.genuine else "counterexample to the obligation " \
                                                      "(not a confirmed run)"
        lines.append(f"   {kind} for {c.obligation} on {c.branch}: {c.explanation}")
        if c.genuine:
            titles = ("initial state", "along the run")
        else:
            # the obligation's symbols: as written in the model, and versions
            # the proof introduced (x_1: a later value of x, e.g. at the start
            # of a loop step; t_1: the duration of a solved ODE)
            titles = ("symbols of the model", "versions introduced by the proof")
        groups = [(titles[0], [kv for kv in c.state if kv[0] in c.initial]),
                  (titles[1], [kv for kv in c.state if kv[0] not in c.initial])]
        for title, kvs in groups:
            if kvs:
                lines.append(f"     {title}:")
            for k, v in kvs:
                dec = f"  (= {v.decimal})" if v.decimal != v.exact else ""
                role = "  (duration of an ODE)" if k in c.durations else ""
                lines.append(f"       {k} = {v.exact}{dec}{role}")
    return "\n".join(lines)


def _indent(s: str) -> str:
    return "\n".join("   " + line for line in s.splitlines())


def summary_text(results: List[EntryResult], seconds: float) -> str:
    counts = {}
    for r in results:
        counts[str(r.verdict)] = counts.get(str(r.verdict), 0) + 1
    parts = ", ".join(f"{n} {v}" for v, n in sorted(counts.items()))
    solver = sum(o.seconds for r in results for o in r.obligations)
    nobs = sum(len(r.obligations) for r in results)
    return (f"total: {len(results)} entries: {parts}; {nobs} obligations, "
            f"solver {solver:.3f} s, wall {seconds:.3f} s")
