"""Runs and seconds to the first confirmed violation, per flawed variant.

    python benchmarks/fuzz_times.py [--seeds N] [--examples N] [--lanes N]

For each archive in encodings/flawed, runs the default fuzz campaign
(Hypothesis examples, then a batch of lanes when Hypothesis found nothing)
with seeds 0..N-1 (default 5), and prints a Markdown table: how many seeds
found a confirmed violation, how many of those the Hypothesis phase found,
the median runs and seconds to the first find (before shrinking) over the
seeds that found one, and the median wall and CPU seconds of the whole
campaign (CPU time is the steadier measure on a shared machine).
"""

import argparse
import glob
import os
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from drillsmt import checker  # noqa: E402
from drillsmt.dynamics import fuzz  # noqa: E402
from drillsmt.frontend.elaborate import elaborate  # noqa: E402
from drillsmt.frontend.parser import parse_archive  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--examples", type=int, default=fuzz.DEFAULT_EXAMPLES)
    ap.add_argument("--lanes", type=int, default=fuzz.DEFAULT_LANES)
    args = ap.parse_args()
    print(f"seeds 0..{args.seeds - 1}, {args.examples} Hypothesis examples, then "
          f"{args.lanes} batch lanes; depth {fuzz.DEFAULT_DEPTH}\n")
    print("| file | expected | found (seeds) | by Hypothesis | median runs to find | "
          "median s to find | median s per campaign | median CPU s per campaign |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for path in sorted(glob.glob(os.path.join(ROOT, "encodings", "flawed", "*.kyx"))):
        text = checker.read_text(path)
        archive = parse_archive(text, path)
        model = elaborate(archive.entries[0], path, text, archive.shared_definitions)
        expected = "refuted" if "Expected: refuted" in text else "unproved"
        runs, secs, total, cpu, hyp = [], [], [], [], 0
        for seed in range(args.seeds):
            c0 = time.process_time()
            r = fuzz.fuzz_campaign(model, args.examples, seed, fuzz.DEFAULT_DEPTH, path,
                                   args.lanes)
            cpu.append(time.process_time() - c0)
            total.append(r.seconds)
            if r.violation is not None and r.violation.confirmed:
                runs.append(r.examples_to_find)
                secs.append(r.seconds_to_find)
                hyp += r.engine == "hypothesis"
        med_r = f"{statistics.median(runs):.0f}" if runs else "-"
        med_s = f"{statistics.median(secs):.2f}" if secs else "-"
        print(f"| `{os.path.basename(path)}` | {expected} | {len(runs)}/{args.seeds} | "
              f"{hyp}/{len(runs)} | {med_r} | {med_s} | {statistics.median(total):.1f} | "
              f"{statistics.median(cpu):.1f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
