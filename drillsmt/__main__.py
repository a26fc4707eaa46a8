"""``python -m drillsmt`` and the installed ``drillsmt`` script (``run``):
the command line (``drillsmt.cli``).

A command that returns has printed and written everything and closed its
files; the process then leaves without the interpreter's teardown
(``os._exit`` after the exit functions and a flush of the standard
streams). Freeing the sympy and Z3 objects one by one takes about half a
second after ``check all`` and changes nothing: the operating system
reclaims the memory at once. The interpreter exits as usual where that
cannot be done cleanly: when this module is not the program itself (run
by a profiler or another tool through ``runpy``, which has work of its own
left), when a thread other than the main one is alive, or when a standard
stream does not flush (a closed pipe: the usual exit reports it).

What it must never do: leave before the command's output is flushed and
the exit functions have run, or exit with another code than the command's.
"""

import atexit
import gc
import os
import sys
import threading


def _collect_less() -> None:
    """A command allocates a few hundred thousand objects that mostly live
    until it ends (sympy's caches, the IR, parsed Z3 formulas): with the
    default thresholds the collector traverses them some 250 times (0.1-0.15
    s of a ``check all``). Collected as usual, only less often; set only
    where this module is the program, never on import by a tool."""
    gc.set_threshold(50_000, 20, 10)


if __name__ == "__main__":        # (also under runpy, a profiler's: harmless)
    _collect_less()

from .cli import main  # noqa: E402


def _leave(code, program: bool) -> None:
    code = 0 if code is None else code
    # atexit has no public way to run its functions early: its private one,
    # where this Python has it; else the usual (slower, equally right) exit
    run_exit_functions = getattr(atexit, "_run_exitfuncs", None)
    if not program or not isinstance(code, int) or threading.active_count() > 1 \
            or run_exit_functions is None:
        sys.exit(code)
    run_exit_functions()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        sys.exit(code)
    os._exit(code)


def run() -> None:
    """The installed ``drillsmt`` script's entry point (pyproject.toml): the
    program itself, as ``python -m drillsmt`` is."""
    _collect_less()
    _leave(main(), True)


if __name__ == "__main__":
    # the program, unless a tool runs this module through runpy (then
    # ``__main__`` is the tool's own module, with work of its own left)
    _spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    _leave(main(), _spec is not None and _spec.name == "drillsmt.__main__")
