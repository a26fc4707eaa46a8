"""``python -m drillsmt mutate FILE``: check mutants of a model's controller
and list those still proved (``drillsmt.mutate`` makes the mutants; the
checker decides each one's verdict).

Exit codes: 0 the run completed (surviving mutants are findings, not
errors); 1 the original model is not proved; 2 usage error or unreadable
input; 3 ``--max-seconds`` (a wall-clock bound on the whole run) was spent
before every mutant was decided (those are unknown, reason: budget); 130
interrupted.

What it must never do: decide a verdict. A mutant survives only when the
checker proves it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Dict, List

from .. import options as opts
from .. import progress
from ..results import EXIT_ERROR, EXIT_FAILED, EXIT_PROVED, EXIT_UNDECIDED, Verdict
from . import common


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``mutate FILE [--timeout S] [--json]`` on the subparsers of
    the command line."""
    p = subparsers.add_parser("mutate", help="check mutants of a model's controller and "
                                             "report those still proved")
    p.add_argument("file", metavar="FILE", help="a .kyx archive")
    p.add_argument("--timeout", type=float, default=opts.DEFAULT_TIMEOUT, metavar="SECONDS",
                   help="solver time limit per obligation (default 10)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    progress.add_argument(p)
    return p


def run(args) -> int:
    """Run the ``mutate`` subcommand for parsed arguments."""
    if args.timeout <= 0:
        return common.error("--timeout must be positive")
    if args.max_seconds < 0:
        return common.error("--max-seconds must be 0 or more")
    try:
        return run_file(args.file, args.timeout, as_json=args.json,
                        max_seconds=args.max_seconds)
    except KeyboardInterrupt:
        return common.interrupted()
    except BrokenPipeError:       # output piped into head & co.: stop quietly
        return common.broken_pipe(0)


def run_file(path: str, timeout: float = opts.DEFAULT_TIMEOUT, out=None, as_json: bool = False,
             err=None, max_seconds: float = 0.0) -> int:
    """Check the original, then every mutant; print a table and the
    surviving mutants (or one JSON document). Exit code: 0 the run
    completed (survivors are findings, not errors), 1 the original is not
    proved, 2 the input cannot be read, 3 ``max_seconds`` (the whole run's
    wall-clock budget) was spent before every mutant was decided."""
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    budget = progress.Budget(max_seconds)          # the whole run, imports included
    from .. import checker, mutate
    t0 = time.perf_counter()
    try:
        text = checker.read_text(path)
        ms = mutate.mutants(path, text=text)
    except common.DrillsmtError as e:
        print(f"drillsmt mutate: {e}", file=err)
        return EXIT_ERROR
    options = opts.Options(timeout=timeout, deadline=budget.deadline)
    with checker.SolverPool.of(options) as pool:
        return _run(path, text, ms, options, pool, out, as_json, err, t0)


def _run(path, text, ms, options, pool, out, as_json, err, t0) -> int:
    from .. import mutate
    from ..frontend.parser import parse_archive
    verdict, results = mutate.verdict(text, path, options, pool)
    original_s = time.perf_counter() - t0
    if verdict == Verdict.ERROR:
        bad = next(r for r in results if r.verdict == Verdict.ERROR)
        print(f"drillsmt mutate: {bad.message}", file=err)
        return EXIT_ERROR
    if verdict != Verdict.PROVED:
        bad = next(r for r in results if r.verdict != Verdict.PROVED)
        if options.left() == 0 and verdict == Verdict.UNKNOWN:
            print(f"drillsmt mutate: --max-seconds spent before the original was decided "
                  f"({bad.message})", file=err)
            return EXIT_UNDECIDED
        if as_json:
            print(json.dumps({"file": path, "original": str(verdict), "mutants": []}, indent=2),
                  file=out)
        else:
            print(f"{path}: the original is not proved ({bad.message}); mutants of a model "
                  f"that is not proved tell nothing", file=out)
        return EXIT_FAILED
    w_id = max([len("id")] + [len(m.id) for m in ms])
    w_op = max([len("operator")] + [len(m.operator) for m in ms])
    w_desc = max([len("description")] + [len(m.description) for m in ms])
    if not as_json:
        print(f"{path}: original proved ({original_s:.2f} s); {len(ms)} mutants of the "
              f"controller", file=out)
        for n in mutate.notes(parse_archive(text, path)):
            print(f"note: {n}", file=out)
        if ms:
            print(f"{'id':<{w_id}}  {'operator':<{w_op}}  {'description':<{w_desc}}  verdict",
                  file=out, flush=True)
    verdicts: List[Verdict] = []
    budgeted = 0           # mutants the budget left undecided
    with progress.Progress(len(ms), "mutants", progress.shown(as_json) and out is sys.stdout) \
            as bar:
        for m in ms:
            v, rs = mutate.verdict(m.text, f"{path} [{m.id}]", options, pool)
            verdicts.append(v)
            if v == Verdict.UNKNOWN and options.left() == 0:
                budgeted += 1
            bar.step(status=m.id)
            if not as_json:
                shown = f"{v} (reason: {progress.BUDGET})" \
                    if v == Verdict.UNKNOWN and options.left() == 0 else str(v)
                line = f"{m.id:<{w_id}}  {m.operator:<{w_op}}  {m.description:<{w_desc}}  {shown}"
                if out is sys.stdout:
                    bar.print(line)
                else:
                    print(line, file=out, flush=True)
    if budgeted:
        print(f"drillsmt mutate: --max-seconds spent: {budgeted} mutant"
              f"{'s' if budgeted != 1 else ''} unknown (reason: budget)", file=err)
    seconds = time.perf_counter() - t0
    if as_json:
        print(json.dumps({"file": path, "original": str(verdict), "mutants": [
            {"id": m.id, "operator": m.operator, "description": m.description,
             "before": m.before, "after": m.after, "verdict": str(v)}
            for m, v in zip(ms, verdicts)]}, indent=2), file=out)
        return EXIT_UNDECIDED if budgeted else EXIT_PROVED
    survivors = [m for m, v in zip(ms, verdicts) if v == Verdict.PROVED]
    counts: Dict[str, int] = {}
    for v in verdicts:
        if v != Verdict.PROVED:
            counts[str(v)] = counts.get(str(v), 0) + 1
    others = ", ".join(f"{n} {v}" for v, n in sorted(counts.items()))
    print(f"{len(ms)} mutants: {len(survivors)} still proved, {len(ms) - len(survivors)} not "
          f"proved{f' ({others})' if others else ''}; {seconds:.2f} s", file=out)
    if not ms:
        print("no tests or assignments with constants in the controller (the loop bodies "
              "and the HP definitions they use)", file=out)
        return EXIT_PROVED
    print("", file=out)
    if not survivors:
        print("surviving mutants: none (no mutant is proved)", file=out)
        return EXIT_UNDECIDED if budgeted else EXIT_PROVED
    print(f"surviving mutants ({len(survivors)}): still proved after the change, so the part "
          f"changed is not needed for the property (redundant), or the property is weaker "
          f"than intended; a strengthened test only removes runs and is expected to survive",
          file=out)
    for m in survivors:
        print(f"  {m.id}  {m.operator}: {m.description}", file=out)
        print(f"      before: {m.before}", file=out)
        print(f"      after:  {m.after}", file=out)
    return EXIT_UNDECIDED if budgeted else EXIT_PROVED
