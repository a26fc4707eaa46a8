"""The near-miss archives of tests/near (issue 17): each file's expected
verdict (its header's ``Expected:`` line) and drillsmt's verdict, as a
Markdown table, for the code of a given checkout.

Usage:  python benchmarks/near_misses.py [--root CHECKOUT] [FILE ...]

``--root``: run ``python -m drillsmt check FILE --json`` in that checkout
(default: this one), so that the same archives can be checked on main's
code and on a branch's side by side.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import re
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NEAR = os.path.join(ROOT, "tests", "near")


def expected(path: str) -> str:
    with open(path, encoding="utf-8") as fh:
        m = re.search(r"Expected:\s*(\w+)", fh.read())
    return m.group(1) if m else "?"


def verdict(root: str, path: str, timeout: float = 300.0):
    t0 = time.perf_counter()
    try:
        out = subprocess.run([sys.executable, "-m", "drillsmt", "check", path, "--json"],
                             cwd=root, capture_output=True, text=True, timeout=timeout)
        data = json.loads(out.stdout)
        rs = data["results"]
        v = ",".join(r["verdict"] for r in rs)
    except subprocess.TimeoutExpired:
        v = "timeout"
    except (ValueError, KeyError):
        v = "error"
    return v, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="*")
    ap.add_argument("--root", default=ROOT)
    args = ap.parse_args(argv)
    files = args.files or sorted(glob.glob(os.path.join(NEAR, "*.kyx")))
    print(f"| archive | expected | verdict ({os.path.basename(args.root.rstrip('/'))}) | s |")
    print("|---|---|---|---|")
    for f in files:
        v, s = verdict(args.root, os.path.abspath(f))
        print(f"| {os.path.basename(f)} | {expected(f)} | {v} | {s:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
