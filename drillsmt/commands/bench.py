"""``python -m drillsmt bench``: solver timings on every obligation and the
corpus scoreboard (``drillsmt.bench`` does the work; see it for what is
measured and written).

Exit codes: 0 done, no contradiction and no disagreement; 1 some solvers
disagree on an obligation or a verdict contradicts SOURCES.md; 2 usage
error or an unwritable output folder; 3 ``--max-seconds`` was spent before
everything was timed (what was not is named; reason: budget); 130
interrupted.

What it must never do: decide a verdict (the checker does) or change one
to make the scoreboard agree.
"""

from __future__ import annotations

import argparse
import os

from .. import options as opts
from .. import progress
from . import common


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("bench", help="time every obligation on every solver; "
                                            "corpus scoreboard")
    p.add_argument("--corpus", metavar="DIR", help="also a directory of .kyx archives "
                                                   "(its SOURCES.md says what to expect)")
    p.add_argument("-n", "--repeats", type=int, default=opts.BENCH_REPEATS, metavar="N",
                   help="runs per obligation and solver on the models (default 3; "
                        "corpus obligations run once)")
    p.add_argument("--timeout", type=float, default=opts.BENCH_TIMEOUT, metavar="SECONDS",
                   help="hard limit per query (default 2)")
    p.add_argument("--out", default=opts.BENCH_RESULTS, metavar="DIR",
                   help="where the tables and the plot go (default benchmarks/results)")
    p.add_argument("--models", nargs="+", metavar="FILE",
                   help="model archives to time (default: encodings/*.kyx)")
    p.add_argument("--no-floor", action="store_true",
                   help="skip timing check all against the import floor")
    p.add_argument("--no-plot", action="store_true", help="no PNG")
    progress.add_argument(p)
    return p


def run(args) -> int:
    if args.repeats < 1:
        return common.error("--repeats must be at least 1")
    if args.timeout <= 0:
        return common.error("--timeout must be positive")
    if args.max_seconds < 0:
        return common.error("--max-seconds must be 0 or more")
    args.budget = progress.Budget(args.max_seconds)
    for m in args.models or []:
        if not os.path.isfile(m):
            return common.error(f"{m}: no such file")
    if args.corpus and not os.path.isdir(args.corpus):
        return common.error(f"{args.corpus}: not a directory")
    from .. import bench
    try:
        return bench.run(args)
    except KeyboardInterrupt:
        return common.interrupted("bench: interrupted")
