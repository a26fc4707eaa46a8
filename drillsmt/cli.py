"""Command line: builds the parser from ``drillsmt.commands`` and dispatches.

    python -m drillsmt check all | PATH... [--json] [--timeout S] [-v|-vv|-q] [-j N] [--bmc K]
                       [--report DIR] [--junit FILE] [--max-seconds S]
                       [--certificate FILE] [--solver z3|cvc5|yices|portfolio] [--memory MB]
                       [--no-synthesis] [--ignore-annotations]
    python -m drillsmt export PATH... --smt2 DIR
    python -m drillsmt bench [--corpus DIR] [-n N] [--timeout S] [--out DIR] [--max-seconds S]
    python -m drillsmt mutate FILE [--timeout S] [--json] [--max-seconds S]
    python -m drillsmt fuzz PATH... [--examples N] [--seed S] [--depth K] [--json] [--report DIR]
                       [--max-seconds S]
    python -m drillsmt simulate FILE [--params TOML] [--iterations N] [--duration S] [--plot PNG] [--json]
    python -m drillsmt bmc PATH [--depth K] [--reach F] [--assume F] [--params [TOML] [--initial]] [--plot PNG] [--json]
                       [--max-seconds S]
    python -m drillsmt upgrade FILE
    python -m drillsmt monitor FILE --lang python|c -o DIR [--entry NAME] [--name IDENT]

Each command is a module of ``drillsmt.commands`` (its parser, its run, its
exit codes in its docstring); they share ``commands.common`` for finding
and reading archives, errors and Ctrl-C. A usage error exits 2 with the
usage line; Ctrl-C exits 130.

What it must never do: import an engine. Building the parsers loads the
command modules and ``drillsmt.options`` only; the command's ``run``
imports what it drives, so ``check`` never loads Hypothesis or matplotlib,
and ``--help`` loads no solver. The CLI prints results; it decides nothing.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys

from .commands import NAMES
from .options import RECURSION_LIMIT
from .results import EXIT_ERROR


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        print(f"drillsmt: error: {message}", file=sys.stderr)
        sys.exit(EXIT_ERROR)


def command(name: str):
    """The module of command ``name`` (``drillsmt.commands.<name>``)."""
    return importlib.import_module(f".commands.{name}", __package__)


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="drillsmt", description="Check KeYmaera X .kyx safety models with Z3.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in NAMES:
        p = command(name).add_parser(sub)
        p.set_defaults(usage_error=ap.error)    # exits 2 with the usage line
    return ap


@contextlib.contextmanager
def _deep_inputs():
    # deep inputs (thousands of conjuncts or statements) recurse deeply in
    # the checker and in the writers of reports and certificates
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, RECURSION_LIMIT))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    with _deep_inputs():
        try:
            return command(args.command).run(args)
        except KeyboardInterrupt:
            # commands that print what they decided before Ctrl-C catch it
            # themselves; for the others: the message and the code, no traceback
            from .commands.common import interrupted
            return interrupted()
        except BrokenPipeError:
            # output piped into head & co. that closed early, wherever a
            # command was printing: stop quietly, as the commands do
            from .commands.common import broken_pipe
            return broken_pipe(0)


if __name__ == "__main__":
    sys.exit(main())
