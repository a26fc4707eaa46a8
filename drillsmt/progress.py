"""Progress on a terminal, and the wall-clock budget of a command.

``Progress`` shows a bar (tqdm) on stderr while a command works through
many items (entries, depths, examples, mutants, benchmark runs), and only
when stderr is a terminal and the command does not print JSON: pipes, CI
logs and JSON documents never carry it. tqdm is imported only when a bar
is shown, so that a plain run loads nothing for it. ``Progress.print``
writes a result line on stdout without tearing the bar.

``Budget`` is ``--max-seconds S``: the instant (``time.monotonic()``) the
whole command must end by; commands ask it how much is left and say
``budget`` for what it left undecided.

What it must never do: decide, change or hide a result. It only shows how
far the work is.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Optional

from .results import BUDGET  # noqa: F401 - the reason given for what the budget left undecided


def shown(json_output: bool = False, stream=None) -> bool:
    """Whether to show progress: stderr is a terminal, the output is not
    JSON, and ``DRILLSMT_NO_PROGRESS`` is not set."""
    stream = stream if stream is not None else sys.stderr
    if json_output or os.environ.get("DRILLSMT_NO_PROGRESS"):
        return False
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class Progress:
    """A bar over ``total`` items (None: unknown), or nothing."""

    def __init__(self, total: Optional[int], what: str, enabled: bool):
        self._bar = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:           # a missing extra costs the bar, nothing else
                tqdm = None
            if tqdm is not None:
                self._bar = tqdm(total=total, desc=what, file=sys.stderr, leave=False,
                                 dynamic_ncols=True, mininterval=0.2)

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def step(self, n: int = 1, status: str = "") -> None:
        """``n`` items done; ``status``: what is being worked on now."""
        if self._bar is not None:
            if status:
                self._bar.set_postfix_str(status[:60], refresh=False)
            self._bar.update(n)

    def status(self, text: str) -> None:
        if self._bar is not None:
            self._bar.set_postfix_str(text[:60])

    def print(self, line: str) -> None:
        """A result line on stdout, above the bar."""
        if self._bar is not None and sys.stdout.isatty():
            self._bar.write(line, file=sys.stdout)
            sys.stdout.flush()
        else:
            print(line, flush=True)

    def note(self, line: str) -> None:
        """A status line on stderr, above the bar."""
        if self._bar is not None:
            self._bar.write(line, file=sys.stderr)
        else:
            print(line, file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


class Budget:
    """``--max-seconds``: a wall-clock bound on a whole command (0 or None:
    none)."""

    def __init__(self, seconds: Optional[float]):
        self.seconds = seconds or 0.0
        self.deadline = time.monotonic() + self.seconds if self.seconds else 0.0

    def left(self) -> Optional[float]:
        """Seconds left (None: no budget; 0 once spent)."""
        if not self.deadline:
            return None
        return max(0.0, self.deadline - time.monotonic())

    @property
    def spent(self) -> bool:
        return self.left() == 0

    def cap(self, seconds: float) -> float:
        """``seconds`` (a limit; 0 meaning none), at most what is left."""
        left = self.left()
        if left is None:
            return seconds
        return min(seconds, left) if seconds else left


def add_argument(parser) -> None:
    """``--max-seconds S`` on a command's parser."""
    parser.add_argument("--max-seconds", type=float, default=0.0, metavar="S",
                        help="wall-clock bound on the whole command: what is not decided "
                             "by then is unknown (reason: budget), exit 3 (default: none)")
