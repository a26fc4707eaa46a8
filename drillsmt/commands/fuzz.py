"""``python -m drillsmt fuzz PATH...``: Hypothesis search for unsafe runs.

What it is for: an independent check of every proof (a proved model must
have no confirmed violation) and a fast way to find real crossings in a
model that does not prove. The engine is ``dynamics.fuzz``; this module
reads the files, prints, writes JSON and reports.

Exit codes: 0 no confirmed violation; 1 a confirmed violation; 2 usage
error or unreadable input; 3 ``--max-seconds`` was spent before every entry
was fuzzed (a campaign ends after the run going on at the deadline, and
skips its batch phase; the entries cut short or not started are listed as
unknown, reason: budget); 130 interrupted. On a terminal a bar shows each
entry's Hypothesis examples.

What it must never do: say a model is safe. "No violation in N runs" is
what it reports; only ``check`` proves. A violation is called real only
after the rigorous re-check (``dynamics.replay.confirm_point``).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import List

from .. import options as opts
from .. import progress
from . import common

EXIT_NONE, EXIT_FOUND, EXIT_UNDECIDED = 0, 1, 3


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("fuzz", help="search for runs that violate the postcondition "
                                           "or the loop invariant (Hypothesis)")
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="'all' (the models in encodings/), .kyx files or directories")
    p.add_argument("--examples", type=int, default=opts.FUZZ_EXAMPLES, metavar="N",
                   help=f"Hypothesis examples per entry, the first phase (default "
                        f"{opts.FUZZ_EXAMPLES}; 0: batch phase only)")
    p.add_argument("--seed", type=int, default=opts.FUZZ_SEED, metavar="S",
                   help=f"Hypothesis seed (default {opts.FUZZ_SEED})")
    p.add_argument("--depth", type=int, default=opts.FUZZ_DEPTH, metavar="K",
                   help=f"most loop iterations per run (default {opts.FUZZ_DEPTH})")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--report", metavar="DIR", help="write a report per violation found")
    p.add_argument("--batch", type=int, metavar="LANES", default=opts.FUZZ_LANES,
                   help=f"the second phase, when Hypothesis found no confirmed violation of the "
                        f"postcondition: LANES random runs in one vectorised simulation, "
                        f"candidates confirmed one by one (default {opts.FUZZ_LANES}; 0: "
                        f"Hypothesis only)")
    progress.add_argument(p)
    return p


def _short(name: str) -> str:
    return name if len(name) <= 30 else name[:29] + "…"


def result_json(r) -> dict:
    v = r.violation
    return {
        "file": r.file, "entry": r.entry, "seed": r.seed, "examples": r.examples,
        "engine": r.engine, "phases": list(r.phases), "lanes": r.lanes,
        "examples_to_find": r.examples_to_find,
        "seconds_to_find": None if r.seconds_to_find is None else round(r.seconds_to_find, 3),
        "drawn": r.drawn, "acceptance": round(r.acceptance, 4), "steps": r.steps,
        "seconds": round(r.seconds, 3), "artefacts": r.artefacts, "repaired": r.repaired,
        "message": r.message,
        "violation": None if v is None else {
            "kind": v.kind, "confirmed": v.confirmed, "explanation": v.explanation,
            "violated": v.violated, "at": v.at_time,
            "values": {k: str(x) for k, x in v.values},
            "trace": [{"time": p.time, "state": {k: float(x) for k, x in p.state},
                       "label": p.label} for p in v.trace.points],
        },
    }


def result_text(r) -> str:
    head = f"== {r.entry}  [{r.file}]"
    phases = {("hypothesis", "batch"): f" (Hypothesis, then a batch of {r.lanes} lanes)",
              ("batch",): f" (a batch of {r.lanes} lanes)"}.get(r.phases, "")
    stats = (f"{r.examples} runs from {r.drawn} drawn initial states{phases} (acceptance "
             f"{100 * r.acceptance:.0f}%), {r.steps} flows, seed {r.seed}, {r.seconds:.1f} s")
    v = r.violation
    if v is None:
        lines = [head, f"   no violation found in {stats} (this is not a proof)"]
        if r.message:
            lines.append(f"   {r.message}")
        return "\n".join(lines)
    first = (f"first found by the {r.engine} phase after {r.examples_to_find} runs "
             f"({r.seconds_to_find:.1f} s); " if r.examples_to_find is not None else "")
    lines = [head, f"   VIOLATION of the {v.kind}: {v.explanation}",
             f"   {first}{stats} in all, shrinking included",
             "   initial state (shrunk): " + ", ".join(f"{k} = {x}" for k, x in v.values)]
    from ..explain import decisions
    ds = decisions(v.trace, given="a drawn duration", upto=v.decisions())
    if ds:
        lines.append("   run: " + "; ".join(ds))
    return "\n".join(lines)


def _report(model, r, directory: str) -> List[str]:
    """The same report as ``check --report``, for the fuzzed run."""
    from ..dynamics import replay as rp
    from ..dynamics.fuzz import loop_invariant
    from ..dynamics.simulate import problem_parts
    from ..logic.obligations import Obligation, Replay
    from ..report import report_names, write_entry_report
    from ..results import Value
    from ..verdict import Counterexample, EntryResult, ObligationResult, Verdict
    v = r.violation
    assumptions, program, post = problem_parts(model.problem)
    inv = loop_invariant(program)
    ob = Obligation("F1", "fuzz", "a run found by fuzz", (assumptions,), post,
                    replay=Replay(program, (), (), inv, post, assumptions))
    state = tuple((k, Value.of(x)) for k, x in v.values)
    genuine = v.confirmed and v.kind == "postcondition"
    cls = rp.GENUINE if genuine else rp.STEP if v.confirmed else rp.NONE
    cex = Counterexample(obligation="F1", branch=ob.branch, state=state, genuine=genuine,
                         explanation=v.explanation, initial=tuple(k for k, _ in state),
                         classification=cls, replay_explanation=v.explanation, run=v.trace,
                         violated=v.violated)
    verdict = Verdict.REFUTED if genuine else Verdict.UNPROVED
    e = EntryResult(file=r.file, entry=r.entry, verdict=verdict, seconds=r.seconds,
                    message=f"fuzz: {v.explanation}",
                    obligations=(ObligationResult(obligation=ob, status="invalid", seconds=0.0,
                                                  reason="", model=state),),
                    counterexample=cex)
    [base] = report_names([e])
    return write_entry_report(e, directory, base)


def run(args) -> int:
    if args.examples < 0 or args.batch < 0 or args.depth < 1 or not (args.examples or args.batch):
        return common.error("--depth must be at least 1, --examples and --batch at least 0, "
                            "and not both 0")
    if args.max_seconds < 0:
        return common.error("--max-seconds must be 0 or more")
    budget = progress.Budget(args.max_seconds)
    from ..dynamics import fuzz as fz         # Hypothesis and numpy: only for this command
    if args.report is not None:
        from ..report import ReportError, prepare_dir
        try:
            prepare_dir(args.report)
        except ReportError as e:
            return common.error(e)
    results, rc, left_out = [], EXIT_NONE, []
    show = progress.shown(args.json)
    bar = progress.Progress(None, "fuzz", False)
    try:
        for path, model in common.each_model(args.paths):
            bar.close()          # one bar per entry: its Hypothesis examples
            bar = progress.Progress(args.examples or None, _short(model.name), show)
            if budget.spent:         # --max-seconds: the entries left are not fuzzed
                left_out.append({"file": path, "entry": model.name, "verdict": "unknown",
                                 "reason": progress.BUDGET})
                if not args.json:
                    bar.print(f"== {model.name}  [{path}]\n   not fuzzed: unknown "
                              f"(reason: {progress.BUDGET})")
                continue
            r = fz.fuzz_campaign(model, args.examples, args.seed, args.depth, path, args.batch,
                                 deadline=budget.deadline, on_example=bar.step)
            if budget.spent and not (r.violation is not None and r.violation.confirmed):
                # the campaign was cut short: no violation in the runs made
                # says even less than usual
                left_out.append({"file": path, "entry": model.name, "verdict": "unknown",
                                 "reason": progress.BUDGET, "runs": r.examples})
            results.append(r)
            if r.violation is not None and r.violation.confirmed:
                rc = EXIT_FOUND
                if args.report is not None:
                    _report(model, r, args.report)
            if not args.json:
                bar.print(result_text(r) + (f"\n   stopped: --max-seconds spent; unknown "
                                            f"(reason: {progress.BUDGET})"
                                            if left_out and left_out[-1]["entry"] == model.name
                                            and left_out[-1]["file"] == path else ""))
    except common.DrillsmtError as e:
        return common.error(e)
    except KeyboardInterrupt:
        return common.interrupted()
    finally:
        bar.close()
    if args.json:
        doc = {"results": [result_json(r) for r in results]}
        if left_out:
            doc["not_fuzzed"] = left_out
        print(json.dumps(doc, sort_keys=True))
    if left_out:
        print(f"drillsmt fuzz: --max-seconds {args.max_seconds:g} spent: {len(left_out)} "
              f"entr{'y' if len(left_out) == 1 else 'ies'} not fuzzed or cut short "
              f"(reason: budget)", file=sys.stderr)
        if rc == EXIT_NONE:
            rc = EXIT_UNDECIDED
    return rc
