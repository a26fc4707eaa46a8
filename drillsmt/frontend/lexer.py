"""Tokens of the .kyx archive syntax.

Turns text into a list of tokens with 1-based line/column positions. Tactic
blocks are not tokenised: after ``Tactic``, its optional ``"name"`` and the
optional ``.`` of the 4.x syntax, the lexer takes the raw text up to the
block's closing ``End.`` (skipping strings and comments) as one ``RAW``
token, because tactic scripts are not a language drillsmt reads.

An exercise blank (``__________``, three or more underscores: KeYmaera X's
placeholder for a part left to the student) is a ``blank`` token, so the
parser can say what it is. With ``recover=True`` a lexical error does not
raise: it becomes an ``error`` token (the error is in ``Lexer.errors``)
and lexing goes on after it, so that the parser can fail only the entry
that holds it. An unclosed comment runs to the end of the file by the
language's own rules (and whole entries are commented out that way), so
lexing stops there: nothing after it can be read without guessing. A
string or Tactic block that would run over the start of the next entry (an
entry keyword first on its line) was never closed: the error is reported
and lexing goes on at that entry.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..errors import KyxSyntaxError

# Longest first: the regex alternation takes the first that matches.
_SYMBOLS = [
    "::=", "<->", ":=", "++", "->", "<-", "<=", ">=", "!=", "^@",
    "=", "<", ">", "!", "&", "|", "+", "-", "*", "/", "^", "(", ")", "{", "}",
    "[", "]", ",", ";", "?", "'", ".", ":",
    "∧", "∨", "→", "↔", "←", "∀", "∃", "≥", "≤", "≠", "¬", "∪",
]
_UNICODE = {"∧": "&", "∨": "|", "→": "->", "↔": "<->", "←": "<-", "∀": "\\forall",
            "∃": "\\exists", "≥": ">=", "≤": "<=", "≠": "!=", "¬": "!", "∪": "++"}

_TOKEN_RE = re.compile(
    r"(?P<ws>[ \t\r\n]+)"
    r"|(?P<comment>/\*.*?\*/)"
    r"|(?P<open_comment>/\*)"
    r"|(?P<number>\d+(?:\.\d+)?)"
    r"|(?P<ident>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<backslash>\\(?:forall|exists))"
    r"|(?P<string>\"(?:[^\"\\]|\\.)*\")"
    r"|(?P<open_string>\")"
    r"|(?P<annotation>@[A-Za-z]+)"
    r"|(?P<symbol>" + "|".join(re.escape(s) for s in _SYMBOLS) + r")",
    re.S,
)

_NEXT_ENTRY = re.compile(r"\n[ \t]*(?:ArchiveEntry|Lemma|Theorem|Exercise)\b")

# A tactic ends at "End." (outside its strings and comments); an entry keyword
# first on a line before that means the block was never closed.
_TACTIC_END = re.compile(r"\"(?:[^\"\\]|\\.)*\"|/\*.*?\*/|\bEnd\s*\."
                         r"|^[ \t]*(?:ArchiveEntry|Lemma|Theorem|Exercise)\b", re.S | re.M)


@dataclass(frozen=True)
class Token:
    kind: str      # number ident string symbol annotation raw blank error eof
    text: str
    line: int
    col: int
    offset: int

    def describe(self) -> str:
        if self.kind == "eof":
            return "end of file"
        if self.kind == "raw":
            return "tactic text"
        return repr(self.text) if len(self.text) <= 40 else repr(self.text[:37] + "...")


class Lexer:
    def __init__(self, text: str, file: str, recover: bool = False):
        if text.startswith("\ufeff"):
            text = text[1:]
        self.text, self.file, self.recover = text, file, recover
        self.errors: dict = {}          # offset of an error token -> its KyxSyntaxError
        self.lines = text.split("\n")
        # offsets of line starts, for offset -> (line, col)
        self._starts = [0]
        for m in re.finditer("\n", text):
            self._starts.append(m.end())

    def where(self, offset: int) -> tuple[int, int]:
        import bisect
        i = bisect.bisect_right(self._starts, offset) - 1
        return i + 1, offset - self._starts[i] + 1

    def error(self, offset: int, expected: str, found: str, hint: str = "") -> KyxSyntaxError:
        line, col = self.where(offset)
        src = self.lines[line - 1] if line - 1 < len(self.lines) else ""
        return KyxSyntaxError(self.file, line, col, expected, found, src.rstrip("\r"), hint)

    def tokens(self) -> list[Token]:
        out: list[Token] = []
        text, i, n = self.text, 0, len(self.text)
        while i < n:
            m = _TOKEN_RE.match(text, i)
            if m is None:
                self._fault(out, self.error(i, "a token", repr(text[i])), i)
                i += 1
                continue
            kind = m.lastgroup
            if kind in ("open_comment", "open_string"):
                what = "'*/' closing this comment" if kind == "open_comment" else \
                    "'\"' closing this string"
                self._fault(out, self.error(i, what, "end of file"), i)
                break
            if kind == "number" and m.end() < n and (text[m.end()].isalpha()
                                                     or text[m.end()] == "_"):
                # "2x" or "1e5": .kyx has neither juxtaposition nor exponents
                # \w, not [A-Za-z_]: str.isalpha is true of non-ASCII letters too
                word = re.match(r"\w+", text[m.end():]).group()
                hint = (f"numbers have no exponent notation in .kyx: write {m.group()}*10^"
                        f"{word[1:]}" if re.fullmatch(r"[eE]\d+", word) else
                        f"write {m.group()}*{word} for a product")
                self._fault(out, self.error(m.end(), f"an operator after the number "
                                                     f"{m.group()}", repr(word), hint), m.end())
                i = m.end() + len(word)
                continue
            if kind == "string" and "\n" in m.group():
                # strings may span lines, but one that runs over the start of
                # the next entry was never closed: say so there, read on
                nxt = _NEXT_ENTRY.search(m.group())
                if nxt is not None:
                    kw = i + nxt.end() - len(nxt.group().lstrip())
                    self._fault(out, self.error(i, "'\"' closing this string",
                                                f"the next entry at "
                                                f"{':'.join(map(str, self.where(kw)))}"), i)
                    i = kw
                    continue
            if kind not in ("ws", "comment"):
                tok_text = m.group()
                if kind == "backslash":
                    kind = "ident"
                elif kind == "symbol" and tok_text in _UNICODE:
                    tok_text = _UNICODE[tok_text]
                    kind = "ident" if tok_text.startswith("\\") else "symbol"
                elif kind == "ident" and len(tok_text) >= 3 and not tok_text.strip("_"):
                    kind = "blank"
                line, col = self.where(i)
                out.append(Token(kind, tok_text, line, col, i))
                if kind == "ident" and tok_text == "Tactic":
                    i = self._tactic_head(m.end(), out)
                    if i < 0:
                        break
                    continue
            i = m.end()
        line, col = self.where(n)
        out.append(Token("eof", "", line, col, n))
        return out

    def _fault(self, out: list[Token], err: KyxSyntaxError, offset: int) -> None:
        if not self.recover:
            raise err
        line, col = self.where(offset)
        self.errors[offset] = err
        out.append(Token("error", "", line, col, offset))

    def _skip_blank(self, i: int) -> int:
        while True:
            m = re.compile(r"[ \t\r\n]+|/\*.*?\*/", re.S).match(self.text, i)
            if not m:
                return i
            i = m.end()

    def _tactic_head(self, i: int, out: list[Token]) -> int:
        """After ``Tactic``: the optional name, the optional ``.``/``;`` (4.x),
        then the raw text. Returns the offset of the closing ``End`` (or -1
        when the block is never closed and recovery is on)."""
        j = self._skip_blank(i)
        m = re.compile(r"\"(?:[^\"\\]|\\.)*\"").match(self.text, j)
        if m:
            line, col = self.where(j)
            out.append(Token("string", m.group(), line, col, j))
            i = m.end()
            j = self._skip_blank(i)
        if j < len(self.text) and self.text[j] in ".;":
            line, col = self.where(j)
            out.append(Token("symbol", self.text[j], line, col, j))
            i = j + 1
        return self._raw_tactic(i, out)

    def _raw_tactic(self, start: int, out: list[Token]) -> int:
        """Append the tactic's text as one RAW token; return the offset of
        its closing ``End``."""
        for m in _TACTIC_END.finditer(self.text, start):
            if m.group().startswith("End"):
                line, col = self.where(start)
                out.append(Token("raw", self.text[start:m.start()].strip(), line, col, start))
                return m.start()
            if not m.group().startswith(("\"", "/*")):
                # the next entry begins: this block was never closed
                kw = m.start() + len(m.group()) - len(m.group().lstrip())
                self._fault(out, self.error(start, "'End.' closing this Tactic block",
                                            f"the next entry at {':'.join(map(str, self.where(kw)))}"),
                            start)
                return kw
        self._fault(out, self.error(start, "'End.' closing this Tactic block", "end of file"),
                    start)
        return -1
