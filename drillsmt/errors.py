"""The single exception root of drillsmt and its few subclasses.

Every failure a user can cause (a file that does not parse, a symbol used
wrongly, an option that makes no sense) is a ``DrillsmtError``; the CLI turns
it into a message and an exit code. Anything else escaping is a bug.
"""

from __future__ import annotations


class DrillsmtError(Exception):
    """Root of every error drillsmt raises on purpose."""


class KyxSyntaxError(DrillsmtError):
    """A .kyx text that cannot be read, with the place where reading stopped.

    ``str()`` gives ``file:line:col: expected X, found Y`` followed by the
    offending source line, a caret under the column and, where a common
    mistake explains the failure, a line ``hint: ...``.
    """

    def __init__(self, file: str, line: int, col: int, expected: str, found: str,
                 source_line: str = "", hint: str = ""):
        self.file, self.line, self.col = file, line, col
        self.expected, self.found, self.source_line = expected, found, source_line
        self.hint = hint
        super().__init__(self._render())

    def _render(self) -> str:
        head = f"{self.file}:{self.line}:{self.col}: expected {self.expected}, found {self.found}"
        caret = " " * (self.col - 1) + "^"
        tail = f"\n  hint: {self.hint}" if self.hint else ""
        return f"{head}\n  {self.source_line}\n  {caret}{tail}"


class KyxSemanticError(KyxSyntaxError):
    """A well-formed text that breaks a declaration rule (undeclared symbol,
    assignment to a constant, wrong arity, ...). Same rendering as a syntax
    error: it points at the place."""


class Unsupported(DrillsmtError):
    """A construct outside drillsmt's fragment (diamonds, games, ...).

    Not a parse error: the entry was read; drillsmt just cannot check it, and
    its verdict is ``unsupported`` naming ``construct``.
    """

    def __init__(self, construct: str):
        self.construct = construct
        super().__init__(construct)
