"""How much does synthesis automate? (issue 13; a benchmark, not a test)

    python benchmarks/automation.py [--corpus ../shared/corpus] [--timeout 2]
                                    [--modes written,ignored] [--search 0] [--bmc 0]
                                    [--every K] [--json OUT.json] [--entries OUT.jsonl]

For every folder of the corpus (and the four models in encodings/), every
archive is checked twice in this process: as written, and with
``--ignore-annotations`` (no @invariant, no Tactic). Prints, per folder
and mode, entries proved (of the valid ones, by the folder's SOURCES.md,
via ``drillsmt.bench.expectations``), how many of them needed synthesis,
which techniques closed them (the ``synthesis techniques:`` notes), any
invalid entry proved (must be 0), unproved entries grouped by the rule
where they stopped, and seconds per entry. The falsification search and
bounded model checking only refute, never prove, so they are off by
default (``--search``/``--bmc`` turn them on, as ``check`` has them).

``--every K`` checks a fixed, deterministic sample: the entries whose
index in their folder (files sorted, entries in file order) is a multiple
of K; the wall time of the full pass is then about K times the sample's
(the table says so). ``--entries`` writes one JSON line per entry checked
(file, entry, mode, verdict, where it stopped, seconds, techniques), for
grouping the unproved ones by why.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from drillsmt import bench, checker  # noqa: E402
from drillsmt.options import Options  # noqa: E402
from drillsmt.verdict import Verdict  # noqa: E402

ENCODINGS = os.path.join(os.path.dirname(HERE), "encodings")


def _stop(r) -> str:
    m = re.match(r"(unproved|unknown): O\d+ ([^ ]+(?: init| step| use| goal| defined)?)", r.message)
    return m.group(2) if m else str(r.verdict)


def _entries(files, every: int):
    """(path, text, archive, entry) of the sampled entries of a folder."""
    from drillsmt.frontend.parser import parse_archive
    k = 0
    for f in files:
        text = checker.read_text(f)
        try:
            archive = parse_archive(text, f, recover=True)
        except Exception:
            continue
        for e in archive.in_order():
            if k % every == 0:
                yield f, text, archive, e
            k += 1


def _check(f, text, archive, e, options, pool):
    from drillsmt.frontend import ir
    from drillsmt.verdict import EntryResult
    if isinstance(e, ir.BrokenEntry):
        return EntryResult(f, e.name, Verdict.ERROR, 0.0, e.message)
    try:
        return checker.check_entry(f, text, archive, e, options, pool)
    except RecursionError:
        return EntryResult(f, e.name, Verdict.ERROR, 0.0, "too deep")


def run_folder(folder: str, files, mode: str, timeout: float, search: float,
               bmc: int = 0, every: int = 1, log=None) -> dict:
    expect = bench.expectations(folder) if folder != ENCODINGS else {}
    row = collections.Counter()
    how = collections.Counter()
    stops = collections.Counter()
    secs = []
    wrong = []
    options = Options(timeout=timeout, search=search, bmc_depth=bmc, synthesis=True,
                      ignore_annotations=(mode == "ignored"))
    with checker.SolverPool.of(options) as pool, checker._deep_inputs():
        for f, text, archive, e in _entries(files, every):
            r = _check(f, text, archive, e, options, pool)
            # a file's status from SOURCES.md; an entry that says
            # "Expected: refuted." (the encodings' converse) is not valid
            valid = expect.get(os.path.basename(f), "valid") == "valid" and \
                "Expected: refuted." not in " ".join(getattr(e, "description", "").split())
            tech = [n.split(": ", 1)[1] for n in r.notes
                    if n.startswith("synthesis techniques: ")]
            if log is not None:
                log.write(json.dumps({"file": os.path.basename(f), "entry": r.entry,
                                      "mode": mode, "valid": valid, "verdict": str(r.verdict),
                                      "stop": _stop(r), "seconds": round(r.seconds, 2),
                                      "techniques": tech[0] if tech else ""}) + "\n")
                log.flush()
            secs.append(r.seconds)
            row["entries"] += 1
            row["valid" if valid else "invalid"] += 1
            if r.verdict == Verdict.PROVED:
                if not valid:
                    wrong.append(f"{os.path.basename(f)}: {r.entry}")
                    continue
                row["proved"] += 1
                if tech:
                    row["by synthesis"] += 1
                    for t in tech[0].split(", "):
                        how[t] += 1
            elif valid:
                stops[_stop(r)] += 1
    return {"folder": os.path.basename(folder), "mode": mode, **row,
            "techniques": dict(how), "unproved_at": dict(stops.most_common()),
            "invalid_proved": wrong, "seconds": round(sum(secs), 1),
            "seconds_per_entry": round(sum(secs) / max(1, len(secs)), 2)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--corpus", default=os.path.join(os.path.dirname(os.path.dirname(HERE)),
                                                     "shared", "corpus"))
    ap.add_argument("--timeout", type=float, default=2.0)
    ap.add_argument("--modes", default="written,ignored")
    ap.add_argument("--search", type=float, default=0.0)
    ap.add_argument("--bmc", type=int, default=0)
    ap.add_argument("--folders", default="", help="comma-separated folder names (default: all)")
    ap.add_argument("--every", type=int, default=1,
                    help="check every K-th entry of each folder (a fixed sample)")
    ap.add_argument("--entries", metavar="OUT.jsonl", help="one JSON line per entry checked")
    ap.add_argument("--json", metavar="OUT")
    args = ap.parse_args(argv)
    folders = [ENCODINGS]
    if os.path.isdir(args.corpus):
        folders += sorted(os.path.join(args.corpus, d) for d in os.listdir(args.corpus)
                          if os.path.isdir(os.path.join(args.corpus, d)))
    if args.folders:
        keep = set(args.folders.split(","))
        folders = [f for f in folders if os.path.basename(f) in keep]
    rows = []
    log = open(args.entries, "w") if args.entries else None
    t_all = time.perf_counter()
    for folder in folders:
        files = sorted(os.path.join(folder, f) for f in os.listdir(folder) if f.endswith(".kyx"))
        for mode in args.modes.split(","):
            t0 = time.perf_counter()
            row = run_folder(folder, files, mode, args.timeout, args.search, args.bmc,
                             args.every, log)
            row["wall"] = round(time.perf_counter() - t0, 1)
            rows.append(row)
            print(json.dumps(row), flush=True)
    print()
    wall = time.perf_counter() - t_all
    print(f"timeout {args.timeout:g} s per obligation, search {args.search:g}, bmc {args.bmc}; "
          f"total wall {wall:.0f} s")
    if args.every > 1:
        print(f"a sample: every {args.every}th entry of each folder; the full pass would take "
              f"about {args.every} x {wall:.0f} = {args.every * wall:.0f} s (extrapolated)")
    print()
    print("| folder | mode | entries | valid | proved | % of valid | by synthesis | "
          "invalid proved | s/entry | wall s |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        pct = 100.0 * r.get("proved", 0) / max(1, r.get("valid", 0))
        print(f"| {r['folder']} | {r['mode']} | {r.get('entries', 0)} | {r.get('valid', 0)} | "
              f"{r.get('proved', 0)} | {pct:.0f}% | {r.get('by synthesis', 0)} | "
              f"{len(r['invalid_proved'])} | {r['seconds_per_entry']} | {r['wall']} |")
    print()
    print("| folder | mode | techniques (entries) | valid entries not proved, by where they stop |")
    print("|---|---|---|---|")
    for r in rows:
        tech = ", ".join(f"{k} {v}" for k, v in sorted(r["techniques"].items())) or "-"
        stops = ", ".join(f"{k} {v}" for k, v in r["unproved_at"].items()) or "-"
        print(f"| {r['folder']} | {r['mode']} | {tech} | {stops} |")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 1 if any(r["invalid_proved"] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
