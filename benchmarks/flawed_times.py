"""Time to a verdict on the flawed variants: solving against replay and search.

    python benchmarks/flawed_times.py [--runs N]

For each archive in encodings/flawed, runs ``python -m drillsmt check FILE
--json`` N times (fresh processes, as a user does) and prints a Markdown
table: the verdict, how it was reached (exact path, replay, another model,
search), the median solver seconds (sum over obligations) and the median
wall seconds of the entry (generation, solving, replays and search).
Ratios between the two say what the counterexample machinery costs.
"""

import argparse
import glob
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def how(message: str) -> str:
    if "a search near" in message:
        return "search"
    if "replaying another model" in message:
        return "replay (another model)"
    if "replaying" in message:
        return "replay"
    if message.startswith("refuted"):
        return "exact path"
    return "-"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    rows = []
    for path in sorted(glob.glob(os.path.join(ROOT, "encodings", "flawed", "*.kyx"))):
        walls, solvers, verdict, route = [], [], "", ""
        for _ in range(args.runs):
            out = subprocess.run([sys.executable, "-m", "drillsmt", "check", path, "--json"],
                                 capture_output=True, text=True, cwd=ROOT)
            [r] = json.loads(out.stdout)["results"]
            walls.append(r["seconds"])
            solvers.append(sum(o["seconds"] for o in r["obligations"]))
            verdict, route = r["verdict"], how(r["message"])
        rows.append((os.path.basename(path), verdict, route, statistics.median(solvers),
                     statistics.median(walls)))
    print(f"median of {args.runs} fresh runs each\n")
    print("| file | verdict | how | solver s | entry wall s | wall / solver |")
    print("|---|---|---|---:|---:|---:|")
    for name, verdict, route, sol, wall in rows:
        print(f"| `{name}` | {verdict} | {route} | {sol:.3f} | {wall:.2f} | {wall / sol:.1f}x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
