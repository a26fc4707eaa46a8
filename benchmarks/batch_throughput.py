"""Closed-loop steps per second: the vectorised batch simulator against the
per-run simulator, side by side in one run.

    python benchmarks/batch_throughput.py [--lanes N] [--iterations K]

A closed-loop step is one loop iteration (controller and flow) of one run.
Both simulators run the same model from the same kind of random initial
states (small numbers, filtered by the assumptions) with random choices;
the per-run simulator uses its fast (float, parametric closed-form) mode.
Prints steps/s of each and the ratio, for models 2 and 4.
"""

import argparse
import os
import sys
import time
from fractions import Fraction

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from drillsmt import checker  # noqa: E402
from drillsmt.dynamics import batch  # noqa: E402
from drillsmt.dynamics.simulate import Policy, Simulator, problem_parts  # noqa: E402
from drillsmt.frontend.elaborate import elaborate  # noqa: E402
from drillsmt.frontend.parser import parse_archive  # noqa: E402


def measure(path, lanes, iterations):
    text = checker.read_text(path)
    archive = parse_archive(text, path)
    m = elaborate(archive.entries[0], path, text, archive.shared_definitions)
    assumptions, program, post = problem_parts(m.problem)
    names = sorted(set(m.constants) | set(m.state_vars))
    rng = np.random.default_rng(0)
    init = batch.initial_states(names, assumptions, lanes, rng)
    env, started = init.env, init.started
    batch.BatchSimulator(8, 0).run(program, {k: v[:8] for k, v in env.items()},
                                   started[:8], 1)                     # warm-up (sympy)
    t = time.perf_counter()
    r = batch.BatchSimulator(lanes, 0).run(program, env, started, iterations, post)
    tb = time.perf_counter() - t
    starts = np.nonzero(started)[0][:100]
    t = time.perf_counter()
    steps = 0
    for k, lane in enumerate(starts):
        vals = init.exact(int(lane))
        sim = Simulator(Policy(seed=k, random_order=True, max_duration=None,
                               iterations=iterations), 10.0, numeric=False, fast=True)
        tr = sim.run(program, vals, iterations)
        steps += tr.iterations
    ts = time.perf_counter() - t
    return r.steps / tb, steps / ts, r.steps, steps


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--lanes", type=int, default=4000)
    ap.add_argument("--iterations", type=int, default=5)
    args = ap.parse_args()
    print(f"{args.lanes} lanes, {args.iterations} iterations; per-run: up to 100 runs\n")
    print("| model | batch steps/s | per-run steps/s | ratio |")
    print("|---|---:|---:|---:|")
    for name in ("2-angular-motion", "4-time-triggered"):
        b, s, nb, ns = measure(os.path.join(ROOT, "encodings", name + ".kyx"), args.lanes,
                               args.iterations)
        print(f"| `{name}` | {b:.0f} ({nb} steps) | {s:.0f} ({ns} steps) | {b / s:.1f}x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
