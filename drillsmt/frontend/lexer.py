"""Tokens of the .kyx archive syntax.

Turns text into a list of tokens with 1-based line/column positions. Tactic
blocks are not tokenised: after ``Tactic "name"`` the lexer takes the raw text
up to the block's closing ``End.`` (skipping strings and comments) as one
``RAW`` token, because tactic scripts are not a language drillsmt reads.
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

_TACTIC_END = re.compile(r"\"(?:[^\"\\]|\\.)*\"|/\*.*?\*/|\bEnd\s*\.", re.S)


@dataclass(frozen=True)
class Token:
    kind: str      # number ident string symbol annotation raw eof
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
    def __init__(self, text: str, file: str):
        if text.startswith("\ufeff"):
            text = text[1:]
        self.text, self.file = text, file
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
                raise self.error(i, "a token", repr(text[i]))
            kind = m.lastgroup
            if kind == "open_comment":
                raise self.error(i, "'*/' closing this comment", "end of file")
            if kind == "open_string":
                raise self.error(i, "'\"' closing this string", "end of file")
            if kind == "number" and m.end() < n and (text[m.end()].isalpha()
                                                     or text[m.end()] == "_"):
                # "2x" or "1e5": .kyx has neither juxtaposition nor exponents
                word = re.match(r"[A-Za-z_][A-Za-z0-9_]*", text[m.end():]).group()
                hint = (f"numbers have no exponent notation in .kyx: write {m.group()}*10^"
                        f"{word[1:]}" if re.fullmatch(r"[eE]\d+", word) else
                        f"write {m.group()}*{word} for a product")
                raise self.error(m.end(), f"an operator after the number {m.group()}",
                                 repr(word), hint)
            if kind not in ("ws", "comment"):
                tok_text = m.group()
                if kind == "backslash":
                    kind = "ident"
                elif kind == "symbol" and tok_text in _UNICODE:
                    tok_text = _UNICODE[tok_text]
                    kind = "ident" if tok_text.startswith("\\") else "symbol"
                line, col = self.where(i)
                out.append(Token(kind, tok_text, line, col, i))
                if (kind == "string" and len(out) >= 2 and out[-2].kind == "ident"
                        and out[-2].text == "Tactic"):
                    i = self._raw_tactic(m.end(), out)
                    continue
            i = m.end()
        line, col = self.where(n)
        out.append(Token("eof", "", line, col, n))
        return out

    def _raw_tactic(self, start: int, out: list[Token]) -> int:
        """Append the tactic's text as one RAW token; return the offset of
        its closing ``End``."""
        for m in _TACTIC_END.finditer(self.text, start):
            if m.group().startswith("End"):
                line, col = self.where(start)
                out.append(Token("raw", self.text[start:m.start()].strip(), line, col, start))
                return m.start()
        raise self.error(start, "'End.' closing this Tactic block", "end of file")
