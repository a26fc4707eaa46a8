"""Command line: ``python -m drillsmt check all | PATH... [--json] [--timeout S] [-j N]``
and ``python -m drillsmt export PATH... --smt2 DIR``.

Exit codes: 0 every entry proved; 1 some entry refuted or unproved;
2 usage error, or a file that could not be read; 3 otherwise (unknown or
unsupported, none refuted). The CLI prints results; it decides nothing.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time

from . import checker, report
from .verdict import EXIT_ERROR, exit_code

ENCODINGS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "encodings")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        print(f"drillsmt: error: {message}", file=sys.stderr)
        sys.exit(EXIT_ERROR)


def _paths(args) -> list:
    out = []
    for p in args:
        if p == "all":
            found = sorted(glob.glob(os.path.join(ENCODINGS, "*.kyx")))
            if not found:
                raise SystemExit(f"drillsmt: no models found in {ENCODINGS}")
            out += [os.path.relpath(f) for f in found]
        elif os.path.isdir(p):
            out += sorted(glob.glob(os.path.join(p, "*.kyx"))) or [p]
        else:
            out.append(p)
    return out


def main(argv=None) -> int:
    ap = _Parser(prog="drillsmt", description="Check KeYmaera X .kyx safety models with Z3.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    c = sub.add_parser("check", help="prove the entries of .kyx archives")
    c.add_argument("paths", nargs="+", metavar="PATH",
                   help="'all' (the models in encodings/), .kyx files or directories")
    c.add_argument("--json", action="store_true", help="print one JSON document")
    c.add_argument("--timeout", type=float, default=checker.DEFAULT_TIMEOUT, metavar="SECONDS",
                   help="solver time limit per obligation (default 10)")
    c.add_argument("-v", "--verbose", action="store_true", help="do not shorten branch names")
    c.add_argument("-j", "--jobs", type=int, default=1, metavar="N",
                   help="solve obligations in N worker processes (default 1; 0: one per core)")
    x = sub.add_parser("export", help="write each obligation as a standalone SMT-LIB 2 file")
    x.add_argument("paths", nargs="+", metavar="PATH", help="'all', .kyx files or directories")
    x.add_argument("--smt2", required=True, metavar="DIR", help="folder to write into")
    args = ap.parse_args(argv)
    if args.command == "export":
        from .export import export
        return export(_paths(args.paths), args.smt2)
    if args.timeout <= 0:
        ap.error("--timeout must be positive")
    if args.jobs < 0:
        ap.error("--jobs must be 0 or more")
    checker.set_jobs(args.jobs or os.cpu_count() or 1)
    t0 = time.perf_counter()
    results = []
    try:
        for path in _paths(args.paths):
            file_results = checker.check_file(path, args.timeout)
            results += file_results
            if not args.json:
                for r in file_results:
                    print(report.entry_text(r, args.verbose), flush=True)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:       # output piped into head & co.: stop quietly
        sys.stderr.close()
        return 0
    finally:
        checker.set_jobs(1)
    if args.json:
        print(report.results_json(results))
    else:
        print(report.summary_text(results, time.perf_counter() - t0))
    return exit_code(r.verdict for r in results)


if __name__ == "__main__":
    sys.exit(main())
