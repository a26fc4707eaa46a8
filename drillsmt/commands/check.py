"""``python -m drillsmt check all | PATH...``: prove the entries of .kyx
archives and print a verdict per entry: one line each and a summary by
default, the obligation tables with ``-v``, the summary alone with ``-q``
(``--json``: one JSON document; ``--junit FILE``: JUnit XML as well, see
``drillsmt.junit``). On a terminal a progress bar runs over the files
(``drillsmt.progress``). ``--max-seconds S`` bounds the whole run: what is
not decided by then is unknown (reason: budget), exit 3.

``--report DIR`` also writes, for every entry that is not proved, a Markdown
report DIR/<file-stem>--<entry>.md with PNG plots of the replayed run next
to it, and DIR/index.md listing all entries; with it, replays may integrate
flows numerically for a better classification (that never changes a
verdict). ``--certificate FILE`` writes the obligations of every proved
entry as one SMT-LIB script for any solver to re-check
(``drillsmt.certificate``).

``--expect`` (implied by ``all``) judges each entry by the verdict its
Description states (``Expected: refuted.`` or ``Expected: unproved.``, the
convention of encodings/flawed; otherwise ``proved``): an entry that gets
its stated verdict counts as passing for the exit code, one that gets a
better or worse one as failing. The verdicts printed and written stay the
checker's own.

Exit codes: 0 every entry proved (with ``--expect``: got its stated verdict); 1 some entry refuted or unproved; 2 usage
error, a file that could not be read, a report folder, certificate or
JUnit file that cannot be written, or ``--solver S`` with S not installed
(``portfolio`` goes on without it); 3 otherwise (unknown or unsupported,
none refuted; a spent ``--max-seconds`` among them); 130 interrupted (the
entries decided before are still printed).

What it must never do: decide a verdict. The checker decides; this module
builds the run's ``Options``, prints and writes what the checker returned.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time

from .. import options as opts
from .. import progress
from . import common


def add_parser(subparsers) -> argparse.ArgumentParser:
    c = subparsers.add_parser("check", help="prove the entries of .kyx archives")
    c.add_argument("paths", nargs="+", metavar="PATH",
                   help="'all' (the models in encodings/), .kyx files or directories")
    c.add_argument("--entry", action="append", metavar="NAME",
                   help="check only the entry named NAME (repeatable; '*' and '?' match "
                        "any text and any one character; default: every entry)")
    c.add_argument("--json", action="store_true", help="print one JSON document")
    c.add_argument("--timeout", type=float, default=opts.DEFAULT_TIMEOUT, metavar="SECONDS",
                   help="solver time limit per obligation (default 10)")
    c.add_argument("-v", "--verbose", action="count", default=0,
                   help="per entry its obligation table, notes, sanity and counterexample "
                        "(-vv: and do not shorten branch names)")
    c.add_argument("-q", "--quiet", action="store_true",
                   help="print only the summary line")
    c.add_argument("--junit", metavar="FILE",
                   help="also write the verdicts as JUnit XML (one testcase per entry) for CI")
    c.add_argument("--expect", action="store_true",
                   help="judge each entry by the verdict its Description states "
                        "('Expected: refuted.'); implied by 'all'")
    progress.add_argument(c)
    c.add_argument("-j", "--jobs", type=int, default=None, metavar="N",
                   help="solve obligations in N worker processes (default 2, or 1 with "
                        "--solver portfolio or --cross-check, which start workers of their "
                        "own per solver; 0: one per core)")
    c.add_argument("--search", type=float, default=opts.SEARCH_SECONDS, metavar="SECONDS",
                   help="cap on the falsification search per entry that is not proved "
                        f"(default {opts.SEARCH_SECONDS:g}; 0: no search)")
    c.add_argument("--certificate", metavar="FILE",
                   help="write the obligations of every proved entry as one SMT-LIB script "
                        "(one block per obligation, each expected unsat)")
    c.add_argument("--bmc", type=int, default=opts.BMC_DEPTH, metavar="K",
                   help="cap on the bounded model checking depth on entries not proved: "
                        f"the depth grows from 0 while {opts.BMC_QUERIES} Z3 queries last "
                        f"(default cap {opts.BMC_DEPTH}; 0: none)")
    c.add_argument("--solver", choices=opts.SOLVER_CHOICES, default="z3",
                   help="who decides the obligations (portfolio: all available ones, the "
                        "first definitive answer wins; default z3)")
    c.add_argument("--cross-check", action="store_true",
                   help="with --solver portfolio: wait for every solver, every disagreement "
                        "an error")
    c.add_argument("--memory", type=int, default=0, metavar="MB",
                   help="memory bound per solver process in MB (default: none)")
    c.add_argument("--no-synthesis", action="store_true",
                   help="do not try synthesised cuts and invariants on entries not proved")
    c.add_argument("--ignore-annotations", action="store_true",
                   help="check as if the files had no @invariant annotations and no Tactic")
    c.add_argument("--report", metavar="DIR",
                   help="write a Markdown report with plots for each entry not proved, "
                        "and DIR/index.md")
    return c


def options_of(args, budget: "progress.Budget | None" = None) -> opts.Options:
    """The run's options from the parsed arguments (already validated);
    ``budget``: the run's --max-seconds, started when the command started
    (default: now)."""
    return opts.Options(timeout=args.timeout, search=args.search, bmc_depth=args.bmc,
                        explain=args.report is not None, solver=args.solver,
                        cross_check=args.cross_check,
                        memory_mb=args.memory, jobs=jobs_of(args),
                        synthesis=not args.no_synthesis,
                        ignore_annotations=args.ignore_annotations,
                        # the float runs are shown only by --json, -v and --report
                        traces=bool(args.json or args.verbose or args.report is not None),
                        report_dir=args.report, certificate=args.certificate,
                        deadline=(budget or progress.Budget(args.max_seconds)).deadline)


DEFAULT_JOBS = 2


def jobs_of(args) -> int:
    """The number of solver workers: ``--jobs`` as given (0: one per
    processor), else ``DEFAULT_JOBS``, the same on every machine. A
    counterexample is the model Z3 finds, and that depends on what the
    worker parsed before it (the terms' ids order nlsat's variables): a
    default taken from the machine's processors would give one machine's
    run other counterexamples than another's. Two, because ``check
    all``'s some sixty batches are small and a second worker solves half
    of each while the first solves the other half: 0.95 s against 1.11 s
    on 2 idle processors (medians of 7 alternating runs); with the
    processors busy with other work it gains nothing (4% slower in one run
    at a load of 2.8). More gain little on batches so small. A portfolio
    or a cross-check already starts one worker per solver."""
    if args.jobs is not None:
        return args.jobs or os.cpu_count() or 1
    if args.solver == "portfolio" or args.cross_check:
        return 1
    return DEFAULT_JOBS


def _usage(args):
    """The first usage error of the arguments, or None."""
    if args.timeout <= 0:
        return "--timeout must be positive"
    if args.jobs is not None and args.jobs < 0:
        return "--jobs must be 0 or more"
    if args.search < 0:
        return "--search must be 0 or more"
    if args.bmc < 0:
        return "--bmc must be 0 or more"
    if args.memory < 0:
        return "--memory must be 0 or more"
    if args.cross_check and args.solver != "portfolio":
        return "--cross-check needs --solver portfolio"
    if args.max_seconds < 0:
        return "--max-seconds must be 0 or more"
    if args.quiet and args.verbose:
        return "-q and -v exclude each other"
    return None


def run(args) -> int:
    budget = progress.Budget(args.max_seconds)     # the whole command, imports included
    from .. import certificate, checker, report
    from ..backends import solvers
    from ..results import exit_code
    bad = _usage(args)
    if bad is not None:
        args.usage_error(bad)
    if args.report is not None:
        try:
            report.prepare_dir(args.report)
        except report.ReportError as e:
            return common.error(e)
    if args.certificate is not None:
        try:
            certificate.prepare(args.certificate)
        except certificate.CertificateError as e:
            return common.error(e)
    if args.junit is not None:
        from .. import junit
        try:
            junit.prepare(args.junit)
        except junit.JUnitError as e:
            return common.error(e)
    if args.solver != "portfolio" and solvers.missing(args.solver):
        return common.error(f"solver {args.solver}: {solvers.missing(args.solver)}")
    if args.solver == "portfolio":
        for n in solvers.NAMES:
            if solvers.missing(n):
                print(f"drillsmt: portfolio without {n}: {solvers.missing(n)}", file=sys.stderr)
    options = options_of(args, budget)
    args.expect = args.expect or "all" in args.paths
    stated_of: dict = {}         # file -> its stated verdicts, read once

    def stated(path):
        if path not in stated_of:
            stated_of[path] = _stated(path)
        return stated_of[path]
    t0 = time.perf_counter()
    results = []
    files = common.paths(args.paths)
    only = None
    if args.entry:
        only, unmatched = _selection(args.entry, files)
        if unmatched:
            return common.error(unmatched)
    bar = progress.Progress(len(files), "check", progress.shown(args.json))
    try:
        with checker.SolverPool.of(options) as pool, bar:
            for path in files:
                bar.status(os.path.basename(path))
                file_results = checker.check_file(path, options=options, pool=pool, only=only)
                results += file_results
                bar.step()
                if not args.json and not args.quiet:
                    says = stated(path) if args.expect else {}
                    for k in range(len(results) - len(file_results), len(results)):
                        line = _entry(results[k], args, results[:k + 1])
                        if says.get(results[k].entry) == results[k].verdict:
                            line += f"  [{results[k].verdict} as its Description states]"
                        bar.print(line)
    except KeyboardInterrupt:
        # what was decided before the interrupt, then the documented code
        if args.json:
            print(report.results_json(results))
        elif results:
            print(report.summary_text(results, time.perf_counter() - t0))
        return common.interrupted(f"interrupted: {len(results)} "
                                  f"entr{'y' if len(results) == 1 else 'ies'} decided before it")
    except BrokenPipeError:       # output piped into head & co.: stop quietly
        return common.broken_pipe(0)
    for r in results:
        if solvers.DISAGREE in r.message:     # loudly: a solver is wrong
            print(f"drillsmt: {r.file}: {r.entry}: {r.message}", file=sys.stderr)
    written = None
    if args.report is not None:
        try:
            written = report.write_reports(results, args.report)
        except report.ReportError as e:
            return common.error(e)
        except RecursionError:
            return common.error("a model is nested too deeply to write its report")
    if args.certificate is not None:
        try:
            certified = certificate.write_certificate(results, args.certificate)
        except certificate.CertificateError as e:
            return common.error(e)
        except RecursionError:
            return common.error("a model is nested too deeply to write its certificate")
        if not args.json and not args.quiet:
            print(f"certificate: {args.certificate} ({certified} obligations)")
    wall = time.perf_counter() - t0
    if args.junit is not None:
        from .. import junit
        try:
            junit.write_junit(results, wall, args.junit,
                              [_judged(r, stated(r.file)) for r in results]
                              if args.expect else None)
        except junit.JUnitError as e:
            return common.error(e)
    undecided = sum(1 for r in results if _budget(r))
    if undecided:
        print(f"drillsmt: --max-seconds {args.max_seconds:g} spent: {undecided} "
              f"entr{'y' if undecided == 1 else 'ies'} unknown (reason: budget)", file=sys.stderr)
    if args.json:
        print(report.results_json(results))
    elif args.quiet:
        print(report.summary_text(results, wall))
    else:
        print(report.summary_text(results, wall))
        if args.junit is not None:
            print(f"junit: {args.junit}")
        if written is not None:
            pages = sum(1 for w in written if w.endswith(".md")) - 1
            print(f"report: {os.path.join(args.report, 'index.md')} "
                  f"({pages} entry report{'s' if pages != 1 else ''})")
    if not args.expect:
        return exit_code(r.verdict for r in results)
    return exit_code(_judged(r, stated(r.file)) for r in results)


def _selection(patterns, files):
    """(accepts(name), message): the entry names ``--entry`` selects (exact
    names, or shell-style patterns with '*' and '?'), and a message naming
    a pattern that matches no entry of ``files`` with the names there are
    (None when each matches one)."""
    import fnmatch
    from ..frontend.parser import parse_archive
    from ..checker import read_text
    names = []
    for path in files:
        try:
            archive = parse_archive(read_text(path), path, recover=True)
        except Exception:     # noqa: BLE001 - check reports the file's own error
            continue
        names += [e.name for e in archive.in_order() if e.name not in names]

    def accepts(name: str) -> bool:
        return any(name == p or fnmatch.fnmatchcase(name, p) for p in patterns)
    for p in patterns:
        if not any(n == p or fnmatch.fnmatchcase(n, p) for n in names):
            shown = ", ".join(repr(n) for n in names[:12])
            more = f" and {len(names) - 12} more" if len(names) > 12 else ""
            return accepts, (f"--entry {p!r}: no entry of the files given has that name "
                             f"(there are: {shown}{more})" if names else
                             f"--entry {p!r}: the files given have no entry")
    return accepts, None


_EXPECTED = re.compile(r"\bExpected:\s*(proved|refuted|unproved)\.", re.I)
# A Description can match _EXPECTED only if the file's text holds the word
# (case as there) or an escape that the parser decodes into letters
# (``parser.string``: unicode_escape's \x, \u, \U, \N and octal escapes)
_MAY_STATE = re.compile(r"expected", re.I)
_LETTER_ESCAPE = re.compile(r"\\[xuUN0-7]")


def _stated(path: str) -> dict:
    """Entry name -> the verdict its Description states, for the entries of
    ``path`` that state one (``Expected: refuted.``); {} for a file that
    cannot be read (its entries were reported as errors already)."""
    from ..frontend.parser import parse_archive
    from ..checker import read_text
    from ..verdict import Verdict
    try:
        text = read_text(path)
        if not _MAY_STATE.search(text) and not _LETTER_ESCAPE.search(text):
            return {}        # no Description can state one: no second parse of the file
        archive = parse_archive(text, path, recover=True)
    except Exception:        # noqa: BLE001 - only the expectation is lost
        return {}
    out = {}
    for e in archive.entries:
        m = _EXPECTED.search(getattr(e, "description", "") or "")
        if m:
            out[e.name] = Verdict[m.group(1).upper()]
    return out


def _judged(r, stated: dict):
    """The verdict that counts for the exit code under ``--expect``: the
    stated one met counts as proved, a stated refutation or failure that
    did not happen as unproved (a model believed unsafe that is not refuted
    is news), entries stating nothing as they are."""
    want = stated.get(r.entry)
    if want is None or want == r.verdict.PROVED:
        return r.verdict
    if r.verdict == want:
        return r.verdict.PROVED
    if r.verdict in (r.verdict.ERROR, r.verdict.UNKNOWN, r.verdict.UNSUPPORTED):
        return r.verdict
    return r.verdict.UNPROVED


def _budget(r) -> bool:
    """Was ``r`` left undecided by ``--max-seconds``?"""
    return r.verdict == r.verdict.UNKNOWN and (
        r.message.endswith(f": {progress.BUDGET}")
        or r.message.startswith(f"unknown: {progress.BUDGET} ("))


def _entry(r, args, so_far) -> str:
    """An entry as printed: one line (default), or its tables (-v, -vv)."""
    from .. import report
    if args.verbose:
        return report.entry_text(r, args.verbose > 1)
    page = None
    if args.report is not None and r.verdict != r.verdict.PROVED:
        page = os.path.join(args.report, report.report_names(so_far)[-1] + ".md")
    return report.entry_line(r, page)
