"""Verdict counts of drillsmt on a directory of .kyx archives.

For each file: entries, entries parsed, and how many got each verdict, with
the time taken; then totals. Default directory: the shared KeYmaera X corpus
(../shared/corpus/keymaerax).

Usage:  python benchmarks/corpus_summary.py [DIR] [--timeout S]
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from drillsmt.checker import check_file  # noqa: E402
from drillsmt.verdict import Verdict  # noqa: E402

ORDER = ["proved", "refuted", "unproved", "unknown", "unsupported", "error"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?", default=os.path.join(ROOT, "..", "shared", "corpus",
                                                           "keymaerax"))
    ap.add_argument("--timeout", type=float, default=10.0)
    args = ap.parse_args()
    files = sorted(glob.glob(os.path.join(args.dir, "*.kyx")))
    if not files:
        print(f"no .kyx files in {args.dir}", file=sys.stderr)
        return 2
    print("| file | entries | " + " | ".join(ORDER) + " | seconds |")
    print("|---|---:|" + "---:|" * len(ORDER) + "---:|")
    total = {k: 0 for k in ORDER}
    n_all, t_all = 0, 0.0
    errors = []
    for f in files:
        t0 = time.perf_counter()
        rs = check_file(f, args.timeout)
        dt = time.perf_counter() - t0
        counts = {k: 0 for k in ORDER}
        for r in rs:
            counts[str(r.verdict)] += 1
            if r.verdict == Verdict.ERROR:
                errors.append(f"{os.path.basename(f)}: {r.entry}: {r.message.splitlines()[0]}")
        for k in ORDER:
            total[k] += counts[k]
        n_all += len(rs)
        t_all += dt
        print(f"| {os.path.basename(f)} | {len(rs)} | " + " | ".join(str(counts[k]) for k in ORDER)
              + f" | {dt:.1f} |")
    print(f"| **total** | {n_all} | " + " | ".join(str(total[k]) for k in ORDER)
          + f" | {t_all:.1f} |")
    for e in errors:
        print(f"- error: {e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
