"""What the commands share: the models of ``all``, reading and elaborating
archives, the one way errors, exit codes and Ctrl-C are reported.

What it must never do: import an engine at module level (``add_parser`` of
every command runs on each start of the CLI), or print anything but the
messages of a failure.
"""

from __future__ import annotations

import glob
import os
import sys
from typing import Iterator, List, Optional, Tuple

from ..errors import DrillsmtError
from ..options import ENCODINGS
from ..results import EXIT_ERROR, EXIT_INTERRUPTED

__all__ = ["DrillsmtError", "EXIT_ERROR", "EXIT_INTERRUPTED", "paths", "read_archive",
           "models", "error", "interrupted", "broken_pipe",
           "each_model", "os_error"]


def paths(args) -> List[str]:
    """``all`` (the models in encodings/), files and directories (their
    .kyx files) as a list of files, in order."""
    out: List[str] = []
    for p in args:
        if p == "all":
            found = sorted(glob.glob(os.path.join(ENCODINGS, "*.kyx")))
            if not found:
                raise SystemExit(f"drillsmt: no models found in {ENCODINGS}")
            out += [_shown(f) for f in found]
        elif os.path.isdir(p):
            out += sorted(glob.glob(os.path.join(p, "*.kyx"))) or [p]
        else:
            out.append(p)
    return out


def _shown(path: str) -> str:
    """A model of ``all`` as printed: relative to the current folder when
    it is below it (a checkout), else absolute (the installed models)."""
    rel = os.path.relpath(path)
    return path if rel.startswith(os.pardir) else rel


def read_archive(path: str):
    """(text, archive) of the file at ``path``. Raises ``DrillsmtError``
    (the single root: a syntax error says file:line:col with a caret and,
    where one helps, a hint)."""
    from ..checker import read_text
    from ..frontend.parser import parse_archive
    text = read_text(path)
    return text, parse_archive(text, path)


def models(path: str, name: Optional[str] = None, *, first: bool = False) -> list:
    """The elaborated entries of the archive at ``path``: every one, the one
    named ``name``, or (``first``) only the first. Raises ``DrillsmtError``
    for an unreadable file, an archive without entries or an unknown name."""
    from ..frontend.elaborate import elaborate
    text, archive = read_archive(path)
    entries = list(archive.entries)
    if name is not None:
        entries = [e for e in entries if e.name == name]
        if not entries:
            raise DrillsmtError(f"{path}: no entry named {name!r} (there are: "
                                + ", ".join(repr(e.name) for e in archive.entries) + ")")
    if not entries:
        raise DrillsmtError(f"{path}: the archive has no entry")
    if first:
        entries = entries[:1]
    return [elaborate(e, path, text, archive.shared_definitions) for e in entries]


def each_model(path_args) -> Iterator[Tuple[str, object]]:
    """(file, elaborated entry) for every entry of every file of ``path_args``
    (``paths``), lazily: a file that cannot be read stops the iteration
    there, with ``DrillsmtError``."""
    from ..frontend.elaborate import elaborate
    for path in paths(path_args):
        text, archive = read_archive(path)
        for e in archive.entries:
            yield path, elaborate(e, path, text, archive.shared_definitions)


def error(message, prefix: str = "drillsmt: error") -> int:
    """Print ``prefix: message`` on stderr; the exit code of a usage error or
    unreadable input (2)."""
    print(f"{prefix}: {message}", file=sys.stderr)
    return EXIT_ERROR


def os_error(e: OSError) -> int:
    """An OSError (a plot or file that cannot be written) as the message of
    the commands that write files."""
    return error(f"{getattr(e, 'filename', '') or ''}: {e.strerror or e}")


def interrupted(message: str = "interrupted") -> int:
    """Ctrl-C: the message on stderr and the exit code 130."""
    print(message, file=sys.stderr)
    return EXIT_INTERRUPTED


def broken_pipe(code: int = 0) -> int:
    """Output piped into ``head`` & co. that closed early: stop quietly
    with ``code``."""
    sys.stderr.close()
    return code
