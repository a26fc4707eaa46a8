"""How parse and check times grow with the size of the input.

Generates, in a temporary folder, two families of archives for each size N:

- ``branches``: one entry whose loop body chooses among N controller
  branches (``?v <= k; a := k;`` for k = 1..N, the last one braking),
  followed by the ODE ``{x' = v, v' = a & v >= 0}``; invariant ``v >= 0``.
  N branches give about N loop-step obligations, each with a solved ODE.
- ``entries``: an archive of N small entries (a loop around an ODE, each
  with its own constants), as in a large benchmark collection.

For each it times parsing alone, and the whole ``check_file`` (parse,
elaborate, obligations, solving, verdict), and prints the ratio of each time
to the one at the previous size: about 2 for a doubling means linear growth.
Each measurement is the best of ``--repeat`` runs (default 3), to damp
the noise of a shared machine.

Usage:  python benchmarks/huge_inputs.py [--sizes 50,100,200,400] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from drillsmt.checker import check_file, read_text  # noqa: E402
from drillsmt.frontend.parser import parse_archive  # noqa: E402


def branches(n: int) -> str:
    alts = [f"{{?v <= {k}; a := {k};}}" for k in range(1, n)] + ["{a := -1;}"]
    body = "\n      ++ ".join(alts)
    return (f'ArchiveEntry "{n} branches"\n'
            "ProgramVariables Real x; Real v; Real a; End.\n"
            "Problem\n  v >= 0 & x = 0 ->\n  [{\n    {" + body + "}\n"
            "    {x' = v, v' = a & v >= 0}\n"
            "  }*@invariant(v >= 0)] v >= 0\nEnd.\nEnd.\n")


def entries(n: int) -> str:
    out = []
    for k in range(n):
        out.append(
            f'ArchiveEntry "entry {k}"\n'
            f"Definitions Real A{k}; Real B{k}; End.\n"
            "ProgramVariables Real x; Real v; Real a; End.\n"
            f"Problem\n  A{k} > 0 & B{k} > 0 & v >= 0 & x = 0 ->\n"
            f"  [{{ {{a := A{k}; ++ a := -B{k};}} {{x' = v, v' = a & v >= 0}} }}*"
            "@invariant(v >= 0)] v >= 0\nEnd.\nEnd.\n")
    return "\n".join(out)


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="50,100,200,400")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    print("| family | N | obligations | verdict | parse s | ratio | check s | ratio |")
    print("|---|---:|---:|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for family, make in (("branches", branches), ("entries", entries)):
            prev = None
            for n in sizes:
                path = os.path.join(tmp, f"{family}-{n}.kyx")
                with open(path, "w", encoding="utf-8") as fh:
                    fh.write(make(n))
                text = read_text(path)
                t_parse = best(lambda: parse_archive(text, path), args.repeat)
                results = []
                t_check = best(lambda: results.append(check_file(path, search=0)),
                               args.repeat)
                rs = results[-1]
                verdicts = sorted({str(r.verdict) for r in rs})
                obs = sum(1 for r in rs for o in r.obligations if o.used)
                rp = f"{t_parse / prev[0]:.2f}" if prev else "-"
                rc = f"{t_check / prev[1]:.2f}" if prev else "-"
                print(f"| {family} | {n} | {obs} | {','.join(verdicts)} | {t_parse:.3f} | {rp} "
                      f"| {t_check:.3f} | {rc} |", flush=True)
                prev = (t_parse, t_check)
    return 0


if __name__ == "__main__":
    sys.exit(main())
