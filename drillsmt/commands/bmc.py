"""``python -m drillsmt bmc PATH --depth K``: bounded model checking from the
command line (``dynamics.bmc`` does the work).

What it is for: find a real run of an entry that breaks its postcondition
within K loop iterations, or (``--reach FORMULA``) a run that reaches a
goal, such as the drill coming within a margin of d; print it, write it as
JSON, plot it. ``--params`` fixes the constants to a documented parameter
set (encodings/parameters.toml), ``--initial`` the initial state too, and
``--assume`` adds a condition on the initial state.

What it must never do: say "proved". "No counterexample up to depth K" is a
bounded search, and is printed as such; a run is printed only once the
rigorous re-execution confirmed it.

Each depth's result is printed as it completes; on a terminal a progress
bar shows the depths (never with ``--json``). ``--max-seconds S`` bounds
the whole command: the search stops when it is spent, and what it did not
settle is unknown (reason: budget), exit 3.

Exit codes: 0 no counterexample up to K (with ``--reach``: a witness was
found); 1 a confirmed counterexample (with ``--reach``: no witness up to K);
2 usage error, unreadable input or parameters, a goal that does not parse
or names an unknown symbol; 3 inconclusive (the solver could not settle
some depth, or the model is outside what BMC unrolls); 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
from fractions import Fraction

from .. import options as opts
from .. import progress
from ..errors import DrillsmtError, Unsupported
from . import common

EXIT_OK, EXIT_FOUND, EXIT_UNDECIDED = 0, 1, 3


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("bmc", help="bounded model checking: real runs that break the "
                                          "postcondition (or reach --reach) within K steps")
    p.add_argument("file", metavar="PATH", help="a .kyx archive")
    p.add_argument("--depth", type=int, default=opts.BMC_COMMAND_DEPTH, metavar="K",
                   help="largest number of loop iterations (default 5)")
    p.add_argument("--entry", metavar="NAME", help="the entry to check (default: every entry)")
    p.add_argument("--reach", metavar="FORMULA",
                   help="find a run ending in FORMULA instead of a counterexample")
    p.add_argument("--assume", metavar="FORMULA",
                   help="an extra condition on the initial state")
    p.add_argument("--params", metavar="TOML", nargs="?", const="",
                   help="fix the constants to a parameter set (default file: "
                        "encodings/parameters.toml)")
    p.add_argument("--initial", action="store_true",
                   help="with --params: fix the initial state to the set's too")
    p.add_argument("--timeout", type=float, default=opts.BMC_COMMAND_TIMEOUT, metavar="SECONDS",
                   help="solver time limit per query (default 20)")
    p.add_argument("--seconds", type=float, default=0.0, metavar="SECONDS",
                   help="overall time cap per entry (default: none)")
    p.add_argument("--plot", metavar="PNG", help="plot the run found (first entry with one)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    progress.add_argument(p)
    return p


def _formula(text: str, model, what: str):
    from ..frontend.parser import parse_formula
    from ..frontend.walk import free_symbols
    f = parse_formula(text, f"<{what}>")
    unknown = sorted(free_symbols(f) - set(model.constants) - set(model.state_vars))
    if unknown:
        raise DrillsmtError(f"{what}: unknown name{'s' if len(unknown) > 1 else ''} "
                            f"{', '.join(unknown)} (use the model's constants and variables)")
    return f


def with_assumptions(model, extra):
    """The model with extra assumptions in front of its Problem."""
    from dataclasses import replace
    from ..frontend import ir
    f = model.problem
    for a in reversed(extra):
        f = ir.Imply(a, f)
    return replace(model, problem=f)


def _depth_line(row) -> str:
    extra = f" ({row['note']})" if "note" in row else ""
    pinned = f", {row['pinned_tries']} pinned tries" if "pinned_tries" in row else ""
    return (f"   depth {row['depth']}: {row['status']} in {row['seconds']:.3f} s, "
            f"{row['rounds']} round{'s' if row['rounds'] != 1 else ''}{pinned}{extra}")


def _text(path, model, r, reach, depths: bool = True) -> str:
    """The entry's result; ``depths``: with a line per depth (False: they
    were printed as each completed)."""
    from ..dynamics import bmc
    lines = [f"== {model.name}  [{path}]"] if depths else []
    lines.append(f"   bmc: {r.explanation}  ({r.seconds:.2f} s)")
    if r.status == bmc.FOUND:
        lines.append("   initial state: " + ", ".join(f"{k} = {_show(v)}" for k, v in r.start))
        chosen = [f"{d[1]} := {_show(d[2])}" for d in r.decisions if d[0] == "any"]
        if chosen:
            lines.append("   choices: " + "; ".join(chosen))
        for s in r.steps:
            st = dict(s.state)
            shown = ", ".join(f"{k} = {_short(st[k])}" for k in sorted(st)
                              if k in model.state_vars)
            lines.append(f"   iteration {s.iteration}: flow from t = {float(s.start_time):.6g} "
                         f"for {float(s.duration):.6g}: {shown}")
        what = "reaches" if reach is not None else "violates the postcondition at"
        fin = dict(r.final)
        lines.append(f"   the run {what}: " + ", ".join(f"{k} = {_short(fin[k])}" for k in sorted(fin)
                                                        if k in model.state_vars))
    if depths:
        lines += [_depth_line(row) for row in r.per_depth]
    if r.divisors:
        lines.append(f"   (closed forms assume {', '.join(r.divisors)} non-zero)")
    return "\n".join(lines)


def _short(s: str) -> str:
    """A long exact rational as a decimal, for reading (JSON keeps it exact)."""
    if "/" in s and len(s) > 16 and not s.startswith("["):
        try:
            return f"{float(Fraction(s)):.9g}"
        except (ValueError, ZeroDivisionError):
            return s
    return s


def _show(v) -> str:
    if isinstance(v, Fraction):
        return str(v) if v.denominator == 1 or v.denominator < 1000 else f"{float(v):.9g}"
    return str(v)


def run(args) -> int:
    if args.depth < 0:
        return common.error("--depth must be 0 or more")
    if args.timeout <= 0 or args.seconds < 0 or args.max_seconds < 0:
        return common.error("--timeout must be positive, --seconds and --max-seconds 0 or more")
    budget = progress.Budget(args.max_seconds)
    if args.initial and args.params is None:
        return common.error("--initial needs --params")
    from ..dynamics import bmc
    from ..dynamics import parameters as params
    from ..frontend import ir
    results, out, plotted = [], [], False
    code = EXIT_OK
    try:
        models = common.models(args.file, args.entry)
        for model in models:
            if budget.spent:         # --max-seconds: the entries left are not searched
                r = bmc.BmcResult(bmc.INCONCLUSIVE, 0, f"unknown (reason: {progress.BUDGET}): "
                                                       f"not searched")
                results.append((model, r))
                code = EXIT_UNDECIDED if code == EXIT_OK else code
                if not args.json:
                    print(_text(args.file, model, r, None), flush=True)
                continue
            reach = _formula(args.reach, model, "--reach") if args.reach else None
            extra = [_formula(args.assume, model, "--assume")] if args.assume else []
            if args.params is not None:
                pfile = args.params or params.DEFAULT_FILE
                pset = params.for_model(model.constants, params.load(pfile), None, pfile)
                fixed = dict(pset.constants)
                if args.initial:
                    fixed.update(pset.initial)
                extra += [ir.Cmp("=", ir.Var(k), ir.Number(v)) for k, v in sorted(fixed.items())
                          if k in model.constants or k in model.state_vars]
            if not args.json:        # each depth's line as it completes
                print(f"== {model.name}  [{args.file}]", flush=True)
            bar = progress.Progress(args.depth + 1, "bmc depth", progress.shown(args.json))

            def depth_done(row, bar=bar):
                bar.step(status=f"depth {row['depth']}: {row['status']}")
                if not args.json:
                    bar.print(_depth_line(row))
            try:
                with bar:
                    r = bmc.run(with_assumptions(model, extra), args.depth, reach, args.timeout,
                                budget.cap(args.seconds), pin=args.params is None,
                                on_depth=depth_done)
            except Unsupported as e:
                r = bmc.BmcResult(bmc.INCONCLUSIVE, 0, f"unsupported: {e.construct}")
            if r.status == bmc.INCONCLUSIVE and budget.spent:
                from dataclasses import replace
                r = replace(r, explanation=f"unknown (reason: {progress.BUDGET}, --max-seconds "
                                           f"{args.max_seconds:g} spent): {r.explanation}")
            results.append((model, r))
            if r.status == bmc.FOUND:
                c = EXIT_OK if reach is not None else EXIT_FOUND
            elif r.status == bmc.NONE_UP_TO:
                c = EXIT_FOUND if reach is not None else EXIT_OK
            else:
                c = EXIT_UNDECIDED
            # the worst outcome decides: a counterexample over inconclusive over none
            rank = {EXIT_OK: 0, EXIT_UNDECIDED: 1, EXIT_FOUND: 2}
            code = c if rank[c] > rank[code] else code
            if args.plot and not plotted and r.trace is not None:
                from .simulate import plot
                plot(model, r.trace, args.plot)
                plotted = True
            if not args.json:
                print(_text(args.file, model, r, reach, depths=False), flush=True)
    except DrillsmtError as e:
        return common.error(e)
    except BrokenPipeError:       # output piped into head & co.: stop quietly
        return common.broken_pipe(code)
    except OSError as e:
        return common.os_error(e)
    except KeyboardInterrupt:
        return common.interrupted()
    try:
        if args.json:
            print(json.dumps({"results": [{"file": args.file, "entry": m.name,
                                           "mode": "reach" if args.reach else "counterexample",
                                           **r.to_json()} for m, r in results]},
                             indent=2, sort_keys=True))
        elif args.plot:
            print(f"   plot: {args.plot}" if plotted else "   (no run to plot)")
    except BrokenPipeError:
        common.broken_pipe(code)
    return code
