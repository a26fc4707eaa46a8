"""Time ``check all --solver portfolio`` against ``check all`` (Z3 alone).

The portfolio's goal (issue 14, item 7) is to stay within 1.5x of Z3
alone: the first definitive answer settles a query, the other solvers join
only where the leader (Z3) is slow or cannot settle it, and they are
stopped as soon as a query is settled (``backends.worker.Pool.race``).
Both commands run interleaved, side by side in one run, N times each
(default 5), and the script prints the median wall and CPU seconds of each
(CPU of the command and the solver processes it waited for) and the ratios
of the medians, and run by run. The machine is shared and noisy: only the
ratios of interleaved runs mean anything.

``--cross-check`` also times ``--solver portfolio --cross-check`` (wait for
every solver), once per round: on model 4 cvc5 runs for a minute.

Usage:  python benchmarks/portfolio_vs_z3.py [-n N] [--cross-check] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

import check_all_vs_floor      # a script beside this one: its timer

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = [sys.executable, "-m", "drillsmt", "check", "all"]
COMMANDS = {
    "z3": BASE,
    "portfolio": BASE + ["--solver", "portfolio"],
}


def run_once(cmd) -> tuple:
    """(wall, CPU) seconds of one run: check_all_vs_floor's timer."""
    return check_all_vs_floor.run_once(cmd)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=5, help="runs of each command (default 5)")
    ap.add_argument("--cross-check", action="store_true",
                    help="also time --solver portfolio --cross-check")
    ap.add_argument("--json", metavar="FILE", help="also write the numbers as JSON")
    args = ap.parse_args()
    commands = dict(COMMANDS)
    if args.cross_check:
        commands["cross-check"] = BASE + ["--solver", "portfolio", "--cross-check"]
    env = dict(os.environ, PYTHONPATH=ROOT)
    env.pop("PYTHONDONTWRITEBYTECODE", None)       # warm-up: compile, fill the file cache
    subprocess.run(BASE, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
    samples = {k: [] for k in commands}
    for _ in range(args.n):
        for name, cmd in commands.items():        # interleaved: the same noise for all
            samples[name].append(run_once(cmd))
    out = {}
    for name, xs in samples.items():
        out[name] = {"wall_median": statistics.median(w for w, _ in xs),
                     "cpu_median": statistics.median(c for _, c in xs),
                     "wall_all": [round(w, 4) for w, _ in xs],
                     "cpu_all": [round(c, 4) for _, c in xs]}
        print(f"{name:12s} wall median {out[name]['wall_median']:.3f} s   "
              f"cpu median {out[name]['cpu_median']:.3f} s   ({args.n} runs)")
    for name in [k for k in commands if k != "z3"]:
        rw = out[name]["wall_median"] / out["z3"]["wall_median"]
        rc = out[name]["cpu_median"] / out["z3"]["cpu_median"]
        pw = [a[0] / b[0] for a, b in zip(samples[name], samples["z3"])]
        pc = [a[1] / b[1] for a, b in zip(samples[name], samples["z3"])]
        out[f"ratio_{name}"] = {"wall": rw, "cpu": rc, "wall_runs": [round(x, 3) for x in pw],
                                "cpu_runs": [round(x, 3) for x in pc]}
        goal = "   (goal: within 1.5x)" if name == "portfolio" else ""
        print(f"ratio {name} / z3: wall {rw:.2f}x, cpu {rc:.2f}x{goal}")
        print(f"  run by run: wall {' '.join(f'{x:.2f}' for x in pw)};  "
              f"cpu {' '.join(f'{x:.2f}' for x in pc)}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
