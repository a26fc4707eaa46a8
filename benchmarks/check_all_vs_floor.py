"""Time ``python -m drillsmt check all`` against the import floor.

The floor is ``python -c "import z3, sympy"``: the cost of loading the two
libraries drillsmt cannot do without. Both commands run interleaved, side by
side in one run, N times each (default 7); the script prints the median wall
and CPU seconds of each and the ratio of the medians. The machine is shared
and noisy, so only the ratio of interleaved runs means anything.

``--against DIR`` also times ``check all`` of another checkout (DIR, run
with PYTHONPATH=DIR) in the same interleaving: before and after a change,
side by side.

drillsmt is timed as installed, with its modules compiled to bytecode, as
z3 and sympy are in site-packages: the warm-up run of each checkout writes
``__pycache__`` even where PYTHONDONTWRITEBYTECODE is set (without it,
every run would compile drillsmt's sources, about 0.1-0.2 s that no
installed copy pays). ``--no-bytecode`` times the sources as they are.

``--paths P ...`` times ``check P ...`` instead of ``check all`` (for
instance the models without a refuted entry: a refutation imports the
dynamics, sympy, numpy and mpmath among them, about 0.5 s that a run of
proofs alone does not pay), with ``check all``'s expectations (``--expect``)
so that exit codes stay those of ``check all``.

``--breakdown`` also runs the command N more times through a wrapper that
imports z3 and sympy first and then reports the processor time of that
import (the floor's work), of the rest of the main process, and of the
solver processes it started (the Z3 workers, counted once they are reaped):
where the time goes, as medians. The parts leave out the interpreter's
start and exit: ``python -m drillsmt`` skips the teardown
(``drillsmt/__main__.py``), which the floor pays (about 0.2-0.4 s here).

Usage:  python benchmarks/check_all_vs_floor.py [-n N] [--json FILE] [--against DIR] [--lean]
        [--no-bytecode] [--paths P ...] [--breakdown]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

COMMANDS = {
    "floor": [sys.executable, "-c", "import z3, sympy"],
    "check all": [sys.executable, "-m", "drillsmt", "check", "all"],
}

# ``--lean``: what ``check all`` does (check every model in encodings/, print
# each entry's report) without the CLI module, which today also imports the
# other commands' engines (Hypothesis, sympy, numpy for fuzz and simulate):
# the cost of checking itself, apart from that import
LEAN = [sys.executable, "-c",
        "import glob, os\n"
        "from drillsmt import checker, report\n"
        "for f in sorted(glob.glob(os.path.join('encodings', '*.kyx'))):\n"
        "    for r in checker.check_file(os.path.relpath(f)):\n"
        "        print(report.entry_text(r))\n"]

# ``--breakdown``: the command's own arguments follow the code; the numbers
# come back on the last line of stderr
BREAKDOWN = (
    "import json, os, runpy, sys\n"
    "t0 = os.times()\n"
    "import z3, sympy\n"
    "t1 = os.times()\n"
    "sys.argv = ['drillsmt'] + sys.argv[1:]\n"
    "try:\n"
    "    runpy.run_module('drillsmt', run_name='__main__')\n"
    "except SystemExit:\n"
    "    pass\n"
    "t2 = os.times()\n"
    "print('BREAKDOWN ' + json.dumps({\n"
    "    'import z3, sympy': t1.user + t1.system - t0.user - t0.system,\n"
    "    'rest of the main process': t2.user + t2.system - t1.user - t1.system,\n"
    "    'solver processes': t2.children_user + t2.children_system}), file=sys.stderr)\n")


def breakdown_once(cmd, root=ROOT) -> dict:
    """Processor seconds of one run of ``cmd`` (a drillsmt command line), split
    as ``BREAKDOWN`` says."""
    env = dict(os.environ, PYTHONPATH=root)
    p = subprocess.run([sys.executable, "-c", BREAKDOWN, *cmd[3:]], cwd=root, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines = [x for x in p.stderr.splitlines() if x.startswith("BREAKDOWN ")]
    if not lines:
        raise SystemExit(f"breakdown run exited {p.returncode}: {p.stderr[-500:]}")
    return json.loads(lines[-1][len("BREAKDOWN "):])


def run_once(cmd, root=ROOT, write_bytecode=False) -> tuple[float, float]:
    t0 = time.perf_counter()
    before = os.times()
    env = dict(os.environ, PYTHONPATH=root)
    if write_bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    p = subprocess.run(cmd, cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    after = os.times()
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {p.returncode}: {p.stderr.decode()[-500:]}")
    cpu = (after.children_user - before.children_user) + (after.children_system
                                                         - before.children_system)
    return wall, cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=7, help="runs of each command (default 7)")
    ap.add_argument("--json", metavar="FILE", help="also write the numbers as JSON")
    ap.add_argument("--against", metavar="DIR", help="another checkout to time beside this one")
    ap.add_argument("--lean", action="store_true",
                    help="also time the checking without the CLI's imports (see LEAN)")
    ap.add_argument("--no-bytecode", action="store_true",
                    help="do not compile drillsmt to bytecode in the warm-up run")
    ap.add_argument("--paths", nargs="+", metavar="P",
                    help="time `check P ...` instead of `check all`")
    ap.add_argument("--breakdown", action="store_true",
                    help="also split the processor time: the z3+sympy import, the rest of "
                         "the main process, the solver processes")
    args = ap.parse_args()
    if args.paths:
        COMMANDS["check all"] = [sys.executable, "-m", "drillsmt", "check", "--expect",
                                 *args.paths]
    print("timing:", " ".join(COMMANDS["check all"][1:]), "against", " ".join(COMMANDS["floor"][1:]))
    commands = {k: (c, ROOT) for k, c in COMMANDS.items()}
    if args.lean:
        commands["lean check"] = (LEAN, ROOT)
    if args.against:
        commands["check all (other)"] = (COMMANDS["check all"], os.path.abspath(args.against))
        if args.lean:
            commands["lean (other)"] = (LEAN, os.path.abspath(args.against))
    samples = {k: [] for k in commands}
    for cmd, root in {r: (COMMANDS["check all"], r) for _, r in commands.values()}.values():
        run_once(cmd, root, write_bytecode=not args.no_bytecode)   # warm the file cache
    for _ in range(args.n):
        for name, (cmd, root) in commands.items():   # interleaved: same noise for all
            samples[name].append(run_once(cmd, root))
    out = {}
    for name, xs in samples.items():
        out[name] = {"wall_median": statistics.median(w for w, _ in xs),
                     "cpu_median": statistics.median(c for _, c in xs),
                     "wall_all": [round(w, 4) for w, _ in xs],
                     "cpu_all": [round(c, 4) for _, c in xs]}
        print(f"{name:18s} wall median {out[name]['wall_median']:.3f} s   "
              f"cpu median {out[name]['cpu_median']:.3f} s   ({args.n} runs)")
    rw = out["check all"]["wall_median"] / out["floor"]["wall_median"]
    rc = out["check all"]["cpu_median"] / out["floor"]["cpu_median"]
    out["ratio_wall"], out["ratio_cpu"] = rw, rc
    print(f"ratio check all / floor: wall {rw:.2f}x, cpu {rc:.2f}x   (goal: within 2x)")
    for name in ("lean check", "lean (other)", "check all (other)"):
        if name in out:
            lw = out[name]["wall_median"] / out["floor"]["wall_median"]
            lc = out[name]["cpu_median"] / out["floor"]["cpu_median"]
            out[f"ratio_{name}_wall"], out[f"ratio_{name}_cpu"] = lw, lc
            print(f"ratio {name} / floor: wall {lw:.2f}x, cpu {lc:.2f}x")
    # run by run (each pair ran back to back, under the same load)
    for name in [k for k in samples if k != "floor"]:
        pw = [c[0] / f[0] for c, f in zip(samples[name], samples["floor"])]
        pc = [c[1] / f[1] for c, f in zip(samples[name], samples["floor"])]
        out[f"ratios_{name}"] = {"wall": [round(x, 3) for x in pw], "cpu": [round(x, 3) for x in pc]}
        print(f"  {name} / floor, run by run: wall {' '.join(f'{x:.2f}' for x in pw)};  "
              f"cpu {' '.join(f'{x:.2f}' for x in pc)}")
    if args.against:
        o = out["check all (other)"]
        out["ratio_to_other_wall"] = out["check all"]["wall_median"] / o["wall_median"]
        out["ratio_to_other_cpu"] = out["check all"]["cpu_median"] / o["cpu_median"]
        print(f"this checkout / {args.against}: wall {out['ratio_to_other_wall']:.3f}x, "
              f"cpu {out['ratio_to_other_cpu']:.3f}x")
    if args.breakdown:
        roots = {"this checkout": ROOT}
        if args.against:
            roots[args.against] = os.path.abspath(args.against)
        runs = {k: [] for k in roots}
        for _ in range(args.n):
            for k, r in roots.items():
                runs[k].append(breakdown_once(COMMANDS["check all"], r))
        out["breakdown"] = {}
        for k, xs in runs.items():
            med = {part: statistics.median(x[part] for x in xs) for part in xs[0]}
            out["breakdown"][k] = med
            print(f"cpu of {k} ({args.n} runs, medians): "
                  + ";  ".join(f"{part} {v:.3f} s" for part, v in med.items()))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
