"""``python -m drillsmt monitor FILE --lang python|c -o DIR``: a runtime
monitor of the model's controller (ModelPlex's controller monitor).

What it is for: deploying a verified model. The generated code
(``drillsmt.monitor``) checks each decision of a real controller against
the model's controller (the loop body before its ODE): ``monitor(pre,
choice)`` is true when some run of the model's controller with those
choices passes all of its tests. ``--lang python`` writes DIR/NAME.py
(standalone: only ``math`` and ``fractions``); ``--lang c`` writes
DIR/NAME.h and DIR/NAME.c (C99, no library beyond the standard headers).
NAME is ``monitor_<file stem>`` unless ``--name`` gives one. Floating-point
comparisons use outward-rounded interval arithmetic: the monitor never
accepts a decision the exact guard rejects (drillsmt/monitor.py says why).

What it must never do: decide or change a verdict, or leave half-written
files. The monitor mirrors the model's controller whatever its verdict: it
is worth what the model's proof is worth (`check` the model first).

Exit codes: 0 written; 2 usage error, unreadable input, a controller the
generator cannot translate, or a folder that cannot be written.
"""

from __future__ import annotations

import argparse
import os
import re

from . import common


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("monitor", help="generate a runtime monitor (Python or C99) of "
                                              "a model's controller")
    p.add_argument("file", metavar="FILE", help="a .kyx archive")
    p.add_argument("--lang", choices=("python", "c"), default="python",
                   help="language of the monitor (default python)")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="folder to write into")
    p.add_argument("--entry", metavar="NAME", help="the entry (default: the first)")
    p.add_argument("--name", metavar="IDENT",
                   help="module / C function name (default monitor_<file stem>)")
    return p


def run(args) -> int:
    from ..monitor import generate, module_name
    from ..report import atomic_write
    name = args.name or module_name(args.file)
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        return common.error(f"--name {name!r}: expected an identifier (letters, digits, _)")
    try:
        [model] = common.models(args.file, args.entry, first=True)
        files = generate(model, "py" if args.lang == "python" else "c", name, args.file)
    except common.DrillsmtError as e:
        return common.error(e)
    try:
        os.makedirs(args.out, exist_ok=True)
        for fname, text in files.items():
            atomic_write(os.path.join(args.out, fname), text.encode())
    except OSError as e:
        return common.os_error(e)
    for fname in files:
        print(os.path.join(args.out, fname))
    return 0
