"""How long a witness for encodings/6-reach-near-d.kyx takes to find and to
confirm, and how many control periods it has, for input scalings of the
parameter file's nominal inputs (wob = 20 N, u = 0.03 N*m).

The checker tries bounded model checking first (Z3 may choose any wob; the
model leaves it unbounded), then the forward simulation
(dynamics/witness.py) that scales the nominal inputs by 1000, 100, 10, 1
and takes the largest the controller's tests allow. This script runs the
forward simulation alone with the scales given and confirms its run with
the rigorous executor, as the checker does.

Usage:  python benchmarks/diamond_witness.py [--scales 1000,100,10,1] [--scales 1]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from drillsmt.dynamics import execute, witness  # noqa: E402
from drillsmt.frontend.elaborate import elaborate  # noqa: E402
from drillsmt.frontend.parser import parse_archive  # noqa: E402

FILE = os.path.join(ROOT, "encodings", "6-reach-near-d.kyx")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scales", action="append", default=None,
                    help="comma-separated input scalings, tried largest first (repeatable)")
    ap.add_argument("--seconds", type=float, default=1800.0)
    args = ap.parse_args(argv)
    text = open(FILE, encoding="utf-8").read()
    archive = parse_archive(text, FILE)
    model = elaborate(archive.in_order()[0], FILE, text, archive.shared_definitions)
    assumptions, diamond = model.problem.left, model.problem.right
    for scales in args.scales or ["1000,100,10,1", "1"]:
        witness.SCALES = tuple(int(s) for s in scales.split(","))
        witness.MAX_ITERATIONS = 10_000
        t0 = time.perf_counter()
        found = witness.propose(model, diamond.program, assumptions, diamond.body,
                                seconds=args.seconds)
        t1 = time.perf_counter()
        if found is None:
            print(f"scales {scales}: no witness within {args.seconds:g} s ({t1 - t0:.1f} s)")
            continue
        start, decisions = found
        c = execute.confirm(diamond.program, dict(start), decisions, reaches=diamond.body,
                            assumptions=assumptions)
        t2 = time.perf_counter()
        wobs = sorted({d[2] for d in decisions if d[0] == "any" and d[1] == "wob"})
        pos = dict(c.final).get("pos")
        print(f"scales {scales}: {decisions[0][1]} control periods; found in {t1 - t0:.1f} s, "
              f"confirmed ({c.ok and c.initial is True}) in {t2 - t1:.1f} s; wob used "
              f"{', '.join(str(w) for w in wobs)} N; final pos {pos} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
